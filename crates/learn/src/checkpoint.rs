//! Checkpoints: everything needed to continue a run exactly where it was, as one
//! [`Container`]: the trainer's counters, exploration and RNG state, the body's state, the
//! replay contents, the frame stack, every network and every optimiser state.
//!
//! The bytes are written to disk atomically by `run_dir` (with the `fs` feature).

use burn::optim::ModuleOptimizer;
use burn::prelude::Device;
use burn::tensor::Bytes;
use mdrl_core::{
    Action, Body, DiscreteAction, FRAME_LEN, Frame, FrameStack, FrontierPlanner, NoveltyMemory,
    Rng, SeenFloor,
};
use serde::{Deserialize, Serialize};

use crate::container::{Container, FileKind};
use crate::metrics::MetricAccumulator;
use crate::priorities::Priorities;
use crate::replay::Replay;
use crate::run_config::RunConfig;
use crate::trainer::{Agent, TrainError, Trainer};
use crate::weights::{load_module, record_bytes};

/// Checkpoint files: their magic (checked, with a CRC-32 at the end) and the one before checksums.
pub const CHECKPOINT: FileKind = FileKind {
    name: "checkpoint",
    magic: b"MDRLCKC2",
    unchecked_magic: b"MDRLCKP1",
};

/// The small part of a checkpoint, as JSON.
#[derive(Serialize, Deserialize)]
struct TrainerState {
    config: RunConfig,
    step: u64,
    rng: Rng,
    metrics: MetricAccumulator,
    distance_m: f64,
    learning: bool,
    /// Absent in checkpoints written before the novelty bonus existed (it was off there).
    #[serde(default)]
    novelty: NoveltyMemory,
    /// Absent in checkpoints written before the frontier band existed (it was off there).
    #[serde(default)]
    seen: SeenFloor,
    /// Absent in checkpoints written before the planner band existed (it was off there).
    #[serde(default)]
    planner: FrontierPlanner,
    /// Absent in checkpoints written before the planner heading reward existed.
    #[serde(default)]
    planner_bearing: Option<f32>,
    /// Absent in checkpoints written before the reversal penalty existed.
    #[serde(default)]
    previous_action: Option<Action>,
    /// Absent in checkpoints written before turns could be held.
    #[serde(default)]
    held_turn: Option<(DiscreteAction, u32)>,
    /// Absent in checkpoints written before turns could commit.
    #[serde(default)]
    committed_turn: Option<(DiscreteAction, u32)>,
}

/// Why a checkpoint could not be read back.
#[derive(Debug, Clone, PartialEq)]
pub enum CheckpointError {
    /// The file is damaged or of another kind.
    Format(String),
    /// The run could not be rebuilt from it.
    Train(TrainError),
}

impl core::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Format(e) => write!(f, "checkpoint: {e}"),
            Self::Train(e) => write!(f, "checkpoint: {e}"),
        }
    }
}

impl std::error::Error for CheckpointError {}

fn format_error(e: impl core::fmt::Display) -> CheckpointError {
    CheckpointError::Format(e.to_string())
}

fn optimizer_bytes(optimizer: &ModuleOptimizer) -> Vec<u8> {
    optimizer
        .into_bytes()
        .expect("optimizer state serialises")
        .to_vec()
}

fn load_optimizer(bytes: &[u8]) -> Result<ModuleOptimizer, CheckpointError> {
    crate::fused_adam::adam()
        .from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(format_error)
}

/// A run's state at one step, taken to be made into checkpoint bytes later, maybe on another
/// thread ([`Trainer::checkpoint_snapshot`]): every section's bytes but the replay's, and a
/// clone of the replay, whose frames it shares copy-on-write with the live one (`replay`'s
/// chunks). What is left for later is the replay's bytes (240 MB for 50,000 transitions of
/// n = 8), the file's layout and the checksum over it all, which together take a loop that
/// must keep its pace (the robot's 5 Hz) far too long.
#[derive(Debug, Clone)]
pub struct CheckpointSnapshot {
    sections: Container,
    replay: Replay,
}

impl CheckpointSnapshot {
    /// The checkpoint file's bytes: those [`Trainer::checkpoint`] returns for the same step.
    pub fn into_bytes(self) -> Vec<u8> {
        let mut sections = self.sections;
        sections.put("replay", self.replay.to_bytes());
        drop(self.replay);
        sections.to_bytes(&CHECKPOINT)
    }
}

impl<B: Body> Trainer<B> {
    /// The whole run as checkpoint bytes.
    pub fn checkpoint(&self) -> Vec<u8> {
        self.checkpoint_snapshot().into_bytes()
    }

    /// The whole run, to be made into checkpoint bytes later ([`CheckpointSnapshot::into_bytes`]).
    /// What it costs the caller is the networks' and optimisers' bytes (a few MB) and a clone
    /// of the replay that shares its frames.
    pub fn checkpoint_snapshot(&self) -> CheckpointSnapshot {
        let mut c = Container::new();
        let state = TrainerState {
            config: self.config.clone(),
            step: self.step,
            rng: self.rng.clone(),
            metrics: self.metrics.clone(),
            distance_m: self.distance_m,
            learning: self.learning,
            novelty: self.novelty.clone(),
            seen: self.seen.clone(),
            planner: self.planner.clone(),
            planner_bearing: self.planner_bearing,
            previous_action: self.previous_action,
            held_turn: self.held_turn,
            committed_turn: self.committed_turn,
        };
        c.put(
            "state",
            serde_json::to_vec_pretty(&state).expect("state serialises"),
        );
        c.put("body", self.body.save_state());
        if let Some(priorities) = &self.priorities {
            c.put("priorities", priorities.to_bytes());
        }
        c.put(
            "frame_stack",
            self.stack
                .newest_first()
                .flat_map(|f| f.as_bytes().iter().copied())
                .collect(),
        );
        match &self.agent {
            Agent::Dqn(agent) => {
                c.put("online", record_bytes(agent.online()));
                c.put("target", record_bytes(agent.target()));
                c.put("optimizer", optimizer_bytes(agent.optimizer()));
            }
            Agent::Ddpg(agent) => {
                let (actor_target, critic_target) = agent.targets();
                let (actor_optimizer, critic_optimizer) = agent.optimizers();
                c.put("actor", record_bytes(agent.actor()));
                c.put("critic", record_bytes(agent.critic()));
                c.put("actor_target", record_bytes(actor_target));
                c.put("critic_target", record_bytes(critic_target));
                c.put("actor_optimizer", optimizer_bytes(actor_optimizer));
                c.put("critic_optimizer", optimizer_bytes(critic_optimizer));
            }
        }
        CheckpointSnapshot {
            sections: c,
            replay: self.replay.clone(),
        }
    }

    /// Continues a run from checkpoint `bytes` with `body`, a fresh body of the same world.
    pub fn resume(bytes: &[u8], body: B, device: &Device) -> Result<Self, CheckpointError> {
        let c = Container::from_bytes(bytes, &CHECKPOINT).map_err(format_error)?;
        let state: TrainerState =
            serde_json::from_slice(c.get("state").map_err(format_error)?).map_err(format_error)?;
        // The replay first, checked against the config, so that the trainer is built around it
        // (one replay in memory, not a fresh one beside it).
        let replay = Replay::from_bytes(c.get("replay").map_err(format_error)?)
            .map_err(CheckpointError::Format)?;
        let memory = &state.config.memory;
        if (replay.capacity(), replay.stack_frames())
            != (memory.replay_capacity, memory.stack_frames)
        {
            // Sampling stacks of another depth would fail at the first learning step.
            return Err(CheckpointError::Format(format!(
                "its replay holds {} transitions of {}-frame states, its config says {} of {}",
                replay.capacity(),
                replay.stack_frames(),
                memory.replay_capacity,
                memory.stack_frames
            )));
        }
        let mut trainer = Trainer::build(state.config, body, device, Some(replay))
            .map_err(CheckpointError::Train)?;
        trainer
            .body
            .load_state(c.get("body").map_err(format_error)?)
            .map_err(|e| CheckpointError::Train(TrainError::Body(e)))?;
        let n = trainer.config.memory.stack_frames;
        let frames = c.get("frame_stack").map_err(format_error)?;
        if frames.len() != n * FRAME_LEN {
            return Err(CheckpointError::Format(format!(
                "frame stack of {} bytes for n = {n}",
                frames.len()
            )));
        }
        let mut stack = FrameStack::new(n).map_err(format_error)?;
        for frame in frames.chunks_exact(FRAME_LEN).rev() {
            stack.push(&Frame::from_bytes(frame).expect("exact length"));
        }
        trainer.stack = stack;
        let get = |name: &str| c.get(name).map_err(format_error);
        if trainer.priorities.is_some() {
            let config = &trainer.config;
            trainer.priorities = Some(
                Priorities::from_bytes(
                    get("priorities")?,
                    config.memory.replay_capacity,
                    config.dqn.priority_alpha,
                )
                .map_err(CheckpointError::Format)?,
            );
        }
        match &mut trainer.agent {
            Agent::Dqn(agent) => {
                let online = load_module(agent.blank_network(device), get("online")?, "online")
                    .map_err(format_error)?;
                let target = load_module(agent.blank_network(device), get("target")?, "target")
                    .map_err(format_error)?;
                agent.restore(online, target, load_optimizer(get("optimizer")?)?);
            }
            Agent::Ddpg(agent) => {
                let blank = || agent.blank_networks(device);
                let actor = load_module(blank().0, get("actor")?, "actor").map_err(format_error)?;
                let critic =
                    load_module(blank().1, get("critic")?, "critic").map_err(format_error)?;
                let actor_target = load_module(blank().0, get("actor_target")?, "actor_target")
                    .map_err(format_error)?;
                let critic_target = load_module(blank().1, get("critic_target")?, "critic_target")
                    .map_err(format_error)?;
                let optimizers = (
                    load_optimizer(get("actor_optimizer")?)?,
                    load_optimizer(get("critic_optimizer")?)?,
                );
                agent.restore((actor, critic, actor_target, critic_target), optimizers);
            }
        }
        trainer.step = state.step;
        trainer.rng = state.rng;
        trainer.metrics = state.metrics;
        trainer.distance_m = state.distance_m;
        trainer.learning = state.learning;
        trainer.novelty = state.novelty;
        trainer.seen = state.seen;
        trainer.planner = state.planner;
        trainer.planner_bearing = state.planner_bearing;
        trainer.previous_action = state.previous_action;
        trainer.held_turn = state.held_turn;
        trainer.committed_turn = state.committed_turn;
        Ok(trainer)
    }
}
