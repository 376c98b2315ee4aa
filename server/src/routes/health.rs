//! `GET /api/health`: liveness and version.

use axum::Json;
use serde_json::{Value, json};

/// Answers while the server is up.
pub async fn health() -> Json<Value> {
    Json(json!({ "status": "ok", "version": env!("CARGO_PKG_VERSION") }))
}
