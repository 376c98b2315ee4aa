//! Where a frontier planner would steer, drawn into the frame below the frontier band: the
//! planner band (our extension, off in every preset; docs/DECISIONS.md, "The planner band").
//!
//! The learnt DQNs drive about as far as a DQN can in a drive, and what keeps them from 1.5
//! times `wander`'s coverage is coverage a metre: they do not choose new floor they cannot see
//! (sweeps/FINDINGS.md). The visit band shows which floor in the camera's 58° view is new, the
//! frontier band how near seen, unentered floor lies in each direction, straight-line, walls or
//! not. Neither says which way leads to it. The frontier planner (`crate::frontier_planner`)
//! does: a breadth-first search over the floor the camera has shown open, to the uncovered cell
//! the body can reach soonest, and a waypoint 0.75 m along that path. The band shows the
//! waypoint's direction, so that the network can follow the search where it pays and leave it
//! where its own view says otherwise, the division of labour of Active Neural SLAM (Chaplot et
//! al. 2020): a global plan to a long-term goal, a learnt local policy. Its 80 columns are 80
//! directions around the body, 4.5° each, as the frontier band's are (the heading in the
//! middle, the left half to the left); the waypoint's column reads 255, falling by 64 a column
//! to either side, so that the first convolution's 8-column windows, 4 apart, all see it; every
//! column reads 0 when there is nowhere to go. The robot computes the same band from its
//! odometry, camera and IR sensors.

use crate::config::FusionConfig;
use crate::frame::{FRAME_WIDTH, Frame};
use crate::frontier_band::column_of;

/// Columns to each side of the waypoint's over which the band falls from 255 to 0.
const SPREAD_COLUMNS: usize = 4;

/// The band's row for a waypoint at `bearing` radians counter-clockwise from the heading, or
/// for none.
pub fn row(bearing: Option<f32>) -> [u8; FRAME_WIDTH] {
    let mut values = [0u8; FRAME_WIDTH];
    let Some(bearing) = bearing else {
        return values;
    };
    let centre = column_of(bearing);
    for (column, value) in values.iter_mut().enumerate() {
        // Columns go round: column 0 and column 79 both look behind.
        let apart = centre
            .abs_diff(column)
            .min(FRAME_WIDTH - centre.abs_diff(column));
        if apart < SPREAD_COLUMNS {
            *value = (255 * (SPREAD_COLUMNS - apart) / SPREAD_COLUMNS) as u8;
        }
    }
    values
}

/// Writes the planner band for a waypoint at `bearing` (or none) into `fusion.planner_rows`
/// rows of `frame` below the visit and frontier bands (nothing when 0).
pub fn draw(frame: &mut Frame, bearing: Option<f32>, fusion: &FusionConfig) {
    if fusion.planner_rows == 0 {
        return;
    }
    let values = row(bearing);
    for pixels in frame
        .as_bytes_mut()
        .chunks_exact_mut(FRAME_WIDTH)
        .skip(fusion.visit_rows + fusion.frontier_rows)
        .take(fusion.planner_rows)
    {
        pixels.copy_from_slice(&values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FRAME_HEIGHT;
    use std::f32::consts::{FRAC_PI_2, PI};

    fn fusion(visit_rows: usize, frontier_rows: usize, planner_rows: usize) -> FusionConfig {
        FusionConfig {
            visit_rows,
            frontier_rows,
            planner_rows,
            ..FusionConfig::default()
        }
    }

    #[test]
    fn the_waypoint_column_is_brightest_and_falls_off_to_the_sides() {
        // Just left of the heading is column 39.
        let ahead = row(Some(0.01));
        assert_eq!(&ahead[35..44], &[0, 63, 127, 191, 255, 191, 127, 63, 0]);
        assert_eq!(ahead.iter().filter(|&&v| v > 0).count(), 7);
        // A quarter turn to the left is column 19, to the right column 60.
        assert_eq!(row(Some(FRAC_PI_2 + 0.01))[19], 255);
        assert_eq!(row(Some(-FRAC_PI_2 - 0.01))[60], 255);
        // Behind by the left, column 0: the fall-off goes round to column 79 and beyond.
        let behind = row(Some(PI - 0.01));
        assert_eq!(behind[0], 255);
        assert_eq!(&behind[77..], &[63, 127, 191]);
        assert_eq!(&behind[1..5], &[191, 127, 63, 0]);
        // Nowhere to go: nothing lit.
        assert!(row(None).iter().all(|&v| v == 0));
    }

    #[test]
    fn the_band_takes_its_rows_below_the_other_bands_only() {
        let mut frame = Frame::zeros();
        frame.as_bytes_mut().fill(9);
        draw(&mut frame, Some(0.01), &fusion(2, 3, 4));
        let rows: Vec<&[u8]> = frame.as_bytes().chunks_exact(FRAME_WIDTH).collect();
        for (r, pixels) in rows.iter().enumerate() {
            if (5..9).contains(&r) {
                assert_eq!(*pixels, &row(Some(0.01))[..], "row {r}");
            } else {
                assert!(pixels.iter().all(|&v| v == 9), "row {r} untouched");
            }
        }
        assert_eq!(rows.len(), FRAME_HEIGHT);
    }

    #[test]
    fn off_it_changes_nothing() {
        let mut frame = Frame::zeros();
        frame.as_bytes_mut().fill(9);
        let before = frame.clone();
        draw(&mut frame, Some(0.3), &fusion(8, 0, 0));
        assert_eq!(frame, before);
    }
}
