//! The real robot's hardware protocols (paper section 4, SPEC section 10): the Kobuki base
//! over its serial protocol, the Arduino that reads the three IR range sensors, and the depth
//! camera's frames.
//!
//! Everything here is pure over bytes: parsers take whatever bytes a port delivered and yield
//! typed packets, encoders produce the bytes to write, and timing is passed in, never read.
//! So tests feed bytes, an emulator can stand in for each device, and the driver that owns the
//! ports and implements [`mdrl_core::Body`] stays thin.
//!
//! - [`kobuki`]: frames, commands ([`BaseControl`] from a [`mdrl_core::Twist`]), feedback
//!   ([`CoreSensors`]), wheel [`Odometry`], the [`CommandWatchdog`], and [`KobukiHost`], which
//!   ties them together for a control loop.
//! - [`ir`]: the Arduino's line protocol ([`IrLineParser`]), the Sharp curve
//!   ([`SharpCurve`]), the per-sensor Kalman filter ([`IrRangeFilter`]), and [`IrHost`], which
//!   ties them together.
//! - [`depth_source`]: the [`DepthSource`] seam and [`RawDepthReader`].
//! - [`body`]: [`KobukiBody`], the real robot as a [`mdrl_core::Body`]: a thread per serial
//!   link, hazard stops, the watchdog, odometry pose.
//! - [`battery`]: [`BatteryGuard`], when to pause for a charge and when to resume.
//! - `control` (feature `control`): the control loop at 5 Hz over a learning run, shared by
//!   `mdrl robot` and the server's robot bridge.
//! - [`serial`]: opening ports ([`serial::open_port`]) and pseudo-terminals for the emulator.
//! - [`emulator`]: the Kobuki and the Arduino seen from the device side, for tests and for
//!   running the driver against the simulator.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod battery;
pub mod body;
#[cfg(feature = "control")]
pub mod control;
pub mod depth_frame;
pub mod depth_plausibility;
pub mod depth_source;
pub mod emulator;
pub mod ir;
pub mod kobuki;
pub mod serial;

pub use battery::{BatteryEvent, BatteryGuard, BatteryPolicy};
pub use body::{KobukiBody, KobukiBodyConfig, RobotStatus, StopHandle};
pub use depth_frame::FramedDepthReader;
pub use depth_source::{DepthError, DepthSource, LatestFrame, RawDepthReader};
pub use ir::host::IrHost;
pub use ir::kalman::{IrRangeFilter, Kalman1d};
pub use ir::protocol::{IrCounts, IrError, IrLine, IrLineParser, IrReading};
pub use ir::sharp::{IrRange, SharpCurve};
pub use kobuki::command::{BaseControl, BaseLimits, Command, SoundSequence};
pub use kobuki::feedback::{BatteryLevel, CoreSensors, Feedback, FeedbackError};
pub use kobuki::frame::{FrameError, FrameParser};
pub use kobuki::host::KobukiHost;
pub use kobuki::odometry::Odometry;
pub use kobuki::watchdog::CommandWatchdog;
