//! `mdrl train`: a training run from a preset or a config file, into a run directory, with a
//! progress bar, checkpoints every K steps and on Ctrl-C, and `--resume DIR`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use mdrl_core::ConfigError;
use mdrl_learn::run_dir::{RunDir, files};
use mdrl_learn::{Job, JobError, MetricRecord, RunConfig, Trainer};
use mdrl_sim::{SimBody, SimConfig};

use crate::cli::TrainArgs;
use crate::progress;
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
    let bar =
        (!args.quiet).then(|| progress::bar(job.trainer().config().steps, job.steps(), "steps"));
    while !job.is_finished() {
        let report = job
            .step(started.elapsed().as_secs_f64())
            .map_err(|e| e.to_string())?;
        if let Some(bar) = &bar {
            bar.set_position(job.steps());
            if let Some(record) = &report.record {
                bar.set_message(progress_message(job.trainer(), record));
            }
        }
        if interrupted.load(Ordering::SeqCst) {
            job.save().map_err(|e| e.to_string())?;
            if let Some(bar) = &bar {
                bar.abandon();
            }
            eprintln!(
                "interrupted at step {}: checkpoint saved; continue with `mdrl train --resume {}`",
                job.steps(),
                job.dir().path().display()
            );
            return Err("interrupted".into());
        }
    }
    if let Some(bar) = &bar {
        bar.finish();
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
/// so that every step is recorded exactly once. A directory with a config and no checkpoint
/// (a run the server created for a Slurm job, not started yet) starts from step 0.
fn resume(path: &Path, steps: Option<u64>) -> Result<Job<SimBody>, String> {
    if !path.join(files::CONFIG).is_file() {
        RunDir::open(path).map_err(|e| format!("--resume: {e}"))?;
    }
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

/// The bar's message: the latest window's reward and coverage, and ε.
fn progress_message(trainer: &Trainer<SimBody>, record: &MetricRecord) -> String {
    format!(
        "window reward {:.1}  coverage {:.1}%  ε {:.3}",
        record.reward_window,
        record.coverage,
        trainer.exploration()
    )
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
