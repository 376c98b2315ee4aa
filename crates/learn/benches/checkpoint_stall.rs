//! How long a periodic checkpoint holds up the loop that steps a run (issue 14: the robot's 5 Hz
//! control loop, whose watchdog stops the base after 0.6 s). A `dqn-n8` job with the paper's
//! 50,000-transition replay steps in `simple` with learning off (so that a step is the sim, the
//! fusion, one batch-1 action and the replay push), a checkpoint every 10,000 steps, until the
//! replay is full and one more save has started. It prints the time of the steps that start a
//! save against all the others (the slowest five named), the last step (whose save is
//! synchronous, as a run ends), and what making the checkpoint's bytes on the loop costs (what
//! the loop paid before `Job::save_in_background` took only a snapshot there).
//!
//! `cargo bench -p mdrl-learn --features fs --bench checkpoint_stall`; `MDRL_BENCH_CAPACITY`
//! sets the replay's capacity (default 50,000). Figures in docs/BENCHMARKS.md. Run it with
//! nothing else on the machine.

use std::time::Instant;

use mdrl_learn::{Job, RunConfig, cpu_device};
use mdrl_sim::{SimBody, SimConfig, shipped};

const CHECKPOINT_EVERY: u64 = 10_000;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let capacity: usize = std::env::var("MDRL_BENCH_CAPACITY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50_000);
    // The first save after the replay is full, and 200 steps past it.
    let saves = (capacity as u64).div_ceil(CHECKPOINT_EVERY) + 1;
    let steps = saves * CHECKPOINT_EVERY + 200;
    let mut config = RunConfig::preset("dqn-n8").expect("the paper's preset");
    config.memory.replay_capacity = capacity;
    config.steps = steps;
    config.checkpoint_every = CHECKPOINT_EVERY;
    config.learning_starts = steps + 1;
    let dir = std::env::temp_dir().join(format!("mdrl-checkpoint-stall-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let body = SimBody::new(
        shipped::world("simple").unwrap().unwrap(),
        SimConfig::default(),
        1,
    )
    .unwrap();
    let mut job = Job::create(&dir, config, body).expect("a job in a temp dir");
    job.trainer_mut().set_learning(false);
    let _ = cpu_device();

    let (mut others, mut at_saves) = (Vec::new(), Vec::new());
    let mut slowest: Vec<(f64, u64)> = Vec::new();
    let mut last_ms = 0.0;
    for _ in 0..steps {
        let start = Instant::now();
        let report = job.step(0.0).expect("a step");
        let ms = start.elapsed().as_secs_f64() * 1e3;
        if report.step == steps {
            // The last step saves before it returns (Job::save, synchronous), as a run ends.
            last_ms = ms;
        } else if report.step.is_multiple_of(CHECKPOINT_EVERY) {
            at_saves.push((report.step, ms));
        } else {
            others.push(ms);
            slowest.push((ms, report.step));
            slowest.sort_by(|a, b| b.0.total_cmp(&a.0));
            slowest.truncate(5);
        }
    }
    job.wait_for_writer().expect("the last periodic save");
    let start = Instant::now();
    let bytes = job.trainer().checkpoint();
    let encode_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    let snapshot = job.trainer().checkpoint_snapshot();
    let snapshot_ms = start.elapsed().as_secs_f64() * 1e3;
    drop(snapshot);

    others.sort_by(f64::total_cmp);
    println!("{}", mdrl_learn::machine::describe());
    println!(
        "replay capacity {capacity}, n = 8, {steps} steps, checkpoint of the full replay {:.1} MB",
        bytes.len() as f64 / 1e6
    );
    println!(
        "steps without a save: median {:.2} ms, p99 {:.2} ms, max {:.2} ms ({} steps)",
        percentile(&others, 0.5),
        percentile(&others, 0.99),
        others.last().copied().unwrap_or(0.0),
        others.len()
    );
    let slowest: Vec<String> = slowest
        .iter()
        .map(|(ms, step)| format!("step {step}: {ms:.1} ms"))
        .collect();
    println!("the slowest steps without a save: {}", slowest.join(", "));
    for (step, ms) in &at_saves {
        println!("step {step} (starts a save): {ms:.2} ms");
    }
    println!("the last step, whose save is written before it returns: {last_ms:.1} ms");
    println!(
        "on the loop, for the full replay: the snapshot {snapshot_ms:.1} ms; the checkpoint's \
         bytes made there instead {encode_ms:.1} ms"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
