//! A deterministic 3-D simulator of a Kobuki with a depth camera and three IR range sensors,
//! faithful enough that a policy trained in it means something (SPEC sections 1 and 2).
//!
//! Worlds are floor plans of vertical prisms (walls, boxes, cylinders, tables with legs) read
//! from `worlds/*.json`. [`SimBody`] implements [`mdrl_core::Body`]: every call to `sense`
//! casts one 3-D ray per pixel and three IR rays, every `drive` integrates the differential
//! drive in sub-steps with continuous collision detection. The same world, seed and actions
//! give the same frames bit for bit, natively and in wasm: all trigonometry comes from `libm`
//! and all randomness from [`mdrl_core::Rng`].
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod bumpers;
pub mod coverage;
pub mod depth_camera;
mod drive;
pub mod golden;
mod grid;
pub mod noise;
mod prism;
pub mod range_sensors;
mod scene;
pub mod shipped;
pub mod sim_body;
pub mod world;
pub mod world_file;

pub use coverage::CoverageGrid;
pub use depth_camera::DepthCamera;
pub use noise::NoiseConfig;
pub use scene::Scene;
pub use sim_body::{SimBody, SimConfig, SimError, SimStats};
pub use world::{BoxShape, Cylinder, Floor, Shape, Table, Wall, World};
pub use world_file::{WorldError, load_world, parse_world};
