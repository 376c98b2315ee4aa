//! How far the body could drive along each image column: the clearance view of the fused
//! frame (`fusion.clearance_radius_m`; our extension, off in every preset; docs/DECISIONS.md,
//! "The clearance view").
//!
//! A depth camera sees through a gap narrower than the robot as well as through a doorway: the
//! columns between the gap's edges read the far wall. The development sweeps' stuck drives are
//! such gaps (a policy trained in `simple`, which has none, drives into the dead end behind a
//! pillar of `worlds/dev/flat.json` whose gap to the wall is 0.35 m, the body 0.354 m, and
//! presses there for thousands of steps). This is the configuration-space idea of motion
//! planning (Lozano-Pérez 1983) applied to one scan: grow every obstacle point by the body's
//! radius, and each column shows where a disc of that radius, driven from the body's centre
//! along the column's bearing, would first touch one. A gap the body cannot pass then looks as
//! closed as a wall; an obstacle straight ahead keeps its depth.
//!
//! The obstacle points are the camera's level row (the row the visit band reads, which meets
//! walls rather than the floor) and the three IR sensors' readings, which see what is nearer
//! than the camera's 0.5 m and lower than its 0.30 m; all in the body's frame, from the
//! default camera and sensor mounts, as the robot's own sensing has them.

use crate::config::{CameraConfig, RangeSensorConfig, RobotConfig};
use crate::frame::FRAME_WIDTH;
use crate::sensors::RawSensors;
use crate::visit_band::{LEVEL_ROW, column_slope};

/// The nearest clearance written, metres: one step of the byte encoding, so that a column
/// blocked at the body never reads as 0, which is a pressed bumper's value.
pub const MIN_CLEARANCE_M: f32 = 0.02;

/// Each column's clearance as a z-depth from the camera (what its pixels are compared with),
/// for a disc of `radius_m` driven from the body's centre along the column's bearing;
/// infinity where no obstacle point lies within `radius_m` of that path.
pub fn column_clearance(sensors: &RawSensors, radius_m: f32) -> [f32; FRAME_WIDTH] {
    let camera = CameraConfig::default();
    let ranges = RangeSensorConfig::default();
    let body_radius = RobotConfig::default().radius_m;
    // The obstacle points in the body's frame (x ahead, y to the left), on the stack: this
    // runs in every fused frame of a run that has the view on. A level pixel of z-depth z lies
    // z ahead of the lens, which sits `forward_offset_m` ahead of the centre.
    let mut points = [(0.0_f32, 0.0_f32); FRAME_WIDTH + 3];
    let mut count = 0;
    for u in 0..FRAME_WIDTH {
        let z = sensors.depth[LEVEL_ROW * FRAME_WIDTH + u];
        if z > 0.0 && z.is_finite() {
            points[count] = (camera.forward_offset_m + z, column_slope(u) * z);
            count += 1;
        }
    }
    for (angle, &range) in ranges.angles_deg.iter().zip(&sensors.ranges) {
        if range < ranges.max_range_m {
            let (sin, cos) = angle.to_radians().sin_cos();
            let distance = body_radius + range.max(0.0);
            points[count] = (cos * distance, sin * distance);
            count += 1;
        }
    }
    let points = &points[..count];

    let mut clearance = [f32::INFINITY; FRAME_WIDTH];
    for (u, out) in clearance.iter_mut().enumerate() {
        let a = column_slope(u);
        let norm = (1.0 + a * a).sqrt();
        let (dx, dy) = (1.0 / norm, a / norm);
        // How far the disc's centre travels before it touches the first point in its way.
        let travel = points
            .iter()
            .filter_map(|&(px, py)| {
                let along = px * dx + py * dy;
                let lateral = (py * dx - px * dy).abs();
                (lateral < radius_m && along > 0.0)
                    .then(|| along - (radius_m * radius_m - lateral * lateral).sqrt())
            })
            .fold(f32::INFINITY, f32::min);
        if travel.is_finite() {
            // The disc's front along the column then, as a z-depth from the camera.
            let front = (travel.max(0.0) + radius_m) * dx - camera.forward_offset_m;
            *out = front.max(MIN_CLEARANCE_M);
        }
    }
    clearance
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FRAME_LEN;

    /// A level scan where column `u` reads `depth(u)` (z-depth), the IR sensors read nothing.
    fn scan(depth: impl Fn(usize) -> f32) -> RawSensors {
        let mut sensors = RawSensors {
            depth: vec![0.0; FRAME_LEN],
            ranges: [2.0; 3],
            bumpers: [false; 3],
        };
        for u in 0..FRAME_WIDTH {
            sensors.depth[LEVEL_ROW * FRAME_WIDTH + u] = depth(u);
        }
        sensors
    }

    /// The lateral offset, metres, of column `u`'s pixel at z-depth `z`.
    fn lateral(u: usize, z: f32) -> f32 {
        column_slope(u) * z
    }

    /// Two posts at z-depth 1 m, `gap` metres apart edge to edge about the axis, and a wall
    /// 4 m off seen between and beside them.
    fn gap_view(gap: f32) -> RawSensors {
        scan(|u| {
            if lateral(u, 1.0).abs() >= gap / 2.0 {
                1.0
            } else {
                4.0
            }
        })
    }

    #[test]
    fn a_gap_narrower_than_the_body_looks_closed_and_a_wide_one_open() {
        let radius = 0.2;
        let narrow = column_clearance(&gap_view(0.35), radius);
        let wide = column_clearance(&gap_view(1.0), radius);
        // The two middle columns look straight through either gap at the wall 4 m off.
        for u in [39, 40] {
            // Closed where the disc's side meets the posts' edges, its front 1.1 m off.
            assert!(narrow[u] < 1.2, "column {u}: {}", narrow[u]);
            assert!(wide[u] > 3.5 && wide[u] <= 4.0, "column {u}: {}", wide[u]);
        }
    }

    #[test]
    fn an_obstacle_straight_ahead_keeps_its_depth_and_open_space_stays_open() {
        let radius = 0.2;
        let wall = column_clearance(&scan(|_| 2.0), radius);
        // Head on, the disc's front meets the wall where the camera sees it.
        assert!((wall[39] - 2.0).abs() < 0.01 && (wall[40] - 2.0).abs() < 0.01);
        // Off axis the disc's front meets it a little nearer than the pixel's depth.
        assert!(wall.iter().all(|&z| z <= 2.0 + 1e-4 && z > 1.5));
        let open = column_clearance(&scan(|_| 0.0), radius);
        assert!(open.iter().all(|z| z.is_infinite()));
    }

    #[test]
    fn a_near_ir_reading_blocks_the_columns_it_lies_across_and_never_reads_as_contact() {
        let mut sensors = scan(|_| 0.0);
        // The centre sensor reads 0.05 m: something just in front of the rim.
        sensors.ranges[1] = 0.05;
        let clearance = column_clearance(&sensors, 0.2);
        assert!(clearance[39] < 0.1 && clearance[40] < 0.1);
        assert!(clearance.iter().all(|&z| z >= MIN_CLEARANCE_M));
        // An IR sensor that reads its maximum saw nothing.
        let mut nothing = scan(|_| 0.0);
        nothing.ranges = [RangeSensorConfig::default().max_range_m; 3];
        assert!(
            column_clearance(&nothing, 0.2)
                .iter()
                .all(|z| z.is_infinite())
        );
    }
}
