//! The three Sharp IR range sensors behind an Arduino (KOBUKI.md, paper section 4.1): the line
//! protocol, the sensor's curve, and the Kalman filter that smooths each sensor.

pub mod host;
pub mod kalman;
pub mod protocol;
pub mod sharp;
