//! The viewer: a trained policy exploring a world in the page. It runs the very `Trainer` of
//! the command line with learning off (paper Algorithm 1, acting only: sense, fuse, stack, act,
//! drive, reward), and keeps what the page draws: the path, the collision points, the last
//! step and the metrics windows so far.

use mdrl_core::{Action, Body, DiscreteAction, Pose};
use mdrl_learn::{MetricRecord, Policy, PolicyOutputs, StepReport, Trainer};
use mdrl_sim::{SimBody, SimConfig, World};
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

use crate::{charts, frames, top_down};

/// The replay the viewer keeps: it never learns, so a few transitions are enough (the trainer
/// stores every step whether or not it learns).
const VIEWER_REPLAY: usize = 64;

/// A policy exploring a world.
#[wasm_bindgen]
pub struct Viewer {
    world: World,
    policy: Policy,
    seed: u64,
    trainer: Trainer<SimBody>,
    path: Vec<[f32; 2]>,
    collisions: Vec<[f32; 2]>,
    records: Vec<MetricRecord>,
    last: Option<StepReport>,
    exploration: f32,
}

fn js_error(context: &str) -> impl Fn(String) -> JsError + '_ {
    move |e| JsError::new(&format!("{context}: {e}"))
}

impl Viewer {
    /// A viewer from parsed parts (what the wasm constructor and native tests both use).
    pub fn from_parts(world: World, policy: Policy, seed: u64) -> Result<Self, String> {
        let trainer = trainer_for(&world, &policy, seed)?;
        let start = trainer.body().pose();
        let mut viewer = Self {
            world,
            policy,
            seed,
            trainer,
            path: vec![[start.x, start.y]],
            collisions: Vec::new(),
            records: Vec::new(),
            last: None,
            exploration: 0.0,
        };
        viewer.set_epsilon(0.0);
        Ok(viewer)
    }

    /// The trainer (body, frame stack, config).
    pub fn trainer(&self) -> &Trainer<SimBody> {
        &self.trainer
    }

    /// The path so far, one point per step.
    pub fn path(&self) -> &[[f32; 2]] {
        &self.path
    }

    /// The last step's report.
    pub fn last_step(&self) -> Option<&StepReport> {
        self.last.as_ref()
    }

    /// The metrics windows so far.
    pub fn records(&self) -> &[MetricRecord] {
        &self.records
    }

    /// One control step; `now_s` is the page's clock.
    pub fn step_at(&mut self, now_s: f64) -> Result<(), String> {
        let report = self.trainer.step(now_s).map_err(|e| e.to_string())?;
        self.record(report);
        Ok(())
    }

    /// One control step from the policy's outputs computed elsewhere (on WebGPU) for the
    /// state of [`Viewer::observe`]: 3 Q values for a DQN, turn and gas for a DDPG actor.
    pub fn step_with_outputs(&mut self, outputs: &[f32], now_s: f64) -> Result<(), String> {
        let algorithm = self.policy.header.algorithm;
        let outputs = PolicyOutputs::from_values(algorithm, outputs).ok_or_else(|| {
            format!(
                "{} outputs for a {algorithm:?} policy (3 Q values for DQN, turn and gas for DDPG)",
                outputs.len()
            )
        })?;
        let report = self
            .trainer
            .step_with(outputs, now_s)
            .map_err(|e| e.to_string())?;
        self.record(report);
        Ok(())
    }

    /// Keeps what the page draws of a step: the path, a collision point, the metrics window.
    fn record(&mut self, report: StepReport) {
        let Pose { x, y, .. } = report.pose;
        self.path.push([x, y]);
        if report.collided {
            self.collisions.push([x, y]);
        }
        if let Some(record) = &report.record {
            self.records.push(record.clone());
        }
        self.last = Some(report);
    }
}

/// The acting-only trainer for `policy` in `world`: the preset of the policy's algorithm with
/// its n, learning off, a tiny replay, the policy's weights loaded.
fn trainer_for(world: &World, policy: &Policy, seed: u64) -> Result<Trainer<SimBody>, String> {
    let mut config = policy.run_config();
    config.world = world.name.clone();
    config.seed = seed;
    config.steps = u64::MAX;
    config.memory.replay_capacity = VIEWER_REPLAY;
    let body =
        SimBody::new(world.clone(), SimConfig::default(), seed).map_err(|e| e.to_string())?;
    let mut trainer =
        Trainer::new(config, body, &mdrl_learn::cpu_device()).map_err(|e| e.to_string())?;
    trainer
        .agent_mut()
        .load_policy(policy)
        .map_err(|e| e.to_string())?;
    trainer.set_learning(false);
    Ok(trainer)
}

#[wasm_bindgen]
impl Viewer {
    /// A viewer of the weights file `weights` (the bytes of a `.mdrl`) in the world given as
    /// JSON (`GET /api/worlds/{name}`), with the simulator's noise seeded by `seed`.
    #[wasm_bindgen(constructor)]
    pub fn new(world_json: &str, weights: &[u8], seed: u64) -> Result<Viewer, JsError> {
        let world = mdrl_sim::parse_world(world_json, "world")
            .map_err(|e| JsError::new(&format!("world: {e}")))?;
        let policy = Policy::from_bytes(weights, &mdrl_learn::cpu_device())
            .map_err(|e| JsError::new(&format!("weights: {e}")))?;
        Self::from_parts(world, policy, seed).map_err(js_error("viewer"))
    }

    /// Swaps the policy for another weights file, keeping world, pose and path.
    pub fn load_weights(&mut self, weights: &[u8]) -> Result<(), JsError> {
        let policy = Policy::from_bytes(weights, &mdrl_learn::cpu_device())
            .map_err(|e| JsError::new(&format!("weights: {e}")))?;
        *self =
            Self::from_parts(self.world.clone(), policy, self.seed).map_err(js_error("viewer"))?;
        Ok(())
    }

    /// Starts again in `world_json` with `seed`: the robot back at the start, path cleared.
    pub fn reset(&mut self, world_json: &str, seed: u64) -> Result<(), JsError> {
        let world = mdrl_sim::parse_world(world_json, "world")
            .map_err(|e| JsError::new(&format!("world: {e}")))?;
        let exploration = self.exploration;
        *self = Self::from_parts(world, self.policy.clone(), seed).map_err(js_error("viewer"))?;
        self.set_epsilon(exploration);
        Ok(())
    }

    /// Exploration while watching: ε for DQN (a random action with this probability), the
    /// noise σ for DDPG. 0 is the policy as learnt.
    pub fn set_epsilon(&mut self, exploration: f32) {
        self.exploration = exploration.clamp(0.0, 1.0);
        self.trainer.set_exploration(Some(self.exploration));
    }

    /// One control step (0.2 s of robot time); `now_ms` is `performance.now()`.
    pub fn step(&mut self, now_ms: f64) -> Result<(), JsError> {
        self.step_at(now_ms / 1000.0).map_err(js_error("step"))
    }

    /// The state the next step acts on: the short-term memory as `n` × 60 × 80 floats, newest
    /// frame first (the input of a `GpuPolicy`).
    pub fn observe(&mut self) -> Vec<f32> {
        self.trainer.observe().to_vec()
    }

    /// The viewer's own policy outputs (flex, on the CPU) for [`Viewer::observe`]'s state: 3 Q
    /// values or the actor's turn and gas, what a `GpuPolicy` of the same weights must give.
    pub fn flex_outputs(&mut self) -> Vec<f32> {
        let state = self.trainer.observe().to_vec();
        // The trainer's states always fit its policy; nothing (an empty list) if one did not.
        self.policy
            .act(&state)
            .map(|(_, outputs)| outputs.values())
            .unwrap_or_default()
    }

    /// One control step from the policy's outputs for [`Viewer::observe`]'s state, computed
    /// on WebGPU by a `GpuPolicy` of the same weights; `now_ms` is `performance.now()`.
    pub fn step_with(&mut self, outputs: &[f32], now_ms: f64) -> Result<(), JsError> {
        self.step_with_outputs(outputs, now_ms / 1000.0)
            .map_err(js_error("step"))
    }

    /// Forgets the path and the collision points drawn so far (the robot stays where it is).
    pub fn clear_path(&mut self) {
        let pose = self.trainer.body().pose();
        self.path = vec![[pose.x, pose.y]];
        self.collisions.clear();
    }

    /// Steps taken.
    pub fn steps(&self) -> f64 {
        self.trainer.steps() as f64
    }

    /// n, the frames of the short-term memory.
    pub fn stack_frames(&self) -> usize {
        self.policy.stack_frames()
    }

    /// The world's name.
    pub fn world_name(&self) -> String {
        self.world.name.clone()
    }

    /// Where things stand, as JSON: step, pose, IR ranges, bumpers, action, the policy's outputs,
    /// reward, coverage, collisions, distance, exploration and the policy's header.
    pub fn status(&self) -> String {
        let stats = self.trainer.body().stats();
        let pose = self.trainer.body().pose();
        let (action, outputs, reward, ranges, bumpers) = match &self.last {
            Some(report) => (
                Some(action_name(report.action)),
                Some(outputs_json(report.outputs)),
                Some(report.reward),
                Some(report.ranges),
                Some(report.bumpers),
            ),
            None => (None, None, None, None, None),
        };
        serde_json::json!({
            "step": self.trainer.steps(),
            "pose": { "x": pose.x, "y": pose.y, "yaw": pose.yaw },
            "ranges": ranges,
            "bumpers": bumpers,
            "action": action,
            "outputs": outputs,
            "reward": reward,
            "coverage": self.trainer.body().coverage().fraction() * 100.0,
            "collisions": stats.collisions,
            "distance_m": stats.distance_m,
            "path_points": self.path.len(),
            "exploration": self.exploration,
            "policy": &self.policy.header,
            "world": self.world.name,
        })
        .to_string()
    }

    /// The metrics windows so far, as JSON records with the stable names.
    pub fn records_json(&self) -> String {
        serde_json::to_string(&self.records).expect("records serialise")
    }

    /// Draws the top-down view: world, coverage, path, collisions, robot, rays and field of
    /// view, scaled to fit `width` × `height`.
    pub fn draw_world(&self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        let body = self.trainer.body();
        top_down::draw(
            ctx,
            &top_down::Scene {
                world: &self.world,
                coverage: body.coverage(),
                path: &self.path,
                collisions: &self.collisions,
                pose: body.pose(),
                ranges: self.last.as_ref().map(|r| r.ranges),
                range_sensors: body.range_sensors(),
                sim: body.config(),
            },
            width,
            height,
        );
    }

    /// Draws the newest fused 80×60 frame at `scale` pixels per pixel.
    pub fn draw_depth(&self, ctx: &CanvasRenderingContext2d, scale: f64) -> Result<(), JsError> {
        frames::draw_frame(ctx, self.trainer.frame_stack().get(0), 0.0, 0.0, scale)
            .map_err(|e| JsError::new(&format!("{e:?}")))
    }

    /// Draws the short-term memory: the n frames, newest first, in a row.
    pub fn draw_stack(&self, ctx: &CanvasRenderingContext2d, scale: f64) -> Result<(), JsError> {
        frames::draw_stack(ctx, self.trainer.frame_stack(), scale)
            .map_err(|e| JsError::new(&format!("{e:?}")))
    }

    /// Draws the charts of this run's windows (reward per window, coverage, collisions per
    /// 1,000 steps).
    pub fn draw_charts(&self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        charts::draw(ctx, &self.records, width, height);
    }
}

fn action_name(action: Action) -> String {
    match action {
        Action::Discrete(DiscreteAction::Left) => "left".into(),
        Action::Discrete(DiscreteAction::Right) => "right".into(),
        Action::Discrete(DiscreteAction::Forward) => "forward".into(),
        Action::Continuous(a) => format!("turn {:+.2}, gas {:.2}", a.turn, a.gas),
    }
}

fn outputs_json(outputs: PolicyOutputs) -> serde_json::Value {
    match outputs {
        PolicyOutputs::Q(q) => {
            serde_json::json!({ "q": { "left": q[0], "right": q[1], "forward": q[2] } })
        }
        PolicyOutputs::Actor(a) => serde_json::json!({ "actor": { "turn": a.turn, "gas": a.gas } }),
    }
}
