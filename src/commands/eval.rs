//! `mdrl eval`: run trained weights in a world, frozen or still learning (the paper's
//! adaptation to a new world, section 3.2), and report coverage, collisions, reward and turning.

use std::time::Instant;

use mdrl_learn::{Algorithm, Policy, cpu_device};

use crate::cli::EvalArgs;
use crate::evaluation::{ChoiceOverride, LearntRun, evaluate_policy_traced};
use crate::world_arg;

pub fn run(args: EvalArgs) -> Result<(), String> {
    let policy = read_policy(&args.weights)?;
    let world = world_arg::resolve(&args.world)?;
    let started = Instant::now();
    let run = LearntRun {
        steps: args.steps,
        seed: args.seed,
        exploration: args.epsilon,
        learn: args.learn,
        choice: ChoiceOverride {
            turn_hold_steps: args.turn_hold_steps,
            turn_commit_steps: args.turn_commit_steps,
            bumper_shield: args.bumper_shield,
            visit_window_steps: args.visit_window_steps,
        },
    };
    let bar = crate::progress::bar(args.steps, 0, "steps");
    let result = match &args.trace {
        None => evaluate_policy_traced(&policy, world, run, |step| {
            bar.set_position(step.step);
            Ok(())
        })?,
        Some(path) => {
            use std::io::Write as _;
            let file = std::fs::File::create(path)
                .map_err(|e| format!("--trace {}: {e}", path.display()))?;
            let mut out = std::io::BufWriter::new(file);
            let result = evaluate_policy_traced(&policy, world, run, |step| {
                bar.set_position(step.step);
                let line = serde_json::to_string(step).expect("a trace step serialises");
                writeln!(out, "{line}").map_err(|e| format!("--trace {}: {e}", path.display()))
            })?;
            out.flush()
                .map_err(|e| format!("--trace {}: {e}", path.display()))?;
            result
        }
    };
    bar.finish_and_clear();
    let exploration = result.exploration.unwrap_or(0.0);
    if args.json {
        // One object on one line, for scripts that compare many weights files.
        let mut summary = serde_json::to_value(&result).expect("an evaluation serialises");
        summary["weights"] = args.weights.display().to_string().into();
        summary["trained_steps"] = policy.header.trained_steps.into();
        if !run.choice.is_empty() {
            summary["choice_override"] =
                serde_json::to_value(run.choice).expect("an override serialises");
        }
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
    let choice = run.choice;
    if choice.turn_hold_steps.is_some()
        || choice.turn_commit_steps.is_some()
        || choice.bumper_shield.is_some()
    {
        let shown = |v: Option<u32>| v.map_or("the weights'".to_string(), |n| n.to_string());
        println!(
            "  action choice   turns held {}, opposite turn closed {}, bumper shield {} (overridden)",
            shown(choice.turn_hold_steps),
            shown(choice.turn_commit_steps),
            choice
                .bumper_shield
                .map_or("the weights'", |on| if on { "on" } else { "off" })
        );
    }
    if let Some(steps) = choice.visit_window_steps {
        println!("  visit window    {steps} steps (0: the whole drive; overridden)");
    }
    println!("  coverage        {:.1} %", result.coverage);
    println!(
        "  collisions      {} ({:.1} per 1,000 steps)",
        result.collisions, result.collisions_per_1k
    );
    println!(
        "  reward sum      {:.1} (mean {:.3} per step)",
        result.reward_sum,
        f64::from(result.reward_sum) / args.steps as f64
    );
    println!("  turning steps   {:.1} %", 100.0 * result.turn_fraction);
    println!("  distance        {:.1} m", result.distance_m);
    println!(
        "  steps/s         {:.1}",
        args.steps as f64 / started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// A weights file, decoded; errors name the file.
pub fn read_policy(path: &std::path::Path) -> Result<Policy, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("--weights {}: {e}", path.display()))?;
    Policy::from_bytes(&bytes, &cpu_device())
        .map_err(|e| format!("--weights {}: {e}", path.display()))
}
