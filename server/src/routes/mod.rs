//! The API's handlers, one file per resource.

pub mod events;
pub mod health;
pub mod metrics;
pub mod models;
pub mod openapi;
pub mod presets;
pub mod robot;
pub mod runs;
pub mod weights;
pub mod worlds;
