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
pub async fn get(State(state): State<AppState>) -> Json<RobotState> {
    Json(state.robot.state())
}

fn sse(event: &RobotEvent) -> Event {
    Event::default().event(event.name()).data(event.data())
}

/// Server-Sent Events: `state` first and then at a bounded rate while driving, `status` at
/// every change, `policy` at a switch, `lagged` when a slow client missed some. Lives across
/// connections; ends when the server shuts down.
pub async fn events(
    State(state): State<AppState>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let (now, receiver) = state.robot.subscribe();
    let first = RobotEvent::State(Box::new(now));
    let events = broadcast_stream(first, receiver, state.shutdown.clone(), sse, |_| false);
    Sse::new(events).keep_alive(KeepAlive::default())
}

/// A connect request as sent; every field is checked by [`ConnectRequest::plan`].
#[derive(Debug, Default, Deserialize)]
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyRequest {
    weights: Option<String>,
}

/// Lets other weights (a finished run or a shipped model) drive the connected robot.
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
