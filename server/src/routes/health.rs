//! `GET /api/health`: liveness and version.

use axum::Json;
use serde::Serialize;

/// The health answer.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Health {
    /// `ok` while the server is up.
    #[schema(value_type = String)]
    pub status: &'static str,
    /// The server's version.
    #[schema(value_type = String)]
    pub version: &'static str,
}

/// Answers while the server is up.
#[utoipa::path(get, path = "/api/health", tag = "server",
    summary = "Liveness and version",
    responses((status = 200, description = "The server is up", body = Health)))]
pub async fn health() -> Json<Health> {
    Json(Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
    })
}
