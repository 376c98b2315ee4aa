//! What a connect request resolves to: the ports, and the weights file of a finished run or a
//! shipped model.

use std::path::{Path, PathBuf};

use mdrl_learn::{Policy, cpu_device};
use mdrl_robot::control::RobotPorts;

use crate::error::ApiError;
use crate::run_status::RunStatus;
use crate::runner::Runner;

/// A connect request, checked: the links, the weights file and how to learn.
#[derive(Debug, Clone)]
pub struct ConnectPlan {
    /// The three links.
    pub ports: RobotPorts,
    /// The weights' name (a run id or a shipped model).
    pub weights: String,
    /// The weights file.
    pub weights_path: PathBuf,
    /// Keep learning on board.
    pub learn: bool,
    /// Exploration (ε or σ); `None` for the default.
    pub epsilon: Option<f32>,
}

/// Finds the weights called `name`: a finished run's `weights.mdrl` first, else a shipped
/// model `MODELS/{name}.mdrl`. `name` must already be checked with [`crate::names::checked`].
pub fn resolve_weights(
    runner: &Runner,
    models_dir: &Path,
    field: &str,
    name: &str,
) -> Result<PathBuf, ApiError> {
    if let Ok(run) = runner.get(name) {
        if run.status != RunStatus::Finished {
            return Err(ApiError::bad_field(
                field,
                format!(
                    "run {name} is {}; only a finished run's weights drive the robot",
                    run.status.as_str()
                ),
            ));
        }
        let path = runner.store().weights(name);
        if path.is_file() {
            return Ok(path);
        }
        return Err(ApiError::bad_field(
            field,
            format!("run {name} has no weights"),
        ));
    }
    let path = models_dir.join(format!("{name}.mdrl"));
    if path.is_file() {
        return Ok(path);
    }
    Err(ApiError::not_found(
        field,
        format!("no finished run and no shipped model named \"{name}\" (see GET /api/models)"),
    ))
}

/// Reads weights for the robot.
pub(super) fn load_policy(field: &str, path: &Path) -> Result<Policy, ApiError> {
    let bytes = std::fs::read(path)
        .map_err(|e| ApiError::internal(format!("reading {}: {e}", path.display())))?;
    Policy::from_bytes(&bytes, &cpu_device())
        .map_err(|e| ApiError::bad_field(field, format!("not usable weights: {e}")))
}
