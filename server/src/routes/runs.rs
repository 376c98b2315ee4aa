//! The runs: `GET /api/runs`, `POST /api/runs`, `GET /api/runs/{id}`,
//! `POST /api/runs/{id}/stop`, `POST /api/runs/{id}/resume` and `DELETE /api/runs/{id}`.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use mdrl_learn::RunConfig;
use mdrl_sim::shipped;

use crate::auth::Operator;
use crate::error::{ApiError, ApiResult};
use crate::json_body::JsonText;
use crate::names::checked;
use crate::runner::RunSummary;
use crate::state::AppState;

/// Every run with its status, step, last metrics and config.
pub async fn list(State(state): State<AppState>) -> Json<Vec<RunSummary>> {
    Json(state.runner.list())
}

/// Starts a run from a run config: the preset it names (`dqn-n8` if none) with the given
/// fields over it. `201 Created` with the run and its `Location`.
pub async fn create(
    _operator: Operator,
    State(state): State<AppState>,
    JsonText(text): JsonText,
) -> ApiResult<Response> {
    let config =
        RunConfig::from_json(&text).map_err(|e| ApiError::bad_field(e.field, e.message))?;
    let world = match shipped::world(&config.world) {
        Some(Ok(world)) => world,
        Some(Err(e)) => return Err(ApiError::internal(format!("shipped world: {e}"))),
        None => {
            return Err(ApiError::bad_field(
                "world",
                format!(
                    "no shipped world named \"{}\" (shipped: {})",
                    config.world.escape_debug(),
                    shipped::names().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    };
    let runner = state.runner.clone();
    let run = tokio::task::spawn_blocking(move || runner.create(config, &world))
        .await
        .map_err(ApiError::internal)??;
    let location = format!("/api/runs/{}", run.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(run),
    )
        .into_response())
}

/// One run.
pub async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<RunSummary>> {
    Ok(Json(state.runner.get(checked("id", &id)?)?))
}

/// Stops a running run with a checkpoint (`202`: the run reports `stopped` once saved) or
/// takes a queued one off the queue (`200`).
pub async fn stop(
    _operator: Operator,
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let id = checked("id", &id)?.to_string();
    let runner = state.runner.clone();
    // Stopping a queued run writes its status file (with an fsync): not on an async worker.
    let run = tokio::task::spawn_blocking(move || runner.stop(&id))
        .await
        .map_err(ApiError::internal)??;
    let code = if run.status == crate::run_status::RunStatus::Stopped {
        StatusCode::OK
    } else {
        StatusCode::ACCEPTED
    };
    Ok((code, Json(run)).into_response())
}

/// Queues a stopped, failed or interrupted run to continue from its last checkpoint.
pub async fn resume(
    _operator: Operator,
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<RunSummary>> {
    let id = checked("id", &id)?.to_string();
    let runner = state.runner.clone();
    let run = tokio::task::spawn_blocking(move || runner.resume(&id))
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(run))
}

/// Deletes a run that is neither running nor queued. `204`.
pub async fn delete(
    _operator: Operator,
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<StatusCode> {
    let id = checked("id", &id)?.to_string();
    let runner = state.runner.clone();
    tokio::task::spawn_blocking(move || runner.delete(&id))
        .await
        .map_err(ApiError::internal)??;
    Ok(StatusCode::NO_CONTENT)
}
