//! Sensor fusion: paper Algorithm 1, SENSOR_FUSION (SPEC section 3).
//!
//! The depth camera is blind nearer than 0.5 m, exactly where obstacles matter most. Each IR
//! sensor covers one column band of the image; when it reads under the threshold, its whole
//! band takes that reading. Nothing else is touched: no filtering, no normalisation beyond the
//! byte encoding.
//!
//! Our extensions, off in the paper's presets: with [`FusionConfig::bumpers`], a pressed bumper
//! is a range of 0 on its side, so it replaces its band the same way; with
//! [`FusionConfig::no_reading_as_far`], a camera pixel with no reading is written as the
//! farthest depth instead of 0, so that open space and contact do not look alike; with
//! [`FusionConfig::clearance_radius_m`], each column shows how far the body could drive along
//! it where that is nearer than the depth (`crate::clearance`).

use crate::clearance::column_clearance;
use crate::config::FusionConfig;
use crate::frame::{FRAME_HEIGHT, FRAME_WIDTH, Frame, encode_depth};
use crate::sensors::RawSensors;

/// Fuses one reading into a frame. Band `i` (left, centre, right) pairs with `ranges[i]`.
///
/// `config` must have passed [`FusionConfig::validate`]; the depth must hold 80×60 values.
pub fn fuse(sensors: &RawSensors, config: &FusionConfig) -> Frame {
    let mut frame = Frame::zeros();
    fuse_into(sensors, config, &mut frame);
    frame
}

/// [`fuse`] into an existing frame, for loops that reuse one buffer.
pub fn fuse_into(sensors: &RawSensors, config: &FusionConfig, frame: &mut Frame) {
    assert_eq!(
        sensors.depth.len(),
        FRAME_WIDTH * FRAME_HEIGHT,
        "depth must be 80×60"
    );
    let pixels = frame.as_bytes_mut();
    let no_reading = if config.no_reading_as_far { u8::MAX } else { 0 };
    let encode = |depth: f32| match encode_depth(depth) {
        0 => no_reading,
        byte => byte,
    };
    if config.clearance_radius_m > 0.0 {
        // Each column shows the nearer of its depth and its clearance; a pixel with no
        // reading shows the clearance where there is one.
        let clearance = column_clearance(sensors, config.clearance_radius_m);
        for (row_out, row_depth) in pixels
            .chunks_exact_mut(FRAME_WIDTH)
            .zip(sensors.depth.chunks_exact(FRAME_WIDTH))
        {
            for ((out, &depth), &clear) in row_out.iter_mut().zip(row_depth).zip(&clearance) {
                *out = encode(if depth > 0.0 { depth.min(clear) } else { clear });
            }
        }
    } else {
        for (out, &depth) in pixels.iter_mut().zip(&sensors.depth) {
            *out = encode(depth);
        }
    }
    let mut band_start = 0;
    for (band, &width) in config.band_columns.iter().enumerate() {
        let range = sensors.ranges[band];
        let written = if config.bumpers && sensors.bumpers[band] {
            Some(0.0)
        } else {
            (range < config.threshold_m).then_some(range)
        };
        if let Some(range) = written {
            let value = encode_depth(range);
            for row in pixels.chunks_exact_mut(FRAME_WIDTH) {
                row[band_start..band_start + width].fill(value);
            }
        }
        band_start += width;
    }
}

/// Whether `frame` shows a contact: a band (left, centre, right) whose every pixel is 0 (below
/// the rows of the visit and frontier bands, [`FusionConfig::overlay_rows`]), which is what a pressed bumper writes
/// with [`FusionConfig::bumpers`]. With
/// [`FusionConfig::no_reading_as_far`] the camera never writes 0, and an IR reading writes 0
/// only at contact too, so the answer is the bumpers'. `pixels` is the frame's 4,800 values in
/// any encoding where 0 stays 0 (bytes, or bytes / 255 as a state holds them).
pub fn shows_contact<T: Copy + PartialEq + Default>(pixels: &[T], config: &FusionConfig) -> bool {
    let zero = T::default();
    let mut band_start = 0;
    config.band_columns.iter().any(|&width| {
        let band = band_start..band_start + width;
        band_start += width;
        width > 0
            && pixels
                .chunks_exact(FRAME_WIDTH)
                .skip(config.overlay_rows())
                .all(|row| row[band.clone()].iter().all(|&p| p == zero))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FRAME_LEN;

    fn gradient_depth() -> Vec<f32> {
        (0..FRAME_LEN)
            .map(|i| 0.6 + (i % 97) as f32 * 0.04)
            .collect()
    }

    #[test]
    fn far_ranges_leave_the_depth_image_as_it_is() {
        let sensors = RawSensors {
            depth: gradient_depth(),
            ranges: [1.0, 0.5, 2.0],
            bumpers: [false; 3],
        };
        let frame = fuse(&sensors, &FusionConfig::default());
        for (i, &depth) in sensors.depth.iter().enumerate() {
            assert_eq!(
                frame.as_bytes()[i],
                encode_depth(depth),
                "pixel {i} must be the camera's"
            );
        }
    }

    #[test]
    fn a_near_range_replaces_exactly_its_band() {
        let config = FusionConfig::default();
        for (band, (start, end)) in [(0, 27), (27, 53), (53, 80)].into_iter().enumerate() {
            let mut ranges = [1.5; 3];
            ranges[band] = 0.3;
            let sensors = RawSensors {
                depth: gradient_depth(),
                ranges,
                bumpers: [false; 3],
            };
            let frame = fuse(&sensors, &config);
            for row in 0..FRAME_HEIGHT {
                for col in 0..FRAME_WIDTH {
                    let expected = if (start..end).contains(&col) {
                        encode_depth(0.3)
                    } else {
                        encode_depth(sensors.depth[row * FRAME_WIDTH + col])
                    };
                    assert_eq!(
                        frame.get(row, col),
                        expected,
                        "band {band}, row {row}, col {col}"
                    );
                }
            }
        }
    }

    #[test]
    fn all_three_bands_can_be_replaced_at_once() {
        let sensors = RawSensors {
            depth: vec![0.0; FRAME_LEN],
            ranges: [0.1, 0.2, 0.45],
            bumpers: [false; 3],
        };
        let frame = fuse(&sensors, &FusionConfig::default());
        assert_eq!(frame.get(59, 0), encode_depth(0.1));
        assert_eq!(frame.get(0, 26), encode_depth(0.1));
        assert_eq!(frame.get(30, 27), encode_depth(0.2));
        assert_eq!(frame.get(30, 52), encode_depth(0.2));
        assert_eq!(frame.get(10, 53), encode_depth(0.45));
        assert_eq!(frame.get(10, 79), encode_depth(0.45));
    }

    #[test]
    fn no_reading_is_written_as_far_only_when_asked_and_near_ranges_still_win() {
        // Half the pixels have no reading (beyond 5 m, or nearer than the camera sees).
        let depth: Vec<f32> = (0..FRAME_LEN)
            .map(|i| if i % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        let sensors = RawSensors {
            depth,
            ranges: [0.3, 1.5, 1.5],
            bumpers: [false, false, true],
        };
        let config = FusionConfig {
            no_reading_as_far: true,
            bumpers: true,
            ..FusionConfig::default()
        };
        let paper = fuse(&sensors, &FusionConfig::default());
        let far = fuse(&sensors, &config);
        // The centre band is the camera's: 0 in the paper's encoding, 255 with the option.
        assert_eq!(
            (paper.get(10, 30), paper.get(10, 31)),
            (0, encode_depth(2.0))
        );
        assert_eq!((far.get(10, 30), far.get(10, 31)), (255, encode_depth(2.0)));
        // The left IR reads near and the right bumper is pressed: their bands are theirs.
        assert!((0..27).all(|c| far.get(20, c) == encode_depth(0.3)));
        assert!((53..80).all(|c| far.get(20, c) == 0));
    }

    #[test]
    fn a_contact_shows_exactly_when_a_bumper_is_pressed() {
        let config = FusionConfig {
            no_reading_as_far: true,
            bumpers: true,
            ..FusionConfig::default()
        };
        // Nothing in the camera's range at all, and the IR sensors read near but not 0.
        let blind = |bumpers| RawSensors {
            depth: vec![0.0; FRAME_LEN],
            ranges: [0.05, 0.2, 0.4],
            bumpers,
        };
        assert!(!shows_contact(
            fuse(&blind([false; 3]), &config).as_bytes(),
            &config
        ));
        for band in 0..3 {
            let mut bumpers = [false; 3];
            bumpers[band] = true;
            let frame = fuse(&blind(bumpers), &config);
            assert!(shows_contact(frame.as_bytes(), &config), "bumper {band}");
            // The same in a state's encoding, bytes / 255.
            let values: Vec<f32> = frame
                .as_bytes()
                .iter()
                .map(|&b| f32::from(b) / 255.0)
                .collect();
            assert!(shows_contact(&values, &config), "bumper {band}, as a state");
        }
        // One pixel of the band that is not 0 is no contact.
        let mut sensors = blind([true, false, false]);
        sensors.bumpers = [false; 3];
        sensors.ranges = [1.0; 3];
        sensors.depth = vec![2.0; FRAME_LEN];
        let mut bytes = fuse(&sensors, &config).as_bytes().to_vec();
        for row in bytes.chunks_exact_mut(FRAME_WIDTH) {
            row[..27].fill(0);
        }
        bytes[59 * FRAME_WIDTH + 26] = 1;
        assert!(!shows_contact(&bytes, &config));

        // The visit band's rows are not depth: a contact shows below them whatever they hold.
        let banded = FusionConfig {
            visit_rows: 8,
            ..config.clone()
        };
        let mut bytes = fuse(&blind([true, false, false]), &banded)
            .as_bytes()
            .to_vec();
        bytes[..8 * FRAME_WIDTH].fill(200);
        assert!(shows_contact(&bytes, &banded));
        assert!(
            !shows_contact(&bytes, &config),
            "without the band they count"
        );
    }

    #[test]
    fn a_pressed_bumper_writes_a_zero_range_into_its_band_only_when_asked() {
        let paper = FusionConfig::default();
        let with_bumpers = FusionConfig {
            bumpers: true,
            ..FusionConfig::default()
        };
        for (band, (start, end)) in [(0, 27), (27, 53), (53, 80)].into_iter().enumerate() {
            let mut bumpers = [false; 3];
            bumpers[band] = true;
            // The band's own range sensor reads near, so the bumper must win over it.
            let mut ranges = [1.5; 3];
            ranges[band] = 0.3;
            let sensors = RawSensors {
                depth: gradient_depth(),
                ranges,
                bumpers,
            };
            let as_paper = fuse(&sensors, &paper);
            let fused = fuse(&sensors, &with_bumpers);
            for row in 0..FRAME_HEIGHT {
                for col in 0..FRAME_WIDTH {
                    let camera = encode_depth(sensors.depth[row * FRAME_WIDTH + col]);
                    let inside = (start..end).contains(&col);
                    let paper_expected = if inside { encode_depth(0.3) } else { camera };
                    let expected = if inside { 0 } else { camera };
                    assert_eq!(as_paper.get(row, col), paper_expected, "paper, band {band}");
                    assert_eq!(fused.get(row, col), expected, "bumpers, band {band}");
                }
            }
        }
    }
}
