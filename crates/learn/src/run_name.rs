//! Run directory names: `{world}__{algo}__n{memory}__{seed}__{time}` (CleanRL's convention),
//! with the time in UTC as `YYYYMMDD-HHMMSS`.

use std::time::{SystemTime, UNIX_EPOCH};

use crate::{Algorithm, RunConfig};

/// The name of a new run of `config` with world name `world`, started now.
pub fn run_name(config: &RunConfig, world: &str) -> String {
    let algo = match config.algorithm {
        Algorithm::Dqn => "dqn",
        Algorithm::Ddpg => "ddpg",
    };
    let seconds = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    format!(
        "{world}__{algo}__n{}__{}__{}",
        config.memory.stack_frames,
        config.seed,
        utc_timestamp(seconds)
    )
}

/// `YYYYMMDD-HHMMSS` for seconds since 1970 (the civil-from-days conversion).
pub fn utc_timestamp(seconds: u64) -> String {
    let days = (seconds / 86_400) as i64;
    let rem = seconds % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_utc_calendar_dates() {
        assert_eq!(utc_timestamp(0), "19700101-000000");
        assert_eq!(utc_timestamp(951_782_400), "20000229-000000", "a leap day");
        assert_eq!(utc_timestamp(1797047999), "20261212-035959");
    }
}
