//! `DIR/slurm/jobs.json`: the job ids of every submission of a sweep to Slurm, newest last, so
//! that `mdrl sweep --status` can ask Slurm about them and a second submission can tell that
//! the first still runs.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::{SLURM_DIR, Submitted};
use crate::sweep::layout;

/// The file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JobsFile {
    /// Oldest first.
    pub submissions: Vec<Submission>,
}

/// One `mdrl sweep --executor slurm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    /// The training array's job id.
    pub train_job: String,
    /// The evaluation array's job id.
    pub evaluate_job: String,
    /// Array tasks of each.
    pub train_tasks: usize,
    /// Array tasks of the evaluation.
    pub evaluate_tasks: usize,
    /// When, seconds since 1970 (UTC).
    pub submitted_unix_s: u64,
}

impl Submission {
    /// A record of `submitted`, made now.
    pub fn now(submitted: &Submitted) -> Self {
        Self {
            train_job: submitted.train_job.clone(),
            evaluate_job: submitted.evaluate_job.clone(),
            train_tasks: submitted.train_tasks,
            evaluate_tasks: submitted.evaluate_tasks,
            submitted_unix_s: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }
}

impl JobsFile {
    fn path(sweep: &Path) -> PathBuf {
        sweep.join(SLURM_DIR).join("jobs.json")
    }

    /// The sweep's record; empty where it was never submitted to Slurm.
    pub fn read(sweep: &Path) -> Self {
        layout::read_json(&Self::path(sweep)).unwrap_or_default()
    }

    /// Writes it back, atomically.
    pub fn write(&self, sweep: &Path) -> Result<(), String> {
        layout::write_json(&Self::path(sweep), self)
    }
}
