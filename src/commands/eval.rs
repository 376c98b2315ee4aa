//! `mdrl eval`: run trained weights in a world, frozen or still learning (the paper's
//! adaptation to a new world, section 3.2), and report coverage, collisions, reward and turning.

use std::time::Instant;

use mdrl_learn::{Algorithm, Policy, Trainer, cpu_device};
use mdrl_sim::{SimBody, SimConfig};

use crate::cli::EvalArgs;
use crate::world_arg;

pub fn run(args: EvalArgs) -> Result<(), String> {
    let device = cpu_device();
    let bytes = std::fs::read(&args.weights)
        .map_err(|e| format!("--weights {}: {e}", args.weights.display()))?;
    let policy = Policy::from_bytes(&bytes, &device)
        .map_err(|e| format!("--weights {}: {e}", args.weights.display()))?;
    let world = world_arg::resolve(&args.world)?;

    let mut config = policy.run_config();
    config.world = world.name.clone();
    config.steps = args.steps;
    config.seed = args.seed;
    // One metrics window over the whole evaluation; learning, if asked, starts once a batch fits.
    config.metrics_window = args.steps;
    config.learning_starts = config.batch_size() as u64;
    let exploration = args
        .epsilon
        .unwrap_or(match (policy.header.algorithm, args.learn) {
            (Algorithm::Dqn, false) => 0.0,
            (Algorithm::Dqn, true) => config.dqn.epsilon_end,
            (Algorithm::Ddpg, false) => 0.0,
            (Algorithm::Ddpg, true) => config.ddpg.noise_sigma,
        });
    config.dqn.epsilon_start = exploration;
    config.dqn.epsilon_end = exploration;
    config.ddpg.noise_sigma = exploration;
    config.validate().map_err(|e| format!("--epsilon: {e}"))?;

    let body = SimBody::new(world, SimConfig::default(), args.seed).map_err(|e| e.to_string())?;
    let mut trainer = Trainer::new(config, body, &device).map_err(|e| e.to_string())?;
    trainer
        .agent_mut()
        .load_policy(&policy)
        .map_err(|e| e.to_string())?;
    trainer.set_learning(args.learn);

    let started = Instant::now();
    let mut record = None;
    while !trainer.is_finished() {
        record = trainer
            .step(started.elapsed().as_secs_f64())
            .map_err(|e| e.to_string())?
            .record
            .or(record);
    }
    let record = record.expect("the last step closes the window");
    let stats = trainer.body().stats();
    if args.json {
        // One object on one line, for scripts that compare many weights files
        // (scripts/experiment.sh chooses a checkpoint this way).
        let summary = serde_json::json!({
            "weights": args.weights.display().to_string(),
            "trained_steps": policy.header.trained_steps,
            "world": args.world,
            "seed": args.seed,
            "steps": args.steps,
            "learn": args.learn,
            "exploration": exploration,
            "coverage": record.coverage,
            "collisions": stats.collisions,
            "collisions_per_1k": record.collisions_per_1k,
            "reward_sum": record.reward_window,
            "turn_fraction": record.turn_fraction,
            "distance_m": stats.distance_m,
        });
        println!("{summary}");
        return Ok(());
    }
    let mode = if args.learn {
        "still learning"
    } else {
        "frozen"
    };
    println!(
        "weights {} ({}, n = {}, trained {} steps in {}) in {}, {} steps, {mode}, exploration {exploration}",
        args.weights.display(),
        match policy.header.algorithm {
            Algorithm::Dqn => "dqn",
            Algorithm::Ddpg => "ddpg",
        },
        policy.stack_frames(),
        policy.header.trained_steps,
        policy.header.world,
        args.world,
        args.steps
    );
    println!("  coverage        {:.1} %", record.coverage);
    println!(
        "  collisions      {} ({:.1} per 1,000 steps)",
        stats.collisions, record.collisions_per_1k
    );
    println!(
        "  reward sum      {:.1} (mean {:.3} per step)",
        record.reward_window, record.reward
    );
    println!("  turning steps   {:.1} %", 100.0 * record.turn_fraction);
    println!("  distance        {:.1} m", stats.distance_m);
    println!(
        "  steps/s         {:.1}",
        args.steps as f64 / started.elapsed().as_secs_f64()
    );
    Ok(())
}
