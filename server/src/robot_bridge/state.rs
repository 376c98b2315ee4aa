//! What the API shows of the robot: its state, the views in it, and the events followers get.

use serde::Serialize;

/// Where the robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum BridgeStatus {
    /// No robot (yet).
    Disconnected,
    /// Opening the ports and waiting for both boards.
    Connecting,
    /// The policy drives it.
    Driving,
    /// Stopped for a charge (battery low); resumes by itself.
    Paused,
    /// Stopped on request or at shutdown; the ports are let go.
    Stopped,
    /// A link or the loop failed; the ports are let go.
    Failed,
}

/// A pose in the odometry frame (where the robot started).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct PoseView {
    /// Metres forward of the start.
    pub x: f32,
    /// Metres left of the start.
    pub y: f32,
    /// Radians counter-clockwise from the start heading.
    pub yaw: f32,
}

/// The three bumpers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
pub struct BumpersView {
    /// Left bumper pressed.
    pub left: bool,
    /// Centre bumper pressed.
    pub centre: bool,
    /// Right bumper pressed.
    pub right: bool,
}

/// The links the robot was connected through.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, utoipa::ToSchema)]
pub struct PortsView {
    /// The Kobuki's serial port.
    pub kobuki: String,
    /// The IR Arduino's serial port.
    pub ranges: String,
    /// The depth source.
    pub depth: String,
}

/// What `GET /api/robot` answers and `state` events carry.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct RobotState {
    /// Whether a control loop holds the ports now.
    pub connected: bool,
    /// Where it stands.
    pub status: BridgeStatus,
    /// The run's step count.
    pub step: u64,
    /// The odometry pose.
    pub pose: Option<PoseView>,
    /// Filtered IR ranges `[left, centre, right]`, metres.
    pub ranges: Option<[f32; 3]>,
    /// The bumpers.
    pub bumpers: Option<BumpersView>,
    /// Battery voltage.
    pub battery_v: Option<f32>,
    /// `charged`, `charging` or `discharging`.
    #[schema(value_type = Option<String>)]
    pub charger: Option<&'static str>,
    /// The BaseControl on the wire now: speed, mm/s.
    pub speed_mm_s: i16,
    /// The BaseControl on the wire now: radius, mm (0 straight, 1 on the spot).
    pub radius_mm: i16,
    /// Whether the last step collided.
    pub collided: bool,
    /// Collisions so far in this connection.
    pub collisions: u64,
    /// Hazard stops so far (bumper, cliff, wheel drop).
    pub hazard_stops: u64,
    /// The weights driving it (a run id or a shipped model's name).
    pub weights: Option<String>,
    /// Whether it keeps learning on board.
    pub learning: bool,
    /// The run on the robot, a directory of `DATA/robot/`.
    pub run: Option<String>,
    /// Its links.
    pub ports: Option<PortsView>,
    /// Why it failed or would not connect.
    pub error: Option<String>,
}

impl RobotState {
    pub(crate) fn disconnected() -> Self {
        Self {
            connected: false,
            status: BridgeStatus::Disconnected,
            step: 0,
            pose: None,
            ranges: None,
            bumpers: None,
            battery_v: None,
            charger: None,
            speed_mm_s: 0,
            radius_mm: 0,
            collided: false,
            collisions: 0,
            hazard_stops: 0,
            weights: None,
            learning: false,
            run: None,
            ports: None,
            error: None,
        }
    }
}

/// One event of `GET /api/robot/events`.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotEvent {
    /// SSE `state`: the whole state, at a bounded rate.
    State(Box<RobotState>),
    /// SSE `status`: where the robot stands changed.
    Status {
        /// The new status.
        status: BridgeStatus,
        /// The step then.
        step: u64,
        /// Why, for a failure.
        error: Option<String>,
    },
    /// SSE `policy`: other weights drive it from this step on.
    Policy {
        /// The weights' name.
        weights: String,
        /// The step.
        step: u64,
    },
}

impl RobotEvent {
    /// The SSE event name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::State(_) => "state",
            Self::Status { .. } => "status",
            Self::Policy { .. } => "policy",
        }
    }

    /// The SSE data: one JSON object.
    pub fn data(&self) -> String {
        match self {
            Self::State(state) => serde_json::to_string(state).expect("state serialises"),
            Self::Status {
                status,
                step,
                error,
            } => crate::events::status_data(status, *step, error.as_deref()),
            Self::Policy { weights, step } => {
                serde_json::json!({ "weights": weights, "step": step }).to_string()
            }
        }
    }
}
