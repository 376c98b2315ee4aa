//! `mdrl sim`: drive a hand-written policy through the paper's loop (sense, fuse, act, drive,
//! reward) and report what it achieved. Until learning lands this is the demo.

use std::time::Instant;

use mdrl_core::{
    Action, ActionConfig, BaselineAgent, Body, Frame, FusionConfig, RawSensors, RewardConfig,
    fusion, reward,
};
use mdrl_sim::{SimBody, SimConfig};

use crate::cli::SimArgs;
use crate::world_arg;

pub fn run(args: SimArgs) -> Result<(), String> {
    let world = world_arg::resolve(&args.world)?;
    let name = world.name.clone();
    let mut body =
        SimBody::new(world, SimConfig::default(), args.seed).map_err(|e| e.to_string())?;
    let mut agent = BaselineAgent::new(args.policy, args.seed);
    let (fusion_config, actions, rewards) = (
        FusionConfig::default(),
        ActionConfig::default(),
        RewardConfig::default(),
    );
    let mut sensors = RawSensors::blank([0.0; 3]);
    let mut frame = Frame::zeros();
    let mut collided = false;
    let mut reward_sum = 0.0f64;
    let mut turning_steps = 0u64;

    let started = Instant::now();
    let mut previous: Option<Action> = None;
    for _ in 0..args.steps {
        body.sense_into(&mut sensors);
        fusion::fuse_into(&sensors, &fusion_config, &mut frame);
        // The reward of the last transition comes from the ranges seen after its move (paper
        // Algorithm 1: r_t follows s_t+1), so one reading serves both.
        if let Some(action) = previous {
            reward_sum += f64::from(reward(sensors.ranges, action, collided, &rewards));
        }
        let action = Action::Discrete(agent.act(sensors.ranges, collided));
        turning_steps += u64::from(action.is_turning());
        collided = body
            .drive(action.to_twist(&actions))
            .map_err(|e| e.to_string())?
            .collided;
        previous = Some(action);
    }
    if let Some(action) = previous {
        body.sense_into(&mut sensors);
        reward_sum += f64::from(reward(sensors.ranges, action, collided, &rewards));
    }
    let seconds = started.elapsed().as_secs_f64();

    let stats = body.stats();
    let steps = args.steps as f64;
    println!(
        "world {name}, policy {}, seed {}, {} steps ({:.0} s of robot time)",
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
        "  coverage       {:.1} % of {:.1} m² free floor",
        100.0 * body.coverage().fraction(),
        body.coverage().free_area_m2()
    );
    println!(
        "  collisions     {} ({:.1} per 1,000 steps)",
        stats.collisions,
        1000.0 * stats.collisions as f64 / steps
    );
    println!(
        "  reward sum     {reward_sum:.1} (mean {:.3} per step)",
        reward_sum / steps
    );
    println!(
        "  turning steps  {:.1} %",
        100.0 * turning_steps as f64 / steps
    );
    println!("  distance       {:.1} m", stats.distance_m);
    Ok(())
}
