//! The run store: one directory per run under `DATA/runs/`, holding the learning crate's
//! run files (`config.json`, `metrics.jsonl`, `checkpoint.bin`, `weights.mdrl`, ...) and the
//! server's `status.json`. Every whole-file write is atomic (temporary file, then rename), so
//! a server killed at any moment leaves each file either old or new.
//!
//! On start the store is read back: a run that was queued or running when the server died is
//! marked `interrupted`, ready to resume; nothing finished is touched.

use std::io;
use std::path::{Path, PathBuf};

use mdrl_learn::run_dir::{files, write_atomic};
use mdrl_learn::{Job, RunConfig};
use mdrl_sim::World;

use crate::names::is_safe_name;
use crate::run_status::{RunStatus, StatusFile, unix_now};

/// The file of the server's run status.
pub const STATUS_FILE: &str = "status.json";

/// A run as read back from disk.
#[derive(Debug, Clone)]
pub struct StoredRun {
    /// Its id (the directory's name).
    pub id: String,
    /// Its status file.
    pub status: StatusFile,
    /// Its config.
    pub config: RunConfig,
}

/// The runs under a data dir.
#[derive(Debug, Clone)]
pub struct RunStore {
    root: PathBuf,
}

impl RunStore {
    /// The store under `data_dir` (its `runs/` folder is created if missing).
    pub fn open(data_dir: &Path) -> io::Result<Self> {
        let root = data_dir.join("runs");
        std::fs::create_dir_all(&root)?;
        Ok(Self { root })
    }

    /// The directory of run `id`.
    pub fn dir(&self, id: &str) -> PathBuf {
        debug_assert!(is_safe_name(id));
        self.root.join(id)
    }

    /// The latest inference weights of run `id` (`weights.mdrl`, written at each checkpoint).
    pub fn weights(&self, id: &str) -> PathBuf {
        self.dir(id).join(mdrl_learn::run_dir::files::WEIGHTS)
    }

    /// A fresh id for a run of `config` in `world`: the CLI's run name, with `-2`, `-3`, ...
    /// when a run of the same name exists.
    pub fn new_id(&self, config: &RunConfig, world: &World) -> String {
        let base = mdrl_learn::run_name::run_name(config, &world.name);
        let mut id = base.clone();
        let mut k = 2;
        while self.dir(&id).exists() {
            id = format!("{base}-{k}");
            k += 1;
        }
        id
    }

    /// Creates run `id` on disk, queued: its directory, `config.json` and `status.json`.
    pub fn create(&self, id: &str, config: &RunConfig) -> io::Result<StatusFile> {
        let dir = self.dir(id);
        std::fs::create_dir(&dir)?;
        let text = serde_json::to_vec_pretty(config).expect("a config serialises");
        write_atomic(&dir.join(files::CONFIG), &text)?;
        let now = unix_now();
        let status = StatusFile {
            status: RunStatus::Queued,
            step: 0,
            error: None,
            created_unix_s: now,
            updated_unix_s: now,
        };
        self.write_status(id, &status)?;
        Ok(status)
    }

    /// Writes run `id`'s status atomically.
    pub fn write_status(&self, id: &str, status: &StatusFile) -> io::Result<()> {
        let text = serde_json::to_vec_pretty(status).expect("a status serialises");
        write_atomic(&self.dir(id).join(STATUS_FILE), &text)
    }

    /// Reads every run; a directory that is not a complete run (a crash while creating it,
    /// a stray folder) is skipped with a warning, never deleted.
    pub fn scan(&self) -> io::Result<Vec<StoredRun>> {
        let mut runs = Vec::new();
        for entry in std::fs::read_dir(&self.root)? {
            let entry = entry?;
            let Some(id) = entry.file_name().to_str().map(str::to_string) else {
                continue;
            };
            if !is_safe_name(&id) || !entry.path().is_dir() {
                continue;
            }
            match self.read(&id) {
                Ok(run) => runs.push(run),
                Err(e) => tracing::warn!("skipping {}: {e}", entry.path().display()),
            }
        }
        runs.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(runs)
    }

    /// Reads run `id` from disk.
    pub fn read(&self, id: &str) -> io::Result<StoredRun> {
        let dir = self.dir(id);
        let status: StatusFile = serde_json::from_slice(&std::fs::read(dir.join(STATUS_FILE))?)
            .map_err(|e| {
                io::Error::new(io::ErrorKind::InvalidData, format!("{STATUS_FILE}: {e}"))
            })?;
        let config = Job::<mdrl_sim::SimBody>::read_config(&dir)
            .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e.to_string()))?;
        Ok(StoredRun {
            id: id.to_string(),
            status,
            config,
        })
    }

    /// Reads every run and marks those that were queued or running as interrupted (the
    /// server that ran them is gone). Returns the runs as they now stand.
    pub fn recover(&self) -> io::Result<Vec<StoredRun>> {
        self.recover_except(|_| false)
    }

    /// As [`RunStore::recover`], leaving queued or running those runs that `still_going`
    /// says go on without this server (a Slurm job that Slurm still holds).
    pub fn recover_except(
        &self,
        still_going: impl Fn(&StoredRun) -> bool,
    ) -> io::Result<Vec<StoredRun>> {
        let mut runs = self.scan()?;
        for run in &mut runs {
            if run.status.status.is_active() && !still_going(run) {
                run.status.status = RunStatus::Interrupted;
                run.status.updated_unix_s = unix_now();
                self.write_status(&run.id, &run.status)?;
                tracing::info!("run {} was cut off; it is now interrupted", run.id);
            }
        }
        Ok(runs)
    }

    /// Deletes run `id` in its first step: renames its directory aside, one atomic step after
    /// which the run is gone, and returns where it went, for the caller to remove when it can
    /// (outside its locks).
    pub fn set_aside(&self, id: &str) -> io::Result<PathBuf> {
        let aside = self.root.join(format!(".deleting-{id}"));
        std::fs::rename(self.dir(id), &aside)?;
        Ok(aside)
    }
}
