//! A training run kept in its run directory: the one loop that `mdrl train`, the server's run
//! threads and the robot share. Each step goes through [`Trainer::step`] (paper Algorithm 1);
//! the job adds what a run on disk needs: the metrics file, a checkpoint every
//! `checkpoint_every` steps and at the end, and the inference weights beside it.
//!
//! Crash safety: every whole file is written atomically (see [`crate::run_dir`]), and a run
//! resumed from its checkpoint first drops the metrics recorded after that checkpoint, so a
//! killed run continues with no metric step duplicated or missing.

use std::path::Path;

use mdrl_core::{Body, BodyError, ConfigError};

use crate::checkpoint::{CheckpointError, CheckpointSnapshot};
use crate::run_dir::{RunDir, files};
use crate::weights::{Policy, TrainingSettings, WEIGHTS_FORMAT, WeightsHeader};
use crate::{RunConfig, StepReport, TrainError, Trainer};

/// Why a job could not go on.
#[derive(Debug)]
pub enum JobError {
    /// A file of the run directory could not be read or written.
    Io {
        /// What the job was doing, e.g. `writing checkpoint.bin`.
        doing: String,
        /// The error.
        error: std::io::Error,
    },
    /// The run config cannot work.
    Config(ConfigError),
    /// The trainer could not start.
    Train(TrainError),
    /// The checkpoint is damaged or does not fit.
    Checkpoint(CheckpointError),
    /// The body failed mid-run.
    Body(BodyError),
}

impl core::fmt::Display for JobError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Io { doing, error } => write!(f, "{doing}: {error}"),
            Self::Config(e) => write!(f, "run config: {e}"),
            Self::Train(e) => write!(f, "{e}"),
            Self::Checkpoint(e) => write!(f, "{e}"),
            Self::Body(e) => write!(f, "the body failed: {e}"),
        }
    }
}

impl std::error::Error for JobError {}

fn io(doing: impl Into<String>) -> impl FnOnce(std::io::Error) -> JobError {
    let doing = doing.into();
    move |error| JobError::Io { doing, error }
}

/// A training run and its directory.
pub struct Job<B: Body> {
    trainer: Trainer<B>,
    dir: RunDir,
    /// Metrics records not yet in the metrics file (its last append failed).
    pending: Vec<crate::MetricRecord>,
    /// A save that is due and has not succeeded yet.
    save_due: bool,
    /// The thread writing the last periodic save, if it may still run ([`Job::flush`]).
    writer: std::sync::Mutex<Option<std::thread::JoinHandle<Result<(), JobError>>>>,
}

impl<B: Body> Drop for Job<B> {
    /// A job is gone only once its last save is on disk.
    fn drop(&mut self) {
        let _ = self.wait_for_writer();
    }
}

impl<B: Body> Job<B> {
    /// A new run in a new directory at `path`, with its config saved as `config.json`. It
    /// trains on the config's backend.
    pub fn create(path: &Path, config: RunConfig, body: B) -> Result<Self, JobError> {
        config.validate().map_err(JobError::Config)?;
        let device = &config.backend.device().map_err(JobError::Config)?;
        let dir = RunDir::create(path).map_err(io(format!("creating {}", path.display())))?;
        let text = serde_json::to_vec_pretty(&config).expect("a config serialises");
        dir.write(files::CONFIG, &text)
            .map_err(io(format!("writing {}", files::CONFIG)))?;
        let trainer = Trainer::new(config, body, device).map_err(JobError::Train)?;
        Ok(Self {
            trainer,
            dir,
            pending: Vec::new(),
            save_due: false,
            writer: std::sync::Mutex::new(None),
        })
    }

    /// The run at `path`, continued from its checkpoint, or started over when it never
    /// reached one. `make_body` builds the body from the run's config (the body's own state
    /// then comes from the checkpoint).
    pub fn resume(
        path: &Path,
        make_body: impl FnOnce(&RunConfig) -> Result<B, JobError>,
    ) -> Result<Self, JobError> {
        let config = Self::read_config(path)?;
        let device = &config.backend.device().map_err(JobError::Config)?;
        let dir = RunDir::existing(path).map_err(io("opening the run directory"))?;
        let body = make_body(&config)?;
        let trainer = if dir.file(files::CHECKPOINT).is_file() {
            let bytes = dir
                .read(files::CHECKPOINT)
                .map_err(io(format!("reading {}", files::CHECKPOINT)))?;
            Trainer::resume(&bytes, body, device).map_err(JobError::Checkpoint)?
        } else {
            Trainer::new(config, body, device).map_err(JobError::Train)?
        };
        dir.truncate_metrics_after(trainer.steps())
            .map_err(io(format!("trimming {}", files::METRICS)))?;
        Ok(Self {
            trainer,
            dir,
            pending: Vec::new(),
            save_due: false,
            writer: std::sync::Mutex::new(None),
        })
    }

    /// The saved config of the run at `path`.
    pub fn read_config(path: &Path) -> Result<RunConfig, JobError> {
        let file = path.join(files::CONFIG);
        let text =
            std::fs::read_to_string(&file).map_err(io(format!("reading {}", file.display())))?;
        RunConfig::from_json(&text).map_err(JobError::Config)
    }

    /// Changes the run's step budget (to extend a finished run) and saves the config.
    pub fn set_step_budget(&mut self, steps: u64) -> Result<(), JobError> {
        if steps < self.trainer.steps() {
            return Err(JobError::Config(ConfigError::new(
                "steps",
                format!(
                    "{steps} is fewer than the {} steps the run has taken",
                    self.trainer.steps()
                ),
            )));
        }
        self.trainer.set_step_budget(steps);
        let text = serde_json::to_vec_pretty(self.trainer.config()).expect("a config serialises");
        self.dir
            .write(files::CONFIG, &text)
            .map_err(io(format!("writing {}", files::CONFIG)))
    }

    /// One step of the paper's loop; its metrics record, if it closed a window, is appended
    /// to the metrics file, and every `checkpoint_every` steps and at the last step the run
    /// is saved.
    ///
    /// A failed write leaves the job whole: the records and the save it could not write wait,
    /// and [`Job::flush`] writes them (a caller retries it, and steps on only once it succeeds;
    /// `step` itself flushes first and refuses to step while it cannot).
    pub fn step(&mut self, now_s: f64) -> Result<StepReport, JobError> {
        self.flush()?;
        let report = self.trainer.step(now_s).map_err(JobError::Body)?;
        if let Some(record) = &report.record {
            self.pending.push(record.clone());
        }
        if self
            .trainer
            .steps()
            .is_multiple_of(self.trainer.config().checkpoint_every)
            // The step that spends the budget, once: a caller stepping past it does not
            // rewrite the checkpoint every step.
            || self.trainer.steps() == self.trainer.config().steps
        {
            self.save_due = true;
        }
        self.flush()?;
        Ok(report)
    }

    /// Writes what earlier writes failed to: waiting metrics records, then a due save. Ok when
    /// nothing waits any more.
    pub fn flush(&mut self) -> Result<(), JobError> {
        // A periodic save that failed off the loop is due again, and its error is this call's,
        // as a failed save on the loop would be.
        let finished = self
            .writer
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .as_ref()
            .is_some_and(std::thread::JoinHandle::is_finished);
        if finished && let Err(e) = self.wait_for_writer() {
            self.save_due = true;
            return Err(e);
        }
        if !self.pending.is_empty() {
            self.dir
                .append_metrics(&self.pending)
                .map_err(io(format!("appending to {}", files::METRICS)))?;
            self.pending.clear();
        }
        if self.save_due {
            if self.trainer.is_finished() {
                // The last save is written before the job says it is finished.
                self.save()?;
            } else {
                self.save_in_background()?;
            }
            self.save_due = false;
        }
        Ok(())
    }

    /// Saves the checkpoint, then the inference weights and their safetensors export, each
    /// atomically, and returns once they are on disk (after a periodic save still being
    /// written). The checkpoint goes first: weights never claim more steps than a resume
    /// would restore.
    pub fn save(&self) -> Result<(), JobError> {
        // This save supersedes the one in flight, so that one's failure no longer matters.
        let _ = self.wait_for_writer();
        write_all(&self.dir, self.files_to_save()?)
    }

    /// A periodic save, off the caller's thread: the state of this step is taken here (each
    /// section's bytes but the replay's, and a clone of the replay that shares its frames
    /// copy-on-write), and a thread makes the replay's bytes, lays out the checkpoint and its
    /// checksum, then writes and syncs every file, so that a loop that must keep its pace (the
    /// robot's 5 Hz, whose watchdog stops the base after 0.6 s) waits neither for the disk nor
    /// for the copy and checksum: the checkpoint of a 50,000-transition replay is about 240 MB,
    /// and issue 14 saw the watchdog stop the base while the loop made, wrote and synced it.
    /// While the writer runs, the loop's pushes copy the 1.2 MB chunk they write to, once.
    /// The save before must have finished: if it failed, that failure is returned here and
    /// this save stays due.
    fn save_in_background(&self) -> Result<(), JobError> {
        self.wait_for_writer()?;
        let files = self.files_to_save()?;
        let dir = self.dir.clone();
        let handle = std::thread::Builder::new()
            .name("checkpoint writer".into())
            .spawn(move || write_all(&dir, files))
            .map_err(io("starting the checkpoint writer"))?;
        *self.writer.lock().unwrap_or_else(|e| e.into_inner()) = Some(handle);
        Ok(())
    }

    /// Waits for the periodic save in flight, if any; its result.
    pub fn wait_for_writer(&self) -> Result<(), JobError> {
        let handle = self.writer.lock().unwrap_or_else(|e| e.into_inner()).take();
        match handle.map(std::thread::JoinHandle::join) {
            None => Ok(()),
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(JobError::Io {
                doing: "writing the checkpoint".into(),
                error: std::io::Error::other("the checkpoint writer panicked"),
            }),
        }
    }

    /// The files a save writes, in order, with their bytes (the checkpoint's still to make).
    fn files_to_save(&self) -> Result<SaveFiles, JobError> {
        let checkpoint = self.trainer.checkpoint_snapshot();
        let mut out = Vec::new();
        let policy = self.policy();
        let weights = policy.to_bytes();
        let safetensors = policy.to_safetensors().map_err(|e| JobError::Io {
            doing: format!("exporting {}", files::SAFETENSORS),
            error: std::io::Error::other(e.to_string()),
        })?;
        if self.trainer.config().keep_weights {
            out.push((files::weights_at(self.trainer.steps()), weights.clone()));
        }
        out.push((files::WEIGHTS.to_string(), weights));
        out.push((files::SAFETENSORS.to_string(), safetensors));
        Ok(SaveFiles {
            checkpoint,
            weights: out,
        })
    }

    /// The current inference policy, with a header that says where it came from.
    pub fn policy(&self) -> Policy {
        let config = self.trainer.config();
        let header = WeightsHeader {
            format: WEIGHTS_FORMAT,
            algorithm: config.algorithm,
            stack_frames: config.memory.stack_frames,
            trained_steps: self.trainer.steps(),
            world: config.world.clone(),
            seed: config.seed,
            preset: config.preset.clone(),
            fusion: config.fusion.clone(),
            training: Some(TrainingSettings::of(config)),
        };
        Policy::from_agent(self.trainer.agent(), header, &crate::cpu_device())
    }

    /// The trainer.
    pub fn trainer(&self) -> &Trainer<B> {
        &self.trainer
    }

    /// The trainer, to change how it learns (e.g. to pause learning).
    pub fn trainer_mut(&mut self) -> &mut Trainer<B> {
        &mut self.trainer
    }

    /// The run directory.
    pub fn dir(&self) -> &RunDir {
        &self.dir
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.trainer.steps()
    }

    /// Whether the step budget is spent.
    pub fn is_finished(&self) -> bool {
        self.trainer.is_finished()
    }
}

/// Writes `files` into `dir` in order, each atomically.
/// What one save writes: the checkpoint first, so that weights never claim more steps than a
/// resume would restore, then the weights files.
struct SaveFiles {
    checkpoint: CheckpointSnapshot,
    /// Names and bytes, in the order they are written.
    weights: Vec<(String, Vec<u8>)>,
}

fn write_all(dir: &RunDir, save: SaveFiles) -> Result<(), JobError> {
    let checkpoint = save.checkpoint.into_bytes();
    dir.write(files::CHECKPOINT, &checkpoint)
        .map_err(io(format!("writing {}", files::CHECKPOINT)))?;
    drop(checkpoint);
    for (name, bytes) in save.weights {
        dir.write(&name, &bytes)
            .map_err(io(format!("writing {name}")))?;
    }
    Ok(())
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use mdrl_sim::{SimBody, SimConfig, shipped};

    /// A periodic save is written by another thread: the step that starts one returns while its
    /// checkpoint cannot even be opened (a FIFO in the place of its temp file blocks the writer
    /// until something reads it). A save on the loop would hold that step until then.
    #[test]
    fn a_periodic_save_does_not_hold_the_step_that_starts_it() {
        let dir = std::env::temp_dir().join(format!("mdrl-job-off-loop-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = RunConfig::preset("dqn-n1").unwrap();
        config.steps = 100;
        config.checkpoint_every = 10;
        config.learning_starts = 1_000;
        config.memory.replay_capacity = 200;
        let world = shipped::world("simple").unwrap().unwrap();
        let body = SimBody::new(world, SimConfig::default(), 1).unwrap();
        let mut job = Job::create(&dir, config, body).unwrap();
        for _ in 0..9 {
            job.step(0.0).unwrap();
        }
        let fifo = dir.join(format!("{}.tmp", files::CHECKPOINT));
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo {}", fifo.display());

        let (returned, stepped) = std::sync::mpsc::channel();
        let stepper = std::thread::spawn(move || {
            let step = job.step(0.0).map(|report| report.step);
            let _ = returned.send(());
            (job, step)
        });
        let in_time = stepped
            .recv_timeout(std::time::Duration::from_secs(60))
            .is_ok();
        // Let the writer through either way, so that nothing is left blocked.
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).map(|bytes| bytes.len()))
        };
        assert!(in_time, "the step that starts a save waited for its write");
        let (job, step) = stepper.join().unwrap();
        assert_eq!(step.unwrap(), 10);
        // A FIFO cannot be synced, so this save fails and stays due; the checkpoint's bytes
        // went through it, whole.
        assert!(job.wait_for_writer().is_err());
        let read = reader.join().unwrap().unwrap();
        assert!(
            read > 1_000,
            "{read} bytes of checkpoint went through the FIFO"
        );
        drop(job);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
