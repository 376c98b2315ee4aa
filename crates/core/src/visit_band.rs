//! Where the body has been, drawn into the top rows of the fused frame: the visit band (our
//! extension, off in the paper's presets; docs/DECISIONS.md, "The visit band").
//!
//! The novelty bonus (`crate::novelty`) pays for entering floor the body has not been on within
//! its window, but a state made of depth frames cannot show which floor that is: the same view
//! down a corridor is new the first time and stale the tenth, so Q can learn only the bonus's
//! average over both, and a greedy policy repeats its own loops. The band makes the bonus
//! observable. For each image column it looks along that column's ray at the floor points
//! [`SAMPLE_DISTANCES_M`] away (no farther than the column's depth, so not through a wall) and
//! writes the share of them that lie in novel cells: 255 where every one is new, 0 where none is
//! or the way is blocked. The pose is the body's own (odometry on the robot), so the real robot
//! draws the same band. Like the paper's fusion of the IR ranges (Algorithm 1), it is written
//! into the image, so the networks keep their input shape and the frame stack its meaning.

use crate::clearance::column_clearance;
use crate::config::{CameraConfig, FusionConfig, RewardConfig};
use crate::frame::{FRAME_HEIGHT, FRAME_WIDTH, Frame};
use crate::kinematics::Pose;
use crate::novelty::NoveltyMemory;
use crate::sensors::RawSensors;

/// How far along each column's ray the band looks, metres: one robot length to four, the floor
/// the next few seconds of Forward would cover.
pub const SAMPLE_DISTANCES_M: [f32; 4] = [0.5, 1.0, 1.5, 2.0];

/// The row whose depth bounds how far a column can see: the one just above the image's centre,
/// which looks level and so meets walls, not the floor.
pub(crate) const LEVEL_ROW: usize = FRAME_HEIGHT / 2 - 1;

/// The leftward slope of image column `u`'s ray in the body's frame: the default camera's
/// pinhole model, as mdrl-sim's depth camera has it, a = (cx − (u + ½)) / fx. A pixel of
/// z-depth z in that column lies z ahead of the lens and a · z to its left.
pub fn column_slope(u: usize) -> f32 {
    let camera = CameraConfig::default();
    let cx = FRAME_WIDTH as f32 * 0.5;
    let fx = cx / (camera.horizontal_fov_deg.to_radians() * 0.5).tan();
    (cx - (u as f32 + 0.5)) / fx
}

/// Writes the visit band into the top `fusion.visit_rows` rows of `frame` (nothing when 0), for
/// a body at `pose` after step `step` whose visits `memory` holds (cells and window as the
/// novelty bonus has them, in `reward`). `sensors` are the readings `frame` was fused from.
pub fn draw(
    frame: &mut Frame,
    sensors: &RawSensors,
    pose: Pose,
    memory: &NoveltyMemory,
    step: u64,
    fusion: &FusionConfig,
    reward: &RewardConfig,
) {
    let rows = fusion.visit_rows;
    if rows == 0 {
        return;
    }
    let mut values = [0u8; FRAME_WIDTH];
    for (value, ray) in values.iter_mut().zip(column_rays(sensors, fusion)) {
        let (sin, cos) = (pose.yaw + ray.bearing).sin_cos();
        let novel = SAMPLE_DISTANCES_M
            .iter()
            .filter(|&&d| {
                // A point within half a cell of the obstacle is counted as blocked.
                d + reward.novelty_cell_m * 0.5 <= ray.open_m
                    && memory.is_novel_at(pose.x + cos * d, pose.y + sin * d, step, reward)
            })
            .count();
        *value = (novel * usize::from(u8::MAX) / SAMPLE_DISTANCES_M.len()) as u8;
    }
    for row in frame
        .as_bytes_mut()
        .chunks_exact_mut(FRAME_WIDTH)
        .take(rows)
    {
        row.copy_from_slice(&values);
    }
}

/// What one image column sees of the floor: the direction of its ray and how far it is open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnRay {
    /// The ray's direction, radians counter-clockwise from the body's heading.
    pub bearing: f32,
    /// How far along the ray the floor is open, metres: the camera's depth along it, or where
    /// the camera has no reading, 0 when the column's IR sensor or bumper shows something near,
    /// else infinity (beyond anything the bands look at).
    pub open_m: f32,
}

/// Each image column's ray, from the level row of the raw depth (`sensors`, which the frame was
/// fused from) and the IR readings and bumpers of the column's band. With
/// `fusion.clearance_in_bands` a ray is open no farther than the body could drive along it
/// ([`crate::clearance`]), so the bands do not show floor beyond a gap it cannot pass.
pub fn column_rays(sensors: &RawSensors, fusion: &FusionConfig) -> [ColumnRay; FRAME_WIDTH] {
    let mut rays = [ColumnRay {
        bearing: 0.0,
        open_m: 0.0,
    }; FRAME_WIDTH];
    let mut band = 0;
    let mut band_end = fusion.band_columns[0];
    for (u, ray) in rays.iter_mut().enumerate() {
        while u >= band_end && band + 1 < fusion.band_columns.len() {
            band += 1;
            band_end += fusion.band_columns[band];
        }
        let slope = column_slope(u);
        let along = (1.0 + slope * slope).sqrt();
        let z = sensors.depth[LEVEL_ROW * FRAME_WIDTH + u];
        ray.bearing = slope.atan();
        ray.open_m = if z > 0.0 {
            z * along
        } else if sensors.bumpers[band] || sensors.ranges[band] < fusion.threshold_m {
            0.0
        } else {
            f32::INFINITY
        };
    }
    if fusion.clearance_in_bands && fusion.clearance_radius_m > 0.0 {
        let clearance = column_clearance(sensors, fusion.clearance_radius_m);
        for (u, (ray, clear_z)) in rays.iter_mut().zip(clearance).enumerate() {
            let slope = column_slope(u);
            ray.open_m = ray.open_m.min(clear_z * (1.0 + slope * slope).sqrt());
        }
    }
    rays
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::fusion::fuse;

    fn fusion(rows: usize) -> FusionConfig {
        FusionConfig {
            visit_rows: rows,
            ..FusionConfig::default()
        }
    }

    /// Cells of 0.25 m, visits remembered 100 steps: the bands' tests' reward.
    pub(crate) fn reward() -> RewardConfig {
        RewardConfig {
            novelty_cell_m: 0.25,
            novelty_window_steps: 100,
            ..RewardConfig::default()
        }
    }

    /// Open floor everywhere: every level pixel 4 m deep, ranges far.
    fn open() -> RawSensors {
        let mut sensors = RawSensors::blank([2.0; 3]);
        sensors.depth = vec![4.0; FRAME_WIDTH * FRAME_HEIGHT];
        sensors
    }

    fn band(frame: &Frame) -> &[u8] {
        &frame.as_bytes()[..FRAME_WIDTH]
    }

    #[test]
    fn off_it_changes_nothing() {
        let sensors = open();
        let mut frame = fuse(&sensors, &fusion(0));
        let before = frame.clone();
        draw(
            &mut frame,
            &sensors,
            Pose::new(0.0, 0.0, 0.0),
            &NoveltyMemory::default(),
            1,
            &fusion(0),
            &reward(),
        );
        assert_eq!(frame, before);
    }

    #[test]
    fn floor_ahead_already_driven_reads_zero_and_fresh_floor_to_the_side_reads_full() {
        let reward = reward();
        let mut memory = NoveltyMemory::default();
        // Drove along the x axis from 0 to 2.5 m, then turned back to face +x at the start.
        for (step, i) in (0..=10).enumerate() {
            memory.enter(Pose::new(i as f32 * 0.25, 0.1, 0.0), step as u64, &reward);
        }
        let sensors = open();
        let config = fusion(3);
        let mut frame = fuse(&sensors, &config);
        let below = frame.as_bytes()[3 * FRAME_WIDTH..].to_vec();
        draw(
            &mut frame,
            &sensors,
            Pose::new(0.0, 0.1, 0.0),
            &memory,
            11,
            &config,
            &reward,
        );
        let band = band(&frame);
        // The centre columns look straight down the driven strip; the outer ones (±29°) reach
        // 1 m to the side at 2 m, off the strip, for their far samples.
        assert_eq!(band[39], 0, "{band:?}");
        assert_eq!(band[40], 0, "{band:?}");
        assert!(band[0] > 100 && band[79] > 100, "{band:?}");
        // Every band row is the same, and the rows below are the fused frame's.
        for row in 1..3 {
            assert_eq!(&frame.as_bytes()[row * FRAME_WIDTH..][..FRAME_WIDTH], band);
        }
        assert_eq!(&frame.as_bytes()[3 * FRAME_WIDTH..], &below[..]);
    }

    #[test]
    fn once_the_window_has_passed_the_floor_is_new_again() {
        let reward = reward();
        let mut memory = NoveltyMemory::default();
        for (step, i) in (0..=10).enumerate() {
            memory.enter(Pose::new(i as f32 * 0.25, 0.1, 0.0), step as u64, &reward);
        }
        let sensors = open();
        let config = fusion(1);
        let mut frame = fuse(&sensors, &config);
        let pose = Pose::new(0.0, 0.1, 0.0);
        draw(&mut frame, &sensors, pose, &memory, 111, &config, &reward);
        assert_eq!(band(&frame)[40], 255, "all of it older than 100 steps");
    }

    #[test]
    fn with_the_clearance_in_the_bands_new_floor_beyond_a_narrow_gap_is_not_shown() {
        let reward = reward();
        let memory = NoveltyMemory::default();
        // Two posts 0.6 m ahead with a 0.3 m gap between them, open floor 4 m beyond it.
        let mut sensors = open();
        for row in sensors.depth.chunks_exact_mut(FRAME_WIDTH) {
            for (u, depth) in row.iter_mut().enumerate() {
                let lateral = column_slope(u) * 0.6;
                if lateral.abs() >= 0.15 {
                    *depth = 0.6;
                }
            }
        }
        let pose = Pose::new(0.0, 0.0, 0.0);
        let middle = |sensors: &RawSensors, config: &FusionConfig| {
            let mut frame = fuse(sensors, config);
            draw(&mut frame, sensors, pose, &memory, 1, config, &reward);
            band(&frame)[40]
        };
        let seen_through = FusionConfig {
            clearance_radius_m: 0.18,
            ..fusion(2)
        };
        assert_eq!(
            middle(&sensors, &seen_through),
            255,
            "the band looks through the gap"
        );
        let blocked = FusionConfig {
            clearance_in_bands: true,
            ..seen_through
        };
        // Only the sample short of the posts (0.5 m) is open: the body could reach it.
        assert_eq!(
            middle(&sensors, &blocked),
            63,
            "the body cannot drive through the gap"
        );
        // A wide gap stays open: the same view with the posts 1 m apart.
        for row in sensors.depth.chunks_exact_mut(FRAME_WIDTH) {
            for (u, depth) in row.iter_mut().enumerate() {
                let lateral = column_slope(u) * 0.6;
                *depth = if lateral.abs() >= 0.5 { 0.6 } else { 4.0 };
            }
        }
        assert_eq!(middle(&sensors, &blocked), 255);
    }

    #[test]
    fn a_wall_near_ahead_blocks_the_samples_beyond_it() {
        let reward = reward();
        let memory = NoveltyMemory::default();
        let mut sensors = open();
        // A wall 0.8 m ahead: only the 0.5 m sample is open (0.5 + 0.125 ≤ 0.8).
        sensors.depth.fill(0.8);
        let config = fusion(2);
        let mut frame = fuse(&sensors, &config);
        let pose = Pose::new(0.0, 0.0, 0.0);
        draw(&mut frame, &sensors, pose, &memory, 1, &config, &reward);
        assert_eq!(band(&frame)[40], 63, "one of four samples is open and new");

        // No camera reading and the centre IR sensor at 0.3 m: blocked; a bumper likewise.
        sensors.depth.fill(0.0);
        sensors.ranges = [2.0, 0.3, 2.0];
        let mut frame = fuse(&sensors, &config);
        draw(&mut frame, &sensors, pose, &memory, 1, &config, &reward);
        assert_eq!(band(&frame)[40], 0);
        assert_eq!(band(&frame)[0], 255, "the left band's sensor reads far");
        sensors.ranges = [2.0; 3];
        sensors.bumpers = [true, false, false];
        let mut frame = fuse(&sensors, &config);
        draw(&mut frame, &sensors, pose, &memory, 1, &config, &reward);
        assert_eq!(band(&frame)[0], 0);
        assert_eq!(band(&frame)[40], 255);
    }
}
