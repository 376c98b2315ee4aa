//! `mdrl sweep --status`: each task's state, one line each. What its files say is done comes
//! first (the truth for either executor); for a sweep submitted to Slurm, the state of its array
//! tasks follows, and a task Slurm ended badly shows the tail of its log.

use std::path::Path;

use super::slurm::SLURM_DIR;
use super::slurm::jobs::JobsFile;
use super::slurm::script::Stage;
use super::spec::SweepSpec;
use super::task::{self, Task};
use mdrl_slurm::client::{self as tools, TaskState};

/// Lines of a failed task's log shown.
const LOG_TAIL_LINES: usize = 8;

/// Slurm's states for a task that ended without finishing its work.
const ENDED_BADLY: [&str; 8] = [
    "FAILED",
    "TIMEOUT",
    "OUT_OF_MEMORY",
    "NODE_FAIL",
    "BOOT_FAIL",
    "DEADLINE",
    "CANCELLED",
    "PREEMPTED",
];

/// The status lines of every task of `spec` in `dir`.
pub fn lines(spec: &SweepSpec, dir: &Path) -> Vec<String> {
    let submission = JobsFile::read(dir).submissions.last().cloned();
    let mut out = Vec::new();
    let states = match &submission {
        Some(s) => {
            out.push(format!(
                "submitted to Slurm: training job {} ({} tasks), evaluation job {} ({} tasks, after the training)",
                s.train_job, s.train_tasks, s.evaluate_job, s.evaluate_tasks
            ));
            tools::array_states(&[&s.train_job, &s.evaluate_job])
        }
        None => Default::default(),
    };
    // Task::training is Task::all's runs in order: the k-th run is training task k.
    let mut runs_seen = 0;
    for (index, task) in Task::all(spec).iter().enumerate() {
        let train_index = matches!(task, Task::Run { .. }).then(|| {
            runs_seen += 1;
            runs_seen - 1
        });
        let mut line = format!("{}: {}", task.label(spec), task::progress(spec, dir, task));
        let mut tails = Vec::new();
        if let Some(s) = &submission {
            let stages = [
                train_index.map(|i| (Stage::Train, &s.train_job, i)),
                Some((Stage::Evaluate, &s.evaluate_job, index)),
            ];
            for (stage, job, i) in stages.into_iter().flatten() {
                let state = states.get(&(job.clone(), i));
                line.push_str(&format!("; {} {job}_{i} {}", stage.name(), describe(state)));
                if state.is_some_and(|s| ENDED_BADLY.contains(&s.state.as_str())) {
                    tails.extend(log_tail(dir, stage, job, i));
                }
            }
        }
        out.push(line);
        out.extend(tails);
    }
    out
}

fn describe(state: Option<&TaskState>) -> String {
    match state {
        Some(s) if s.detail.is_empty() || s.detail == "None" => s.state.clone(),
        Some(s) => format!("{} ({})", s.state, s.detail),
        None => "unknown to Slurm (not yet listed, or ended long ago)".to_string(),
    }
}

/// The last lines of the task's log, indented under its line.
fn log_tail(dir: &Path, stage: Stage, job: &str, index: usize) -> Vec<String> {
    let path = dir
        .join(SLURM_DIR)
        .join("logs")
        .join(stage.log_file(job, index));
    // A task that never started (its dependency failed) has none.
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Vec::new();
    };
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut tail = vec![format!("    {}:", path.display())];
    tail.extend(
        lines[lines.len().saturating_sub(LOG_TAIL_LINES)..]
            .iter()
            .map(|l| format!("    | {l}")),
    );
    tail
}
