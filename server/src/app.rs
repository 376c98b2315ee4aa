//! The router: the API under `/api`, and the page, its assets, the worlds and the shipped
//! models from the same origin. Every API route has a body limit and a timeout except the
//! event streams, which live as long as their run or the server. `GET /api/openapi.json`
//! documents exactly the routes registered here (a test checks both ways).

use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::extract::Request;
use axum::http::{StatusCode, Uri, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tower_http::services::{ServeDir, ServeFile};
use tower_http::timeout::TimeoutLayer;

use crate::error::ApiError;
use crate::routes::{
    events, health, metrics, models, openapi, presets, robot, runs, weights, worlds,
};
use crate::state::AppState;

/// The largest request body accepted (a run config is about 2 KB).
pub const BODY_LIMIT_BYTES: usize = 64 * 1024;

/// The longest request target (path and query) accepted; every route's fits in a few hundred
/// bytes. Longer ones get 414 before any route or extractor sees them.
pub const MAX_URI_BYTES: usize = 8 * 1024;

/// How long any API request other than the event streams may take.
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(30);

/// The whole application.
pub fn app(state: AppState) -> Router {
    let api = Router::new()
        .route("/api/health", get(health::health))
        .route("/api/worlds", get(worlds::list))
        .route("/api/worlds/{name}", get(worlds::get))
        .route("/api/presets", get(presets::list))
        .route("/api/runs", get(runs::list).post(runs::create))
        .route("/api/runs/{id}", get(runs::get).delete(runs::delete))
        .route("/api/runs/{id}/metrics", get(metrics::get))
        .route("/api/runs/{id}/stop", post(runs::stop))
        .route("/api/runs/{id}/resume", post(runs::resume))
        .route("/api/runs/{id}/weights", get(weights::get))
        .route("/api/models", get(models::list))
        .route("/api/robot", get(robot::get))
        .route("/api/robot/connect", post(robot::connect))
        .route("/api/robot/policy", post(robot::policy))
        .route("/api/robot/stop", post(robot::stop))
        .route("/api/openapi.json", get(openapi::document))
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            REQUEST_TIMEOUT,
        ));
    let stream = Router::new()
        .route("/api/runs/{id}/events", get(events::stream))
        .route("/api/robot/events", get(robot::events));
    let site = &state.site;
    let files = Router::new()
        .route_service("/", ServeFile::new(site.root.join("index.html")))
        .route_service("/index.html", ServeFile::new(site.root.join("index.html")))
        .nest_service("/web", ServeDir::new(&site.web))
        .nest_service("/worlds", ServeDir::new(&site.worlds));
    Router::new()
        .merge(api)
        .merge(stream)
        .merge(files)
        .fallback(not_found)
        .layer(axum::middleware::from_fn(refuse_long_uris))
        .layer(axum::middleware::map_response(json_api_errors))
        .with_state(state)
}

/// The largest error body that is turned into JSON; longer ones are cut (axum's own rejections
/// are a line).
const ERROR_TEXT_LIMIT: usize = 4 * 1024;

/// Every error answer under `/api` as JSON `{"error": ...}`: what axum and tower answer
/// themselves (a path that is not UTF-8, a method the route lacks, a body over the limit,
/// the request timeout) comes as plain text or with an empty body; it is rewritten here with
/// the same status, its text kept as the message (or the status's reason when empty).
async fn json_api_errors(uri: Uri, response: Response) -> Response {
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !uri.path().starts_with("/api")
        || !(status.is_client_error() || status.is_server_error())
        || is_json
    {
        return response;
    }
    let (parts, body) = response.into_parts();
    let text = match axum::body::to_bytes(body, ERROR_TEXT_LIMIT).await {
        Ok(bytes) => String::from_utf8_lossy(&bytes).trim().to_string(),
        Err(_) => String::new(),
    };
    let message = if text.is_empty() {
        status.canonical_reason().unwrap_or("error").to_lowercase()
    } else {
        text
    };
    let mut answer = ApiError::with_status(status, message).into_response();
    // Headers a client may need (Allow on a 405) stay; the body's own ones are the new body's.
    for (name, value) in &parts.headers {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            answer.headers_mut().append(name.clone(), value.clone());
        }
    }
    answer
}

/// 414 for a request target over [`MAX_URI_BYTES`] (made JSON under `/api` by
/// [`json_api_errors`]), so that no handler parses a query of any length.
async fn refuse_long_uris(request: Request, next: Next) -> Response {
    let length = request
        .uri()
        .path_and_query()
        .map_or(0, |target| target.as_str().len());
    if length > MAX_URI_BYTES {
        return (
            StatusCode::URI_TOO_LONG,
            format!("the request target is {length} bytes, over the limit of {MAX_URI_BYTES}"),
        )
            .into_response();
    }
    next.run(request).await
}

/// Unknown paths: a JSON error under `/api`, plain text elsewhere.
async fn not_found(uri: Uri) -> Response {
    if uri.path().starts_with("/api") {
        ApiError::with_status(
            StatusCode::NOT_FOUND,
            "no such API route (see /api/openapi.json)",
        )
        .into_response()
    } else {
        (StatusCode::NOT_FOUND, "not found").into_response()
    }
}
