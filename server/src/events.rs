//! What a run tells its followers over `GET /api/runs/{id}/events` (Server-Sent Events).

use mdrl_learn::MetricRecord;
use serde::Serialize;

use crate::run_status::RunStatus;

/// Live progress of a training run, sent at a bounded rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Progress {
    /// Steps taken.
    pub step: u64,
    /// The step budget.
    pub steps: u64,
    /// Steps per second since the run (re)started.
    pub sps: f64,
    /// Seconds left at that rate.
    pub eta_s: f64,
    /// The latest metrics window, with the learning crate's stable names (`charts/reward_window`,
    /// `charts/coverage`, `charts/collisions_per_1k`, `charts/epsilon`, `losses/td_loss`, ...).
    pub metrics: Option<MetricRecord>,
    /// ε now (DQN) or the action noise σ (DDPG).
    pub exploration: f32,
}

/// One event of a run's stream.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEvent {
    /// SSE event `progress`.
    Progress(Progress),
    /// SSE event `status`: the run changed state.
    Status {
        /// The new status.
        status: RunStatus,
        /// Steps taken then.
        step: u64,
        /// Why it failed, if it did.
        error: Option<String>,
    },
}

impl RunEvent {
    /// The SSE event name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Progress(_) => "progress",
            Self::Status { .. } => "status",
        }
    }

    /// The SSE data: one JSON object.
    pub fn data(&self) -> String {
        match self {
            Self::Progress(p) => serde_json::to_string(p).expect("progress serialises"),
            Self::Status {
                status,
                step,
                error,
            } => status_data(status, *step, error.as_deref()),
        }
    }
}

/// The data of a `status` event, the same for runs and for the robot.
pub fn status_data(status: impl serde::Serialize, step: u64, error: Option<&str>) -> String {
    serde_json::json!({ "status": status, "step": step, "error": error }).to_string()
}
