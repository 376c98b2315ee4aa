//! The sweep directory, and what each file in it records. Everything `mdrl report` reads is
//! small text; checkpoints, replay and weights stay beside it and out of git:
//!
//! ```text
//! DIR/sweep.json                          the sweep file as it started (the protocol, fixed)
//! DIR/configs/CONFIG.json                 each config's full settings as they started (pinned)
//! DIR/runs/CONFIG/seed-S/config.json      a run: its config, metrics.jsonl, run.json,
//!                        metrics.jsonl    choice.json, validation/ and eval/ (kept), and
//!                        run.json         checkpoint.bin, weights.mdrl, weights/ (ignored)
//!                        choice.json
//!                        eval/WORLD__eps-E__seed-S.json
//! DIR/baselines/POLICY/seed-S/eval/WORLD__seed-S.json
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::provenance::Machine;

/// The spec's copy inside the sweep directory.
pub const SPEC_FILE: &str = "sweep.json";
/// A run's provenance and wall time.
pub const RUN_RECORD: &str = "run.json";
/// A run's checkpoint choice.
pub const CHOICE: &str = "choice.json";

/// A run's folder: `DIR/runs/CONFIG/seed-S`.
pub fn run_dir(sweep: &Path, config: &str, seed: u64) -> PathBuf {
    sweep.join("runs").join(config).join(format!("seed-{seed}"))
}

/// A baseline replica's folder: `DIR/baselines/POLICY/seed-S`, where S is a training seed: each
/// baseline is run once per training seed (its own random choices seeded by it), so that its
/// scores form the same runs × evaluation seeds matrix as a learnt config's.
pub fn baseline_dir(sweep: &Path, policy: &str, seed: u64) -> PathBuf {
    sweep
        .join("baselines")
        .join(policy)
        .join(format!("seed-{seed}"))
}

/// A world's name as it appears in file names: a shipped world's name, or a world file's stem.
pub fn world_label(world: &str) -> String {
    Path::new(world)
        .file_stem()
        .map_or_else(|| world.to_string(), |s| s.to_string_lossy().into_owned())
}

/// The folder of a run's (or a baseline replica's) evaluation drives.
pub const EVAL_DIR: &str = "eval";

/// The folder of a run's validation drives (the checkpoint rule's).
pub const VALIDATION_DIR: &str = "validation";

/// A learnt policy's evaluation file inside its run folder.
pub fn eval_file(run: &Path, world: &str, epsilon: f32, seed: u64) -> PathBuf {
    run.join(EVAL_DIR).join(format!(
        "{}__eps-{epsilon}__seed-{seed}.json",
        world_label(world)
    ))
}

/// A baseline's evaluation file inside its replica folder.
pub fn baseline_eval_file(replica: &Path, world: &str, seed: u64) -> PathBuf {
    replica
        .join(EVAL_DIR)
        .join(format!("{}__seed-{seed}.json", world_label(world)))
}

/// A validation drive of one kept checkpoint.
pub fn validation_file(run: &Path, step: u64, seed: u64) -> PathBuf {
    run.join(VALIDATION_DIR)
        .join(format!("step-{step:07}__seed-{seed}.json"))
}

/// `run.json`: which code and machine made a run, and how long it took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The config's name in the sweep.
    pub config: String,
    /// The training seed.
    pub seed: u64,
    /// Steps trained so far.
    pub steps: u64,
    /// Whether training reached its step budget.
    pub finished: bool,
    /// Wall time of all segments, seconds.
    pub wall_s: f64,
    /// Each stretch of training between a start or resume and an end or interruption.
    pub segments: Vec<Segment>,
}

/// One stretch of a run's training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// The binary's commit.
    pub commit: String,
    /// The machine.
    pub machine: Machine,
    /// When it started, seconds since 1970 (UTC).
    pub started_unix_s: u64,
    /// The step it started at.
    pub from_step: u64,
    /// The step it reached.
    pub to_step: u64,
    /// Its wall time, seconds.
    pub wall_s: f64,
}

/// `choice.json`: which weights of a run were evaluated, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    /// `final` or `best_validation`.
    pub rule: String,
    /// The training step of the chosen weights.
    pub step: u64,
    /// The chosen weights, relative to the run's folder.
    pub weights: String,
    /// For `best_validation`: each candidate's lowest coverage over the validation seeds and
    /// highest collisions per 1,000 steps, by step.
    pub candidates: Vec<Candidate>,
    /// Why this one: the rule's outcome in words.
    pub reason: String,
}

/// One checkpoint's validation scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its training step.
    pub step: u64,
    /// The lowest coverage over the validation seeds, percent.
    pub min_coverage: f32,
    /// The highest collisions per 1,000 steps over the validation seeds.
    pub max_collisions_per_1k: f32,
}

/// Reads a JSON file into `T`; `None` if it is missing or unreadable (a file cut short by a
/// crash is treated as missing and made again).
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    let bytes = std::fs::read(path).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// Writes `value` as pretty JSON, atomically, creating its folder.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), String> {
    if let Some(folder) = path.parent() {
        std::fs::create_dir_all(folder)
            .map_err(|e| format!("creating {}: {e}", folder.display()))?;
    }
    let mut text = serde_json::to_vec_pretty(value).expect("a record serialises");
    text.push(b'\n');
    mdrl_learn::run_dir::write_atomic(path, &text)
        .map_err(|e| format!("writing {}: {e}", path.display()))
}
