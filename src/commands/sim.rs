//! `mdrl sim`: drive a hand-written policy through the paper's loop (sense, fuse, act, drive,
//! reward) and report what it achieved: the baselines every learnt policy is compared with.

use std::time::Instant;

use crate::cli::SimArgs;
use crate::evaluation::evaluate_baseline;
use crate::world_arg;

pub fn run(args: SimArgs) -> Result<(), String> {
    let world = world_arg::resolve(&args.world)?;
    let started = Instant::now();
    let result = evaluate_baseline(args.policy, world.clone(), args.steps, args.seed, args.seed)?;
    let seconds = started.elapsed().as_secs_f64();
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&result).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    let free_area_m2 = mdrl_sim::SimBody::new(world, mdrl_sim::SimConfig::default(), 0)
        .map_err(|e| e.to_string())?
        .coverage()
        .free_area_m2();
    let steps = args.steps as f64;
    println!(
        "world {}, policy {}, seed {}, {} steps ({:.0} s of robot time)",
        result.world,
        args.policy.name(),
        args.seed,
        args.steps,
        steps * 0.2
    );
    println!(
        "  steps/s        {:.0} (sense + fuse + act + drive, one thread)",
        steps / seconds
    );
    println!(
        "  coverage       {:.1} % of {free_area_m2:.1} m² free floor",
        result.coverage
    );
    println!(
        "  collisions     {} ({:.1} per 1,000 steps)",
        result.collisions, result.collisions_per_1k
    );
    println!(
        "  reward sum     {:.1} (mean {:.3} per step)",
        result.reward_sum,
        f64::from(result.reward_sum) / steps
    );
    println!("  turning steps  {:.1} %", 100.0 * result.turn_fraction);
    println!("  distance       {:.1} m", result.distance_m);
    Ok(())
}
