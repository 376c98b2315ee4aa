//! Inference weights: the one compact format the browser, the robot and `mdrl eval` load. A
//! [`crate::container::Container`] with a JSON header (algorithm, n, provenance) and the
//! policy network as a burnpack record; DDPG files carry the critic too, so the robot can keep
//! learning on board (paper section 4.3). Also exported as safetensors for PyTorch.

use burn::module::Module;
use burn::prelude::Device;
use burn::store::{ModuleRecord, ModuleSnapshot, SafetensorsStore};
use burn::tensor::Bytes;
use mdrl_core::{
    Action, ActionConfig, ConfigError, FRAME_LEN, FusionConfig, MAX_STACK_FRAMES, RewardConfig,
};
use serde::{Deserialize, Serialize};

use crate::container::{Container, ContainerError, FileKind};
use crate::ddpg::{DdpgConfig, actor_action};
use crate::dqn::{DqnConfig, greedy, q_values};
use crate::networks::{
    Actor, ActorConfig, Critic, CriticConfig, DqnNet, DqnNetConfig, state_input,
};
use crate::run_config::{Algorithm, RunConfig};
use crate::trainer::{Agent, PolicyOutputs};

/// Weights files: their magic (checked, with a CRC-32 at the end) and the one before checksums.
pub const WEIGHTS: FileKind = FileKind {
    name: "weights",
    magic: b"MDRLWTC2",
    unchecked_magic: b"MDRLWTS1",
};

/// The header's format version.
pub const WEIGHTS_FORMAT: u32 = 1;

/// What a weights file says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightsHeader {
    /// Format version ([`WEIGHTS_FORMAT`]).
    pub format: u32,
    /// Which agent the weights belong to.
    pub algorithm: Algorithm,
    /// n, the frames per state the network takes.
    pub stack_frames: usize,
    /// Steps trained when exported.
    pub trained_steps: u64,
    /// World trained in.
    pub world: String,
    /// Seed of the run.
    pub seed: u64,
    /// Preset of the run.
    pub preset: String,
    /// How the run fused its sensors, which acting must repeat: the policy learnt from frames
    /// made this way. Files written before the field existed used the paper's fusion.
    #[serde(default)]
    pub fusion: FusionConfig,
    /// How the run acted, was rewarded and learnt, which acting and learning on from these
    /// weights must repeat (`mdrl eval --learn`, the browser, the robot). Files written before
    /// the field existed have none, and act and learn on with their preset's settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainingSettings>,
}

/// The parts of a [`RunConfig`] that a policy carries with it: its agent's hyperparameters,
/// the reward it learnt from, its action scales and how often it learnt. Not the world, seed,
/// steps or backend, which whoever acts with the policy chooses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingSettings {
    /// DQN hyperparameters.
    pub dqn: DqnConfig,
    /// DDPG hyperparameters.
    pub ddpg: DdpgConfig,
    /// The reward (paper eq. 6).
    pub reward: RewardConfig,
    /// How actions became velocity commands.
    pub actions: ActionConfig,
    /// Replay capacity (long-term memory).
    pub replay_capacity: usize,
    /// Steps of acting before each update.
    pub train_every: u64,
}

impl TrainingSettings {
    /// The settings of `config`.
    pub fn of(config: &RunConfig) -> Self {
        Self {
            dqn: config.dqn.clone(),
            ddpg: config.ddpg.clone(),
            reward: config.reward.clone(),
            actions: config.actions.clone(),
            replay_capacity: config.memory.replay_capacity,
            train_every: config.train_every,
        }
    }

    /// Writes them into `config`.
    fn apply_to(&self, config: &mut RunConfig) {
        config.dqn = self.dqn.clone();
        config.ddpg = self.ddpg.clone();
        config.reward = self.reward.clone();
        config.actions = self.actions.clone();
        config.memory.replay_capacity = self.replay_capacity;
        config.train_every = self.train_every;
    }
}

/// Why weights could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WeightsError(pub String);

impl core::fmt::Display for WeightsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WeightsError {}

impl From<ContainerError> for WeightsError {
    fn from(e: ContainerError) -> Self {
        Self(e.0)
    }
}

/// The networks a weights file holds.
#[allow(clippy::large_enum_variant)] // one per loaded policy
#[derive(Debug, Clone)]
pub enum PolicyNet {
    /// The DQN's online network.
    Dqn(DqnNet),
    /// The DDPG actor, and the critic for further learning.
    Ddpg(Actor, Critic),
}

/// A policy loaded for acting: greedy for DQN, noiseless for DDPG.
#[derive(Debug, Clone)]
pub struct Policy {
    /// What the file said about itself.
    pub header: WeightsHeader,
    /// The networks.
    pub net: PolicyNet,
    device: Device,
}

/// A module's parameters as burnpack bytes.
pub(crate) fn record_bytes<M: Module>(module: &M) -> Vec<u8> {
    module
        .clone()
        .into_record()
        .into_bytes()
        .expect("a module's record serialises")
        .to_vec()
}

/// Loads burnpack `bytes` into `blank`, which must have the same structure.
pub(crate) fn load_module<M: Module>(
    blank: M,
    bytes: &[u8],
    what: &str,
) -> Result<M, WeightsError> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| WeightsError(format!("{what}: {e}")))?;
    blank
        .try_load_record(record)
        .map_err(|e| WeightsError(format!("{what} does not fit the network: {e}")))
}

/// The header of a weights container, checked against what this build reads.
fn checked_header(container: &Container) -> Result<WeightsHeader, WeightsError> {
    let header: WeightsHeader = serde_json::from_slice(container.get("header")?)
        .map_err(|e| WeightsError(format!("header: {e}")))?;
    if header.format != WEIGHTS_FORMAT {
        return Err(WeightsError(format!(
            "weights format {} is not the supported {WEIGHTS_FORMAT}",
            header.format
        )));
    }
    if !(1..=MAX_STACK_FRAMES).contains(&header.stack_frames) {
        return Err(WeightsError(format!(
            "header: stack_frames {} is outside 1 to {MAX_STACK_FRAMES}",
            header.stack_frames
        )));
    }
    header
        .fusion
        .validate()
        .map_err(|e| WeightsError(format!("header: {}", e.within("fusion"))))?;
    Ok(header)
}

impl Policy {
    /// The run config for acting with this policy, or for learning on from it (`mdrl eval`,
    /// the browser viewer, the robot): the preset of its algorithm with its n, the fusion and
    /// the training settings it was trained with (the preset's where the file predates them).
    /// Callers set the world, seed, steps and exploration.
    pub fn run_config(&self) -> RunConfig {
        let preset = match self.header.algorithm {
            Algorithm::Dqn => "dqn-n8",
            Algorithm::Ddpg => "ddpg",
        };
        let mut config = RunConfig::preset(preset).expect("the presets exist");
        config.memory.stack_frames = self.header.stack_frames;
        config.fusion = self.header.fusion.clone();
        if let Some(training) = &self.header.training {
            training.apply_to(&mut config);
        }
        config
    }

    /// The current policy of a training agent.
    pub fn from_agent(agent: &Agent, header: WeightsHeader, device: &Device) -> Self {
        let net = match agent {
            Agent::Dqn(a) => PolicyNet::Dqn(a.online().valid()),
            Agent::Ddpg(a) => PolicyNet::Ddpg(a.actor().valid(), a.critic().valid()),
        };
        Self {
            header,
            net,
            device: device.clone(),
        }
    }

    /// Reads only the header of a weights file (what a model list shows), without building
    /// the networks.
    pub fn read_header(bytes: &[u8]) -> Result<WeightsHeader, WeightsError> {
        let container = Container::from_bytes(bytes, &WEIGHTS)?;
        checked_header(&container)
    }

    /// Reads a weights file's bytes onto `device`.
    pub fn from_bytes(bytes: &[u8], device: &Device) -> Result<Self, WeightsError> {
        let container = Container::from_bytes(bytes, &WEIGHTS)?;
        let header = checked_header(&container)?;
        let n = header.stack_frames;
        let net = match header.algorithm {
            Algorithm::Dqn => PolicyNet::Dqn(load_module(
                match &header.training {
                    Some(training) => training.dqn.net_config(n),
                    // Files written before the settings were: the paper's network.
                    None => DqnNetConfig::new(n),
                }
                .init(device),
                container.get("policy")?,
                "policy",
            )?),
            Algorithm::Ddpg => PolicyNet::Ddpg(
                load_module(
                    ActorConfig::new().with_stack_frames(n).init(device),
                    container.get("policy")?,
                    "policy",
                )?,
                load_module(
                    CriticConfig::new().with_stack_frames(n).init(device),
                    container.get("critic")?,
                    "critic",
                )?,
            ),
        };
        Ok(Self {
            header,
            net,
            device: device.clone(),
        })
    }

    /// The weights file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut container = Container::new();
        container.put(
            "header",
            serde_json::to_vec_pretty(&self.header).expect("header serialises"),
        );
        match &self.net {
            PolicyNet::Dqn(net) => container.put("policy", record_bytes(net)),
            PolicyNet::Ddpg(actor, critic) => {
                container.put("policy", record_bytes(actor));
                container.put("critic", record_bytes(critic));
            }
        }
        container.to_bytes(&WEIGHTS)
    }

    /// The policy network as safetensors, readable from PyTorch (`safetensors.torch.load`).
    pub fn to_safetensors(&self) -> Result<Vec<u8>, WeightsError> {
        let mut store = SafetensorsStore::from_bytes(None);
        let result = match &self.net {
            PolicyNet::Dqn(net) => net.save_into(&mut store),
            PolicyNet::Ddpg(actor, _) => actor.save_into(&mut store),
        };
        result.map_err(|e| WeightsError(format!("safetensors export: {e}")))?;
        store
            .get_bytes()
            .map_err(|e| WeightsError(format!("safetensors export: {e}")))
    }

    /// n, frames per state.
    pub fn stack_frames(&self) -> usize {
        self.header.stack_frames
    }

    /// An error unless `state` holds this policy's n frames of 60 × 80 floats.
    fn check_state(&self, state: &[f32]) -> Result<(), WeightsError> {
        let expected = self.header.stack_frames * FRAME_LEN;
        if state.len() == expected {
            Ok(())
        } else {
            Err(WeightsError(format!(
                "a state of {} floats, where {} frames of 60 × 80 are {expected}",
                state.len(),
                self.header.stack_frames
            )))
        }
    }

    /// The action for a state (`[n, 60, 80]` floats): greedy (DQN) or noiseless (DDPG). A state
    /// of another length is an error, not a panic in the network.
    pub fn act(&self, state: &[f32]) -> Result<(Action, PolicyOutputs), WeightsError> {
        self.check_state(state)?;
        Ok(match &self.net {
            PolicyNet::Dqn(net) => {
                let q = q_values(net, state, self.header.stack_frames, &self.device);
                (Action::Discrete(greedy(q)), PolicyOutputs::Q(q))
            }
            PolicyNet::Ddpg(actor, _) => {
                let a = actor_action(actor, state, self.header.stack_frames, &self.device);
                (Action::Continuous(a), PolicyOutputs::Actor(a))
            }
        })
    }

    /// The policy's outputs for a state, read back without blocking: what a device whose
    /// results arrive asynchronously needs (WebGPU in a browser, where a blocking read is
    /// impossible). On flex it gives what [`Policy::act`] gives.
    pub async fn outputs_async(&self, state: &[f32]) -> Result<PolicyOutputs, WeightsError> {
        self.check_state(state)?;
        let input = state_input(state, self.header.stack_frames, &self.device);
        let output = match &self.net {
            PolicyNet::Dqn(net) => net.forward(input),
            PolicyNet::Ddpg(actor, _) => actor.forward(input),
        };
        let values = output
            .into_data_async()
            .await
            .map_err(|e| WeightsError(format!("reading the policy's outputs: {e:?}")))?
            .try_into_vec::<f32>()
            .map_err(|e| WeightsError(format!("the policy's outputs: {e:?}")))?;
        PolicyOutputs::from_values(self.header.algorithm, &values).ok_or_else(|| {
            WeightsError(format!(
                "the policy gave {} outputs for one state",
                values.len()
            ))
        })
    }

    /// The device the networks live on.
    pub fn device(&self) -> &Device {
        &self.device
    }
}

impl Agent {
    /// Starts the agent from trained weights: networks and targets become the policy's, the
    /// optimisers start afresh (what adapting to a new world or to the real robot starts from).
    pub fn load_policy(&mut self, policy: &Policy) -> Result<(), ConfigError> {
        match (self, &policy.net) {
            (Agent::Dqn(agent), PolicyNet::Dqn(net)) => {
                agent.start_from(net.clone());
                Ok(())
            }
            (Agent::Ddpg(agent), PolicyNet::Ddpg(actor, critic)) => {
                agent.start_from(actor.clone(), critic.clone());
                Ok(())
            }
            _ => Err(ConfigError::new(
                "algorithm",
                "the weights are of the other algorithm",
            )),
        }
    }
}
