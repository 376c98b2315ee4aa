//! The robot: `GET /api/robot`, `GET /api/robot/events`, and the driving routes
//! `POST /api/robot/connect`, `POST /api/robot/policy` and `POST /api/robot/stop`.
//!
//! Driving routes move a real machine, so they answer only requests from the loopback
//! interface (127.0.0.1, ::1), or requests that carry `Authorization: Bearer TOKEN` with the
//! token `mdrl serve --robot-token` was started with. Anything else gets 403. A request whose
//! peer address is unknown counts as off the loopback.

use std::convert::Infallible;
use std::net::{IpAddr, SocketAddr};

use axum::Json;
use axum::extract::connect_info::ConnectInfo;
use axum::extract::{FromRequestParts, State};
use axum::http::request::Parts;
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::Stream;
use mdrl_robot::control::{RobotPorts, parse_size};
use serde::Deserialize;

use crate::error::{ApiError, ApiResult};
use crate::json_body::{JsonText, parse};
use crate::names::checked;
use crate::robot_bridge::{ConnectPlan, RobotEvent, RobotState, resolve_weights};
use crate::routes::events::broadcast_stream;
use crate::state::AppState;

/// The depth frame size when a connect request names none (a Kinect's).
pub const DEFAULT_DEPTH_SIZE: &str = "640x480";

/// Proof that a request may drive the robot: it came from this machine, or it carries the
/// token.
pub struct Driver;

fn is_loopback(ip: IpAddr) -> bool {
    match ip {
        IpAddr::V4(v4) => v4.is_loopback(),
        IpAddr::V6(v6) => {
            v6.is_loopback() || v6.to_ipv4_mapped().is_some_and(|v4| v4.is_loopback())
        }
    }
}

/// Compares without stopping at the first difference, so timing does not tell how much of a
/// guess was right.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

impl FromRequestParts<AppState> for Driver {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let peer = parts
            .extensions
            .get::<ConnectInfo<SocketAddr>>()
            .map(|info| info.0.ip());
        if peer.is_some_and(is_loopback) {
            return Ok(Self);
        }
        let Some(token) = state.robot.token() else {
            return Err(ApiError::with_status(
                StatusCode::FORBIDDEN,
                "the robot can be driven from this machine only (start mdrl serve with --robot-token to allow others)",
            ));
        };
        let sent = parts
            .headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::trim);
        if sent.is_some_and(|sent| same_secret(sent.as_bytes(), token.as_bytes())) {
            Ok(Self)
        } else {
            Err(ApiError::with_status(
                StatusCode::FORBIDDEN,
                "driving the robot from another machine needs Authorization: Bearer with the server's robot token",
            ))
        }
    }
}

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
    _driver: Driver,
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
    _driver: Driver,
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
pub async fn stop(_driver: Driver, State(state): State<AppState>) -> ApiResult<Json<RobotState>> {
    let robot = state.robot.clone();
    let stopped = tokio::task::spawn_blocking(move || robot.stop())
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(stopped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_in_every_spelling_and_nothing_else() {
        for ip in ["127.0.0.1", "127.1.2.3", "::1", "::ffff:127.0.0.1"] {
            assert!(is_loopback(ip.parse().unwrap()), "{ip}");
        }
        for ip in [
            "10.0.0.1",
            "192.168.1.5",
            "0.0.0.0",
            "::",
            "fe80::1",
            "::ffff:10.0.0.1",
        ] {
            assert!(!is_loopback(ip.parse().unwrap()), "{ip}");
        }
    }

    #[test]
    fn secrets_match_only_exactly() {
        assert!(same_secret(b"s3cret", b"s3cret"));
        assert!(!same_secret(b"s3cret", b"s3cre"));
        assert!(!same_secret(b"s3cret", b"s3creT"));
        assert!(!same_secret(b"", b"x"));
    }
}
