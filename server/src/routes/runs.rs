//! The runs: `GET /api/runs`, `POST /api/runs`, `GET /api/runs/{id}`,
//! `POST /api/runs/{id}/stop`, `POST /api/runs/{id}/resume` and `DELETE /api/runs/{id}`.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use mdrl_learn::RunConfig;
use mdrl_sim::shipped;

use crate::auth::Operator;
use crate::error::{ApiError, ApiResult, ErrorBody};
use crate::json_body::JsonText;
use crate::names::checked;
use crate::runner::RunSummary;
use crate::state::AppState;

/// The `{id}` of the run routes.
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
#[allow(dead_code)] // read by the OpenAPI document only: handlers take the id as a string
pub struct RunId {
    /// A run id: letters, digits, '_', '-', '.', starting with a letter or digit.
    #[param(pattern = "^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")]
    id: String,
}

/// Every run with its status, step, last metrics and config.
#[utoipa::path(get, path = "/api/runs", tag = "runs",
    summary = "Every run with its status, step, last metrics and config",
    responses((status = 200, description = "The runs", body = Vec<RunSummary>)))]
pub async fn list(State(state): State<AppState>) -> Json<Vec<RunSummary>> {
    Json(state.runner.list())
}

/// Starts a run from a run config: the preset it names (`dqn-n8` if none) with the given
/// fields over it. `201 Created` with the run and its `Location`.
#[utoipa::path(post, path = "/api/runs", tag = "runs",
    summary = "Start a run from a run config: the preset it names (dqn-n8 if none) with the given fields over it",
    security((), ("token" = [])),
    request_body(content = RunConfig, content_type = "application/json"),
    responses(
        (status = 201, description = "Created and queued", body = RunSummary,
            headers(("Location" = String, description = "/api/runs/{id}"))),
        (status = 400, description = "Malformed JSON, a wrong type, an unknown or out-of-range field, an unknown world; `field` names it", body = ErrorBody),
        (status = 403, description = "A route that changes something, from off the loopback interface without the server's token", body = ErrorBody),
        (status = 413, description = "The body is over 64 KiB", body = ErrorBody),
        (status = 415, description = "The body is not application/json", body = ErrorBody),
        (status = 422, description = "With `mdrl serve --executor slurm`: Slurm did not take the job; `error` gives sbatch's reason, `field` is `executor`, and no run is kept", body = ErrorBody),
        (status = 429, description = "64 runs wait in the queue already, the most it takes", body = ErrorBody),
        (status = 503, description = "The server is shutting down", body = ErrorBody)))]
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
#[utoipa::path(get, path = "/api/runs/{id}", tag = "runs", summary = "One run", params(RunId),
    responses(
        (status = 200, description = "The run", body = RunSummary),
        (status = 400, description = "The id is not a valid id", body = ErrorBody),
        (status = 404, description = "No run with that id", body = ErrorBody)))]
pub async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<RunSummary>> {
    Ok(Json(state.runner.get(checked("id", &id)?)?))
}

/// Stops a running run with a checkpoint (`202`: the run reports `stopped` once saved) or
/// takes a queued one off the queue (`200`).
#[utoipa::path(post, path = "/api/runs/{id}/stop", tag = "runs",
    summary = "Stop a run: a running run checkpoints, then reports `stopped`; a queued run leaves the queue",
    params(RunId), security((), ("token" = [])),
    responses(
        (status = 200, description = "Stopped (it was queued)", body = RunSummary),
        (status = 202, description = "Stopping (it checkpoints first)", body = RunSummary),
        (status = 400, description = "The id is not a valid id", body = ErrorBody),
        (status = 403, description = "A route that changes something, from off the loopback interface without the server's token", body = ErrorBody),
        (status = 404, description = "No run with that id", body = ErrorBody),
        (status = 409, description = "The run's status does not allow it", body = ErrorBody)))]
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
#[utoipa::path(post, path = "/api/runs/{id}/resume", tag = "runs",
    summary = "Queue a stopped, failed or interrupted run to continue from its last checkpoint",
    params(RunId), security((), ("token" = [])),
    responses(
        (status = 200, description = "Queued", body = RunSummary),
        (status = 400, description = "The id is not a valid id", body = ErrorBody),
        (status = 403, description = "A route that changes something, from off the loopback interface without the server's token", body = ErrorBody),
        (status = 404, description = "No run with that id", body = ErrorBody),
        (status = 409, description = "The run's status does not allow it", body = ErrorBody),
        (status = 422, description = "With `--executor slurm`: Slurm did not take the job (sbatch's reason in `error`); the run keeps its status", body = ErrorBody),
        (status = 429, description = "The queue is full", body = ErrorBody),
        (status = 503, description = "The server is shutting down", body = ErrorBody)))]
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
#[utoipa::path(delete, path = "/api/runs/{id}", tag = "runs",
    summary = "Delete a run that is neither running nor queued, with all its files",
    params(RunId), security((), ("token" = [])),
    responses(
        (status = 204, description = "Deleted"),
        (status = 400, description = "The id is not a valid id", body = ErrorBody),
        (status = 403, description = "A route that changes something, from off the loopback interface without the server's token", body = ErrorBody),
        (status = 404, description = "No run with that id", body = ErrorBody),
        (status = 409, description = "The run's status does not allow it", body = ErrorBody)))]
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
