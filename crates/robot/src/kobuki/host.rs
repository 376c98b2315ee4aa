//! The host's side of the Kobuki link in one value, for a control loop: bytes from the port
//! go in, the latest sensors, the odometry pose and a latched bumper come out, and the bytes
//! to write back come from the policy's last command through the watchdog.
//!
//! The base reports at 50 Hz and the policy acts at 5 Hz (SPEC section 1), so a bumper pressed
//! for one 20 ms frame must not be lost between two decisions: [`KobukiHost::take_bumped`]
//! latches any press since it was last called (the real robot's collision, paper eq. 6).

use std::time::Duration;

use mdrl_core::{Pose, Twist};

use super::command::{BaseControl, BaseLimits, Command};
use super::feedback::{CoreSensors, Feedback, FeedbackError};
use super::frame::{FrameError, FrameParser};
use super::odometry::Odometry;
use super::watchdog::CommandWatchdog;

/// What one [`KobukiHost::receive`] call found.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Received {
    /// Feedback frames read.
    pub frames: usize,
    /// Frames dropped by the parser.
    pub bad_frames: Vec<FrameError>,
    /// Frames that parsed but whose feedback did not decode.
    pub bad_feedback: Vec<FeedbackError>,
}

/// The host's state of the Kobuki link.
#[derive(Debug, Clone)]
pub struct KobukiHost {
    parser: FrameParser,
    odometry: Odometry,
    watchdog: CommandWatchdog,
    limits: BaseLimits,
    latest: Option<CoreSensors>,
    last_feedback_at: Option<Duration>,
    bumped: bool,
}

impl Default for KobukiHost {
    fn default() -> Self {
        Self::new(Pose::default())
    }
}

impl KobukiHost {
    /// A link whose odometry starts at `pose`, with the default watchdog (0.6 s) and limits.
    pub fn new(pose: Pose) -> Self {
        Self::with(pose, CommandWatchdog::default(), BaseLimits::default())
    }

    /// A link with a chosen watchdog and base limits.
    pub fn with(pose: Pose, watchdog: CommandWatchdog, limits: BaseLimits) -> Self {
        Self {
            parser: FrameParser::new(),
            odometry: Odometry::new(pose),
            watchdog,
            limits,
            latest: None,
            last_feedback_at: None,
            bumped: false,
        }
    }

    /// Takes bytes read from the port at time `now`, updating sensors, odometry and the bumper
    /// latch for each feedback frame in them.
    pub fn receive(&mut self, now: Duration, bytes: &[u8]) -> Received {
        let mut out = Received::default();
        for frame in self.parser.feed(bytes) {
            let payload = match frame {
                Ok(p) => p,
                Err(e) => {
                    out.bad_frames.push(e);
                    continue;
                }
            };
            match Feedback::decode(&payload) {
                Ok(Feedback {
                    core: Some(core),
                    inertia,
                    ..
                }) => {
                    self.odometry.update_with_gyro(
                        core.left_encoder,
                        core.right_encoder,
                        inertia.map(|i| f64::from(i.angle_rad())),
                    );
                    self.bumped |= core.any_bumper();
                    self.latest = Some(core);
                    self.last_feedback_at = Some(now);
                    out.frames += 1;
                }
                Ok(_) => out.frames += 1,
                Err(e) => out.bad_feedback.push(e),
            }
        }
        out
    }

    /// Records the policy's command at `now`.
    pub fn set_command(&mut self, now: Duration, twist: Twist) {
        self.watchdog.command(now, twist);
    }

    /// Keeps only the turn of the command in force (a bumper or cliff ahead); see
    /// [`CommandWatchdog::block_forward`].
    pub fn block_forward(&mut self) {
        self.watchdog.block_forward();
    }

    /// The BaseControl to send at `now`: the last command while fresh, stop once it is older
    /// than the watchdog's timeout.
    pub fn base_control(&self, now: Duration) -> BaseControl {
        BaseControl::from_twist_within(self.watchdog.output(now), &self.limits)
    }

    /// The bytes to write to the port at `now` (send them every control tick, or faster: the
    /// base needs the command repeated).
    pub fn command_bytes(&self, now: Duration) -> Vec<u8> {
        Command::BaseControl(self.base_control(now)).frame()
    }

    /// Whether the policy's command has gone stale at `now`.
    pub fn command_is_stale(&self, now: Duration) -> bool {
        self.watchdog.is_stale(now)
    }

    /// The latest core sensors, once any arrived.
    pub fn core(&self) -> Option<&CoreSensors> {
        self.latest.as_ref()
    }

    /// How long ago the last core sensors arrived (`None` before the first): a driver treats a
    /// long silence as a dead link.
    pub fn feedback_age(&self, now: Duration) -> Option<Duration> {
        self.last_feedback_at.map(|at| now.saturating_sub(at))
    }

    /// The odometry pose.
    pub fn pose(&self) -> Pose {
        self.odometry.pose()
    }

    /// Puts the odometry at `pose` (when a checkpoint is loaded).
    pub fn reset_pose(&mut self, pose: Pose) {
        self.odometry.reset(pose);
    }

    /// Whether any bumper was pressed in any frame since the last call; clears the latch.
    pub fn take_bumped(&mut self) -> bool {
        core::mem::take(&mut self.bumped)
    }

    /// Counts of the frame parser.
    pub fn parser_stats(&self) -> super::frame::ParserStats {
        self.parser.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kobuki::feedback::Bumpers;

    fn feedback(left: u16, right: u16, bumpers: u8) -> Vec<u8> {
        Feedback {
            core: Some(CoreSensors {
                left_encoder: left,
                right_encoder: right,
                bumpers: Bumpers(bumpers),
                battery_decivolts: 160,
                ..CoreSensors::default()
            }),
            ..Feedback::default()
        }
        .frame()
    }

    #[test]
    fn a_bumper_press_in_one_frame_is_latched_until_taken() {
        let mut host = KobukiHost::default();
        let t = Duration::from_millis(20);
        host.receive(t, &feedback(0, 0, 0));
        host.receive(2 * t, &feedback(0, 0, Bumpers::LEFT));
        host.receive(3 * t, &feedback(0, 0, 0));
        assert!(!host.core().unwrap().any_bumper(), "released now");
        assert!(host.take_bumped(), "but pressed since the last decision");
        assert!(!host.take_bumped(), "the latch clears");
        assert_eq!(host.feedback_age(4 * t), Some(t));
    }

    #[test]
    fn odometry_follows_the_feedback_and_bad_frames_are_reported() {
        let mut host = KobukiHost::default();
        let mut bytes = feedback(100, 100, 0);
        bytes.extend([0xAA, 0x55, 0x02, 0x01, 0x00, 0x00]);
        bytes.extend(feedback(100 + 11_724, 100 + 11_724, 0));
        let got = host.receive(Duration::ZERO, &bytes);
        assert_eq!(got.frames, 2);
        assert_eq!(got.bad_frames.len(), 1);
        assert!((host.pose().x - 1.0).abs() < 1e-3, "{:?}", host.pose());
        let bad = Feedback::default();
        let mut payload = bad.encode();
        payload.extend([1, 2, 0, 0]);
        let frame = crate::kobuki::frame::encode_frame(&payload).unwrap();
        assert_eq!(host.receive(Duration::ZERO, &frame).bad_feedback.len(), 1);
    }

    #[test]
    fn the_watchdog_turns_a_stale_command_into_stop() {
        let mut host = KobukiHost::default();
        let ms = Duration::from_millis;
        assert_eq!(host.base_control(ms(0)), BaseControl::STOP);
        host.set_command(ms(100), Twist::new(0.25, 0.0));
        assert_eq!(host.base_control(ms(300)).speed_mm_s, 250);
        assert_eq!(
            host.command_bytes(ms(300)),
            Command::BaseControl(BaseControl::from_twist(Twist::new(0.25, 0.0))).frame()
        );
        assert!(host.command_is_stale(ms(701)));
        assert_eq!(host.base_control(ms(701)), BaseControl::STOP);
    }
}
