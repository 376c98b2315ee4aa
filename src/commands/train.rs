//! `mdrl train`: a training run from a preset or a config file, into a run directory, with a
//! progress line, checkpoints every K steps and on Ctrl-C, and `--resume DIR`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use mdrl_learn::run_dir::{RunDir, files};
use mdrl_learn::{MetricRecord, Policy, RunConfig, Trainer, WeightsHeader, cpu_device};
use mdrl_sim::{SimBody, SimConfig};

use crate::cli::TrainArgs;
use crate::run_name::run_name;
use crate::world_arg;

pub fn run(args: TrainArgs) -> Result<(), String> {
    let device = cpu_device();
    let (mut trainer, dir) = match &args.resume {
        Some(path) => resume(path, args.steps, &device)?,
        None => start(&args, &device)?,
    };
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot watch for Ctrl-C: {e}"))?;
    }
    eprintln!("run directory {}", dir.path().display());
    let every = trainer.config().checkpoint_every;
    let started = Instant::now();
    let first_step = trainer.steps();
    let mut last_print = Instant::now();
    let mut last_record: Option<MetricRecord> = None;
    while !trainer.is_finished() {
        let report = trainer
            .step(started.elapsed().as_secs_f64())
            .map_err(|e| format!("the body failed: {e}"))?;
        if let Some(record) = report.record {
            dir.append_metrics(std::slice::from_ref(&record))
                .map_err(|e| format!("writing metrics: {e}"))?;
            last_record = Some(record);
        }
        if trainer.steps().is_multiple_of(every) {
            save(&trainer, &dir)?;
        }
        if !args.quiet && (last_print.elapsed().as_secs_f32() > 0.5 || trainer.is_finished()) {
            print_progress(&trainer, first_step, started, last_record.as_ref());
            last_print = Instant::now();
        }
        if interrupted.load(Ordering::SeqCst) {
            save(&trainer, &dir)?;
            eprintln!(
                "\ninterrupted at step {}: checkpoint saved; continue with `mdrl train --resume {}`",
                trainer.steps(),
                dir.path().display()
            );
            return Err("interrupted".into());
        }
    }
    save(&trainer, &dir)?;
    if !args.quiet {
        eprintln!();
    }
    println!(
        "finished {} steps; weights in {}",
        trainer.steps(),
        dir.file(files::WEIGHTS).display()
    );
    Ok(())
}

/// A new run: its config, world, body and directory.
fn start(
    args: &TrainArgs,
    device: &mdrl_learn::Device,
) -> Result<(Trainer<SimBody>, RunDir), String> {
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
    let source = if args.config.is_some() {
        "--config"
    } else {
        "run config"
    };
    config.validate().map_err(|e| format!("{source}: {e}"))?;
    let world = world_arg::resolve(&config.world)?;
    let body = SimBody::new(world.clone(), SimConfig::default(), config.seed)
        .map_err(|e| e.to_string())?;
    let dir = RunDir::create(&args.out.join(run_name(&config, &world.name)))
        .map_err(|e| format!("--out: {e}"))?;
    dir.write(
        files::CONFIG,
        &serde_json::to_vec_pretty(&config).expect("config serialises"),
    )
    .map_err(|e| format!("--out: {e}"))?;
    let trainer = Trainer::new(config, body, device).map_err(|e| e.to_string())?;
    Ok((trainer, dir))
}

/// A run continued from its directory's checkpoint; metrics after the checkpoint are dropped
/// so that every step is recorded exactly once.
fn resume(
    path: &Path,
    steps: Option<u64>,
    device: &mdrl_learn::Device,
) -> Result<(Trainer<SimBody>, RunDir), String> {
    let dir = RunDir::open(path).map_err(|e| format!("--resume: {e}"))?;
    let config =
        read_config(&dir.file(files::CONFIG)).map_err(|e| e.replace("--config", "--resume"))?;
    let world = world_arg::resolve(&config.world)?;
    let body = SimBody::new(world, SimConfig::default(), config.seed).map_err(|e| e.to_string())?;
    let bytes = dir
        .read(files::CHECKPOINT)
        .map_err(|e| format!("--resume: {e}"))?;
    let mut trainer =
        Trainer::resume(&bytes, body, device).map_err(|e| format!("--resume: {e}"))?;
    if let Some(steps) = steps {
        if steps < trainer.steps() {
            return Err(format!(
                "--steps: {steps} is fewer than the {} steps the run has taken",
                trainer.steps()
            ));
        }
        trainer.set_step_budget(steps);
        let config = serde_json::to_vec_pretty(trainer.config()).expect("config serialises");
        dir.write(files::CONFIG, &config)
            .map_err(|e| format!("--resume: {e}"))?;
    }
    dir.truncate_metrics_after(trainer.steps())
        .map_err(|e| format!("--resume: {e}"))?;
    eprintln!(
        "resuming at step {} of {}",
        trainer.steps(),
        trainer.config().steps
    );
    Ok((trainer, dir))
}

/// A run config from a JSON file; errors name the file and the field.
pub fn read_config(path: &PathBuf) -> Result<RunConfig, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("--config {}: {e}", path.display()))?;
    let config: RunConfig =
        serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(&text))
            .map_err(|e| format!("--config {}: {}: {}", path.display(), e.path(), e.inner()))?;
    config
        .validate()
        .map_err(|e| format!("--config {}: {e}", path.display()))?;
    Ok(config)
}

/// Checkpoint, weights and safetensors, each written atomically.
fn save(trainer: &Trainer<SimBody>, dir: &RunDir) -> Result<(), String> {
    let io = |e: std::io::Error| format!("saving to {}: {e}", dir.path().display());
    dir.write(files::CHECKPOINT, &trainer.checkpoint())
        .map_err(io)?;
    let config = trainer.config();
    let header = WeightsHeader {
        format: mdrl_learn::weights::WEIGHTS_FORMAT,
        algorithm: config.algorithm,
        stack_frames: config.memory.stack_frames,
        trained_steps: trainer.steps(),
        world: config.world.clone(),
        seed: config.seed,
        preset: config.preset.clone(),
    };
    let policy = Policy::from_agent(trainer.agent(), header, &cpu_device());
    dir.write(files::WEIGHTS, &policy.to_bytes()).map_err(io)?;
    dir.write(
        files::SAFETENSORS,
        &policy.to_safetensors().map_err(|e| e.to_string())?,
    )
    .map_err(io)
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

fn format_duration(seconds: f64) -> String {
    let s = seconds as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, s / 60 % 60)
    } else {
        format!("{}m{:02}s", s / 60, s % 60)
    }
}
