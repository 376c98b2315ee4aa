//! `GET /api/runs/{id}/weights`: a run's latest inference weights (`weights.mdrl`, the file
//! the browser and the robot load), as written at its last checkpoint.

use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};

use crate::error::{ApiError, ApiResult};
use crate::names::checked;
use crate::state::AppState;

/// The weights file's bytes.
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
