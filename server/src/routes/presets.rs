//! `GET /api/presets`: the paper's run presets as full run configs, ready to edit and post.

use axum::Json;
use mdrl_learn::{PRESETS, RunConfig};
use serde::Serialize;

/// One preset.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Preset {
    /// `dqn-n1`, `dqn-n5`, `dqn-n8` or `ddpg`.
    #[schema(value_type = String)]
    pub name: &'static str,
    /// Its complete run config.
    pub config: RunConfig,
}

/// The presets `dqn-n1`, `dqn-n5`, `dqn-n8` and `ddpg`.
#[utoipa::path(get, path = "/api/presets", tag = "runs",
    summary = "The run presets (the paper's dqn-n1, dqn-n5, dqn-n8 and ddpg, and the project's exploring presets) as full run configs",
    responses((status = 200, description = "Name and config of each", body = Vec<Preset>)))]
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
