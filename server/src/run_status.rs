//! A run's lifecycle and the `status.json` that records it in the run's directory.

use serde::{Deserialize, Serialize};

/// Where a run is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Waiting for a free training slot.
    Queued,
    /// Training on its thread.
    Running,
    /// Stopped by a request, with a checkpoint; can be resumed.
    Stopped,
    /// Reached its step budget.
    Finished,
    /// Ended by an error (the status holds it); can be resumed from its last checkpoint.
    Failed,
    /// Was queued or running when the server stopped (a crash or a shutdown); can be resumed.
    Interrupted,
}

impl RunStatus {
    /// Whether the run holds or waits for a training slot.
    pub fn is_active(self) -> bool {
        matches!(self, Self::Queued | Self::Running)
    }

    /// Whether `POST /api/runs/{id}/resume` may continue it.
    pub fn can_resume(self) -> bool {
        matches!(self, Self::Stopped | Self::Failed | Self::Interrupted)
    }

    /// The name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Queued => "queued",
            Self::Running => "running",
            Self::Stopped => "stopped",
            Self::Finished => "finished",
            Self::Failed => "failed",
            Self::Interrupted => "interrupted",
        }
    }
}

/// The contents of `status.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatusFile {
    /// The status.
    pub status: RunStatus,
    /// Steps taken when the status was written.
    pub step: u64,
    /// Why the run failed, if it did.
    pub error: Option<String>,
    /// When the run was created, seconds since 1970 (UTC).
    pub created_unix_s: u64,
    /// When the status was last written.
    pub updated_unix_s: u64,
}

/// Seconds since 1970 now.
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}
