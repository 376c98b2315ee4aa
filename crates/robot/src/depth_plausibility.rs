//! A plausibility check of a raw depth stream's frame size (`--depth-size`), on its first
//! frame. A raw stream has no header, so a size whose frames divide the stream evenly (160×120 or
//! 40×30 given for an 80×60 camera) reads without error and gives nonsense. What gives it away
//! is the image's own structure: in a depth image a pixel is most like the one directly below
//! it. So the check measures the mean difference between each pixel and the one a row later,
//! for the width given, for half of it and for twice it. If a half row or a double row is
//! clearly more alike than the row given, and more alike than one pixel to either side of it
//! (the columns line up there: it is a row, not a smooth stretch such as a floor, whose pixels
//! are alike at any offset along a row), the size is wrong.
//!
//! What it cannot see: a wrong size that is not the right one halved or doubled, or a
//! height alone wrong (the rows still line up, and every frame holds the rows of the next). It
//! cannot judge a featureless frame either (a wall filling the view, everything out of range),
//! and then says nothing.

/// The check's verdict needs both lags to be this many times apart: the right width measured
/// 1.8 to 1.9 times more alike than twice it on the simulator's frames, and the wrong ones
/// 0.52 to 0.55 times.
const CLEARLY: f64 = 0.6;

/// A row length is one when it is this much more alike than one pixel to either side of it.
const ALIGNED: f64 = 0.8;

/// Below this mean difference (millimetres) a frame is too featureless to judge.
const FEATURELESS_MM: f64 = 10.0;

/// The fewest pixel pairs with a reading on both sides for a verdict.
const MIN_PAIRS: usize = 500;

/// The mean absolute difference, in millimetres, between each pixel of `pixels` and the one
/// `lag` later, over pairs where both have a reading (non-zero); `None` with too few pairs.
fn mean_difference(pixels: &[u16], lag: usize) -> Option<f64> {
    if lag == 0 || lag >= pixels.len() {
        return None;
    }
    let (mut sum, mut pairs) = (0u64, 0usize);
    for (a, b) in pixels.iter().zip(&pixels[lag..]) {
        if *a != 0 && *b != 0 {
            sum += u64::from(a.abs_diff(*b));
            pairs += 1;
        }
    }
    (pairs >= MIN_PAIRS).then(|| sum as f64 / pairs as f64)
}

/// The width the frame's rows seem to have, when it is clearly not `width`: half or twice it.
pub fn likely_width(pixels: &[u16], width: usize) -> Option<usize> {
    let given = mean_difference(pixels, width)?;
    if given < FEATURELESS_MM {
        return None;
    }
    let aligned = |w: usize, d: f64| {
        let beside = mean_difference(pixels, w - 1)?.min(mean_difference(pixels, w + 1)?);
        Some(d <= ALIGNED * beside)
    };
    [width / 2, width * 2]
        .into_iter()
        .filter(|&w| w > 1)
        .filter_map(|w| Some((w, mean_difference(pixels, w)?)))
        .filter(|&(w, d)| d < CLEARLY * given && aligned(w, d) == Some(true))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(w, _)| w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A room-like 80×60 depth image: a floor that nears the camera row by row below a wall at
    /// a distance that changes along the columns.
    fn scene() -> Vec<u16> {
        let mut pixels = Vec::with_capacity(80 * 60);
        for row in 0..60u16 {
            for col in 0..80u16 {
                let wall = 2500 + 12 * col;
                let floor = if row > 30 {
                    4000 - 90 * (row - 30)
                } else {
                    u16::MAX
                };
                pixels.push(wall.min(floor) + (row * 7 + col * 13) % 5);
            }
        }
        pixels
    }

    #[test]
    fn the_right_width_passes_and_half_or_twice_it_are_caught() {
        // A stream of four frames, read as the size given would read it.
        let stream: Vec<u16> = (0..4).flat_map(|_| scene()).collect();
        assert_eq!(likely_width(&stream[..80 * 60], 80), None);
        // 160×120: one "frame" is the four real ones, rows of two real rows each.
        assert_eq!(likely_width(&stream[..160 * 120], 160), Some(80));
        // 40×30: one "frame" is a quarter of a real one, rows of half a real row.
        assert_eq!(likely_width(&stream[..40 * 30], 40), Some(80));
    }

    #[test]
    fn a_raw_reader_given_twice_the_width_refuses_its_first_frame_naming_the_flag() {
        use crate::depth_source::{DepthError, DepthSource, RawDepthReader};
        let bytes: Vec<u8> = (0..8)
            .flat_map(|_| scene())
            .flat_map(u16::to_le_bytes)
            .collect();
        let mut right = RawDepthReader::new(&bytes[..], 80, 60).unwrap();
        assert!(right.next_frame().is_ok());
        assert!(
            right.next_frame().is_ok(),
            "checked once, on the first frame"
        );
        let mut wrong = RawDepthReader::new(&bytes[..], 160, 120).unwrap();
        let error = wrong.next_frame().unwrap_err();
        assert!(
            matches!(
                error,
                DepthError::SizeLooksWrong {
                    likely: (80, 240),
                    given: (160, 120)
                }
            ),
            "{error:?}"
        );
        assert!(error.to_string().contains("--depth-size"), "{error}");
    }

    #[test]
    fn a_featureless_or_empty_frame_gets_no_verdict() {
        let wall = vec![1800u16; 80 * 60];
        assert_eq!(likely_width(&wall, 160), None);
        let nothing = vec![0u16; 160 * 120];
        assert_eq!(likely_width(&nothing, 160), None);
    }
}
