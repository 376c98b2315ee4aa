//! The Kobuki base's serial protocol (KOBUKI.md): framing, commands, feedback, odometry and the
//! host's command watchdog. Everything here works on bytes and injected times; the port, the
//! threads and the clock belong to the driver above.

pub mod command;
pub mod feedback;
pub mod frame;
pub mod host;
pub mod odometry;
pub mod watchdog;
