//! The command watchdog (KOBUKI.md "Serial link"): the base keeps driving on its last command,
//! so the host must stop it itself when the policy falls silent (a stalled learner, a crashed
//! process upstream). Like ROS kobuki_node's `cmd_vel` timeout, a command older than 0.6 s
//! becomes speed 0.
//!
//! The watchdog is pure: the caller passes the time, as a [`Duration`] since any fixed start
//! (`start.elapsed()` of one `Instant`), so tests and emulators step time by hand and nothing
//! here sleeps or reads a clock.

use std::time::Duration;

use mdrl_core::Twist;

/// The timeout KOBUKI.md gives (ROS kobuki_node's `cmd_vel` timeout).
pub const COMMAND_TIMEOUT: Duration = Duration::from_millis(600);

/// Remembers the last command and when it came; says what to send now.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandWatchdog {
    timeout: Duration,
    last: Option<(Duration, Twist)>,
}

impl Default for CommandWatchdog {
    fn default() -> Self {
        Self::new(COMMAND_TIMEOUT)
    }
}

impl CommandWatchdog {
    /// A watchdog with `timeout`; until the first command it says stop.
    pub fn new(timeout: Duration) -> Self {
        Self {
            timeout,
            last: None,
        }
    }

    /// Records a fresh command from the policy at time `now`.
    pub fn command(&mut self, now: Duration, twist: Twist) {
        self.last = Some((now, twist));
    }

    /// Drops the forward part of the command in force and keeps its turn, in place (a hazard
    /// ahead), without making it any fresher: it still goes stale when the policy's command
    /// would have.
    pub fn block_forward(&mut self) {
        if let Some((at, twist)) = self.last {
            self.last = Some((at, twist.turn_in_place()));
        }
    }

    /// Whether the last command has gone stale at `now` (or none ever came). A command is
    /// fresh for exactly `timeout`: stale once strictly more time has passed. A `now` earlier
    /// than the command counts as no time passed.
    pub fn is_stale(&self, now: Duration) -> bool {
        match self.last {
            None => true,
            Some((at, _)) => now.saturating_sub(at) > self.timeout,
        }
    }

    /// What to send to the base at `now`: the last command while fresh, [`Twist::STOP`] after.
    pub fn output(&self, now: Duration) -> Twist {
        match self.last {
            Some((_, twist)) if !self.is_stale(now) => twist,
            _ => Twist::STOP,
        }
    }

    /// The timeout this watchdog applies.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocking_forward_keeps_the_turn_and_the_deadline() {
        let mut w = CommandWatchdog::new(Duration::from_millis(600));
        w.block_forward();
        assert_eq!(
            w.output(Duration::ZERO),
            Twist::STOP,
            "nothing to block yet"
        );
        w.command(Duration::from_millis(100), Twist::new(0.2, 0.8));
        w.block_forward();
        assert_eq!(w.output(Duration::from_millis(650)), Twist::new(0.0, 0.8));
        assert_eq!(
            w.output(Duration::from_millis(701)),
            Twist::STOP,
            "stale when the policy's command would have been"
        );
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn stops_before_any_command() {
        let dog = CommandWatchdog::default();
        assert!(dog.is_stale(ms(0)));
        assert_eq!(dog.output(ms(0)), Twist::STOP);
    }

    #[test]
    fn keeps_a_fresh_command_and_stops_after_600_ms() {
        let mut dog = CommandWatchdog::default();
        let forward = Twist::new(0.25, 0.0);
        dog.command(ms(1000), forward);
        assert_eq!(dog.output(ms(1000)), forward);
        assert_eq!(dog.output(ms(1599)), forward);
        assert_eq!(
            dog.output(ms(1600)),
            forward,
            "fresh for exactly the timeout"
        );
        assert_eq!(dog.output(ms(1601)), Twist::STOP, "stale past 0.6 s");
        assert!(dog.is_stale(ms(5000)));
    }

    #[test]
    fn each_new_command_restarts_the_timeout() {
        let mut dog = CommandWatchdog::default();
        let left = Twist::new(0.0, 1.0);
        for step in 0..20u64 {
            // The 5 Hz control loop of SPEC section 1.
            dog.command(ms(200 * step), left);
            assert_eq!(dog.output(ms(200 * step + 199)), left);
        }
        assert_eq!(dog.output(ms(200 * 19 + 601)), Twist::STOP);
    }

    #[test]
    fn a_clock_reading_before_the_command_is_not_stale() {
        let mut dog = CommandWatchdog::new(ms(100));
        dog.command(ms(500), Twist::new(0.1, 0.0));
        assert!(!dog.is_stale(ms(400)));
        assert_eq!(dog.timeout(), ms(100));
    }
}
