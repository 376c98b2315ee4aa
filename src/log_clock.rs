//! The clock of the JSON logs: `mdrl emulate` and `mdrl robot` both stamp their events with
//! it, so the events of the two processes can be put on one time line.

use std::time::{SystemTime, UNIX_EPOCH};

/// Seconds since the Unix epoch.
pub fn unix_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
