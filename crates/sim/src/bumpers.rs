//! The Kobuki's three bumpers, simulated: which parts of the front half of the body touch
//! something (SPEC section 1 counts a blocked move as the real robot's bumper).
//!
//! A round body is blocked going forward exactly when something touches it within ±90° of its
//! heading, so the bumpers tell a policy what the range sensors (±30°) and the camera (±29°,
//! blind nearer than 0.5 m) cannot: that Forward will fail although the view ahead is open.

use core::f32::consts::{FRAC_PI_2, FRAC_PI_6};

use glam::Vec2;
use mdrl_core::{Pose, RobotConfig, normalize_angle};

use crate::grid::GridScratch;
use crate::prism::Aabb;
use crate::scene::Scene;

/// How near an obstacle must come to the body's outline to press a bumper, metres: the
/// bumper's travel. A blocked move stops 0.1 mm short of contact (`drive`), well within it.
pub const BUMPER_REACH_M: f32 = 0.01;

/// Index of the left bumper in [`mdrl_core::RawSensors::bumpers`], the same order as the range
/// sensors and the image's bands.
pub const BUMPER_LEFT: usize = 0;
/// Index of the centre bumper.
pub const BUMPER_CENTRE: usize = 1;
/// Index of the right bumper.
pub const BUMPER_RIGHT: usize = 2;

/// Which bumpers `[left, centre, right]` are pressed with the body at `pose`. The centre
/// bumper covers ±30° around the heading, the side bumpers from there to ±90°; a contact
/// behind the body presses none. Shapes the body passes under (a table top) and the edges of
/// the floor, which stop the body too, count as obstacles.
pub(crate) fn pressed(
    scene: &Scene,
    pose: Pose,
    robot: &RobotConfig,
    scratch: &mut GridScratch,
) -> [bool; 3] {
    let centre = Vec2::new(pose.x, pose.y);
    let reach = robot.radius_m + BUMPER_REACH_M;
    let mut bumpers = [false; 3];
    let mut touch = |point: Vec2| {
        let offset = point - centre;
        if offset.length() < reach
            && let Some(bumper) = bumper_at(offset, pose.yaw)
        {
            bumpers[bumper] = true;
        }
    };
    // Only the prisms in the grid cells around the body can be within reach.
    let around = Aabb::around(&[centre]).grown(reach);
    scene
        .grid
        .query(around, &mut scratch.mailbox, &mut scratch.candidates);
    for &index in &scratch.candidates {
        let prism = &scene.prisms[index as usize];
        if prism.z_min < robot.height_m {
            touch(prism.footprint.closest_point(centre));
        }
    }
    let (lo, hi) = (scene.floor.min, scene.floor.max);
    touch(Vec2::new(lo.x, centre.y));
    touch(Vec2::new(hi.x, centre.y));
    touch(Vec2::new(centre.x, lo.y));
    touch(Vec2::new(centre.x, hi.y));
    bumpers
}

/// The bumper a contact in direction `offset` from the body's centre presses, if any.
fn bumper_at(offset: Vec2, yaw: f32) -> Option<usize> {
    if offset.length() < 1e-6 {
        return None; // no direction: the centre itself is inside a shape, which drive forbids
    }
    let bearing = normalize_angle(libm::atan2f(offset.y, offset.x) - yaw);
    if bearing.abs() > FRAC_PI_2 {
        None
    } else if bearing > FRAC_PI_6 {
        Some(BUMPER_LEFT)
    } else if bearing < -FRAC_PI_6 {
        Some(BUMPER_RIGHT)
    } else {
        Some(BUMPER_CENTRE)
    }
}
