//! A training run's directory on disk: `config.json`, `metrics.jsonl`, `checkpoint.bin`,
//! `weights.mdrl` and `weights.safetensors`. Every whole-file write goes to a temporary file
//! first and is then renamed over the old one, so a crash at any moment leaves either the old
//! file or the new one, never half of one.

use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use crate::metrics::MetricRecord;

/// File names inside a run directory.
pub mod files {
    /// The run's config.
    pub const CONFIG: &str = "config.json";
    /// One metrics record per line.
    pub const METRICS: &str = "metrics.jsonl";
    /// The latest checkpoint.
    pub const CHECKPOINT: &str = "checkpoint.bin";
    /// The latest inference weights.
    pub const WEIGHTS: &str = "weights.mdrl";
    /// The latest inference weights as safetensors.
    pub const SAFETENSORS: &str = "weights.safetensors";
    /// The folder of every checkpoint's inference weights, when the run keeps them.
    pub const WEIGHTS_HISTORY: &str = "weights";

    /// The kept inference weights of the checkpoint at `step`, inside [`WEIGHTS_HISTORY`];
    /// zero-padded so that names sort by step.
    pub fn weights_at(step: u64) -> String {
        format!("{WEIGHTS_HISTORY}/step-{step:07}.mdrl")
    }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed to disk, then
/// renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
    }
    fs::rename(&tmp, path)
}

/// A run directory.
#[derive(Debug, Clone)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// The run directory at `path` (created if missing).
    pub fn create(path: &Path) -> std::io::Result<Self> {
        fs::create_dir_all(path)?;
        Ok(Self {
            path: path.to_path_buf(),
        })
    }

    /// An existing run directory, for reading; fails if there is no such directory.
    pub fn existing(path: &Path) -> std::io::Result<Self> {
        if !path.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{} is not a directory", path.display()),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
        })
    }

    /// An existing run directory; fails if it has no checkpoint.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        let dir = Self {
            path: path.to_path_buf(),
        };
        if !dir.file(files::CHECKPOINT).is_file() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{} has no {}", path.display(), files::CHECKPOINT),
            ));
        }
        Ok(dir)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A file inside the directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Writes a whole file atomically, creating the folder it is in (`name` may hold `/`).
    pub fn write(&self, name: &str, bytes: &[u8]) -> std::io::Result<()> {
        let path = self.file(name);
        if let Some(folder) = path.parent() {
            fs::create_dir_all(folder)?;
        }
        write_atomic(&path, bytes)
    }

    /// Reads a whole file.
    pub fn read(&self, name: &str) -> std::io::Result<Vec<u8>> {
        fs::read(self.file(name))
    }

    /// Appends metrics records, one JSON object per line.
    pub fn append_metrics(&self, records: &[MetricRecord]) -> std::io::Result<()> {
        if records.is_empty() {
            return Ok(());
        }
        let mut text = String::new();
        for record in records {
            text.push_str(&serde_json::to_string(record).expect("a record serialises"));
            text.push('\n');
        }
        let mut file = fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.file(files::METRICS))?;
        // All or nothing, so that a caller may append the same records again after a failure
        // without a torn or repeated line: a write or sync that fails is cut back off.
        let before = file.metadata()?.len();
        let written = file
            .write_all(text.as_bytes())
            .and_then(|()| file.sync_data());
        if written.is_err() {
            let _ = file.set_len(before);
        }
        written
    }

    /// Every metrics record, in order. A last line cut short by a crash is skipped.
    pub fn read_metrics(&self) -> std::io::Result<Vec<MetricRecord>> {
        let path = self.file(files::METRICS);
        if !path.exists() {
            return Ok(Vec::new());
        }
        let mut records = Vec::new();
        for line in BufReader::new(fs::File::open(path)?).lines() {
            if let Ok(record) = serde_json::from_str::<MetricRecord>(&line?) {
                records.push(record);
            }
        }
        Ok(records)
    }

    /// Keeps only the records up to `step`, the checkpoint a run resumes from, so the resumed
    /// run writes each later step once (no duplicates, no gaps).
    pub fn truncate_metrics_after(&self, step: u64) -> std::io::Result<()> {
        let kept: Vec<MetricRecord> = self
            .read_metrics()?
            .into_iter()
            .filter(|r| r.step <= step)
            .collect();
        let mut text = String::new();
        for record in &kept {
            text.push_str(&serde_json::to_string(record).expect("a record serialises"));
            text.push('\n');
        }
        self.write(files::METRICS, text.as_bytes())
    }
}
