//! `GET /api/models`: what the viewer can load: the shipped weights in `web/models/` and every
//! finished run's weights, each with where to fetch it and what its header says.

use axum::Json;
use axum::extract::State;
use mdrl_learn::{Policy, WeightsHeader};
use serde::Serialize;

use crate::error::{ApiError, ApiResult};
use crate::names::is_safe_name;
use crate::run_status::RunStatus;
use crate::state::AppState;

/// One loadable model.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Model {
    /// Its name: the file stem of a shipped model, or the run id.
    pub name: String,
    /// `shipped` or `run`.
    #[schema(value_type = String)]
    pub source: &'static str,
    /// Where to GET its weights.
    pub url: String,
    /// The weights' header (algorithm, n, steps trained, world, seed, preset).
    #[schema(value_type = Object)]
    pub header: WeightsHeader,
}

/// Shipped models, then finished runs.
#[utoipa::path(get, path = "/api/models", tag = "models",
    summary = "Models the viewer can load: shipped weights and finished runs",
    responses((status = 200, description = "Name, source, URL and weights header of each", body = Vec<Model>)))]
pub async fn list(State(state): State<AppState>) -> ApiResult<Json<Vec<Model>>> {
    let runs = state.runner.list();
    let store = state.runner.store().clone();
    let models_dir = state.site.models.clone();
    let models = tokio::task::spawn_blocking(move || {
        let mut models = Vec::new();
        let mut shipped: Vec<_> = std::fs::read_dir(&models_dir)
            .map(|dir| dir.filter_map(Result::ok).map(|e| e.path()).collect())
            .unwrap_or_default();
        shipped.sort();
        for path in shipped {
            let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
                continue;
            };
            if path.extension().and_then(|e| e.to_str()) != Some("mdrl") || !is_safe_name(stem) {
                continue;
            }
            match std::fs::read(&path)
                .map_err(|e| e.to_string())
                .and_then(|bytes| Policy::read_header(&bytes).map_err(|e| e.to_string()))
            {
                Ok(header) => models.push(Model {
                    name: stem.to_string(),
                    source: "shipped",
                    url: format!("/web/models/{stem}.mdrl"),
                    header,
                }),
                Err(e) => tracing::warn!("skipping model {}: {e}", path.display()),
            }
        }
        for run in runs.iter().filter(|r| r.status == RunStatus::Finished) {
            let path = store.weights(&run.id);
            let Ok(bytes) = std::fs::read(&path) else {
                continue;
            };
            if let Ok(header) = Policy::read_header(&bytes) {
                models.push(Model {
                    name: run.id.clone(),
                    source: "run",
                    url: format!("/api/runs/{}/weights", run.id),
                    header,
                });
            }
        }
        models
    })
    .await
    .map_err(ApiError::internal)?;
    Ok(Json(models))
}
