//! One run config holds every hyperparameter of a training run, the world, the seed and the
//! backend (CleanRL's `Args` is the model: nothing hidden in code). It is saved as
//! `config.json` in the run directory and returned by the API with the run.

use burn::prelude::Device;
use mdrl_core::{ActionConfig, ConfigError, FusionConfig, MemoryConfig, RewardConfig};
use serde::{Deserialize, Serialize};

use crate::ddpg::DdpgConfig;
use crate::dqn::DqnConfig;

/// The most bytes one training batch may hold (its states and next states as f32): 256 MB,
/// 873 states of 8 frames or 436 of 16, where the paper's batches take 9.8 MB (32 × 8) and
/// 2.5 MB (64 × 1).
pub const MAX_BATCH_BYTES: u64 = 256_000_000;

/// Which agent learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// Discrete actions (Left, Right, Forward) with a deep Q-network.
    Dqn,
    /// Continuous actions (turn, gas) with pixel DDPG.
    Ddpg,
}

/// Where the tensors live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// burn's pure-Rust CPU backend (the fastest CPU backend here; see docs/DECISIONS.md), with
    /// the custom convolutions of `fast_conv`. The default; every build has it.
    Flex,
    /// libtorch on the CPU, through burn-tch: builds with the `tch` feature and an installed
    /// PyTorch 2.9.0 (`LIBTORCH_USE_PYTORCH=1`).
    TchCpu,
    /// libtorch on the first CUDA GPU (the `tch` feature, PyTorch with CUDA).
    TchCuda,
    /// burn's wgpu backend on the default GPU adapter (Vulkan, Metal, DX12): builds with the
    /// `wgpu` feature.
    Wgpu,
}

impl BackendKind {
    /// The name in run configs and on the command line (`flex`, `tch_cpu`, `tch_cuda`, `wgpu`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Flex => "flex",
            Self::TchCpu => "tch_cpu",
            Self::TchCuda => "tch_cuda",
            Self::Wgpu => "wgpu",
        }
    }

    /// The backend named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Flex, Self::TchCpu, Self::TchCuda, Self::Wgpu]
            .into_iter()
            .find(|kind| kind.name() == name)
    }

    /// Whether this build can run the backend (the `tch` and `wgpu` features).
    pub fn is_built(self) -> bool {
        match self {
            Self::Flex => true,
            Self::TchCpu | Self::TchCuda => cfg!(feature = "tch"),
            Self::Wgpu => cfg!(feature = "wgpu"),
        }
    }

    /// The device the networks train on (without autodiff), or why this build has none.
    pub fn device(self) -> Result<Device, ConfigError> {
        match self {
            Self::Flex => Ok(Device::flex()),
            #[cfg(feature = "tch")]
            #[allow(deprecated)]
            // burn-tch is deprecated upstream; it is what runs libtorch
            Self::TchCpu => Ok(Device::libtorch()),
            #[cfg(feature = "tch")]
            #[allow(deprecated)]
            Self::TchCuda => Ok(Device::libtorch_cuda(0usize)),
            #[cfg(feature = "wgpu")]
            Self::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[allow(unreachable_patterns)] // every backend is reachable with all features on
            _ => Err(ConfigError::new(
                "backend",
                format!(
                    "this build has no {} backend: build with `--features {}`",
                    self.name(),
                    if self == Self::Wgpu { "wgpu" } else { "tch" }
                ),
            )),
        }
    }
}

/// The `preset` field's schema: a string, one of [`PRESETS`] (its enum, which a literal in an
/// attribute could not follow).
#[cfg(feature = "openapi")]
pub fn preset_schema() -> utoipa::openapi::Object {
    utoipa::openapi::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::String)
        .enum_values(Some(PRESETS.iter().copied()))
        .description(Some(
            "The preset this config started from, for people reading a run list (`dqn-n8`)",
        ))
        .build()
}

/// Everything a training run needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// The preset this config started from, for people reading a run list (`dqn-n8`).
    #[cfg_attr(feature = "openapi", schema(schema_with = crate::run_config::preset_schema))]
    pub preset: String,
    /// The agent.
    pub algorithm: Algorithm,
    /// The world trained in: a shipped world's name or a world file.
    #[cfg_attr(feature = "openapi", schema(min_length = 1))]
    pub world: String,
    /// Seed of network initialisation, exploration, replay sampling and sensor noise.
    #[cfg_attr(feature = "openapi", schema(minimum = 0))]
    pub seed: u64,
    /// Steps to train for (100,000 discrete and 20,000 continuous in the paper).
    #[cfg_attr(feature = "openapi", schema(minimum = 1))]
    pub steps: u64,
    /// Where the tensors live.
    pub backend: BackendKind,
    /// Short-term memory n and the replay capacity (50,000 discrete, 20,000 continuous).
    pub memory: MemoryConfig,
    /// Steps of acting before the first update (1,000).
    #[cfg_attr(feature = "openapi", schema(minimum = 0))]
    pub learning_starts: u64,
    /// One update every this many steps (1, as in the paper).
    #[cfg_attr(feature = "openapi", schema(minimum = 1))]
    pub train_every: u64,
    /// Steps per metrics record: the reward window of the paper's figures (500 for DQN, 100
    /// for DDPG).
    #[cfg_attr(feature = "openapi", schema(minimum = 1))]
    pub metrics_window: u64,
    /// Steps between checkpoints (5,000).
    #[cfg_attr(feature = "openapi", schema(minimum = 1))]
    pub checkpoint_every: u64,
    /// Also keep the inference weights of every checkpoint, as `weights/step-NNNNNNN.mdrl` in
    /// the run directory (off). A study can then evaluate the policy at each point of training
    /// and choose one on a validation run (`scripts/experiment.sh`).
    pub keep_weights: bool,
    /// DQN hyperparameters (used when `algorithm` is `dqn`).
    pub dqn: DqnConfig,
    /// DDPG hyperparameters (used when `algorithm` is `ddpg`).
    pub ddpg: DdpgConfig,
    /// The reward of paper eq. 6.
    pub reward: RewardConfig,
    /// How actions become velocity commands.
    pub actions: ActionConfig,
    /// Sensor fusion.
    pub fusion: FusionConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self::preset("dqn-n8").expect("dqn-n8 is a preset")
    }
}

/// The names of the presets: the paper's experiments, then the project's own exploring DQN
/// and DDPG (docs/DECISIONS.md, "The exploring presets").
pub const PRESETS: [&str; 20] = [
    "dqn-n1",
    "dqn-n5",
    "dqn-n8",
    "ddpg",
    "explore-dqn-n1",
    "explore-dqn-n5",
    "explore-dqn-n8",
    "explore-dqn-visits-n1",
    "explore-dqn-visits-n5",
    "explore-dqn-visits-n8",
    "explore-dqn-novelty-led-n1",
    "explore-dqn-novelty-led-n5",
    "explore-dqn-novelty-led-n8",
    "explore-dqn-planner-n1",
    "explore-dqn-planner-n5",
    "explore-dqn-planner-n8",
    "explore-ddpg",
    "explore-ddpg-visits",
    "explore-ddpg-commit",
    "explore-ddpg-turn",
];

impl RunConfig {
    /// The preset `name`: the paper's experiments `dqn-n1`, `dqn-n5`, `dqn-n8` (100,000 steps,
    /// replay 50,000) or `ddpg` (n = 1, 20,000 steps, replay 20,000, window 100), or the
    /// project's exploring DQN `explore-dqn-n1`, `-n5`, `-n8` ([`RunConfig::explore_dqn`]) and
    /// DDPG `explore-ddpg` ([`RunConfig::explore_ddpg`]), and the exploring DQN that sees where
    /// it has been, `explore-dqn-visits-n1`, `-n5`, `-n8` ([`RunConfig::explore_dqn_visits`]),
    /// and that paid mostly for new floor, `explore-dqn-novelty-led-n1`, `-n5`, `-n8`
    /// ([`RunConfig::explore_dqn_novelty_led`]), and that led by the frontier planner,
    /// `explore-dqn-planner-n1`, `-n5`, `-n8` ([`RunConfig::explore_dqn_planner`]),
    /// and its DDPG counterpart `explore-ddpg-visits` ([`RunConfig::explore_ddpg_visits`]), and
    /// that with its turns committed, `explore-ddpg-commit` ([`RunConfig::explore_ddpg_commit`]),
    /// and that with twice the turning cost, `explore-ddpg-turn` ([`RunConfig::explore_ddpg_turn`]).
    pub fn preset(name: &str) -> Option<Self> {
        if name == "explore-ddpg" {
            return Some(Self::explore_ddpg());
        }
        if name == "explore-ddpg-visits" {
            return Some(Self::explore_ddpg_visits());
        }
        if name == "explore-ddpg-commit" {
            return Some(Self::explore_ddpg_commit());
        }
        if name == "explore-ddpg-turn" {
            return Some(Self::explore_ddpg_turn());
        }
        if let Some(n) = name.strip_prefix("explore-dqn-planner-n") {
            return match n {
                "1" => Some(Self::explore_dqn_planner(name, 1)),
                "5" => Some(Self::explore_dqn_planner(name, 5)),
                "8" => Some(Self::explore_dqn_planner(name, 8)),
                _ => None,
            };
        }
        if let Some(n) = name.strip_prefix("explore-dqn-novelty-led-n") {
            return match n {
                "1" => Some(Self::explore_dqn_novelty_led(name, 1)),
                "5" => Some(Self::explore_dqn_novelty_led(name, 5)),
                "8" => Some(Self::explore_dqn_novelty_led(name, 8)),
                _ => None,
            };
        }
        if let Some(n) = name.strip_prefix("explore-dqn-visits-n") {
            return match n {
                "1" => Some(Self::explore_dqn_visits(name, 1)),
                "5" => Some(Self::explore_dqn_visits(name, 5)),
                "8" => Some(Self::explore_dqn_visits(name, 8)),
                _ => None,
            };
        }
        if let Some(n) = name.strip_prefix("explore-dqn-n") {
            return match n {
                "1" => Some(Self::explore_dqn(name, 1)),
                "5" => Some(Self::explore_dqn(name, 5)),
                "8" => Some(Self::explore_dqn(name, 8)),
                _ => None,
            };
        }
        let dqn = |n: usize| Self {
            preset: name.to_string(),
            algorithm: Algorithm::Dqn,
            world: "simple".to_string(),
            seed: 1,
            steps: 100_000,
            backend: BackendKind::Flex,
            memory: MemoryConfig {
                stack_frames: n,
                replay_capacity: 50_000,
            },
            learning_starts: 1_000,
            train_every: 1,
            metrics_window: 500,
            checkpoint_every: 5_000,
            keep_weights: false,
            dqn: DqnConfig::default(),
            ddpg: DdpgConfig::default(),
            reward: RewardConfig::default(),
            actions: ActionConfig::default(),
            fusion: FusionConfig::default(),
        };
        match name {
            "dqn-n1" => Some(dqn(1)),
            "dqn-n5" => Some(dqn(5)),
            "dqn-n8" => Some(dqn(8)),
            "ddpg" => Some(Self {
                algorithm: Algorithm::Ddpg,
                steps: 20_000,
                memory: MemoryConfig {
                    stack_frames: 1,
                    replay_capacity: 20_000,
                },
                metrics_window: 100,
                ..dqn(1)
            }),
            _ => None,
        }
    }

    /// The project's exploring DQN with a memory of `n` frames: the paper's DQN preset with
    /// every change below, each an option that is off in the paper's presets and argued in
    /// docs/DECISIONS.md ("The exploring preset"):
    /// - pressed bumpers in the fused frame, and a camera pixel with no reading written as far;
    /// - a collision penalty of 3, and a novelty bonus of 1 for entering a 0.25 m cell not
    ///   visited in the last 1,000 steps;
    /// - Double DQN targets, the Huber loss, γ = 0.9, a learning rate of 2.5 × 10⁻⁴;
    /// - 40,000 steps, one update every 4 steps, ε annealed over 30,000 steps, a checkpoint
    ///   every 2,500 steps;
    /// - turns held 4 steps and committed 4 steps (the opposite turn closed), and the bumper
    ///   shield (Forward closed while a bumper is pressed).
    pub fn explore_dqn(name: &str, n: usize) -> Self {
        let paper = Self::preset(&format!("dqn-n{n}")).expect("a paper preset");
        Self {
            preset: name.to_string(),
            steps: 40_000,
            train_every: 4,
            checkpoint_every: 2_500,
            dqn: DqnConfig {
                learning_rate: 2.5e-4,
                gamma: 0.9,
                epsilon_anneal_steps: 30_000,
                loss: crate::dqn::TdLoss::Huber,
                double: true,
                ..paper.dqn.clone()
            },
            reward: RewardConfig {
                collision_penalty: 3.0,
                novelty_bonus: 1.0,
                novelty_window_steps: 1_000,
                ..paper.reward.clone()
            },
            fusion: FusionConfig {
                bumpers: true,
                no_reading_as_far: true,
                ..paper.fusion.clone()
            },
            actions: ActionConfig {
                turn_hold_steps: 4,
                turn_commit_steps: 4,
                bumper_shield: true,
                ..paper.actions.clone()
            },
            ..paper
        }
    }

    /// The exploring DQN ([`RunConfig::explore_dqn`]) with the visit band: the top 8 of the
    /// frame's 60 rows show, per column, how much of the floor 0.5 to 2 m along it the body has
    /// not entered within the novelty bonus's window (`mdrl_core::visit_band`), so the bonus
    /// it is paid is one it can see coming. Everything else is `explore-dqn-n{n}`'s.
    pub fn explore_dqn_visits(name: &str, n: usize) -> Self {
        let explore = Self::explore_dqn(name, n);
        Self {
            fusion: FusionConfig {
                visit_rows: 8,
                ..explore.fusion.clone()
            },
            ..explore
        }
    }

    /// The exploring DQN that sees where it has been ([`RunConfig::explore_dqn_visits`]), paid
    /// mostly for new floor: a novelty bonus of 5 a new cell instead of 1 (about 1 a step while
    /// it drives onto new floor), and eq. 6's ranges divided by 6 m instead of 2, so that open
    /// space pays at most 1 a step instead of 3 (docs/DECISIONS.md, "A reward led by new
    /// floor"; chosen in the development sweep `dev-novelty-led`, in `office`). Everything
    /// else is `explore-dqn-visits-n{n}`'s.
    pub fn explore_dqn_novelty_led(name: &str, n: usize) -> Self {
        let visits = Self::explore_dqn_visits(name, n);
        Self {
            reward: RewardConfig {
                novelty_bonus: 5.0,
                range_scale_m: 6.0,
                ..visits.reward.clone()
            },
            ..visits
        }
    }

    /// The exploring DQN led by the frontier planner: `explore-dqn-novelty-led-n{n}`
    /// ([`RunConfig::explore_dqn_novelty_led`]) with the four changes that the development
    /// sweeps `dev-planner`, `dev-follow10`, `dev-retarget-clearance` and `dev-hold3` passed one
    /// after another (docs/DECISIONS.md, "The planner band" to "A shorter turn hold"):
    /// - the planner band in 4 rows of the frame, the direction of the planner's shortest path
    ///   to new floor (`fusion.planner_rows`), re-targeted as the body turns away
    ///   (`fusion.planner_retarget`);
    /// - 20 a metre paid for driving along that direction (`reward.planner_heading`);
    /// - the clearance view: obstacles drawn as near as the body's edge, 0.18 m
    ///   (`fusion.clearance_radius_m`);
    /// - a turn held 3 steps instead of 4 (`actions.turn_hold_steps`).
    ///
    /// Its n = 1 is the config the shipped DQN was trained with, and its n = 1, 5 and 8 are the
    /// configs of the sweep `explore-dqn-hold3-memory` (a test compares them field by field).
    pub fn explore_dqn_planner(name: &str, n: usize) -> Self {
        let led = Self::explore_dqn_novelty_led(name, n);
        Self {
            reward: RewardConfig {
                planner_heading: 20.0,
                ..led.reward.clone()
            },
            fusion: FusionConfig {
                planner_rows: 4,
                planner_retarget: true,
                clearance_radius_m: 0.18,
                ..led.fusion.clone()
            },
            actions: ActionConfig {
                turn_hold_steps: 3,
                ..led.actions.clone()
            },
            ..led
        }
    }

    /// The project's exploring pixel DDPG: the paper's `ddpg` preset with the exploring DQN's
    /// state and reward options (bumpers and far no-reading pixels in the frame, a collision
    /// penalty of 3, the novelty bonus), and a turn that costs 1 × |turn| (SPEC section 5 sets
    /// the continuous turn's cost to 0, and the paper's DDPG learns to circle for ever:
    /// docs/EARLY_RUNS.md, "Pixel DDPG"). A circle stays in a handful of cells, so the novelty
    /// bonus does not pay for it either.
    pub fn explore_ddpg() -> Self {
        let paper = Self::preset("ddpg").expect("the paper's ddpg preset");
        let dqn = Self::explore_dqn("explore-dqn-n1", 1);
        Self {
            preset: "explore-ddpg".to_string(),
            reward: RewardConfig {
                continuous_turn_penalty: 1.0,
                ..dqn.reward
            },
            fusion: dqn.fusion,
            ..paper
        }
    }

    /// The exploring pixel DDPG ([`RunConfig::explore_ddpg`]) that sees where it has been and
    /// cannot push against a contact (docs/DECISIONS.md, "explore-ddpg-visits"):
    /// - the visit band in the frame's top 8 rows, as `explore-dqn-visits-n1` has it;
    /// - a novelty bonus of 3 instead of 1, so that new floor outweighs the open space that
    ///   eq. 6 pays up to 3 a step for (the loop `explore-ddpg` falls into earns about 3.5 a
    ///   step without ever entering a new cell);
    /// - the bumper shield, which closes the gas while a bumper is pressed.
    ///
    /// Everything else is `explore-ddpg`'s.
    pub fn explore_ddpg_visits() -> Self {
        let explore = Self::explore_ddpg();
        Self {
            preset: "explore-ddpg-visits".to_string(),
            reward: RewardConfig {
                novelty_bonus: 3.0,
                ..explore.reward.clone()
            },
            fusion: FusionConfig {
                visit_rows: 8,
                ..explore.fusion.clone()
            },
            actions: ActionConfig {
                bumper_shield: true,
                ..explore.actions.clone()
            },
            ..explore
        }
    }

    /// [`RunConfig::explore_ddpg_visits`] with its turns committed 4 steps, as the exploring
    /// DQN's are (`actions.turn_commit_steps`; for DDPG, `ddpg::commit_turn`): after a step
    /// that mostly turns, a step that mostly turns the other way is driven towards the same
    /// side. Driven this way at evaluation time in the development world, the weights of the
    /// four `explore-ddpg-visits` runs that do not circle stopped turning in place
    /// (docs/DECISIONS.md, "The continuous turn commitment"). Everything else is
    /// `explore-ddpg-visits`'.
    pub fn explore_ddpg_commit() -> Self {
        let visits = Self::explore_ddpg_visits();
        Self {
            preset: "explore-ddpg-commit".to_string(),
            actions: ActionConfig {
                turn_commit_steps: 4,
                ..visits.actions.clone()
            },
            ..visits
        }
    }

    /// [`RunConfig::explore_ddpg_commit`] with a turn that costs 2 × |turn| a step instead of
    /// 1 × (`reward.continuous_turn_penalty`, eq. 6's `A_turning`). One run in five of
    /// `explore-ddpg-visits` and of `explore-ddpg-commit` learnt to circle: full gas with a small
    /// steady turn in the open, where eq. 6 pays up to 3 a step for the ranges and the loop never
    /// enters a new cell; the commitment and the shield cannot touch a loop, the turning cost
    /// can. With it no run of five circles (`sweeps/explore-ddpg-turn.json`; docs/DECISIONS.md,
    /// "Twice the turning cost"). Everything else is `explore-ddpg-commit`'s.
    pub fn explore_ddpg_turn() -> Self {
        let commit = Self::explore_ddpg_commit();
        Self {
            preset: "explore-ddpg-turn".to_string(),
            reward: RewardConfig {
                continuous_turn_penalty: 2.0,
                ..commit.reward.clone()
            },
            ..commit
        }
    }

    /// Checks every field; errors carry the dotted path (`memory.stack_frames`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.world.trim().is_empty() {
            return Err(ConfigError::new("world", "must name a world"));
        }
        if self.steps == 0 {
            return Err(ConfigError::new("steps", "must be at least 1"));
        }
        self.backend.device()?;
        self.memory.validate().map_err(|e| e.within("memory"))?;
        if self.train_every == 0 {
            return Err(ConfigError::new("train_every", "must be at least 1"));
        }
        if self.metrics_window == 0 {
            return Err(ConfigError::new("metrics_window", "must be at least 1"));
        }
        if self.checkpoint_every == 0 {
            return Err(ConfigError::new("checkpoint_every", "must be at least 1"));
        }
        match self.algorithm {
            Algorithm::Dqn => self.dqn.validate().map_err(|e| e.within("dqn"))?,
            Algorithm::Ddpg => self.ddpg.validate().map_err(|e| e.within("ddpg"))?,
        }
        // A batch holds s and s′ as f32 stacks: 4096 states of 16 frames would be 2.5 GB.
        let batch_bytes = self.batch_size() as u64
            * self.memory.stack_frames as u64
            * mdrl_core::FRAME_LEN as u64
            * 4
            * 2;
        if batch_bytes > MAX_BATCH_BYTES {
            return Err(ConfigError::new(
                match self.algorithm {
                    Algorithm::Dqn => "dqn.batch_size",
                    Algorithm::Ddpg => "ddpg.batch_size",
                },
                format!(
                    "{} states of {} frames take {:.2} GB a batch, over the {} MB this allows",
                    self.batch_size(),
                    self.memory.stack_frames,
                    batch_bytes as f64 / 1e9,
                    MAX_BATCH_BYTES / 1_000_000
                ),
            ));
        }
        self.reward.validate().map_err(|e| e.within("reward"))?;
        self.actions.validate().map_err(|e| e.within("actions"))?;
        if self.algorithm == Algorithm::Ddpg && self.actions.turn_hold_steps > 1 {
            return Err(ConfigError::new(
                "actions.turn_hold_steps",
                "holds a DQN's discrete turns; a DDPG run chooses every step (1), and \
                 actions.turn_commit_steps is its counterpart",
            ));
        }
        if self.actions.bumper_shield && !(self.fusion.bumpers && self.fusion.no_reading_as_far) {
            return Err(ConfigError::new(
                "actions.bumper_shield",
                "needs fusion.bumpers and fusion.no_reading_as_far: it reads a contact from the \
                 band a pressed bumper writes as 0, which without them the camera can write too",
            ));
        }
        if self.algorithm == Algorithm::Dqn
            && self.dqn.predicts_band()
            && self.fusion.visit_rows == 0
        {
            return Err(ConfigError::new(
                "dqn.band_prediction_weight",
                "predicts the visit band, so it needs fusion.visit_rows above 0 (or 0 here)",
            ));
        }
        if self.algorithm == Algorithm::Dqn && self.dqn.recurrent && self.memory.stack_frames < 2 {
            return Err(ConfigError::new(
                "dqn.recurrent",
                format!(
                    "folds the state's frames with a GRU, so it needs memory.stack_frames of 2 or \
                     more, got {}",
                    self.memory.stack_frames
                ),
            ));
        }
        self.fusion.validate().map_err(|e| e.within("fusion"))
    }

    /// A run config from JSON text: the preset named by its `"preset"` field (`dqn-n8` when
    /// absent) with every field the text gives laid over it, then validated. So
    /// `{"preset": "ddpg", "steps": 500}` is the DDPG preset cut to 500 steps. Unknown fields
    /// and wrong types are refused; the error names the dotted field (empty when the text is
    /// not a JSON object at all).
    pub fn from_json(text: &str) -> Result<Self, ConfigError> {
        let given: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| ConfigError::new("", format!("not valid JSON: {e}")))?;
        let serde_json::Value::Object(fields) = &given else {
            return Err(ConfigError::new("", "a run config must be a JSON object"));
        };
        let preset = match fields.get("preset") {
            None => "dqn-n8",
            Some(serde_json::Value::String(name)) => name.as_str(),
            Some(_) => return Err(ConfigError::new("preset", "must be a string")),
        };
        let base = Self::preset(preset).ok_or_else(|| {
            ConfigError::new(
                "preset",
                format!(
                    "unknown preset \"{preset}\" (presets: {})",
                    PRESETS.join(", ")
                ),
            )
        })?;
        let mut merged = serde_json::to_value(&base).expect("a config serialises");
        lay_over(&mut merged, given);
        let config: Self = serde_path_to_error::deserialize(merged)
            .map_err(|e| ConfigError::new(e.path().to_string(), e.inner().to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// The batch size of the chosen algorithm.
    pub fn batch_size(&self) -> usize {
        match self.algorithm {
            Algorithm::Dqn => self.dqn.batch_size,
            Algorithm::Ddpg => self.ddpg.batch_size,
        }
    }
}

/// Lays `top` over `base`: objects merge field by field, anything else replaces.
fn lay_over(base: &mut serde_json::Value, top: serde_json::Value) {
    match (base, top) {
        (serde_json::Value::Object(base), serde_json::Value::Object(top)) => {
            for (key, value) in top {
                match base.get_mut(&key) {
                    Some(slot) => lay_over(slot, value),
                    None => {
                        base.insert(key, value);
                    }
                }
            }
        }
        (slot, value) => *slot = value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backends_are_named_as_in_configs_and_missing_ones_are_refused_by_field() {
        for kind in [
            BackendKind::Flex,
            BackendKind::TchCpu,
            BackendKind::TchCuda,
            BackendKind::Wgpu,
        ] {
            assert_eq!(BackendKind::from_name(kind.name()), Some(kind));
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(
                json,
                format!("\"{}\"", kind.name()),
                "serde uses the same name"
            );
            assert_eq!(kind.device().is_ok(), kind.is_built());
        }
        assert_eq!(BackendKind::from_name("cuda"), None);
        let mut config = RunConfig::preset("dqn-n8").unwrap();
        config.backend = BackendKind::Wgpu;
        if !BackendKind::Wgpu.is_built() {
            let e = config.validate().unwrap_err();
            assert_eq!(e.field, "backend");
            assert!(e.message.contains("--features wgpu"), "{}", e.message);
        }
    }

    #[test]
    fn presets_follow_the_paper() {
        for name in PRESETS {
            let config = RunConfig::preset(name).unwrap();
            assert_eq!(config.validate(), Ok(()), "{name}");
            assert_eq!(config.preset, name);
        }
        assert_eq!(RunConfig::preset("dqn-n5").unwrap().memory.stack_frames, 5);
        let ddpg = RunConfig::preset("ddpg").unwrap();
        assert_eq!(
            (ddpg.steps, ddpg.memory.replay_capacity, ddpg.metrics_window),
            (20_000, 20_000, 100)
        );
        assert!(RunConfig::preset("ppo").is_none());
    }

    #[test]
    fn the_planner_presets_are_the_configs_of_their_memory_sweep() {
        // explore-dqn-hold3-memory trained these configs as explore-dqn-novelty-led-n{n} with
        // the planner's fields named over it, before the preset had a name. A sweep sets the
        // seed and keeps every checkpoint's weights for its checkpoint rule.
        let pinned = [
            (
                1,
                include_str!("../../../results/explore-dqn-hold3-memory/configs/hold3-n1.json"),
            ),
            (
                5,
                include_str!("../../../results/explore-dqn-hold3-memory/configs/hold3-n5.json"),
            ),
            (
                8,
                include_str!("../../../results/explore-dqn-hold3-memory/configs/hold3-n8.json"),
            ),
        ];
        for (n, json) in pinned {
            let swept = RunConfig::from_json(json).unwrap();
            assert_eq!(swept.preset, format!("explore-dqn-novelty-led-n{n}"));
            let preset = RunConfig::preset(&format!("explore-dqn-planner-n{n}")).unwrap();
            assert_eq!(
                RunConfig {
                    preset: swept.preset.clone(),
                    seed: swept.seed,
                    keep_weights: swept.keep_weights,
                    ..preset
                },
                swept,
                "n = {n}"
            );
        }
    }

    #[test]
    fn every_option_beyond_the_paper_is_off_in_its_presets_and_named_in_ours() {
        for name in ["dqn-n1", "dqn-n5", "dqn-n8", "ddpg"] {
            let paper = RunConfig::preset(name).unwrap();
            assert_eq!(paper.reward, RewardConfig::default(), "{name}");
            assert_eq!(paper.fusion, FusionConfig::default(), "{name}");
            assert_eq!(paper.dqn, DqnConfig::default(), "{name}");
            assert_eq!(
                paper.actions.turn_hold_steps, 1,
                "{name}: every step chosen"
            );
            assert_eq!(paper.train_every, 1, "{name}");
        }
        for n in [1, 5, 8] {
            let ours = RunConfig::preset(&format!("explore-dqn-n{n}")).unwrap();
            let paper = RunConfig::preset(&format!("dqn-n{n}")).unwrap();
            assert_eq!(ours.memory, paper.memory, "the memory is the paper's");
            assert!(ours.fusion.bumpers && ours.fusion.no_reading_as_far);
            assert!(ours.reward.novelty_bonus > 0.0 && ours.reward.collision_penalty > 0.0);
            assert!(ours.dqn.double);
            assert!(ours.actions.bumper_shield && ours.actions.turn_commit_steps > 1);
            // Everything not listed in RunConfig::explore_dqn is the paper's.
            let unchanged = RunConfig {
                preset: paper.preset.clone(),
                steps: paper.steps,
                train_every: paper.train_every,
                checkpoint_every: paper.checkpoint_every,
                dqn: paper.dqn.clone(),
                reward: paper.reward.clone(),
                fusion: paper.fusion.clone(),
                actions: paper.actions.clone(),
                ..ours.clone()
            };
            assert_eq!(unchanged, paper);
            assert_eq!(
                ours.fusion.visit_rows, 0,
                "explore-dqn-n{n} has no visit band"
            );
            // The visits presets are explore-dqn's with the band, and nothing else changed.
            let visits = RunConfig::preset(&format!("explore-dqn-visits-n{n}")).unwrap();
            assert!(visits.fusion.visit_rows > 0);
            assert_eq!(visits.preset, format!("explore-dqn-visits-n{n}"));
            let without_band = RunConfig {
                preset: ours.preset.clone(),
                fusion: ours.fusion.clone(),
                ..visits
            };
            assert_eq!(without_band, ours);
        }
        assert!(RunConfig::preset("explore-dqn-n3").is_none());
        assert!(RunConfig::preset("explore-dqn-visits-n3").is_none());
        for n in [1, 5, 8] {
            // The novelty-led presets are the visits presets with the two reward fields changed
            // (the sweeps that trained them name those fields over explore-dqn-visits-n{n}).
            let visits = RunConfig::preset(&format!("explore-dqn-visits-n{n}")).unwrap();
            let led = RunConfig::preset(&format!("explore-dqn-novelty-led-n{n}")).unwrap();
            assert_eq!(led.preset, format!("explore-dqn-novelty-led-n{n}"));
            assert_eq!(
                (led.reward.novelty_bonus, led.reward.range_scale_m),
                (5.0, 6.0)
            );
            let unled = RunConfig {
                preset: visits.preset.clone(),
                reward: visits.reward.clone(),
                ..led.clone()
            };
            assert_eq!(unled, visits);
            assert_ne!(led.reward, visits.reward);
        }
        assert!(RunConfig::preset("explore-dqn-novelty-led-n3").is_none());
        for n in [1, 5, 8] {
            // The planner presets are the novelty-led presets with the five fields changed.
            let led = RunConfig::preset(&format!("explore-dqn-novelty-led-n{n}")).unwrap();
            let planner = RunConfig::preset(&format!("explore-dqn-planner-n{n}")).unwrap();
            assert_eq!(planner.preset, format!("explore-dqn-planner-n{n}"));
            assert_eq!(
                (
                    planner.fusion.planner_rows,
                    planner.fusion.planner_retarget,
                    planner.fusion.clearance_radius_m,
                    planner.reward.planner_heading,
                    planner.actions.turn_hold_steps
                ),
                (4, true, 0.18, 20.0, 3)
            );
            let unled = RunConfig {
                preset: led.preset.clone(),
                reward: led.reward.clone(),
                fusion: led.fusion.clone(),
                actions: led.actions.clone(),
                ..planner.clone()
            };
            assert_eq!(unled, led);
            assert_eq!(
                RewardConfig {
                    planner_heading: 0.0,
                    ..planner.reward.clone()
                },
                led.reward
            );
            assert_eq!(
                ActionConfig {
                    turn_hold_steps: 4,
                    ..planner.actions.clone()
                },
                led.actions
            );
        }
        assert!(RunConfig::preset("explore-dqn-planner-n3").is_none());
        let ddpg = RunConfig::preset("explore-ddpg").unwrap();
        let paper = RunConfig::preset("ddpg").unwrap();
        assert_eq!(
            (ddpg.algorithm, ddpg.steps, ddpg.ddpg.clone()),
            (paper.algorithm, paper.steps, paper.ddpg.clone())
        );
        assert!(ddpg.reward.continuous_turn_penalty > 0.0 && ddpg.reward.novelty_bonus > 0.0);
        assert_eq!(
            RunConfig {
                reward: paper.reward.clone(),
                fusion: paper.fusion.clone(),
                preset: paper.preset.clone(),
                ..ddpg.clone()
            },
            paper
        );
        // explore-ddpg-visits is explore-ddpg with the band, a bonus of 3 and the shield only.
        let visits = RunConfig::preset("explore-ddpg-visits").unwrap();
        assert_eq!(visits.fusion.visit_rows, 8);
        assert_eq!(visits.reward.novelty_bonus, 3.0);
        assert!(visits.actions.bumper_shield && !ddpg.actions.bumper_shield);
        assert_eq!(
            RunConfig {
                preset: ddpg.preset.clone(),
                reward: ddpg.reward.clone(),
                fusion: ddpg.fusion.clone(),
                actions: ddpg.actions.clone(),
                ..visits.clone()
            },
            ddpg
        );
        // explore-ddpg-commit is explore-ddpg-visits with its turns committed 4 steps only.
        let commit = RunConfig::preset("explore-ddpg-commit").unwrap();
        assert_eq!(commit.actions.turn_commit_steps, 4);
        assert_eq!(visits.actions.turn_commit_steps, 1);
        assert_eq!(
            RunConfig {
                preset: visits.preset.clone(),
                actions: visits.actions.clone(),
                ..commit.clone()
            },
            visits
        );
        // explore-ddpg-turn is explore-ddpg-commit with twice its turning cost only.
        let turn = RunConfig::preset("explore-ddpg-turn").unwrap();
        assert_eq!(commit.reward.continuous_turn_penalty, 1.0);
        assert_eq!(turn.reward.continuous_turn_penalty, 2.0);
        assert_eq!(
            RunConfig {
                preset: commit.preset.clone(),
                reward: commit.reward.clone(),
                ..turn
            },
            commit
        );
    }

    #[test]
    fn configs_from_json_fill_defaults_and_refuse_unknown_fields() {
        let config: RunConfig =
            serde_json::from_str(r#"{"steps": 300, "memory": {"stack_frames": 5}}"#).unwrap();
        assert_eq!(
            (
                config.steps,
                config.memory.stack_frames,
                config.memory.replay_capacity
            ),
            (300, 5, 50_000)
        );
        assert!(
            serde_json::from_str::<RunConfig>(r#"{"step": 300}"#)
                .unwrap_err()
                .to_string()
                .contains("step")
        );
        let bad = RunConfig {
            memory: MemoryConfig {
                stack_frames: 17,
                replay_capacity: 10,
            },
            ..RunConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "memory.stack_frames");
        let bad = RunConfig {
            dqn: DqnConfig {
                gamma: 1.5,
                ..DqnConfig::default()
            },
            ..RunConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "dqn.gamma");
    }

    #[test]
    fn json_configs_start_from_their_preset_and_name_bad_fields() {
        let ddpg = RunConfig::from_json(r#"{"preset": "ddpg", "steps": 500}"#).unwrap();
        assert_eq!(
            (ddpg.algorithm, ddpg.steps, ddpg.memory.replay_capacity),
            (Algorithm::Ddpg, 500, 20_000)
        );
        let n5 = RunConfig::from_json(r#"{"memory": {"stack_frames": 5}}"#).unwrap();
        assert_eq!((n5.preset.as_str(), n5.memory.stack_frames), ("dqn-n8", 5));
        let field = |text: &str| RunConfig::from_json(text).unwrap_err().field;
        let dqn_of = |text: &str| RunConfig::from_json(text).unwrap().dqn;
        assert_eq!(
            field(r#"{"memory": {"stack_frames": 17}}"#),
            "memory.stack_frames"
        );
        // A batch over its memory bound, named by the agent's batch field.
        assert_eq!(
            field(r#"{"memory": {"stack_frames": 16}, "dqn": {"batch_size": 4096}}"#),
            "dqn.batch_size"
        );
        assert!(
            RunConfig::from_json(r#"{"memory": {"stack_frames": 16}, "dqn": {"batch_size": 400}}"#)
                .is_ok()
        );
        // A task that never ends has unbounded returns at γ = 1.
        assert_eq!(field(r#"{"dqn": {"gamma": 1.0}}"#), "dqn.gamma");
        assert_eq!(
            field(r#"{"preset": "ddpg", "ddpg": {"gamma": 1.0}}"#),
            "ddpg.gamma"
        );
        assert!(RunConfig::from_json(r#"{"dqn": {"gamma": 0.999}}"#).is_ok());
        // The band head predicts the visit band, so it needs one, and a weight that is a weight.
        assert_eq!(
            field(r#"{"dqn": {"band_prediction_weight": 1.0}}"#),
            "dqn.band_prediction_weight"
        );
        for bad in ["-1.0", "-0.001"] {
            assert_eq!(
                field(&format!(
                    r#"{{"preset": "explore-dqn-novelty-led-n1", "dqn": {{"band_prediction_weight": {bad}}}}}"#
                )),
                "dqn.band_prediction_weight",
                "{bad}"
            );
        }
        assert!(
            dqn_of(
                r#"{"preset": "explore-dqn-novelty-led-n1", "dqn": {"band_prediction_weight": 1.0}}"#
            )
            .predicts_band()
        );
        // A recurrent network folds two frames or more.
        assert_eq!(
            field(r#"{"preset": "explore-dqn-novelty-led-n1", "dqn": {"recurrent": true}}"#),
            "dqn.recurrent"
        );
        assert!(
            dqn_of(r#"{"preset": "explore-dqn-novelty-led-n5", "dqn": {"recurrent": true}}"#)
                .recurrent
        );
        // Prioritised replay's exponents are from 0 to 1.
        for bad in ["-0.1", "1.5"] {
            assert_eq!(
                field(&format!(r#"{{"dqn": {{"priority_alpha": {bad}}}}}"#)),
                "dqn.priority_alpha"
            );
            assert_eq!(
                field(&format!(r#"{{"dqn": {{"priority_beta": {bad}}}}}"#)),
                "dqn.priority_beta"
            );
        }
        assert!(dqn_of(r#"{"dqn": {"priority_alpha": 0.6}}"#).prioritised());
        assert!(!dqn_of(r#"{"dqn": {"priority_beta": 0.5}}"#).prioritised());
        // Multi-step returns take 1 to 10 steps.
        assert_eq!(field(r#"{"dqn": {"n_step": 0}}"#), "dqn.n_step");
        assert_eq!(field(r#"{"dqn": {"n_step": 11}}"#), "dqn.n_step");
        assert_eq!(dqn_of(r#"{"dqn": {"n_step": 3}}"#).n_step, 3);
        // The clearance view's disc is from 0 (off) to 1 m.
        for bad in ["-0.1", "1.5"] {
            assert_eq!(
                field(&format!(r#"{{"fusion": {{"clearance_radius_m": {bad}}}}}"#)),
                "fusion.clearance_radius_m"
            );
        }
        assert!(RunConfig::from_json(r#"{"fusion": {"clearance_radius_m": 0.2}}"#).is_ok());
        // The shield reads contacts from bumper bands, which the paper's fusion lacks.
        assert_eq!(
            field(r#"{"actions": {"bumper_shield": true}}"#),
            "actions.bumper_shield"
        );
        // DDPG's shield closes the gas instead of Forward.
        assert!(
            RunConfig::from_json(
                r#"{"preset": "explore-ddpg", "actions": {"bumper_shield": true}}"#
            )
            .is_ok()
        );
        assert_eq!(
            field(r#"{"preset": "ddpg", "actions": {"bumper_shield": true}}"#),
            "actions.bumper_shield"
        );
        assert!(
            RunConfig::from_json(
                r#"{"preset": "explore-dqn-n8", "actions": {"bumper_shield": true}}"#
            )
            .is_ok()
        );
        assert_eq!(
            field(r#"{"actions": {"turn_commit_steps": 0}}"#),
            "actions.turn_commit_steps"
        );
        assert_eq!(
            field(r#"{"actions": {"turn_hold_steps": 33}}"#),
            "actions.turn_hold_steps"
        );
        // A DDPG run has no discrete turn to hold; its commitment is accepted.
        assert_eq!(
            field(r#"{"preset": "ddpg", "actions": {"turn_hold_steps": 4}}"#),
            "actions.turn_hold_steps"
        );
        assert!(
            RunConfig::from_json(r#"{"preset": "ddpg", "actions": {"turn_commit_steps": 4}}"#)
                .is_ok()
        );
        assert_eq!(
            field(r#"{"memory": {"stack_frames": 0}}"#),
            "memory.stack_frames"
        );
        assert_eq!(field(r#"{"steps": -5}"#), "steps");
        assert_eq!(field(r#"{"steps": "many"}"#), "steps");
        assert_eq!(field(r#"{"algorithm": "ppo"}"#), "algorithm");
        assert_eq!(field(r#"{"dqn": {"gama": 0.9}}"#), "dqn.gama");
        assert_eq!(field(r#"{"preset": "dqn-n9"}"#), "preset");
        assert_eq!(field("[1, 2]"), "");
        assert_eq!(field("{\"steps\": "), "");
    }
}
