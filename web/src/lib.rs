//! The browser client of mdrl: the same simulator and the same trained policy as natively,
//! compiled to WebAssembly, and everything the page draws. The page's JavaScript only wires
//! the DOM to this API (no logic lives in JS):
//!
//! - [`Viewer`]: a world, a body and a policy stepping through the paper's loop (acting only),
//!   with the exploration path and the metrics windows of the run so far;
//! - drawing: the top-down world with the robot, its IR rays, the camera's field of view, the
//!   path, collision points and the coverage overlay ([`top_down`]); the fused depth frame and
//!   the short-term memory stack ([`frames`]); line charts of metric windows ([`charts`]);
//! - [`RobotTrack`]: the real robot's odometry path from the server's robot bridge.
#![warn(missing_docs)]

pub mod charts;
pub mod frames;
pub mod robot_track;
pub mod top_down;
pub mod viewer;
#[cfg(feature = "webgpu")]
pub mod webgpu;

pub use robot_track::RobotTrack;
pub use viewer::Viewer;
#[cfg(feature = "webgpu")]
pub use webgpu::{GpuPolicy, gpu_policy};

use wasm_bindgen::prelude::*;

/// The burn backend the viewer's own policy runs on: flex, burn's pure-Rust CPU backend
/// (faster than ndarray in wasm, see docs/DECISIONS.md). A `GpuPolicy` (the `webgpu`
/// build) runs the forward pass on burn's wgpu backend instead.
#[wasm_bindgen]
pub fn backend() -> String {
    "flex (wasm32, simd128)".to_string()
}

/// Draws the charts of metric records given as JSON (an array of records with the stable
/// metric names, as `GET /api/runs/{id}/metrics` returns them): the dashboard's charts of a
/// training run, the same as the viewer's.
#[wasm_bindgen]
pub fn draw_metric_charts(
    ctx: &web_sys::CanvasRenderingContext2d,
    records_json: &str,
    width: f64,
    height: f64,
) -> Result<(), JsError> {
    let records: Vec<mdrl_learn::MetricRecord> = serde_json::from_str(records_json)
        .map_err(|e| JsError::new(&format!("metric records: {e}")))?;
    charts::draw(ctx, &records, width, height);
    Ok(())
}
