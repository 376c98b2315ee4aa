//! `GET /api/presets`: the paper's run presets as full run configs, ready to edit and post.

use axum::Json;
use mdrl_learn::{PRESETS, RunConfig};
use serde::Serialize;

/// One preset.
#[derive(Debug, Clone, Serialize)]
pub struct Preset {
    /// `dqn-n1`, `dqn-n5`, `dqn-n8` or `ddpg`.
    pub name: &'static str,
    /// Its complete run config.
    pub config: RunConfig,
}

/// The presets `dqn-n1`, `dqn-n5`, `dqn-n8` and `ddpg`.
pub async fn list() -> Json<Vec<Preset>> {
    Json(
        PRESETS
            .iter()
            .map(|&name| Preset {
                name,
                config: RunConfig::preset(name).expect("a listed preset exists"),
            })
            .collect(),
    )
}
