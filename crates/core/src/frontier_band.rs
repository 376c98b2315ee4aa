//! Where floor the body has seen but not entered lies, all around it, drawn into the frame below
//! the visit band: the frontier band (our extension, off in the paper's presets;
//! docs/DECISIONS.md, "The frontier band").
//!
//! The visit band (`crate::visit_band`) shows which floor in the camera's view is new. Once the
//! floor in view has all been driven, it reads 0 in every column and says nothing about which
//! way new floor lies, so a policy there drives as blindly as `wander`, and most of what it
//! covers per metre it covers again. The frontier band keeps a second memory from the same
//! odometry and the same depth: the floor cells the camera has seen open ([`SeenFloor`]). Its
//! 80 columns are 80 directions around the body, 4.5° each, the heading in the middle and the
//! left half to the left, as the image's are; each shows how near the nearest cell lies in that
//! direction that was seen open and is novel (not entered within the novelty window), 255 at the
//! body falling to 1 at [`FRONTIER_RANGE_M`], 0 where there is none. This is the frontier of
//! frontier-based exploration (Yamauchi 1997), made something the network can see. Only floor
//! that was seen counts, so the inside of a cabinet, which the body can never enter, never
//! lures it. The robot computes the same band from its odometry and its camera.

use std::collections::HashSet;

use serde::{Deserialize, Serialize};

use crate::config::{FusionConfig, RewardConfig};
use crate::frame::{FRAME_WIDTH, Frame};
use crate::kinematics::{Pose, normalize_angle};
use crate::novelty::{NoveltyMemory, cell_of};
use crate::sensors::RawSensors;
use crate::visit_band::column_rays;

/// How far around the body the band looks for novel floor, metres: about the width of a room.
pub const FRONTIER_RANGE_M: f32 = 4.0;

/// How far along each column's ray the camera's view marks floor as seen, metres: nearer than
/// its 5 m limit, where the depth of a level ray is still a good bound of open floor.
pub const SEEN_RANGE_M: f32 = 3.0;

/// The floor cells (of the novelty bonus's size) that the camera has seen open since the drive
/// began.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "Vec<(i32, i32)>", into = "Vec<(i32, i32)>")]
pub struct SeenFloor {
    cells: HashSet<(i32, i32)>,
}

impl From<Vec<(i32, i32)>> for SeenFloor {
    fn from(cells: Vec<(i32, i32)>) -> Self {
        Self {
            cells: cells.into_iter().collect(),
        }
    }
}

impl From<SeenFloor> for Vec<(i32, i32)> {
    fn from(seen: SeenFloor) -> Self {
        let mut cells: Vec<(i32, i32)> = seen.cells.into_iter().collect();
        // A stable order, so that equal memories give equal checkpoints.
        cells.sort_unstable();
        cells
    }
}

impl SeenFloor {
    /// Marks the floor each image column shows open, from a body at `pose` whose raw readings
    /// are `sensors`: the cells along the column's ray from one cell out to [`SEEN_RANGE_M`],
    /// stopping half a cell short of what the ray meets.
    pub fn see(
        &mut self,
        sensors: &RawSensors,
        pose: Pose,
        fusion: &FusionConfig,
        reward: &RewardConfig,
    ) {
        let cell_m = reward.novelty_cell_m;
        for ray in column_rays(sensors, fusion) {
            let reach = (ray.open_m - cell_m * 0.5).min(SEEN_RANGE_M);
            let (sin, cos) = (pose.yaw + ray.bearing).sin_cos();
            let mut d = cell_m;
            while d <= reach {
                self.cells
                    .insert(cell_of(pose.x + cos * d, pose.y + sin * d, cell_m));
                d += cell_m;
            }
        }
    }

    /// Whether the cell holding the floor point (`x`, `y`) has been seen open.
    pub fn contains(&self, x: f32, y: f32, cell_m: f32) -> bool {
        self.cells.contains(&cell_of(x, y, cell_m))
    }

    /// Cells seen so far.
    pub fn cells(&self) -> usize {
        self.cells.len()
    }
}

/// The band's column for a direction `bearing` radians counter-clockwise from the heading:
/// column 0 looks behind by the left, the middle two straddle the heading, 79 looks behind by
/// the right.
pub fn column_of(bearing: f32) -> usize {
    let turn = std::f32::consts::PI - normalize_angle(bearing);
    let column = (turn / std::f32::consts::TAU * FRAME_WIDTH as f32).floor();
    (column.max(0.0) as usize).min(FRAME_WIDTH - 1)
}

/// How far the body at `pose` is from the nearest floor cell it has seen open and not entered
/// within the novelty window, metres, capped at [`FRONTIER_RANGE_M`] (also where there is none
/// within it): the distance that `reward.frontier_progress` pays the body to shorten
/// (`crate::reward::frontier_progress`).
pub fn nearest_novel_m(
    pose: Pose,
    seen: &SeenFloor,
    memory: &NoveltyMemory,
    step: u64,
    reward: &RewardConfig,
) -> f32 {
    let mut nearest = FRONTIER_RANGE_M;
    for_novel_seen_cells(pose, seen, memory, step, reward, |_, _, distance| {
        nearest = nearest.min(distance);
    });
    nearest
}

/// Calls `visit(dx, dy, distance)` for each cell within [`FRONTIER_RANGE_M`] of `pose` that
/// `seen` holds and that is novel at `step` (`dx`, `dy`: its centre less the body's position).
fn for_novel_seen_cells(
    pose: Pose,
    seen: &SeenFloor,
    memory: &NoveltyMemory,
    step: u64,
    reward: &RewardConfig,
    mut visit: impl FnMut(f32, f32, f32),
) {
    let cell_m = reward.novelty_cell_m;
    let (cx, cy) = cell_of(pose.x, pose.y, cell_m);
    let reach = (FRONTIER_RANGE_M / cell_m).ceil() as i32;
    for gy in cy - reach..=cy + reach {
        for gx in cx - reach..=cx + reach {
            if !seen.cells.contains(&(gx, gy)) {
                continue;
            }
            // The cell's centre.
            let x = (gx as f32 + 0.5) * cell_m;
            let y = (gy as f32 + 0.5) * cell_m;
            let (dx, dy) = (x - pose.x, y - pose.y);
            let distance = (dx * dx + dy * dy).sqrt();
            if distance > FRONTIER_RANGE_M || !memory.is_novel_at(x, y, step, reward) {
                continue;
            }
            visit(dx, dy, distance);
        }
    }
}

/// Writes the frontier band into `fusion.frontier_rows` rows of `frame` below the visit band's
/// (nothing when 0), for a body at `pose` after step `step` that has seen `seen` and whose
/// visits `memory` holds (cells and window as the novelty bonus has them, in `reward`).
pub fn draw(
    frame: &mut Frame,
    pose: Pose,
    seen: &SeenFloor,
    memory: &NoveltyMemory,
    step: u64,
    fusion: &FusionConfig,
    reward: &RewardConfig,
) {
    let rows = fusion.frontier_rows;
    if rows == 0 {
        return;
    }
    // The nearest novel seen cell per column, metres.
    let mut nearest = [f32::INFINITY; FRAME_WIDTH];
    for_novel_seen_cells(pose, seen, memory, step, reward, |dx, dy, distance| {
        let column = column_of(dy.atan2(dx) - pose.yaw);
        nearest[column] = nearest[column].min(distance);
    });
    let values = nearest.map(|d| {
        if d.is_finite() {
            1 + ((1.0 - d / FRONTIER_RANGE_M).max(0.0) * 254.0).round() as u8
        } else {
            0
        }
    });
    for row in frame
        .as_bytes_mut()
        .chunks_exact_mut(FRAME_WIDTH)
        .skip(fusion.visit_rows)
        .take(rows)
    {
        row.copy_from_slice(&values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FRAME_HEIGHT;
    use crate::fusion::fuse;
    use crate::visit_band::tests::reward;

    fn fusion(visit_rows: usize, frontier_rows: usize) -> FusionConfig {
        FusionConfig {
            visit_rows,
            frontier_rows,
            ..FusionConfig::default()
        }
    }

    /// Every level pixel `depth_m` deep, ranges far.
    fn open(depth_m: f32) -> RawSensors {
        let mut sensors = RawSensors::blank([2.0; 3]);
        sensors.depth = vec![depth_m; FRAME_WIDTH * FRAME_HEIGHT];
        sensors
    }

    fn row(frame: &Frame, row: usize) -> &[u8] {
        &frame.as_bytes()[row * FRAME_WIDTH..][..FRAME_WIDTH]
    }

    #[test]
    fn columns_go_round_from_behind_by_the_left_to_behind_by_the_right() {
        use std::f32::consts::{FRAC_PI_2, PI};
        assert_eq!(column_of(0.01), 39, "just left of the heading");
        assert_eq!(column_of(-0.01), 40, "just right of it");
        assert_eq!(column_of(FRAC_PI_2 + 0.01), 19, "to the left");
        assert_eq!(column_of(-FRAC_PI_2 - 0.01), 60, "to the right");
        assert_eq!(column_of(PI - 0.01), 0);
        assert_eq!(column_of(-PI + 0.01), 79);
        assert_eq!(column_of(2.0 * PI + 0.01), 39, "angles wrap");
    }

    #[test]
    fn the_camera_marks_the_floor_it_sees_open_and_not_beyond_a_wall() {
        let reward = reward();
        let mut seen = SeenFloor::default();
        // A wall 1 m ahead everywhere in view: the cells from 0.25 to 0.875 m along each ray.
        seen.see(&open(1.0), Pose::new(0.1, 0.1, 0.0), &fusion(0, 4), &reward);
        assert!(seen.contains(0.1 + 0.8, 0.1, 0.25), "0.8 m ahead is open");
        assert!(!seen.contains(0.1 + 1.1, 0.1, 0.25), "beyond the wall");
        assert!(!seen.contains(0.1 - 0.8, 0.1, 0.25), "behind the camera");
        // Far walls: the floor is seen out to 3 m, no farther.
        let mut far = SeenFloor::default();
        far.see(&open(4.9), Pose::new(0.1, 0.1, 0.0), &fusion(0, 4), &reward);
        assert!(far.contains(0.1 + 2.9, 0.1, 0.25));
        assert!(!far.contains(0.1 + 3.3, 0.1, 0.25));
        assert!(far.cells() > seen.cells());
        // A bumper pressed in the centre band with no camera reading: nothing seen down the
        // middle (2 m out, where the side bands' rays have spread 0.3 m and more to the sides).
        let mut sensors = open(0.0);
        sensors.bumpers = [false, true, false];
        let mut bumped = SeenFloor::default();
        bumped.see(&sensors, Pose::new(0.1, 0.1, 0.0), &fusion(0, 4), &reward);
        assert!(!bumped.contains(0.1 + 2.0, 0.1, 0.25));
        assert!(
            bumped.contains(0.1 + 2.0, 0.1 + 0.8, 0.25),
            "the left band is open"
        );
        // Round trip through a checkpoint.
        let json = serde_json::to_string(&far).unwrap();
        assert_eq!(serde_json::from_str::<SeenFloor>(&json).unwrap(), far);
    }

    #[test]
    fn the_band_points_to_the_nearest_seen_floor_not_yet_entered() {
        let reward = reward();
        let config = fusion(2, 3);
        let mut seen = SeenFloor::default();
        let mut memory = NoveltyMemory::default();
        // Seen: a strip along +x from the body out to 3 m, and one cell 2 m to the left (+y).
        for i in 0..12 {
            seen.cells.insert((i, 0));
        }
        seen.cells.insert((0, 8));
        // Entered: the strip's first 2 m (cells 0 to 7), the body now in cell 0 facing +x.
        for (step, i) in (0..8).rev().enumerate() {
            memory.enter(
                Pose::new(i as f32 * 0.25 + 0.1, 0.1, 0.0),
                step as u64,
                &reward,
            );
        }
        let pose = Pose::new(0.1, 0.1, 0.0);
        let mut frame = fuse(&open(4.0), &config);
        let below = frame.as_bytes()[5 * FRAME_WIDTH..].to_vec();
        draw(&mut frame, pose, &seen, &memory, 8, &config, &reward);
        let band = row(&frame, 2).to_vec();
        // Ahead (its centre 0.025 m to the left of the heading, so column 39), the nearest novel
        // seen cell is cell 8, 2.025 m off: 1 + 0.49 × 254.
        let ahead = 1 + ((1.0 - 2.025 / FRONTIER_RANGE_M) * 254.0).round() as u8;
        assert_eq!(band[39], ahead, "{band:?}");
        // To the left, cell (0, 8): about 2.02 m off at about 89.7°, column 20.
        assert!(band[20] > 100 && band[20] < 140, "{band:?}");
        // Behind and to the right nothing was seen.
        assert_eq!(band[0], 0);
        assert_eq!(band[60], 0);
        assert_eq!(band.iter().filter(|&&v| v > 0).count(), 2, "{band:?}");
        // The band fills its rows only: the visit band's above and the depth below are kept.
        for r in 3..5 {
            assert_eq!(row(&frame, r), &band[..]);
        }
        assert_eq!(&frame.as_bytes()[5 * FRAME_WIDTH..], &below[..]);

        // Once the window has passed, the driven strip is novel again and lies right ahead.
        let mut later = fuse(&open(4.0), &config);
        draw(&mut later, pose, &seen, &memory, 200, &config, &reward);
        assert!(row(&later, 2)[39] > ahead, "{:?}", row(&later, 2));
    }

    #[test]
    fn the_nearest_novel_seen_floor_is_measured_from_the_body_and_capped() {
        let reward = reward();
        let mut seen = SeenFloor::default();
        let mut memory = NoveltyMemory::default();
        let pose = Pose::new(0.1, 0.1, 0.0);
        assert_eq!(
            nearest_novel_m(pose, &seen, &memory, 1, &reward),
            FRONTIER_RANGE_M,
            "nothing seen"
        );
        // Seen: a strip along +x out to 3 m, its first 2 m entered (cells 0 to 7).
        for i in 0..12 {
            seen.cells.insert((i, 0));
        }
        for (step, i) in (0..8).rev().enumerate() {
            memory.enter(
                Pose::new(i as f32 * 0.25 + 0.1, 0.1, 0.0),
                step as u64,
                &reward,
            );
        }
        // Cell 8's centre, (2.125, 0.125), is 2.025 m along and 0.025 m aside of the body; the
        // heading does not matter.
        for yaw in [0.0, 2.0] {
            let pose = Pose::new(0.1, 0.1, yaw);
            let d = nearest_novel_m(pose, &seen, &memory, 8, &reward);
            assert!((d - 2.025f32.hypot(0.025)).abs() < 1e-5, "{d}");
        }
        // Driving 1 m along the strip brings it 1 m nearer.
        let d = nearest_novel_m(Pose::new(1.1, 0.1, 0.0), &seen, &memory, 8, &reward);
        assert!((d - 1.025f32.hypot(0.025)).abs() < 1e-5, "{d}");
        // Farther than the band's range counts as the range.
        let far = nearest_novel_m(Pose::new(-3.0, 0.1, 0.0), &seen, &memory, 8, &reward);
        assert_eq!(far, FRONTIER_RANGE_M);
        // Once the window has passed, the body's own cell is novel again.
        let later = nearest_novel_m(pose, &seen, &memory, 200, &reward);
        assert!(later < 0.1, "{later}");
    }

    #[test]
    fn off_it_changes_nothing() {
        let config = fusion(8, 0);
        let mut frame = fuse(&open(4.0), &config);
        let before = frame.clone();
        let mut seen = SeenFloor::default();
        seen.cells.insert((3, 0));
        let pose = Pose::new(0.1, 0.1, 0.0);
        draw(
            &mut frame,
            pose,
            &seen,
            &NoveltyMemory::default(),
            1,
            &config,
            &reward(),
        );
        assert_eq!(frame, before);
    }
}
