//! The sbatch scripts of a sweep on Slurm, one per stage, written into `DIR/slurm/` so that
//! people can read them and submit them again by hand.
//!
//! Each array task runs `mdrl sweep-task DIR --stage STAGE --index $SLURM_ARRAY_TASK_ID` in the
//! background and forwards a SIGTERM to it: Slurm sends one to the batch shell 120 s before the
//! time limit (`--signal=B:TERM@120`), and to every process of the job when it preempts,
//! requeues or cancels it. The task then saves its checkpoint and exits with
//! [`EXIT_INTERRUPTED`]. If the job is still RUNNING at that point, the signal was the time
//! limit's warning, and the script requeues its own task (`--requeue` allows it); if Slurm is
//! already ending the job (a requeue or a preemption, which requeue it themselves, or a
//! cancel, which must not be undone), its state is no longer RUNNING and the script leaves it
//! alone. A requeued task finds its checkpoint and resumes.

use std::path::{Path, PathBuf};

use mdrl_slurm::{EXIT_INTERRUPTED, SlurmOptions, quoted, run_forwarding_term};

/// How far ahead of its time limit a task is warned.
pub const WARNING_S: u32 = 120;

/// A stage's script.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// One task per run.
    Train,
    /// One task per run and baseline replica, after every training task succeeded.
    Evaluate,
}

impl Stage {
    /// The name used in the script's file, its job name and `mdrl sweep-task --stage`.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Train => "train",
            Stage::Evaluate => "evaluate",
        }
    }

    /// The script's file name in `DIR/slurm/`.
    pub fn script_file(self) -> String {
        format!("{}.sbatch", self.name())
    }

    /// The log of array task `index` of job `job`, relative to `DIR/slurm/logs/` (sbatch's
    /// `%A_%a`).
    pub fn log_file(self, job: &str, index: usize) -> String {
        format!("{}-{job}_{index}.log", self.name())
    }
}

/// Everything a script needs.
pub struct ScriptInput<'a> {
    /// The sweep's name (for the job name).
    pub sweep_name: &'a str,
    /// The sweep directory, absolute.
    pub dir: &'a Path,
    /// The working directory the tasks run in (where relative world paths resolve), absolute.
    pub workdir: PathBuf,
    /// The `mdrl` binary the tasks run, absolute.
    pub mdrl: PathBuf,
    /// Tasks in the stage (array indices 0 to tasks − 1).
    pub tasks: usize,
    /// Array tasks run at once (`%K`), from `--jobs`.
    pub at_once: usize,
    /// The sbatch options.
    pub options: &'a SlurmOptions,
}

/// The stage's sbatch script.
pub fn render(stage: Stage, input: &ScriptInput) -> String {
    let dir = input.dir.display();
    let mut sbatch = vec![
        format!("--job-name=mdrl-{}-{}", input.sweep_name, stage.name()),
        format!(
            "--array=0-{}%{}",
            input.tasks.saturating_sub(1),
            input.at_once.max(1)
        ),
        format!("--output={dir}/slurm/logs/{}-%A_%a.log", stage.name()),
        "--open-mode=append".to_string(),
        format!("--chdir={}", input.workdir.display()),
        "--requeue".to_string(),
        format!("--signal=B:TERM@{WARNING_S}"),
        format!("--cpus-per-task={}", input.options.cpus_per_task()),
    ];
    if stage == Stage::Evaluate {
        // Without every run trained there is nothing to evaluate: the job goes rather than
        // waiting for ever.
        sbatch.push("--kill-on-invalid-dep=yes".to_string());
    }
    sbatch.extend(input.options.sbatch_lines());

    let resubmit = match stage {
        Stage::Train => format!("sbatch --parsable {dir}/slurm/{}", stage.script_file()),
        Stage::Evaluate => format!(
            "sbatch --parsable --dependency=afterok:TRAIN_JOB {dir}/slurm/{}",
            stage.script_file()
        ),
    };
    let what = match stage {
        Stage::Train => "trains one run (a config x seed)",
        Stage::Evaluate => {
            "chooses one run's weights by the checkpoint rule and evaluates them, or evaluates one baseline replica"
        }
    };
    let mut text = format!(
        "#!/bin/bash\n\
         # Sweep {name}, stage {stage}: written by `mdrl sweep --executor slurm`. Array task i\n\
         # {what}: task i of `mdrl sweep {dir}/sweep.json --out {dir} --status`.\n\
         # Submit again by hand with: {resubmit}\n\
         # Finished tasks return at once; interrupted ones resume from their checkpoints.\n",
        name = input.sweep_name,
        stage = stage.name(),
    );
    for option in &sbatch {
        text.push_str(&format!("#SBATCH {option}\n"));
    }
    text.push_str(&run_forwarding_term(
        "task ${SLURM_ARRAY_TASK_ID} of job ${SLURM_ARRAY_JOB_ID}",
        &format!(
            "{} sweep-task {} --stage {} --index \"$SLURM_ARRAY_TASK_ID\"",
            quoted(&input.mdrl),
            quoted(input.dir),
            stage.name()
        ),
    ));
    // Stopped by a signal with its checkpoint saved: requeued if the job still runs (the time
    // limit's warning); a requeue, a preemption or a cancel has moved it on already.
    text.push_str(&format!(
        r#"if [ "$status" = {EXIT_INTERRUPTED} ]; then
  state=$(squeue -h -j "$SLURM_JOB_ID" -o %T 2> /dev/null)
  if [ "$state" = RUNNING ]; then
    echo "stopped before the time limit: requeued to resume from the checkpoint"
    scontrol requeue "$SLURM_JOB_ID"
  fi
fi
exit "$status"
"#
    ));
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input<'a>(options: &'a SlurmOptions) -> ScriptInput<'a> {
        ScriptInput {
            sweep_name: "tiny",
            dir: Path::new("/shared/results/tiny"),
            workdir: PathBuf::from("/shared/mdrl"),
            mdrl: PathBuf::from("/shared/bin/it's/mdrl"),
            tasks: 4,
            at_once: 2,
            options,
        }
    }

    #[test]
    fn the_training_script_is_a_throttled_requeueable_array_with_the_options_given() {
        let options = SlurmOptions {
            partition: Some("gpu".into()),
            time: Some("2:00:00".into()),
            gres: Some("gpu:1".into()),
            cpus: Some(4),
            extra: vec!["--qos=long".into()],
            ..SlurmOptions::default()
        };
        let text = render(Stage::Train, &input(&options));
        for line in [
            "#SBATCH --array=0-3%2",
            "#SBATCH --requeue",
            "#SBATCH --signal=B:TERM@120",
            "#SBATCH --output=/shared/results/tiny/slurm/logs/train-%A_%a.log",
            "#SBATCH --chdir=/shared/mdrl",
            "#SBATCH --cpus-per-task=4",
            "#SBATCH --partition=gpu",
            "#SBATCH --time=2:00:00",
            "#SBATCH --gres=gpu:1",
            "#SBATCH --qos=long",
        ] {
            assert!(text.lines().any(|l| l == line), "{line} missing:\n{text}");
        }
        assert!(!text.contains("--account"));
        assert!(!text.contains("kill-on-invalid-dep"));
        // The binary's path is one quoted word, whatever it holds.
        assert!(text.contains(
            r"'/shared/bin/it'\''s/mdrl' sweep-task '/shared/results/tiny' --stage train"
        ));
        // Every #SBATCH line comes before the first command, or sbatch ignores it.
        let lines: Vec<&str> = text.lines().collect();
        let first_command = lines.iter().position(|l| l.starts_with("set -u")).unwrap();
        let last_option = lines
            .iter()
            .rposition(|l| l.starts_with("#SBATCH"))
            .unwrap();
        assert!(last_option < first_command);
    }

    #[test]
    fn the_evaluation_script_goes_when_training_failed() {
        let options = SlurmOptions::default();
        let text = render(Stage::Evaluate, &input(&options));
        assert!(
            text.lines()
                .any(|l| l == "#SBATCH --kill-on-invalid-dep=yes")
        );
        assert!(text.lines().any(|l| l == "#SBATCH --cpus-per-task=1"));
        assert!(text.contains("--stage evaluate"));
    }
}
