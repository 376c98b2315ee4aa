//! Velocity commands and poses, in the ROS conventions (REP-103): x forward, y left, yaw
//! counter-clockwise, SI units.

use serde::{Deserialize, Serialize};

/// A velocity command for one control period, like ROS `cmd_vel`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Forward speed in m/s.
    pub linear: f32,
    /// Turn rate in rad/s, counter-clockwise positive.
    pub angular: f32,
}

impl Twist {
    /// A command of `linear` m/s and `angular` rad/s.
    pub const fn new(linear: f32, angular: f32) -> Self {
        Self { linear, angular }
    }

    /// Standing still.
    pub const STOP: Twist = Twist::new(0.0, 0.0);

    /// What is left of this command when the way ahead is blocked: the turn, in place. A round
    /// body can always turn where it stands, so a blocked move loses its translation and keeps
    /// its rotation, in the simulator and on the robot alike. Without that, a continuous
    /// policy whose gas is never exactly 0 (a sigmoid) could never turn away from a wall.
    pub const fn turn_in_place(self) -> Twist {
        Twist::new(0.0, self.angular)
    }
}

/// Where the robot's centre is on the floor and which way it faces.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Metres along the world's x axis.
    pub x: f32,
    /// Metres along the world's y axis.
    pub y: f32,
    /// Heading in radians, counter-clockwise from the x axis, in (−π, π].
    pub yaw: f32,
}

impl Pose {
    /// A pose at (`x`, `y`) facing `yaw` (normalised to (−π, π]).
    pub fn new(x: f32, y: f32, yaw: f32) -> Self {
        Self {
            x,
            y,
            yaw: normalize_angle(yaw),
        }
    }

    /// Whether every field is a finite number.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Wraps an angle into (−π, π]. Uses only `+`, `−` and a floor, so it is bit-identical on
/// every target.
pub fn normalize_angle(angle: f32) -> f32 {
    use core::f32::consts::{PI, TAU};
    if angle > -PI && angle <= PI {
        return angle;
    }
    let wrapped = angle - TAU * libm::floorf((angle + PI) / TAU);
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn angles_wrap_into_half_open_interval() {
        assert_eq!(normalize_angle(0.5), 0.5);
        assert!((normalize_angle(3.0 * PI) - PI).abs() < 1e-5);
        assert!(
            (normalize_angle(-3.0 * PI).abs() - PI).abs() < 1e-5,
            "−3π wraps to ±π"
        );
        assert_eq!(normalize_angle(-PI), PI, "exactly −π becomes +π");
        assert!((normalize_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-5);
        assert!((normalize_angle(-PI / 2.0 - 2.0 * PI) + PI / 2.0).abs() < 1e-5);
    }
}
