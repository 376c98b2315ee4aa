//! The vocabulary of mdrl, shared by the simulator, the learner, the robot, the server and the
//! browser: velocity commands and poses, what the sensors deliver, the fused 80×60 frame, the
//! [`Body`] seam between learning and the world, and the paper's pure functions (sensor fusion,
//! short-term memory, reward).
//!
//! The paper is Hamed Ghazvini et al., "MDRL" (see `docs/` and `SPEC.md`): its Algorithm 1 is
//! `Body::sense` → [`fuse`] → [`FrameStack`] → act → `Body::drive` → [`reward()`]. Nothing here
//! knows burn, files, threads or clocks, so the crate builds unchanged for `wasm32`.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod action;
pub mod baseline;
pub mod body;
pub mod clearance;
pub mod config;
pub mod config_error;
pub mod digest;
pub mod frame;
pub mod frame_stack;
pub mod frontier_band;
pub mod frontier_explorer;
pub mod frontier_planner;
pub mod fusion;
pub mod kinematics;
pub mod normal;
pub mod novelty;
pub mod planner_band;
pub mod reward;
pub mod rng;
pub mod sensors;
pub mod visit_band;

pub use action::{Action, ContinuousAction, DiscreteAction};
pub use baseline::{BaselineAgent, BaselinePolicy};
pub use body::{Body, BodyError, BodyErrorKind, BodyPart, DriveOutcome};
pub use config::{
    ActionConfig, CameraConfig, ConfigError, FusionConfig, MAX_REPLAY_CAPACITY,
    MAX_TURN_HOLD_STEPS, MAX_VISIT_ROWS, MemoryConfig, RangeSensorConfig, RewardConfig,
    RobotConfig,
};
pub use digest::Digest;
pub use frame::{ENCODING_MAX_DEPTH_M, FRAME_HEIGHT, FRAME_LEN, FRAME_WIDTH, Frame, encode_depth};
pub use frame_stack::{FrameStack, MAX_STACK_FRAMES};
pub use frontier_band::SeenFloor;
pub use frontier_explorer::FrontierExplorer;
pub use frontier_planner::FrontierPlanner;
pub use fusion::fuse;
pub use kinematics::{Pose, Twist, normalize_angle};
pub use novelty::NoveltyMemory;
pub use reward::{frontier_progress, planner_heading, planner_turn, reversal_penalty, reward};
pub use rng::Rng;
pub use sensors::{RANGE_CENTRE, RANGE_LEFT, RANGE_RIGHT, RawSensors};
