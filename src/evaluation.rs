//! One evaluation: a policy drives a fixed number of control steps in a world from its start
//! pose, and what it did is measured the same way whatever the policy is. `mdrl eval`, `mdrl
//! sim` and the sweeps' evaluations and baselines all go through here, so a learnt policy and a
//! hand-written one are compared on the same numbers.

use mdrl_core::{
    Action, ActionConfig, BaselineAgent, BaselinePolicy, Body, Frame, FusionConfig, RawSensors,
    RewardConfig, fusion, reward,
};
use mdrl_learn::{Algorithm, Decision, Policy, RunConfig, Trainer, cpu_device};
use mdrl_sim::{SimBody, SimConfig, World};
use serde::{Deserialize, Serialize};

/// What one evaluation measured: the record `mdrl eval --json` prints and a sweep stores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// `learnt`, or the baseline's name (`random`, `forward`, `wander`, `frontier`).
    pub policy: String,
    /// The world's name.
    pub world: String,
    /// Seed of the sensor noise (and, for a learnt policy, of its ε-greedy choices).
    pub seed: u64,
    /// Control steps driven.
    pub steps: u64,
    /// ε (DQN) or noise σ (DDPG) the learnt policy acted with; absent for baselines.
    pub exploration: Option<f32>,
    /// Whether the policy kept learning while it drove.
    pub learn: bool,
    /// Share of the free floor covered, percent.
    pub coverage: f32,
    /// Control periods whose move was blocked.
    pub collisions: u64,
    /// Collisions per 1,000 steps.
    pub collisions_per_1k: f32,
    /// Share of the steps whose action turned.
    pub turn_fraction: f32,
    /// Distance driven, metres.
    pub distance_m: f32,
    /// Reward summed over the steps, by the reward the policy was trained with (the paper's
    /// for baselines).
    pub reward_sum: f32,
}

/// How a learnt policy is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearntRun {
    /// Control steps.
    pub steps: u64,
    /// Seed of the sensor noise and the exploration.
    pub seed: u64,
    /// ε or σ; `None` takes the default: 0 frozen, the run's floor while learning.
    pub exploration: Option<f32>,
    /// Keep learning while driving (the paper's adaptation to a new world, section 3.2).
    pub learn: bool,
    /// How the policy's actions are chosen, where it should differ from how it was trained.
    pub choice: ChoiceOverride,
}

/// Action-choice options (`actions.turn_hold_steps`, `turn_commit_steps`, `bumper_shield`),
/// and how long the visit band remembers a cell (`reward.novelty_window_steps`), to run trained
/// weights with instead of the ones they were trained with: to see what each does to a policy
/// without training it again. `None` keeps the weights' own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct ChoiceOverride {
    /// `actions.turn_hold_steps`.
    pub turn_hold_steps: Option<u32>,
    /// `actions.turn_commit_steps`.
    pub turn_commit_steps: Option<u32>,
    /// `actions.bumper_shield`.
    pub bumper_shield: Option<bool>,
    /// `reward.novelty_window_steps`: the window of the visit memory that the visit band draws
    /// and the novelty bonus pays from (0: a cell stays visited for the whole drive). Training
    /// needs a window, because a run that is never reset covers its room over and over; a drive
    /// through a new room does not, and with the training window the band shows floor the body
    /// covered more than a window ago as new again.
    pub visit_window_steps: Option<u64>,
}

impl ChoiceOverride {
    /// Whether anything is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    fn apply(&self, config: &mut RunConfig) {
        if let Some(steps) = self.turn_hold_steps {
            config.actions.turn_hold_steps = steps;
        }
        if let Some(steps) = self.turn_commit_steps {
            config.actions.turn_commit_steps = steps;
        }
        if let Some(on) = self.bumper_shield {
            config.actions.bumper_shield = on;
        }
        if let Some(steps) = self.visit_window_steps {
            config.reward.novelty_window_steps = steps;
        }
    }
}

/// The command-line flag of a run config field that [`LearntRun`] sets.
fn flag_of(field: &str) -> &'static str {
    match field {
        "actions.turn_hold_steps" => "--turn-hold-steps",
        "actions.turn_commit_steps" => "--turn-commit-steps",
        "actions.bumper_shield" => "--bumper-shield",
        "reward.novelty_window_steps" => "--visit-window-steps",
        _ => "--epsilon",
    }
}

/// One step of a traced evaluation: where the body was, what the policy computed and did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TraceStep {
    /// Steps taken, this one included.
    pub step: u64,
    /// The pose after the step: x, y (metres), yaw (radians).
    pub pose: [f32; 3],
    /// The action taken: `left`, `right`, `forward`, or `[turn, gas]` for DDPG.
    pub action: serde_json::Value,
    /// The policy's outputs for the state it acted on: Q of Left, Right, Forward, or the
    /// actor's noiseless (turn, gas).
    pub outputs: Vec<f32>,
    /// The IR ranges after the step, `[left, centre, right]`, metres.
    pub ranges: [f32; 3],
    /// The bumpers pressed after the step.
    pub bumpers: [bool; 3],
    /// Whether the move collided.
    pub collided: bool,
    /// The step's reward.
    pub reward: f32,
    /// How a DQN's action came about: `held` (a held turn went on), `greedy` or `random` (ε's
    /// draw chose it, which may be the greedy action too). Absent for DDPG.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decision: Option<&'static str>,
    /// At a DQN's decision, the best open action by its Q values: what greedy would have taken.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub greedy: Option<String>,
    /// The bearing of the planner's waypoint in the state acted on, radians to the left of the
    /// heading. Absent when the run has no planner or it had nowhere to go.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planner_bearing: Option<f32>,
}

/// Runs trained weights in `world`. Learning, if asked, starts once a batch fits.
pub fn evaluate_policy(
    policy: &Policy,
    world: World,
    run: LearntRun,
) -> Result<Evaluation, String> {
    evaluate_policy_traced(policy, world, run, |_| Ok(()))
}

/// [`evaluate_policy`], handing every step to `trace` (`mdrl eval --trace`), to see why a
/// policy does what it does.
pub fn evaluate_policy_traced(
    policy: &Policy,
    world: World,
    run: LearntRun,
    mut trace: impl FnMut(&TraceStep) -> Result<(), String>,
) -> Result<Evaluation, String> {
    let device = cpu_device();
    let world_name = world.name.clone();
    let mut config = policy.run_config();
    config.world = world_name.clone();
    config.steps = run.steps;
    config.seed = run.seed;
    // One metrics window over the whole evaluation.
    config.metrics_window = run.steps;
    config.learning_starts = config.batch_size() as u64;
    let exploration = run
        .exploration
        .unwrap_or(match (policy.header.algorithm, run.learn) {
            (Algorithm::Dqn, true) => config.dqn.epsilon_end,
            (Algorithm::Ddpg, true) => config.ddpg.noise_sigma,
            (_, false) => 0.0,
        });
    config.dqn.epsilon_start = exploration;
    config.dqn.epsilon_end = exploration;
    config.ddpg.noise_sigma = exploration;
    run.choice.apply(&mut config);
    config
        .validate()
        .map_err(|e| format!("{}: {e}", flag_of(&e.field)))?;

    let body = SimBody::new(world, SimConfig::default(), run.seed).map_err(|e| e.to_string())?;
    let mut trainer = Trainer::new(config, body, &device).map_err(|e| e.to_string())?;
    trainer
        .agent_mut()
        .load_policy(policy)
        .map_err(|e| e.to_string())?;
    trainer.set_learning(run.learn);
    let mut record = None;
    while !trainer.is_finished() {
        let report = trainer.step(0.0).map_err(|e| e.to_string())?;
        trace(&TraceStep {
            step: report.step,
            pose: [report.pose.x, report.pose.y, report.pose.yaw],
            action: match report.action {
                Action::Discrete(a) => serde_json::json!(format!("{a:?}").to_lowercase()),
                Action::Continuous(a) => serde_json::json!([a.turn, a.gas]),
            },
            outputs: report.outputs.values(),
            ranges: report.ranges,
            bumpers: report.bumpers,
            collided: report.collided,
            reward: report.reward,
            decision: report.decision.map(|d| match d {
                Decision::Held => "held",
                Decision::Chosen(c) if c.random => "random",
                Decision::Chosen(_) => "greedy",
            }),
            greedy: report.decision.and_then(|d| match d {
                Decision::Held => None,
                Decision::Chosen(c) => Some(format!("{:?}", c.best).to_lowercase()),
            }),
            planner_bearing: report.planner_bearing,
        })?;
        record = report.record.or(record);
    }
    let record = record.expect("the last step closes the window");
    let stats = trainer.body().stats();
    Ok(Evaluation {
        policy: "learnt".into(),
        world: world_name,
        seed: run.seed,
        steps: run.steps,
        exploration: Some(exploration),
        learn: run.learn,
        coverage: record.coverage,
        collisions: stats.collisions,
        collisions_per_1k: record.collisions_per_1k,
        turn_fraction: record.turn_fraction,
        distance_m: stats.distance_m as f32,
        reward_sum: record.reward_window,
    })
}

/// Drives a hand-written policy in `world` through the paper's loop (sense, fuse, act, drive,
/// reward) with the paper's fusion, actions and reward. `noise_seed` seeds the sensor noise as
/// a learnt policy's evaluation seed does; `policy_seed` the policy's own random choices.
pub fn evaluate_baseline(
    policy: BaselinePolicy,
    world: World,
    steps: u64,
    noise_seed: u64,
    policy_seed: u64,
) -> Result<Evaluation, String> {
    let world_name = world.name.clone();
    let mut body =
        SimBody::new(world, SimConfig::default(), noise_seed).map_err(|e| e.to_string())?;
    let mut agent = BaselineAgent::new(policy, policy_seed);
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
    let mut previous: Option<Action> = None;
    for _ in 0..steps {
        body.sense_into(&mut sensors);
        fusion::fuse_into(&sensors, &fusion_config, &mut frame);
        // The reward of the last transition comes from the ranges seen after its move (paper
        // Algorithm 1: r_t follows s_t+1), so one reading serves both.
        if let Some(action) = previous {
            reward_sum += f64::from(reward(sensors.ranges, action, collided, &rewards));
        }
        let action = Action::Discrete(agent.act(&sensors, body.pose(), collided));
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
    let stats = body.stats();
    let per_step = |count: u64| count as f64 / steps.max(1) as f64;
    Ok(Evaluation {
        policy: policy.name().into(),
        world: world_name,
        seed: noise_seed,
        steps,
        exploration: None,
        learn: false,
        coverage: 100.0 * body.coverage().fraction(),
        collisions: stats.collisions,
        collisions_per_1k: (1000.0 * per_step(stats.collisions)) as f32,
        turn_fraction: per_step(turning_steps) as f32,
        distance_m: stats.distance_m as f32,
        reward_sum: reward_sum as f32,
    })
}
