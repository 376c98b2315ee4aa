//! Slurm's own commands, run as child processes: `sbatch` to submit, `squeue` for the jobs
//! Slurm still holds, and `sacct` (where accounting is on) or `scontrol show job` (for the jobs
//! slurmctld still remembers) for those that ended. Every failure is one line naming the tool.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Where `tool` is on PATH, if it is.
pub fn find_on_path(tool: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(tool))
        .find(|candidate| candidate.is_file())
}

/// The last non-empty line of a tool's error output: sbatch's reason, without its usage text.
fn reason(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    match lines.as_slice() {
        [] => "no reason given".to_string(),
        [only] => only.to_string(),
        // sbatch says `sbatch: error: invalid partition specified: X` and then
        // `sbatch: error: Batch job submission failed: Invalid partition name specified`: both.
        [.., before, last] => format!("{before}; {last}"),
    }
}

/// Runs `sbatch` on `script` with `args` first; the job id (`--parsable` prints `ID` or
/// `ID;CLUSTER`), or sbatch's reason for refusing.
pub fn sbatch(script: &Path, args: &[String]) -> Result<String, String> {
    let output = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(|e| format!("sbatch cannot be run: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "sbatch refused the job: {}",
            reason(&output.stderr)
        ));
    }
    let printed = String::from_utf8_lossy(&output.stdout);
    let id = printed
        .lines()
        .last()
        .and_then(|line| line.split(';').next())
        .map(str::trim)
        .unwrap_or_default();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(format!("sbatch printed no job id: {printed:?}"));
    }
    Ok(id.to_string())
}

/// Asks sbatch whether it would take `script` (`--test-only`: slurmctld checks the partition,
/// account, limits and resources, and nothing is queued).
pub fn sbatch_would_take(script: &Path) -> Result<(), String> {
    let output = Command::new("sbatch")
        .arg("--test-only")
        .arg(script)
        .output()
        .map_err(|e| format!("sbatch cannot be run: {e}"))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!(
            "sbatch refused the job: {}",
            reason(&output.stderr)
        ))
    }
}

/// Cancels `job` (used when the second of two submissions fails, so no half-sweep is queued).
pub fn scancel(job: &str) {
    let _ = Command::new("scancel").arg(job).output();
}

/// Sends SIGTERM to every process of a running `job`, its batch shell included (`scancel
/// --signal=TERM --full`): the shell passes it on, and the run checkpoints and exits. A job
/// still pending has no process to signal, and is cancelled outright.
pub fn terminate(job: &str) -> Result<(), String> {
    let pending = job_state(job).is_some_and(|s| s.state == "PENDING");
    let mut command = Command::new("scancel");
    if !pending {
        command.args(["--signal=TERM", "--full"]);
    }
    let output = command
        .arg(job)
        .output()
        .map_err(|e| format!("scancel cannot be run: {e}"))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!("scancel refused: {}", reason(&output.stderr)))
    }
}

/// The state of one job that is not an array: squeue's while Slurm holds it, then sacct's or
/// scontrol's once it ended; `None` where no tool knows it (it ended long ago, or Slurm is
/// gone).
pub fn job_state(job: &str) -> Option<TaskState> {
    if let Some(lines) = lines_of("squeue", &["-h", "-j", job, "-o", "%T|%r"])
        && let Some(state) = lines.first().and_then(|l| squeue_state(l))
    {
        return Some(state);
    }
    if let Some(lines) = lines_of(
        "sacct",
        &["-n", "-P", "-X", "-j", job, "-o", "State,ExitCode"],
    ) && let Some(state) = lines.first().and_then(|l| sacct_state(l))
    {
        return Some(state);
    }
    let lines = lines_of("scontrol", &["show", "job", "-o", job])?;
    let fields = scontrol_fields(lines.first()?);
    scontrol_state(&fields)
}

/// The lines `tool` prints with `args`, if it runs and succeeds.
fn lines_of(tool: &str, args: &[&str]) -> Option<Vec<String>> {
    let output = Command::new(tool).args(args).output().ok()?;
    output.status.success().then(|| {
        String::from_utf8_lossy(&output.stdout)
            .lines()
            .map(str::to_string)
            .collect()
    })
}

/// squeue's `STATE|REASON`.
fn squeue_state(line: &str) -> Option<TaskState> {
    let (state, reason) = line.split_once('|')?;
    Some(TaskState {
        state: state.trim().to_string(),
        detail: reason.trim().to_string(),
    })
}

/// sacct's `STATE|EXITCODE` (`CANCELLED by 0` is CANCELLED).
fn sacct_state(line: &str) -> Option<TaskState> {
    let (state, exit) = line.split_once('|')?;
    Some(TaskState {
        state: state.split_whitespace().next()?.to_string(),
        detail: format!("exit code {}", exit.trim()),
    })
}

/// One line of `scontrol show job -o` as its `KEY=VALUE` fields.
fn scontrol_fields(line: &str) -> BTreeMap<&str, &str> {
    line.split_whitespace()
        .filter_map(|field| field.split_once('='))
        .collect()
}

/// A job's state from its scontrol fields: its reason while it has one, else its exit code.
fn scontrol_state(fields: &BTreeMap<&str, &str>) -> Option<TaskState> {
    let detail = match (fields.get("Reason"), fields.get("ExitCode")) {
        (Some(reason), _) if *reason != "None" => reason.to_string(),
        (_, Some(exit)) => format!("exit code {exit}"),
        _ => String::new(),
    };
    Some(TaskState {
        state: fields.get("JobState")?.to_string(),
        detail,
    })
}

/// Whether Slurm's state is one of a job that has not ended (it waits, runs or is being
/// requeued or wound down).
pub fn is_live(state: &str) -> bool {
    matches!(
        state,
        "PENDING"
            | "RUNNING"
            | "CONFIGURING"
            | "COMPLETING"
            | "REQUEUED"
            | "REQUEUE_FED"
            | "REQUEUE_HOLD"
            | "RESIZING"
            | "SUSPENDED"
            | "STOPPED"
            | "SIGNALING"
            | "STAGE_OUT"
    )
}

/// The state of one array task of a job, as Slurm names it (PENDING, RUNNING, COMPLETED,
/// FAILED, ...), with its reason where Slurm gives one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskState {
    /// Slurm's state.
    pub state: String,
    /// Why it waits, or how it ended (squeue's reason, sacct's exit code).
    pub detail: String,
}

/// Every array task Slurm knows of `jobs`, by (job id, array index): squeue for those it still
/// holds, then sacct, or scontrol where accounting is off, for those that ended. Empty where
/// none of the tools answers.
pub fn array_states(jobs: &[&str]) -> BTreeMap<(String, usize), TaskState> {
    let mut states = BTreeMap::new();
    ended_states(jobs, &mut states);
    // squeue's view is the newest: it overrides what the accounting says.
    let list = jobs.join(",");
    for line in lines_of("squeue", &["-h", "-r", "-j", &list, "-o", "%i|%T|%r"]).unwrap_or_default()
    {
        if let Some((id, rest)) = line.split_once('|')
            && let Some(state) = squeue_state(rest)
        {
            for key in array_tasks(id) {
                states.insert(key, state.clone());
            }
        }
    }
    states
}

/// `JOB_INDEX`, or `JOB_[RANGES]` for array tasks not yet started, into (job, index) pairs.
fn array_tasks(id: &str) -> Vec<(String, usize)> {
    let Some((job, indices)) = id.trim().split_once('_') else {
        return Vec::new();
    };
    let indices = indices.trim_start_matches('[').trim_end_matches(']');
    expand_indices(indices)
        .into_iter()
        .map(|index| (job.to_string(), index))
        .collect()
}

/// Slurm's array index list (`3`, `0-9%2`, `1,4-6`) as indices; the throttle `%K` is dropped.
fn expand_indices(text: &str) -> Vec<usize> {
    let list = text.split('%').next().unwrap_or_default();
    let mut indices = Vec::new();
    for part in list.split(',') {
        let bounds: Option<(usize, usize)> = match part.split_once('-') {
            Some((a, b)) => a.parse().ok().zip(b.parse().ok()),
            None => part.parse().ok().map(|i| (i, i)),
        };
        // A list too long to be a sweep's is not expanded.
        if let Some((first, last)) = bounds
            && last >= first
            && last - first < 100_000
        {
            indices.extend(first..=last);
        }
    }
    indices
}

fn ended_states(jobs: &[&str], states: &mut BTreeMap<(String, usize), TaskState>) {
    let list = jobs.join(",");
    let sacct = ["-n", "-P", "-X", "-j", &list, "-o", "JobID,State,ExitCode"];
    if let Some(lines) = lines_of("sacct", &sacct) {
        for line in lines {
            if let Some((id, rest)) = line.split_once('|')
                && let Some(state) = sacct_state(rest)
            {
                for key in array_tasks(id) {
                    states.insert(key, state.clone());
                }
            }
        }
        return;
    }
    // No accounting: slurmctld remembers an ended job for MinJobAge seconds.
    for job in jobs {
        for line in lines_of("scontrol", &["show", "job", "-o", job]).unwrap_or_default() {
            let fields = scontrol_fields(&line);
            let (Some(array_job), Some(indices), Some(state)) = (
                fields.get("ArrayJobId"),
                fields.get("ArrayTaskId"),
                scontrol_state(&fields),
            ) else {
                continue;
            };
            for index in expand_indices(indices) {
                states.insert((array_job.to_string(), index), state.clone());
            }
        }
    }
}

/// Whether any of `jobs` is still queued or running.
pub fn any_active(jobs: &[&str]) -> bool {
    let list = jobs.join(",");
    Command::new("squeue")
        .args(["-h", "-j", &list, "-o", "%i"])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.iter().all(u8::is_ascii_whitespace))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_tool_s_line_gives_the_state_and_its_detail() {
        let state = |state: &str, detail: &str| TaskState {
            state: state.into(),
            detail: detail.into(),
        };
        assert_eq!(
            squeue_state("PENDING|BeginTime"),
            Some(state("PENDING", "BeginTime"))
        );
        assert_eq!(
            sacct_state("CANCELLED by 0|75:0"),
            Some(state("CANCELLED", "exit code 75:0"))
        );
        let line = "JobId=33 ArrayJobId=33 ArrayTaskId=0%1 JobState=CANCELLED Reason=DependencyNeverSatisfied ExitCode=0:0";
        let fields = scontrol_fields(line);
        assert_eq!(fields.get("ArrayTaskId"), Some(&"0%1"));
        assert_eq!(
            scontrol_state(&fields),
            Some(state("CANCELLED", "DependencyNeverSatisfied"))
        );
        let ended = scontrol_fields("JobState=COMPLETED Reason=None ExitCode=0:0");
        assert_eq!(
            scontrol_state(&ended),
            Some(state("COMPLETED", "exit code 0:0"))
        );
        assert_eq!(squeue_state("no separator"), None);
    }

    #[test]
    fn array_task_ids_split_into_job_and_indices() {
        let job = |indices: &[usize]| -> Vec<(String, usize)> {
            indices.iter().map(|&i| ("123".to_string(), i)).collect()
        };
        assert_eq!(array_tasks("123_4"), job(&[4]));
        assert_eq!(array_tasks(" 123_0 "), job(&[0]));
        // Tasks not yet started, as sacct and scontrol list them.
        assert_eq!(array_tasks("123_[2-5%2]"), job(&[2, 3, 4, 5]));
        assert_eq!(array_tasks("123_[0,3-4]"), job(&[0, 3, 4]));
        assert_eq!(expand_indices("0%1"), vec![0]);
        // A plain job is no array task.
        assert_eq!(array_tasks("123"), job(&[]));
    }

    #[test]
    fn a_refusal_keeps_sbatch_s_last_two_lines() {
        let stderr = b"sbatch: error: invalid partition specified: nosuch\nsbatch: error: Batch job submission failed: Invalid partition name specified\n";
        assert_eq!(
            reason(stderr),
            "sbatch: error: invalid partition specified: nosuch; sbatch: error: Batch job submission failed: Invalid partition name specified"
        );
        assert_eq!(reason(b"\n"), "no reason given");
    }
}
