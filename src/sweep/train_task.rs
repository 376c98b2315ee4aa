//! Training one run of a sweep, or continuing it: a finished run is left alone (unless its
//! config now asks for more steps than it was trained for: then it goes on to them), a run with
//! a checkpoint resumes from it (its metrics after the checkpoint dropped, so no window is
//! duplicated or missing), and anything else (a run never started, or one whose checkpoint was
//! lost) starts from its config. `run.json` is rewritten at every checkpoint with the run's
//! provenance and wall time so far.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use mdrl_learn::run_dir::files;
use mdrl_learn::{Job, RunConfig};

use super::layout::{self, RunRecord, Segment};
use super::provenance::{COMMIT, Machine};
use crate::commands::train::sim_body;

/// How a training task ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trained {
    /// It was finished before this call.
    AlreadyDone,
    /// It reached its step budget in this call.
    Finished,
    /// It was asked to stop; its checkpoint is saved.
    Interrupted,
}

/// Trains the run in `dir` with `config` until it is finished or `stop` is raised.
pub fn train(
    dir: &Path,
    name: &str,
    config: RunConfig,
    stop: &AtomicBool,
) -> Result<Trained, String> {
    let record_path = dir.join(layout::RUN_RECORD);
    let previous: Option<RunRecord> = layout::read_json(&record_path);
    if previous
        .as_ref()
        .is_some_and(|r| r.finished && r.steps >= config.steps)
    {
        return Ok(Trained::AlreadyDone);
    }
    let budget = config.steps;
    let mut job = if dir.join(files::CONFIG).is_file() {
        Job::resume(dir, sim_body).map_err(|e| format!("resuming {}: {e}", dir.display()))?
    } else {
        let body = sim_body(&config).map_err(|e| e.to_string())?;
        Job::create(dir, config, body).map_err(|e| format!("creating {}: {e}", dir.display()))?
    };
    // A run trained to fewer steps than its config now asks for (a config given a longer
    // budget, its shorter runs copied in) goes on from its checkpoint: every schedule runs on
    // absolute steps, so it trains what a run of the whole budget from step 0 would. Its
    // weights choice and evaluation drives are of the shorter run and are made again; its
    // validation drives of earlier checkpoints stay, as those weights do.
    if job.trainer().config().steps < budget {
        job.set_step_budget(budget)
            .map_err(|e| format!("extending {}: {e}", dir.display()))?;
        forget_choice_and_evaluations(dir)?;
    }
    // A run whose checkpoint is gone (a machine that kept only the committed text files) starts
    // again from step 0 above; the segments of its lost work go with it, so the record's wall
    // time and provenance describe the weights this run will have.
    let previous = previous.filter(|_| job.steps() > 0);
    if job.steps() == 0 {
        forget_drives_of_lost_weights(dir)?;
    }
    let mut record = previous.unwrap_or_else(|| RunRecord {
        config: name.to_string(),
        seed: job.trainer().config().seed,
        steps: 0,
        finished: false,
        wall_s: 0.0,
        segments: Vec::new(),
    });
    let earlier_wall_s: f64 = record.segments.iter().map(|s| s.wall_s).sum();
    record.segments.push(Segment {
        commit: COMMIT.to_string(),
        machine: Machine::this(),
        started_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        from_step: job.steps(),
        to_step: job.steps(),
        wall_s: 0.0,
    });
    let started = Instant::now();
    let write_record = |job: &Job<_>, record: &mut RunRecord| {
        let segment = record.segments.last_mut().expect("pushed above");
        segment.to_step = job.steps();
        segment.wall_s = started.elapsed().as_secs_f64();
        record.steps = job.steps();
        record.finished = job.is_finished();
        record.wall_s = earlier_wall_s + segment.wall_s;
        layout::write_json(&record_path, record)
    };
    let every = job.trainer().config().checkpoint_every;
    while !job.is_finished() {
        job.step(started.elapsed().as_secs_f64())
            .map_err(|e| e.to_string())?;
        // Job::step saved a checkpoint on these steps; the record follows it.
        if job.steps().is_multiple_of(every) || job.is_finished() {
            write_record(&job, &mut record)?;
        }
        if stop.load(Ordering::SeqCst) && !job.is_finished() {
            job.save().map_err(|e| e.to_string())?;
            write_record(&job, &mut record)?;
            return Ok(Trained::Interrupted);
        }
    }
    // Also where a run was killed after its last checkpoint and before its record.
    write_record(&job, &mut record)?;
    Ok(Trained::Finished)
}

/// Removes the validation and evaluation drives (and the choice made from them) of a run that
/// starts again from step 0: they drove weights that are gone, and the sweep reuses any drive
/// file it finds.
fn forget_drives_of_lost_weights(dir: &Path) -> Result<(), String> {
    remove_dir(&dir.join(layout::VALIDATION_DIR))?;
    forget_choice_and_evaluations(dir)
}

/// Removes a run's weights choice and the evaluation drives of the weights it chose.
fn forget_choice_and_evaluations(dir: &Path) -> Result<(), String> {
    remove_dir(&dir.join(layout::EVAL_DIR))?;
    match std::fs::remove_file(dir.join(layout::CHOICE)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(format!(
            "removing {}: {e}",
            dir.join(layout::CHOICE).display()
        )),
        _ => Ok(()),
    }
}

/// Removes `folder` and what is in it, if it is there.
fn remove_dir(folder: &Path) -> Result<(), String> {
    match std::fs::remove_dir_all(folder) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(format!("removing {}: {e}", folder.display()))
        }
        _ => Ok(()),
    }
}
