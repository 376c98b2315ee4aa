//! Device-side emulators of the Kobuki base and the IR sensors' Arduino, as pure state
//! machines over bytes: the host's bytes go in, the device's bytes come out for a simulated
//! robot state. They let the real robot's driver run against the simulator (wired to
//! pseudo-terminals elsewhere) and let this crate test its host side against a device.

pub mod arduino;
pub mod kobuki;

pub use arduino::ArduinoEmulator;
pub use kobuki::{BatteryModel, HostEvent, KobukiEmulator, PowerSource, wheel_travel};
