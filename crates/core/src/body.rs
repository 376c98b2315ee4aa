//! The seam between learning and the world (ARCHITECTURE "One loop, two bodies"). The
//! simulator and the real robot's driver both implement [`Body`]; nothing above it knows which
//! one it talks to, which is how weights trained in simulation drive the real robot (paper
//! section 4.3).

use crate::kinematics::{Pose, Twist};
use crate::sensors::RawSensors;

/// A robot, simulated or real, that the learning loop senses and drives.
pub trait Body {
    /// Reads the depth camera and the three range sensors as they are now.
    fn sense(&mut self) -> Result<RawSensors, BodyError>;

    /// Applies `twist` for one control period (SPEC section 1: 0.2 s), then reports whether
    /// the move was blocked by an obstacle (a collision: the real robot's bumper).
    fn drive(&mut self, twist: Twist) -> Result<DriveOutcome, BodyError>;

    /// The body's pose: ground truth in simulation, wheel odometry on the robot.
    fn pose(&self) -> Pose;

    /// Share of the free floor covered so far, 0 to 1, where the body knows the floor (the
    /// simulator does; a real robot does not, and reports `None`).
    fn coverage(&self) -> Option<f32> {
        None
    }

    /// Everything a checkpoint needs to continue this body exactly where it is (pose, noise
    /// generators, counters), as bytes.
    fn save_state(&self) -> Vec<u8>;

    /// Continues from a state written by [`Body::save_state`], when a run resumes from its
    /// checkpoint. This is the only way a body's pose changes other than by driving.
    fn load_state(&mut self, state: &[u8]) -> Result<(), BodyError>;
}

/// What happened during one control period of [`Body::drive`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriveOutcome {
    /// The move was blocked: the body stopped at contact (or a bumper fired).
    pub collided: bool,
}

/// What kind of failure a [`BodyError`] is, so callers can decide to retry, pause or stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyErrorKind {
    /// The link to a device failed (a serial port closed, a pipe broke).
    Io,
    /// A device stopped answering within its deadline.
    Timeout,
    /// A device sent something that does not follow its protocol.
    Protocol,
    /// The body refuses to move for a reason of its own (low battery, wheel drop).
    Halted,
}

/// Which part of a body a [`BodyError`] came from, where the body knows: a robot's error names
/// the link to check (and the command line the flag that set it up).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyPart {
    /// The depth camera or its stream.
    Depth,
    /// The base: motors, odometry, bumpers (the Kobuki).
    Base,
    /// The range sensors (the IR board).
    Ranges,
}

/// A body could not sense or drive.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BodyError {
    /// What kind of failure this is.
    pub kind: BodyErrorKind,
    /// What went wrong, for a person to read.
    pub message: String,
    /// The part it came from, if the body knows.
    pub part: Option<BodyPart>,
}

impl BodyError {
    /// An error of `kind` with a message for a person.
    pub fn new(kind: BodyErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
            part: None,
        }
    }

    /// The same error, from `part`.
    pub fn from_part(mut self, part: BodyPart) -> Self {
        self.part = Some(part);
        self
    }
}

impl core::fmt::Display for BodyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}: {}", self.kind, self.message)
    }
}

impl std::error::Error for BodyError {}
