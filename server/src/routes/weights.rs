//! `GET /api/runs/{id}/weights`: a run's latest inference weights (`weights.mdrl`, the file
//! the browser and the robot load), as written at its last checkpoint.

use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};

use crate::error::{ApiError, ApiResult};
use crate::names::checked;
use crate::state::AppState;

/// The weights file's bytes.
#[utoipa::path(get, path = "/api/runs/{id}/weights", tag = "runs",
    summary = "The run's latest inference weights (weights.mdrl), the format the browser and the robot load",
    params(crate::routes::runs::RunId),
    responses(
        (status = 200, description = "The weights file", content_type = "application/octet-stream", body = Vec<u8>),
        (status = 400, description = "The id is not a valid id", body = crate::error::ErrorBody),
        (status = 404, description = "No such run, or no checkpoint yet", body = crate::error::ErrorBody)))]
pub async fn get(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Response> {
    let id = checked("id", &id)?.to_string();
    state.runner.get(&id)?;
    let path = state.runner.store().weights(&id);
    let bytes = match tokio::fs::read(&path).await {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ApiError::not_found(
                "id",
                format!("run {id} has no weights yet: they are written at its first checkpoint"),
            ));
        }
        Err(e) => {
            return Err(ApiError::internal(format!(
                "reading {}: {e}",
                path.display()
            )));
        }
    };
    Ok((
        [
            (header::CONTENT_TYPE, "application/octet-stream".to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{id}.mdrl\""),
            ),
        ],
        bytes,
    )
        .into_response())
}
