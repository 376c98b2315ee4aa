//! Property: every run config that validates trains without a panic. A config is a preset,
//! shrunk to a few steps, with one to four of its fields set to an edge value of its type (NaN,
//! infinities, negative, zero, tiny, huge; for the band widths an overflowing sum too).
//! `RunConfig::validate` must refuse every one that cannot work, by field, before anything is
//! allocated or run; whatever it lets through must train. The sizes that only cost memory and
//! time (replay capacity, batch size, steps) stay small here; their limits have their own tests.

use mdrl_learn::{Algorithm, RunConfig, TdLoss, Trainer, cpu_device};
use mdrl_sim::{SimBody, SimConfig, shipped};
use proptest::prelude::*;
use proptest::strategy::ValueTree;

/// Edge values every field is tried with, cast to its type (saturating for integers).
const VALUES: [f64; 13] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -1.0,
    0.0,
    1e-12,
    0.05,
    0.5,
    1.0,
    3.0,
    17.0,
    1e9,
    f64::MAX,
];

/// Sets field `field` of `config` to `v` (cast to the field's type).
fn set(config: &mut RunConfig, field: usize, v: f64) {
    let f = v as f32;
    let small = |v: f64, max: f64| {
        if v.is_nan() {
            0
        } else {
            v.clamp(0.0, max) as u64
        }
    };
    match field {
        0 => config.memory.stack_frames = small(v, 20.0) as usize,
        1 => config.memory.replay_capacity = small(v, 300.0) as usize,
        2 => config.learning_starts = small(v, 4.0),
        3 => config.train_every = small(v, 4.0),
        4 => config.metrics_window = small(v, u64::MAX as f64),
        5 => config.checkpoint_every = small(v, u64::MAX as f64),
        6 => config.dqn.learning_rate = v,
        7 => config.dqn.gamma = f,
        8 => config.dqn.batch_size = small(v, 40.0) as usize,
        9 => config.dqn.tau = f,
        10 => config.dqn.epsilon_start = f,
        11 => config.dqn.epsilon_end = f,
        12 => config.dqn.epsilon_anneal_steps = small(v, u64::MAX as f64),
        13 => config.dqn.double = v > 0.5,
        14 => config.dqn.loss = if v > 0.5 { TdLoss::Huber } else { TdLoss::Mse },
        15 => config.ddpg.actor_learning_rate = v,
        16 => config.ddpg.critic_learning_rate = v,
        17 => config.ddpg.gamma = f,
        18 => config.ddpg.batch_size = small(v, 40.0) as usize,
        19 => config.ddpg.tau = f,
        20 => config.ddpg.noise_sigma = f,
        21 => config.reward.range_scale_m = f,
        22 => config.reward.collision_penalty = f,
        23 => config.reward.continuous_turn_penalty = f,
        24 => config.reward.novelty_bonus = f,
        25 => config.reward.novelty_cell_m = f,
        26 => config.reward.novelty_window_steps = small(v, u64::MAX as f64),
        27 => config.reward.reversal_penalty = f,
        28 => config.actions.forward_speed_mps = f,
        29 => config.actions.turn_rate_radps = f,
        30 => config.actions.max_linear_mps = f,
        31 => config.actions.max_angular_radps = f,
        32 => config.actions.turn_hold_steps = small(v, 40.0) as u32,
        33 => config.actions.turn_commit_steps = small(v, 40.0) as u32,
        34 => config.actions.bumper_shield = v > 0.5,
        35 => config.fusion.threshold_m = f,
        36 => config.fusion.band_columns[0] = small(v, u64::MAX as f64) as usize,
        37 => config.fusion.band_columns[1] = small(v, 90.0) as usize,
        38 => config.fusion.band_columns = [usize::MAX, 1, 80],
        39 => config.fusion.bumpers = v > 0.5,
        40 => config.fusion.no_reading_as_far = v > 0.5,
        41 => {
            config.algorithm = if v > 0.5 {
                // A DDPG run takes no turn hold; an exploring DQN preset switched to DDPG
                // drops its own, so the switch alone stays valid (field 32 sets one back).
                config.actions.turn_hold_steps = 1;
                Algorithm::Ddpg
            } else {
                Algorithm::Dqn
            }
        }
        42 => config.fusion.visit_rows = small(v, 100.0) as usize,
        43 => config.dqn.max_grad_norm = f,
        44 => config.ddpg.max_grad_norm = f,
        45 => config.fusion.frontier_rows = small(v, 100.0) as usize,
        46 => config.dqn.n_step = small(v, 20.0) as usize,
        47 => config.reward.frontier_progress = f,
        48 => config.dqn.mirror = v > 0.5,
        49 => config.fusion.clearance_radius_m = f,
        50 => config.fusion.clearance_in_bands = v > 0.5,
        51 => config.reward.motion_weight = f,
        52 => config.dqn.band_prediction_weight = f,
        53 => config.dqn.recurrent = v > 0.5,
        54 => config.dqn.priority_alpha = f,
        55 => config.dqn.priority_beta = f,
        56 => config.fusion.planner_rows = small(v, 100.0) as usize,
        57 => config.reward.planner_heading = f,
        58 => config.fusion.planner_retarget = v > 0.5,
        59 => config.reward.planner_turn = f,
        _ => config.seed = small(v, u64::MAX as f64),
    }
}

const FIELDS: usize = 61;

fn run_config() -> impl Strategy<Value = RunConfig> {
    (
        prop::sample::select(mdrl_learn::PRESETS.to_vec()),
        prop::collection::vec((0..FIELDS, 0..VALUES.len()), 1..=4),
    )
        .prop_map(|(preset, changes)| {
            let mut config = RunConfig::preset(preset).unwrap();
            // A few steps that learn, record and checkpoint-count, on small memories.
            config.steps = 3;
            config.learning_starts = 2;
            config.metrics_window = 2;
            config.memory.replay_capacity = 50;
            config.dqn.batch_size = 4;
            config.ddpg.batch_size = 4;
            for (field, value) in changes {
                set(&mut config, field, VALUES[value]);
            }
            config
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn every_config_that_validates_trains_without_a_panic(config in run_config()) {
        if config.validate().is_ok() {
            let world = shipped::world("simple").unwrap().unwrap();
            let body = SimBody::new(world, SimConfig::default(), config.seed).unwrap();
            let device = cpu_device();
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let mut trainer = Trainer::new(config.clone(), body, &device)?;
                while !trainer.is_finished() {
                    trainer.step(0.0).map_err(mdrl_learn::TrainError::Body)?;
                }
                Ok::<_, mdrl_learn::TrainError>(())
            }));
            prop_assert!(outcome.is_ok(), "a valid config panicked: {config:?}");
        }
    }
}

#[test]
fn most_fuzzed_configs_are_valid_so_the_property_is_exercised() {
    // About a third or more (30 %) must validate, or the property above would test little. The
    // exact count moves with the preset list the strategy draws from (99 of 300 with 13).
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strategy = run_config();
    let valid = (0..300)
        .filter(|_| {
            strategy
                .new_tree(&mut runner)
                .unwrap()
                .current()
                .validate()
                .is_ok()
        })
        .count();
    assert!(valid >= 90, "{valid} of 300 validate");
}
