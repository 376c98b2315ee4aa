//! Slurm, as mdrl uses it: the sbatch options of a submission ([`SlurmOptions`]), and Slurm's
//! own commands run as child processes ([`client`]). The sweep's executor (`mdrl sweep
//! --executor slurm`) and the server's (`mdrl serve --executor slurm`) both submit through it,
//! so a cluster sees one way of asking.
#![forbid(unsafe_code)]

pub mod client;

use std::path::Path;

/// The exit status of a task stopped by a signal after saving its checkpoint (EX_TEMPFAIL).
pub const EXIT_INTERRUPTED: u8 = 75;

/// The sbatch options both stages share, from the command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--time`.
    pub time: Option<String>,
    /// `--cpus-per-task` (1 where not given: one task is one training run's compute).
    pub cpus: Option<u32>,
    /// `--gres`.
    pub gres: Option<String>,
    /// Further options, each written as an `#SBATCH` line.
    pub extra: Vec<String>,
}

impl SlurmOptions {
    /// The `#SBATCH` options these ask for, after the ones a script sets itself.
    pub fn sbatch_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for (flag, value) in [
            ("partition", &self.partition),
            ("account", &self.account),
            ("time", &self.time),
            ("gres", &self.gres),
        ] {
            if let Some(value) = value {
                lines.push(format!("--{flag}={value}"));
            }
        }
        lines.extend(self.extra.iter().cloned());
        lines
    }

    /// The `--cpus-per-task` a task gets: 1 where not given (one task is one training run).
    pub fn cpus_per_task(&self) -> u32 {
        self.cpus.unwrap_or(1)
    }

    /// Refuses a value that cannot go into a script line, naming its flag.
    pub fn check(&self) -> Result<(), String> {
        let named = [
            ("--partition", &self.partition),
            ("--account", &self.account),
            ("--time", &self.time),
            ("--gres", &self.gres),
        ];
        for (flag, value) in named {
            if let Some(value) = value {
                check_word(flag, value)?;
            }
        }
        for value in &self.extra {
            check_word("--sbatch-arg", value)?;
            if !value.starts_with('-') {
                return Err(format!(
                    "--sbatch-arg {value:?}: expected an sbatch option (e.g. --qos=long)"
                ));
            }
        }
        Ok(())
    }
}

/// A value for one `#SBATCH` line: no whitespace (sbatch reads the line's first word) and
/// nothing empty.
fn check_word(flag: &str, value: &str) -> Result<(), String> {
    if value.is_empty() || value.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err(format!(
            "{flag} {value:?}: expected one word, without spaces or line breaks"
        ));
    }
    Ok(())
}

/// The body of a batch script after its `#SBATCH` lines: `hello` echoed (what the task is),
/// then `command` run in the background with its compute threads set to the CPUs Slurm gave,
/// every SIGTERM to the batch shell passed on to it, and its exit status left in `$status`
/// once it has ended. Slurm signals the batch shell (`--signal=B:`, `scancel --batch`), and a
/// shell that died of the signal would take the command down with it before it could
/// checkpoint; a shell waiting in the foreground would not act on the signal until the
/// command ended.
pub fn run_forwarding_term(hello: &str, command: &str) -> String {
    format!(
        r#"
set -u
export RAYON_NUM_THREADS="${{SLURM_CPUS_PER_TASK:-1}}"
echo "{hello} on $(hostname), restart ${{SLURM_RESTART_COUNT:-0}}, $(date -u +%FT%TZ)"
{command} &
task=$!
trap 'kill -TERM "$task" 2> /dev/null' TERM
while :; do
  wait "$task"
  kill -0 "$task" 2> /dev/null || break
done
wait "$task"
status=$?
"#
    )
}

/// A path as one bash word, in single quotes.
pub fn quoted(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_that_would_break_its_line_is_refused_naming_the_flag() {
        let spaced = SlurmOptions {
            partition: Some("a b".into()),
            ..SlurmOptions::default()
        };
        assert!(spaced.check().unwrap_err().starts_with("--partition"));
        let broken = SlurmOptions {
            extra: vec!["--qos=x\nrm -rf /".into()],
            ..SlurmOptions::default()
        };
        assert!(broken.check().unwrap_err().starts_with("--sbatch-arg"));
        let bare = SlurmOptions {
            extra: vec!["qos=long".into()],
            ..SlurmOptions::default()
        };
        assert!(bare.check().unwrap_err().starts_with("--sbatch-arg"));
        assert!(SlurmOptions::default().check().is_ok());
    }

    #[test]
    fn options_become_sbatch_lines_in_a_fixed_order() {
        let options = SlurmOptions {
            gres: Some("gpu:1".into()),
            partition: Some("gpu".into()),
            extra: vec!["--qos=long".into()],
            ..SlurmOptions::default()
        };
        assert_eq!(
            options.sbatch_lines(),
            vec!["--partition=gpu", "--gres=gpu:1", "--qos=long"]
        );
        assert_eq!(options.cpus_per_task(), 1);
    }

    #[test]
    fn a_path_is_one_quoted_word() {
        assert_eq!(quoted(Path::new("/a/it's b")), r"'/a/it'\''s b'");
    }
}
