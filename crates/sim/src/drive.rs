//! Differential-drive motion of a round body over one control period, in sub-steps, with
//! continuous collision detection (SPEC section 1). A move that would touch an obstacle stops
//! its translation at contact and counts as a collision; its rotation goes on, since a round
//! body turns in place without touching anything ([`Twist::turn_in_place`]). The body never
//! enters an obstacle, whatever the speed and the number of sub-steps, because each sub-step's
//! whole path is swept, not only its end.

use glam::Vec2;
use mdrl_core::{Pose, RobotConfig, Twist, normalize_angle};

use crate::grid::GridScratch;
use crate::prism::Aabb;
use crate::scene::Scene;

/// Gap left between the body and what it stopped against, metres, so that rounding can never
/// put it inside.
const CONTACT_SKIN_M: f32 = 1e-4;

/// What one sub-step did.
pub(crate) struct SubStep {
    pub pose: Pose,
    /// The fraction of the sub-step's translation that happened (1 unless blocked); the
    /// rotation always happens in full.
    pub fraction: f32,
    pub blocked: bool,
}

/// The twist the wheels can deliver: both wheel speeds within the limit, scaled together so the
/// curvature of the path is kept.
pub(crate) fn achievable(twist: Twist, robot: &RobotConfig) -> Twist {
    let half = robot.wheel_separation_m * 0.5;
    let (left, right) = (
        twist.linear - twist.angular * half,
        twist.linear + twist.angular * half,
    );
    let fastest = left.abs().max(right.abs());
    if fastest > robot.max_wheel_speed_mps {
        let k = robot.max_wheel_speed_mps / fastest;
        Twist::new(twist.linear * k, twist.angular * k)
    } else {
        twist
    }
}

/// Moves the body from `pose` along `twist` for `dt` seconds: the exact arc of constant
/// speeds, its translation stopped at first contact, its heading turned by the whole
/// sub-step's rotation.
pub(crate) fn sub_step(
    scene: &Scene,
    robot: &RobotConfig,
    pose: Pose,
    twist: Twist,
    dt: f32,
    scratch: &mut GridScratch,
) -> SubStep {
    let heading = pose.yaw + twist.angular * dt;
    let start = Vec2::new(pose.x, pose.y);
    let end = if twist.angular.abs() > 1e-6 {
        let r = twist.linear / twist.angular;
        start
            + Vec2::new(
                r * (libm::sinf(heading) - libm::sinf(pose.yaw)),
                -r * (libm::cosf(heading) - libm::cosf(pose.yaw)),
            )
    } else {
        start + Vec2::new(libm::cosf(pose.yaw), libm::sinf(pose.yaw)) * (twist.linear * dt)
    };
    let delta = end - start;
    let length = delta.length();
    if length == 0.0 {
        return SubStep {
            pose: Pose::new(start.x, start.y, heading),
            fraction: 1.0,
            blocked: false,
        };
    }
    let radius = robot.radius_m;
    let mut toi = floor_exit(scene, start, delta, radius);
    let swept = Aabb::around(&[start, end]).grown(radius);
    scene
        .grid
        .query(swept, &mut scratch.mailbox, &mut scratch.candidates);
    for &index in &scratch.candidates {
        let prism = &scene.prisms[index as usize];
        if prism.z_min >= robot.height_m {
            continue; // the body passes under it (a table top)
        }
        if let Some(t) = prism.footprint.sweep_disc(start, delta, radius) {
            toi = toi.min(t);
        }
    }
    if toi >= 1.0 {
        return SubStep {
            pose: Pose::new(end.x, end.y, heading),
            fraction: 1.0,
            blocked: false,
        };
    }
    let fraction = (toi - CONTACT_SKIN_M / length).max(0.0);
    let stop = start + delta * fraction;
    // The grid query above covered the whole swept path, so its candidates are all the prisms
    // the stopping point could touch.
    let clear = scratch.candidates.iter().all(|&index| {
        let prism = &scene.prisms[index as usize];
        prism.z_min >= robot.height_m || prism.footprint.distance(stop) >= radius
    });
    let (at, fraction) = if clear {
        (stop, fraction)
    } else {
        (start, 0.0)
    };
    // The arc stops at contact; the body then turns in place for the rest of the sub-step.
    let yaw = normalize_angle(heading);
    SubStep {
        pose: Pose {
            x: at.x,
            y: at.y,
            yaw,
        },
        fraction,
        blocked: true,
    }
}

/// The fraction of the move at which the body would leave the floor rectangle (like a cliff
/// sensor stopping it), or infinity.
fn floor_exit(scene: &Scene, start: Vec2, delta: Vec2, radius: f32) -> f32 {
    let (lo, hi) = (
        scene.floor.min + Vec2::splat(radius),
        scene.floor.max - Vec2::splat(radius),
    );
    let mut t = f32::INFINITY;
    for axis in 0..2 {
        let (p, d) = (start[axis], delta[axis]);
        if d > 0.0 {
            t = t.min(((hi[axis] - p) / d).max(0.0));
        } else if d < 0.0 {
            t = t.min(((lo[axis] - p) / d).max(0.0));
        }
    }
    t
}
