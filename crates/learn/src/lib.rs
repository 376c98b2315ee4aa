//! Learning for mdrl: the paper's long-term memory (replay), its networks (DQN, DDPG actor and
//! critic) in burn, the two agents, and the step-driven [`Trainer`] that runs Algorithm 1 over
//! any [`mdrl_core::Body`], with metrics, checkpoints and exported weights.
//!
//! The crate knows no simulator and no files (run directories are behind the `fs` feature), so
//! networks, replay and acting build for `wasm32` too.
#![warn(missing_docs)]

pub mod allocator;
pub mod checkpoint;
pub mod container;
pub mod crc32;
pub mod data_parallel;
pub mod ddpg;
pub mod dqn;
pub mod fast_conv;
mod flex_view;
pub mod fused_adam;
pub mod fused_blend;
pub mod grad_clip;
pub mod init;
#[cfg(feature = "fs")]
pub mod job;
#[cfg(not(target_arch = "wasm32"))]
pub mod machine;
pub mod metrics;
pub mod mirror;
pub mod networks;
pub mod priorities;
pub mod replay;
pub mod run_config;
#[cfg(feature = "fs")]
pub mod run_dir;
#[cfg(feature = "fs")]
pub mod run_name;
pub mod schedule;
pub mod soft_update;
pub mod trainer;
pub mod weights;

pub use burn::prelude::Device;
pub use checkpoint::CheckpointError;
pub use ddpg::{DdpgAgent, DdpgConfig};
pub use dqn::{DqnAgent, DqnConfig, DqnLosses, TdLoss};
#[cfg(feature = "fs")]
pub use job::{Job, JobError};
pub use metrics::{MetricRecord, names as metric_names};
pub use replay::{Batch, Replay};
pub use run_config::{Algorithm, BackendKind, PRESETS, RunConfig};
pub use trainer::{Agent, Decision, PolicyOutputs, StepReport, TrainError, Trainer};
pub use weights::{Policy, TrainingSettings, WeightsError, WeightsHeader};

/// The default device: burn's pure-Rust CPU backend.
pub fn cpu_device() -> Device {
    Device::flex()
}
