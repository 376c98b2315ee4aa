//! `mdrl train`: a training run from a preset or a config file, into a run directory, with a
//! progress line, checkpoints every K steps and on Ctrl-C, and `--resume DIR`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use mdrl_core::ConfigError;
use mdrl_learn::run_dir::{RunDir, files};
use mdrl_learn::{Job, JobError, MetricRecord, RunConfig, Trainer};
use mdrl_sim::{SimBody, SimConfig};

use crate::cli::TrainArgs;
use crate::world_arg;
use mdrl_learn::run_name::run_name;

pub fn run(args: TrainArgs) -> Result<(), String> {
    let mut job = match &args.resume {
        Some(path) => resume(path, args.steps)?,
        None => start(&args)?,
    };
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot watch for Ctrl-C: {e}"))?;
    }
    eprintln!("run directory {}", job.dir().path().display());
    let started = Instant::now();
    let first_step = job.steps();
    let mut last_print = Instant::now();
    let mut last_record: Option<MetricRecord> = None;
    while !job.is_finished() {
        let report = job
            .step(started.elapsed().as_secs_f64())
            .map_err(|e| e.to_string())?;
        if report.record.is_some() {
            last_record = report.record;
        }
        if !args.quiet && (last_print.elapsed().as_secs_f32() > 0.5 || job.is_finished()) {
            print_progress(job.trainer(), first_step, started, last_record.as_ref());
            last_print = Instant::now();
        }
        if interrupted.load(Ordering::SeqCst) {
            job.save().map_err(|e| e.to_string())?;
            eprintln!(
                "\ninterrupted at step {}: checkpoint saved; continue with `mdrl train --resume {}`",
                job.steps(),
                job.dir().path().display()
            );
            return Err("interrupted".into());
        }
    }
    if !args.quiet {
        eprintln!();
    }
    println!(
        "finished {} steps; weights in {}",
        job.steps(),
        job.dir().file(files::WEIGHTS).display()
    );
    Ok(())
}

/// A new run: its config, world, body and directory.
fn start(args: &TrainArgs) -> Result<Job<SimBody>, String> {
    let mut config = match &args.config {
        Some(path) => read_config(path)?,
        None => {
            let preset = args.preset.as_deref().unwrap_or("dqn-n8");
            RunConfig::preset(preset).ok_or_else(|| {
                format!(
                    "--preset: unknown preset \"{preset}\" (presets: {})",
                    mdrl_learn::PRESETS.join(", ")
                )
            })?
        }
    };
    if let Some(world) = &args.world {
        config.world = world.clone();
    }
    if let Some(steps) = args.steps {
        config.steps = steps;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(every) = args.checkpoint_every {
        config.checkpoint_every = every;
    }
    if let Some(backend) = args.backend {
        config.backend = backend;
    }
    let source = if args.config.is_some() {
        "--config"
    } else {
        "run config"
    };
    config.validate().map_err(|e| format!("{source}: {e}"))?;
    let world = world_arg::resolve(&config.world)?;
    let body = SimBody::new(world.clone(), SimConfig::default(), config.seed)
        .map_err(|e| e.to_string())?;
    let path = args.out.join(run_name(&config, &world.name));
    Job::create(&path, config, body).map_err(|e| format!("--out: {e}"))
}

/// A run continued from its directory's checkpoint; metrics after the checkpoint are dropped
/// so that every step is recorded exactly once.
fn resume(path: &Path, steps: Option<u64>) -> Result<Job<SimBody>, String> {
    RunDir::open(path).map_err(|e| format!("--resume: {e}"))?;
    let mut job = Job::resume(path, sim_body).map_err(|e| format!("--resume: {e}"))?;
    if let Some(steps) = steps {
        job.set_step_budget(steps).map_err(|e| match e {
            JobError::Config(e) => format!("--steps: {}", e.message),
            e => format!("--resume: {e}"),
        })?;
    }
    eprintln!(
        "resuming at step {} of {}",
        job.steps(),
        job.trainer().config().steps
    );
    Ok(job)
}

/// The simulated body a run trains in: its config's world, with sensor noise seeded by the
/// run's seed (a resumed run's body state then comes from its checkpoint).
pub fn sim_body(config: &RunConfig) -> Result<SimBody, JobError> {
    let world = world_arg::resolve(&config.world)
        .map_err(|e| JobError::Config(ConfigError::new("world", e)))?;
    SimBody::new(world, SimConfig::default(), config.seed)
        .map_err(|e| JobError::Config(ConfigError::new("world", e.to_string())))
}

/// A run config from a JSON file (the preset it names, with its fields laid over); errors
/// name the file and the field.
pub fn read_config(path: &PathBuf) -> Result<RunConfig, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("--config {}: {e}", path.display()))?;
    RunConfig::from_json(&text).map_err(|e| {
        if e.field.is_empty() {
            format!("--config {}: {}", path.display(), e.message)
        } else {
            format!("--config {}: {e}", path.display())
        }
    })
}

fn print_progress(
    trainer: &Trainer<SimBody>,
    first_step: u64,
    started: Instant,
    record: Option<&MetricRecord>,
) {
    let (step, total) = (trainer.steps(), trainer.config().steps);
    let elapsed = started.elapsed().as_secs_f64().max(1e-9);
    let sps = (step - first_step) as f64 / elapsed;
    let eta = if sps > 0.0 {
        (total - step) as f64 / sps
    } else {
        0.0
    };
    let width = 24;
    let filled = (width as f64 * step as f64 / total as f64) as usize;
    let bar: String = "#".repeat(filled) + &"-".repeat(width - filled);
    let (window, coverage) = record.map_or((f32::NAN, f32::NAN), |r| (r.reward_window, r.coverage));
    eprint!(
        "\r[{bar}] {step}/{total}  {sps:.1} steps/s  ETA {}  window reward {window:.1}  coverage {coverage:.1}%  ε {:.3}   ",
        format_duration(eta),
        trainer.exploration()
    );
    let _ = std::io::stderr().flush();
}

/// `1h02m` or `3m07s`.
pub fn format_duration(seconds: f64) -> String {
    let s = seconds as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, s / 60 % 60)
    } else {
        format!("{}m{:02}s", s / 60, s % 60)
    }
}
