//! Odometry from the Kobuki's encoder ticks and gyro (KOBUKI.md "Odometry"): the real robot's
//! [`Body::pose`](mdrl_core::Body::pose) (SPEC section 10), the counterpart of the simulator's
//! ground truth.
//!
//! The distance comes from the wheels, the heading from the gyro where the base sends it, as
//! kobuki_core does: wheels scrub when the base turns, so encoder yaw overstates each turn and
//! drifts most when turning in place, which these policies do a lot. The gyro's angle is relative
//! to where the base was powered on, so its first reading sets the offset to the odometry's yaw.
//!
//! The encoders are free-running u16 counters that wrap; a step's motion is
//! `current.wrapping_sub(last) as i16` ticks, right as long as a wheel moves less than half the
//! counter (32 767 ticks, about 2.8 m) between two feedback frames, 20 ms apart.

use mdrl_core::Pose;

use super::command::WHEEL_SEPARATION_M;

/// Wheel radius, metres (KOBUKI.md).
pub const WHEEL_RADIUS_M: f64 = 0.035;

/// Radians of wheel turn per encoder tick (KOBUKI.md's 0.002436916871363930187454, to f64's
/// precision; about 2578.33 ticks per turn).
pub const TICK_TO_RAD: f64 = 0.002_436_916_871_363_93;

/// Metres of floor per encoder tick.
pub const METRES_PER_TICK: f64 = TICK_TO_RAD * WHEEL_RADIUS_M;

/// Encoder ticks per metre of floor (about 11 724).
pub const TICKS_PER_METRE: f64 = 1.0 / METRES_PER_TICK;

/// How far each wheel rolled in one update, metres (forward positive).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelTravel {
    /// Left wheel.
    pub left_m: f64,
    /// Right wheel.
    pub right_m: f64,
}

/// Dead reckoning from encoder readings.
///
/// Accumulates in f64: the robot runs for hours without a reset (SPEC section 1), and f32
/// would lose millimetres once it is metres from where it started.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    x: f64,
    y: f64,
    yaw: f64,
    last: Option<(u16, u16)>,
    wheel_separation_m: f64,
    /// The odometry's yaw minus the gyro's angle, set by the first gyro reading.
    gyro_offset: Option<f64>,
}

impl Default for Odometry {
    fn default() -> Self {
        Self::new(Pose::default())
    }
}

impl Odometry {
    /// Odometry that starts at `pose`; the first encoder reading only sets the reference.
    pub fn new(pose: Pose) -> Self {
        Self {
            x: pose.x as f64,
            y: pose.y as f64,
            yaw: pose.yaw as f64,
            last: None,
            wheel_separation_m: WHEEL_SEPARATION_M as f64,
            gyro_offset: None,
        }
    }

    /// Feeds one reading of the left and right encoders and returns how far each wheel moved
    /// since the previous one (zero for the first).
    /// Wheels only: the heading from the encoders too.
    pub fn update(&mut self, left: u16, right: u16) -> WheelTravel {
        self.update_with_gyro(left, right, None)
    }

    /// [`Odometry::update`] with the gyro's angle of the same feedback frame (radians,
    /// counter-clockwise, from where the base was powered on), which then gives the heading.
    pub fn update_with_gyro(
        &mut self,
        left: u16,
        right: u16,
        gyro_rad: Option<f64>,
    ) -> WheelTravel {
        let last = self.last.replace((left, right));
        let gyro_yaw = gyro_rad.map(|angle| {
            let offset = *self.gyro_offset.get_or_insert(self.yaw - angle);
            wrap(angle + offset)
        });
        let Some((last_left, last_right)) = last else {
            return WheelTravel::default();
        };
        let travel = WheelTravel {
            left_m: tick_delta(last_left, left) as f64 * METRES_PER_TICK,
            right_m: tick_delta(last_right, right) as f64 * METRES_PER_TICK,
        };
        let turn = match gyro_yaw {
            Some(yaw) => wrap(yaw - self.yaw),
            None => (travel.right_m - travel.left_m) / self.wheel_separation_m,
        };
        self.integrate(travel, turn);
        travel
    }

    /// Moves the pose by one step of wheel travel turning by `turn`: a straight segment along
    /// the mean heading of the step (second-order in the turn, exact for a straight or a spin).
    fn integrate(&mut self, travel: WheelTravel, turn: f64) {
        let distance = (travel.left_m + travel.right_m) / 2.0;
        let heading = self.yaw + turn / 2.0;
        self.x += distance * heading.cos();
        self.y += distance * heading.sin();
        self.yaw = wrap(self.yaw + turn);
    }

    /// The pose now.
    pub fn pose(&self) -> Pose {
        Pose::new(self.x as f32, self.y as f32, self.yaw as f32)
    }

    /// Puts the robot at `pose` (a checkpoint's) and forgets the last encoder reading and the
    /// gyro's offset, so the next readings only set the references again.
    pub fn reset(&mut self, pose: Pose) {
        *self = Self::new(pose);
    }
}

/// Signed ticks from `last` to `current` across the u16 wrap (KOBUKI.md).
pub fn tick_delta(last: u16, current: u16) -> i16 {
    current.wrapping_sub(last) as i16
}

/// Wraps into (−π, π] in f64, like [`mdrl_core::normalize_angle`] does in f32.
pub(crate) fn wrap(angle: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    let a = angle % TAU;
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    fn ticks(metres: f64) -> i32 {
        (metres * TICKS_PER_METRE).round() as i32
    }

    #[test]
    fn ticks_per_metre_follow_wheel_radius_and_tick_angle() {
        let per_turn = 2.0 * PI / TICK_TO_RAD;
        assert!((per_turn - 2578.33).abs() < 0.01, "{per_turn}");
        assert!(
            (TICKS_PER_METRE - 11_724.0).abs() < 1.0,
            "{TICKS_PER_METRE}"
        );
    }

    #[test]
    fn tick_delta_wraps_both_ways() {
        assert_eq!(tick_delta(65_530, 4), 10);
        assert_eq!(tick_delta(4, 65_530), -10);
        assert_eq!(tick_delta(100, 100), 0);
        assert_eq!(tick_delta(0, 32_767), 32_767);
    }

    #[test]
    fn straight_drive_across_the_wrap_moves_forward() {
        let mut odo = Odometry::default();
        let start = 65_000u16;
        assert_eq!(odo.update(start, start), WheelTravel::default());
        let step = ticks(0.1) as u16;
        let mut l = start;
        for _ in 0..10 {
            l = l.wrapping_add(step);
            odo.update(l, l);
        }
        let pose = odo.pose();
        assert!((pose.x - 1.0).abs() < 1e-3, "a metre forward: {pose:?}");
        assert!(pose.y.abs() < 1e-6 && pose.yaw.abs() < 1e-6);
        assert!(l < start, "the counters wrapped during the test");
    }

    #[test]
    fn reversing_across_the_wrap_moves_backward() {
        let mut odo = Odometry::default();
        odo.update(200, 200);
        let back = ticks(0.5) as u16;
        let travel = odo.update(200u16.wrapping_sub(back), 200u16.wrapping_sub(back));
        assert!((travel.left_m + 0.5).abs() < 1e-4);
        assert!((odo.pose().x + 0.5).abs() < 1e-4, "{:?}", odo.pose());
    }

    #[test]
    fn opposite_wheels_spin_in_place() {
        let mut odo = Odometry::default();
        odo.update(10, 65_500);
        // A quarter turn counter-clockwise: each wheel rolls b/2 · π/2.
        let arc = ticks(WHEEL_SEPARATION_M as f64 / 2.0 * PI / 2.0);
        let mut l = 10u16;
        let mut r = 65_500u16;
        for _ in 0..4 {
            l = l.wrapping_sub((arc / 4) as u16);
            r = r.wrapping_add((arc / 4) as u16);
            odo.update(l, r);
        }
        let pose = odo.pose();
        assert!(
            (pose.yaw - core::f32::consts::FRAC_PI_2).abs() < 2e-3,
            "{pose:?}"
        );
        assert!(pose.x.abs() < 1e-6 && pose.y.abs() < 1e-6, "{pose:?}");
    }

    #[test]
    fn an_arc_ends_where_geometry_says() {
        // Half a circle of radius 0.5 m to the left, in 100 steps: end at (0, 1), facing back.
        let radius = 0.5;
        let b = WHEEL_SEPARATION_M as f64;
        let mut odo = Odometry::default();
        let (mut lt, mut rt) = (0.0f64, 0.0f64);
        odo.update(0, 0);
        for _ in 0..100 {
            lt += (radius - b / 2.0) * PI / 100.0 * TICKS_PER_METRE;
            rt += (radius + b / 2.0) * PI / 100.0 * TICKS_PER_METRE;
            odo.update(lt.round() as i64 as u16, rt.round() as i64 as u16);
        }
        let pose = odo.pose();
        assert!(
            pose.x.abs() < 2e-3 && (pose.y - 1.0).abs() < 2e-3,
            "{pose:?}"
        );
        assert!(
            (pose.yaw.abs() - core::f32::consts::PI).abs() < 1e-3,
            "{pose:?}"
        );
    }

    #[test]
    fn with_a_gyro_the_heading_is_the_gyros_from_where_the_odometry_began() {
        // Starts facing +y (a checkpoint's pose) while the gyro, powered on elsewhere, reads
        // 0.3 rad; the encoders claim a turn the gyro does not see.
        let mut odo = Odometry::new(Pose::new(0.0, 0.0, FRAC_PI_2 as f32));
        odo.update_with_gyro(0, 0, Some(0.3));
        // Wheels: 0.1 m of spin each way (a 0.87 rad turn by the encoders); the gyro says 0.5.
        let spin = (0.1 * TICKS_PER_METRE).round() as u16;
        odo.update_with_gyro(0u16.wrapping_sub(spin), spin, Some(0.8));
        assert!(
            (odo.pose().yaw as f64 - (FRAC_PI_2 + 0.5)).abs() < 1e-6,
            "{:?}",
            odo.pose()
        );
        // Then 1 m straight on: along the gyro's heading.
        let metre = (TICKS_PER_METRE).round() as u16;
        odo.update_with_gyro(
            0u16.wrapping_sub(spin).wrapping_add(metre),
            spin.wrapping_add(metre),
            Some(0.8),
        );
        let pose = odo.pose();
        let heading = FRAC_PI_2 + 0.5;
        assert!((pose.x as f64 - heading.cos()).abs() < 1e-3, "{pose:?}");
        assert!((pose.y as f64 - heading.sin()).abs() < 1e-3, "{pose:?}");
        // A reset forgets the offset: the gyro's next reading is the new pose's heading.
        odo.reset(Pose::new(0.0, 0.0, 0.0));
        odo.update_with_gyro(0, 0, Some(2.0));
        odo.update_with_gyro(0, 0, Some(2.1));
        assert!((odo.pose().yaw - 0.1).abs() < 1e-6);
    }

    #[test]
    fn reset_restarts_from_a_pose() {
        let mut odo = Odometry::default();
        odo.update(0, 0);
        odo.update(1000, 1000);
        odo.reset(Pose::new(1.0, 2.0, 0.5));
        assert_eq!(odo.update(5000, 9000), WheelTravel::default());
        assert_eq!(odo.pose(), Pose::new(1.0, 2.0, 0.5));
    }
}
