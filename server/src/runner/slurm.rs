//! The runner's Slurm executor (`mdrl serve --executor slurm`): a run is a Slurm job instead of
//! a thread, and the rest of the API does not change.
//!
//! - Creating or resuming a run writes `slurm-job.sbatch` into its directory, which runs
//!   `mdrl train --resume DIR` there, and submits it. A refusal is answered 422 with sbatch's
//!   reason, and a new run's directory is removed.
//! - A watcher thread per run follows the job. It reads squeue (then sacct or scontrol) for
//!   queued and running, and the run's `metrics.jsonl` for the progress events. When the job
//!   ends it records finished, stopped, interrupted or failed from the run's checkpoint and
//!   Slurm's state. The run directory must be on a filesystem the nodes share.
//! - Stop sends `scancel --signal=TERM --full`: the run checkpoints first (a pending job is
//!   simply cancelled). A server that shuts down leaves its jobs running. Started again, it
//!   finds them by `slurm-job.json` and follows them again.

use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::{Duration, Instant};

use mdrl_learn::MetricRecord;
use mdrl_slurm::{SlurmOptions, client, quoted, run_forwarding_term};
use serde::{Deserialize, Serialize};

use super::{Inner, SHUTTING_DOWN, STOP_REQUESTED};
use crate::error::ApiError;
use crate::events::Progress;
use crate::run_status::{RunStatus, unix_now};

/// The run's sbatch script, in its directory.
pub const SCRIPT_FILE: &str = "slurm-job.sbatch";
/// The run's current job id.
pub const JOB_FILE: &str = "slurm-job.json";

/// How the server submits runs to Slurm.
#[derive(Debug, Clone)]
pub struct SlurmExecutor {
    /// The sbatch options (`--partition` and the rest of `mdrl serve`'s flags).
    pub options: SlurmOptions,
    /// The `mdrl` binary the jobs run, on the shared filesystem.
    pub mdrl: PathBuf,
    /// How often a watcher asks Slurm and reads the metrics.
    pub poll: Duration,
}

/// `slurm-job.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The job id sbatch gave.
    pub job: String,
    /// When it was submitted, seconds since 1970 (UTC).
    pub submitted_unix_s: u64,
}

/// The run's current job, if it was ever submitted.
pub fn read_job(dir: &Path) -> Option<JobRecord> {
    let bytes = std::fs::read(dir.join(JOB_FILE)).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// Whether the run in `dir` has a job that Slurm still holds (queued or running).
pub fn has_live_job(dir: &Path) -> bool {
    read_job(dir)
        .and_then(|record| client::job_state(&record.job))
        .is_some_and(|state| client::is_live(&state.state))
}

/// The script of run `dir`.
fn render(executor: &SlurmExecutor, id: &str, dir: &Path) -> String {
    let mut options = vec![
        format!("--job-name=mdrl-{id}"),
        format!("--output={}/slurm-%j.log", dir.display()),
        "--open-mode=append".to_string(),
        format!("--chdir={}", dir.display()),
        // Preempted, Slurm queues it again, and it resumes from its checkpoint.
        "--requeue".to_string(),
        format!("--cpus-per-task={}", executor.options.cpus_per_task()),
    ];
    options.extend(executor.options.sbatch_lines());
    let mut text = format!(
        "#!/bin/bash\n# Run {id} of `mdrl serve --executor slurm`: trains it from its checkpoint (or from\n# step 0) to its step budget. A SIGTERM makes it checkpoint and exit.\n"
    );
    for option in options {
        text.push_str(&format!("#SBATCH {option}\n"));
    }
    text.push_str(&run_forwarding_term(
        "job ${SLURM_JOB_ID}",
        &format!(
            "{} train --resume {} --quiet",
            quoted(&executor.mdrl),
            quoted(dir)
        ),
    ));
    text.push_str("exit \"$status\"\n");
    text
}

/// Writes run `id`'s script and submits it; the job id, also written to `slurm-job.json`. A
/// refusal is a 422 naming sbatch's reason.
pub fn submit(executor: &SlurmExecutor, id: &str, dir: &Path) -> Result<String, ApiError> {
    let dir = std::path::absolute(dir)
        .map_err(|e| ApiError::internal(format!("run {id}'s directory: {e}")))?;
    let script = dir.join(SCRIPT_FILE);
    mdrl_learn::run_dir::write_atomic(&script, render(executor, id, &dir).as_bytes())
        .map_err(|e| ApiError::internal(format!("writing {}: {e}", script.display())))?;
    let job = client::sbatch(&script, &[]).map_err(|reason| {
        let mut error = ApiError::with_status(
            axum::http::StatusCode::UNPROCESSABLE_ENTITY,
            format!("Slurm did not take the run: {reason}"),
        );
        error.field = Some("executor".to_string());
        error
    })?;
    let record = JobRecord {
        job: job.clone(),
        submitted_unix_s: unix_now(),
    };
    let text = serde_json::to_vec_pretty(&record).expect("a job record serialises");
    mdrl_learn::run_dir::write_atomic(&dir.join(JOB_FILE), &text)
        .map_err(|e| ApiError::internal(format!("writing {JOB_FILE} of run {id}: {e}")))?;
    tracing::info!("run {id} submitted to Slurm as job {job}");
    Ok(job)
}

/// New whole lines of `metrics.jsonl`, from where the last read stopped.
struct MetricsTail {
    path: PathBuf,
    offset: u64,
}

impl MetricsTail {
    /// From the end of what the run had recorded when the watch began.
    fn at_end(path: PathBuf) -> Self {
        let offset = std::fs::metadata(&path).map_or(0, |m| m.len());
        Self { path, offset }
    }

    fn read_new(&mut self) -> Vec<MetricRecord> {
        let Ok(mut file) = std::fs::File::open(&self.path) else {
            return Vec::new();
        };
        // A resume drops records after the checkpoint: the file got shorter.
        if file.metadata().map_or(0, |m| m.len()) < self.offset {
            self.offset = 0;
        }
        if file.seek(SeekFrom::Start(self.offset)).is_err() {
            return Vec::new();
        }
        let mut records = Vec::new();
        let mut reader = BufReader::new(file);
        let mut line = String::new();
        while reader.read_line(&mut line).is_ok_and(|n| n > 0) {
            // A line still being written waits for the next read.
            if !line.ends_with('\n') {
                break;
            }
            self.offset += line.len() as u64;
            if let Ok(record) = serde_json::from_str(&line) {
                records.push(record);
            }
            line.clear();
        }
        records
    }
}

/// The last non-empty line of the job's log, for a failed run's error.
fn log_tail(dir: &Path, job: &str) -> String {
    std::fs::read_to_string(dir.join(format!("slurm-{job}.log")))
        .ok()
        .and_then(|text| {
            text.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(str::to_string)
        })
        .unwrap_or_else(|| "no log".to_string())
}

/// Follows run `id`'s job `job` until it ends (then records how) or the server shuts down
/// (then leaves it be): the body of a watcher thread.
pub(super) fn watch(inner: Arc<Inner>, id: String, job: String, stop: Arc<AtomicU8>) {
    let Some(poll) = inner.slurm.as_ref().map(|s| s.poll) else {
        return;
    };
    let dir = inner.store.dir(&id);
    let mut metrics = MetricsTail::at_end(dir.join(mdrl_learn::run_dir::files::METRICS));
    let mut last_record: Option<MetricRecord> = None;
    // What the API shows already (queued after a submission, or what a restarted server read).
    let mut shown = inner.get_status(&id);
    let mut signalled = false;
    let mut last_sent = Instant::now();
    let ended = loop {
        match stop.load(Ordering::SeqCst) {
            SHUTTING_DOWN => {
                tracing::info!("run {id} goes on as Slurm job {job}");
                return;
            }
            STOP_REQUESTED if !signalled => {
                signalled = true;
                if let Err(e) = client::terminate(&job) {
                    tracing::error!("stopping run {id} (Slurm job {job}): {e}");
                }
            }
            _ => {}
        }
        let state = client::job_state(&job);
        match state.as_ref().map(|s| s.state.as_str()) {
            Some(s) if client::is_live(s) => {
                let status = if s == "RUNNING" {
                    RunStatus::Running
                } else if s == "PENDING" {
                    RunStatus::Queued
                } else {
                    shown.unwrap_or(RunStatus::Running)
                };
                if shown != Some(status) {
                    inner.set_status(&id, status, None);
                    shown = Some(status);
                }
            }
            _ => break state,
        }
        let records = metrics.read_new();
        if let Some(record) = records.last() {
            inner.update(&id, record.step, Some(record.clone()));
            last_record = Some(record.clone());
        }
        if !records.is_empty() || last_sent.elapsed() >= inner.progress_interval * 8 {
            publish(&inner, &id, last_record.as_ref());
            last_sent = Instant::now();
        }
        std::thread::sleep(poll);
    };
    // The job is over: its last records, then how it ended.
    if let Some(record) = metrics.read_new().last() {
        inner.update(&id, record.step, Some(record.clone()));
    }
    let status_step = inner.get_step(&id);
    let step = super::checkpoint_step(&inner.store, &id, status_step);
    inner.update(&id, step, None);
    let steps = inner.get_steps(&id);
    let slurm_state = ended.map_or_else(|| "unknown".to_string(), |s| s.state);
    let (status, error) = if step >= steps {
        (RunStatus::Finished, None)
    } else if signalled {
        (RunStatus::Stopped, None)
    } else if matches!(
        slurm_state.as_str(),
        "CANCELLED" | "TIMEOUT" | "PREEMPTED" | "NODE_FAIL" | "DEADLINE"
    ) {
        (
            RunStatus::Interrupted,
            Some(format!(
                "Slurm job {job} ended {slurm_state} at step {step}"
            )),
        )
    } else {
        (
            RunStatus::Failed,
            Some(format!(
                "Slurm job {job} ended {slurm_state} at step {step}: {}",
                log_tail(&dir, &job)
            )),
        )
    };
    let mut control = inner.control.lock().expect("control lock");
    control.active.remove(&id);
    inner.set_status(&id, status, error);
}

fn publish(inner: &Inner, id: &str, record: Option<&MetricRecord>) {
    let step = inner.get_step(id);
    let steps = inner.get_steps(id);
    let sps = record.map_or(0.0, |r| f64::from(r.sps));
    inner.publish(
        id,
        Progress {
            step,
            steps,
            sps,
            eta_s: if sps > 0.0 {
                steps.saturating_sub(step) as f64 / sps
            } else {
                0.0
            },
            metrics: record.cloned(),
            exploration: record.map_or(0.0, |r| r.epsilon),
        },
    );
}
