//! The robot: `GET /api/robot`, `GET /api/robot/events`, and the driving routes
//! `POST /api/robot/connect`, `POST /api/robot/policy` and `POST /api/robot/stop`.
//!
//! Driving routes move a real machine; like every route that changes something they answer only
//! this machine, or a request with the server's token ([`crate::auth::Operator`]).

use std::convert::Infallible;

use axum::Json;
use axum::extract::State;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::Stream;
use mdrl_robot::control::{RobotPorts, parse_size};
use serde::Deserialize;

use crate::auth::Operator;
use crate::error::{ApiError, ApiResult};
use crate::json_body::{JsonText, parse};
use crate::names::checked;
use crate::robot_bridge::{ConnectPlan, RobotEvent, RobotState, resolve_weights};
use crate::routes::events::broadcast_stream;
use crate::state::AppState;

/// The depth frame size when a connect request names none (a Kinect's).
pub const DEFAULT_DEPTH_SIZE: &str = "640x480";

/// The robot's state now.
#[utoipa::path(get, path = "/api/robot", tag = "robot",
    summary = "The robot's state: connected or not, status, step, odometry pose, IR ranges, bumpers, battery, the command on the wire, the weights driving it",
    responses((status = 200, description = "The state", body = RobotState)))]
pub async fn get(State(state): State<AppState>) -> Json<RobotState> {
    Json(state.robot.state())
}

fn sse(event: &RobotEvent) -> Event {
    Event::default().event(event.name()).data(event.data())
}

/// Server-Sent Events: `state` first and then at a bounded rate while driving, `status` at
/// every change, `policy` at a switch, `lagged` when a slow client missed some. Lives across
/// connections; ends when the server shuts down.
#[utoipa::path(get, path = "/api/robot/events", tag = "robot",
    summary = "Server-Sent Events of the robot: `state` first and then at most 10 a second while it drives, `status` at every change (disconnected, connecting, driving, paused, stopped, failed), `policy` when other weights take over, `lagged` when a slow client missed some. Lives across connections; ends when the server shuts down.",
    responses((status = 200, description = "An event stream", content_type = "text/event-stream", body = String)))]
pub async fn events(
    State(state): State<AppState>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let (now, receiver) = state.robot.subscribe();
    let first = RobotEvent::State(Box::new(now));
    let events = broadcast_stream(first, receiver, state.shutdown.clone(), sse, |_| false);
    Sse::new(events).keep_alive(KeepAlive::default())
}

/// A connect request as sent; every field is checked by [`ConnectRequest::plan`].
#[derive(Debug, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ConnectRequest {
    /// The Kobuki's serial port.
    pub kobuki: Option<String>,
    /// The IR Arduino's serial port.
    pub ranges: Option<String>,
    /// `tcp:HOST:PORT` or a file or pipe of raw frames.
    pub depth: Option<String>,
    /// `WIDTHxHEIGHT` of the depth frames (default 640x480).
    pub depth_size: Option<String>,
    /// A finished run's id or a shipped model's name.
    pub weights: Option<String>,
    /// Keep learning on board.
    pub learn: Option<bool>,
    /// Exploration, 0 to 1 (ε for DQN, σ for DDPG).
    pub epsilon: Option<f32>,
}

fn required<'a>(field: &str, value: &'a Option<String>, what: &str) -> ApiResult<&'a str> {
    let value = value
        .as_deref()
        .ok_or_else(|| ApiError::bad_field(field, format!("required: {what}")))?;
    if value.trim().is_empty() {
        return Err(ApiError::bad_field(field, format!("empty: {what}")));
    }
    if value.len() > 4096 || value.chars().any(char::is_control) {
        return Err(ApiError::bad_field(
            field,
            "not a device or file name (too long, or control characters)",
        ));
    }
    Ok(value)
}

impl ConnectRequest {
    /// Checks every field; the weights are looked up in `state`.
    pub fn plan(&self, state: &AppState) -> ApiResult<ConnectPlan> {
        let kobuki = required("kobuki", &self.kobuki, "the Kobuki's serial port")?;
        let ranges = required("ranges", &self.ranges, "the IR Arduino's serial port")?;
        let depth = required(
            "depth",
            &self.depth,
            "tcp:HOST:PORT or a file of raw frames",
        )?;
        if let Some(addr) = depth.strip_prefix("tcp:") {
            let port = addr
                .rsplit_once(':')
                .map(|(host, port)| (host, port.parse::<u16>()));
            if !matches!(port, Some((host, Ok(p))) if !host.is_empty() && p > 0) {
                return Err(ApiError::bad_field(
                    "depth",
                    format!("\"{}\" is not tcp:HOST:PORT", depth.escape_debug()),
                ));
            }
        }
        let depth_size = parse_size(self.depth_size.as_deref().unwrap_or(DEFAULT_DEPTH_SIZE))
            .map_err(|e| ApiError::bad_field("depth_size", e))?;
        if let Some(e) = self.epsilon
            && !(e.is_finite() && (0.0..=1.0).contains(&e))
        {
            return Err(ApiError::bad_field(
                "epsilon",
                format!("{e} is out of 0 to 1"),
            ));
        }
        let weights = self.weights.as_deref().ok_or_else(|| {
            ApiError::bad_field(
                "weights",
                "required: a finished run's id or a shipped model's name",
            )
        })?;
        let weights = checked("weights", weights)?;
        let weights_path = resolve_weights(&state.runner, &state.site.models, "weights", weights)?;
        Ok(ConnectPlan {
            ports: RobotPorts {
                kobuki: kobuki.to_string(),
                ranges: ranges.to_string(),
                depth: depth.to_string(),
                depth_size,
            },
            weights: weights.to_string(),
            weights_path,
            learn: self.learn.unwrap_or(false),
            epsilon: self.epsilon,
        })
    }
}

/// Connects to the robot and starts driving it; 409 when one is connected.
#[utoipa::path(post, path = "/api/robot/connect", tag = "robot",
    summary = "Connect the robot (two serial ports and a depth source) and drive it with the weights of a finished run or a shipped model. Driving route: from off the loopback interface it needs `Authorization: Bearer TOKEN` (mdrl serve --token).",
    security((), ("token" = [])),
    request_body(content = ConnectRequest, content_type = "application/json"),
    responses(
        (status = 200, description = "Connected and driving", body = RobotState),
        (status = 400, description = "A missing or bad field, or a port or depth source that cannot be opened; `field` names it", body = crate::error::ErrorBody),
        (status = 403, description = "A driving route, from off the loopback interface without the server's token", body = crate::error::ErrorBody),
        (status = 404, description = "No finished run or shipped model by that name (field `weights`)", body = crate::error::ErrorBody),
        (status = 409, description = "A robot is connected already", body = crate::error::ErrorBody),
        (status = 413, description = "The body is over 64 KiB", body = crate::error::ErrorBody),
        (status = 415, description = "The body is not application/json", body = crate::error::ErrorBody),
        (status = 503, description = "The server is shutting down", body = crate::error::ErrorBody),
        (status = 504, description = "A board was opened but never reported; `field` names it", body = crate::error::ErrorBody)))]
pub async fn connect(
    _operator: Operator,
    State(state): State<AppState>,
    JsonText(text): JsonText,
) -> ApiResult<Json<RobotState>> {
    let request: ConnectRequest = parse(&text)?;
    let plan = request.plan(&state)?;
    let robot = state.robot.clone();
    let connected = tokio::task::spawn_blocking(move || robot.connect(plan))
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(connected))
}

/// A policy switch request.
#[derive(Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PolicyRequest {
    /// A finished run's id or a shipped model's name (same algorithm and n).
    pub weights: Option<String>,
}

/// Lets other weights (a finished run or a shipped model) drive the connected robot.
#[utoipa::path(post, path = "/api/robot/policy", tag = "robot",
    summary = "Let other weights (a finished run or a shipped model, same algorithm and n) drive the connected robot from its next step. Driving route.",
    security((), ("token" = [])),
    request_body(content = PolicyRequest, content_type = "application/json"),
    responses(
        (status = 200, description = "The new weights drive it", body = RobotState),
        (status = 400, description = "A bad name, or weights of another algorithm or n (field `weights`)", body = crate::error::ErrorBody),
        (status = 403, description = "A driving route, from off the loopback interface without the server's token", body = crate::error::ErrorBody),
        (status = 404, description = "No finished run or shipped model by that name", body = crate::error::ErrorBody),
        (status = 409, description = "No robot is connected", body = crate::error::ErrorBody),
        (status = 415, description = "The body is not application/json", body = crate::error::ErrorBody)))]
pub async fn policy(
    _operator: Operator,
    State(state): State<AppState>,
    JsonText(text): JsonText,
) -> ApiResult<Json<RobotState>> {
    let request: PolicyRequest = parse(&text)?;
    let weights = request.weights.as_deref().ok_or_else(|| {
        ApiError::bad_field(
            "weights",
            "required: a finished run's id or a shipped model's name",
        )
    })?;
    let weights = checked("weights", weights)?.to_string();
    let path = resolve_weights(&state.runner, &state.site.models, "weights", &weights)?;
    let robot = state.robot.clone();
    let switched = tokio::task::spawn_blocking(move || robot.switch_policy(&weights, &path))
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(switched))
}

/// Speed 0, a checkpoint, and the ports let go; 409 when no robot is connected.
#[utoipa::path(post, path = "/api/robot/stop", tag = "robot",
    summary = "Speed 0 at once, then the run on the robot checkpoints and the ports are let go. Driving route.",
    security((), ("token" = [])),
    responses(
        (status = 200, description = "Stopped", body = RobotState),
        (status = 403, description = "A driving route, from off the loopback interface without the server's token", body = crate::error::ErrorBody),
        (status = 409, description = "No robot is connected", body = crate::error::ErrorBody)))]
pub async fn stop(
    _operator: Operator,
    State(state): State<AppState>,
) -> ApiResult<Json<RobotState>> {
    let robot = state.robot.clone();
    let stopped = tokio::task::spawn_blocking(move || robot.stop())
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(stopped))
}
