//! The fused frame: 80×60 bytes (SPEC section 3 encoding). Bytes, not floats, because the
//! replay memory stores every frame once and 4,800 bytes a frame is what keeps 50,000
//! transitions under a third of a gigabyte (SPEC section 6).

/// Image width in pixels (columns).
pub const FRAME_WIDTH: usize = 80;
/// Image height in pixels (rows).
pub const FRAME_HEIGHT: usize = 60;
/// Pixels in one frame.
pub const FRAME_LEN: usize = FRAME_WIDTH * FRAME_HEIGHT;
/// The depth that encodes as 255 (SPEC section 3, decided).
pub const ENCODING_MAX_DEPTH_M: f32 = 5.0;

/// Encodes a depth in metres as `round(255 · depth / 5 m)`, 0 for no reading (0, negative or
/// not finite). Depths beyond 5 m saturate at 255.
#[inline]
pub fn encode_depth(depth_m: f32) -> u8 {
    // 255 / 5 = 51 exactly; `+ 0.5` then a saturating cast rounds half up, which equals
    // `round` for the non-negative values that reach it, without a libm call per pixel.
    if depth_m > 0.0 && depth_m.is_finite() {
        (depth_m * (255.0 / ENCODING_MAX_DEPTH_M) + 0.5) as u8
    } else {
        0
    }
}

/// One fused 80×60 image, one byte per pixel, row-major, row 0 at the top.
#[derive(Clone, PartialEq, Eq)]
pub struct Frame(Box<[u8; FRAME_LEN]>);

impl Frame {
    /// A frame with no reading anywhere.
    pub fn zeros() -> Self {
        Self(Box::new([0; FRAME_LEN]))
    }

    /// A frame from exactly [`FRAME_LEN`] bytes; `None` for any other length.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        let array: [u8; FRAME_LEN] = bytes.try_into().ok()?;
        Some(Self(Box::new(array)))
    }

    /// The pixels, row-major.
    pub fn as_bytes(&self) -> &[u8; FRAME_LEN] {
        &self.0
    }

    /// The pixels, row-major, for writing.
    pub fn as_bytes_mut(&mut self) -> &mut [u8; FRAME_LEN] {
        &mut self.0
    }

    /// The pixel at `row`, `col`.
    pub fn get(&self, row: usize, col: usize) -> u8 {
        self.0[row * FRAME_WIDTH + col]
    }

    /// The depth in metres a pixel stands for (0 for no reading).
    pub fn depth_m(&self, row: usize, col: usize) -> f32 {
        f32::from(self.get(row, col)) * (ENCODING_MAX_DEPTH_M / 255.0)
    }
}

impl core::fmt::Debug for Frame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let nonzero = self.0.iter().filter(|&&p| p != 0).count();
        write!(
            f,
            "Frame {{ {FRAME_WIDTH}x{FRAME_HEIGHT}, {nonzero} pixels with a reading }}"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_follows_spec_formula() {
        assert_eq!(encode_depth(0.0), 0, "no reading stays 0");
        assert_eq!(encode_depth(-1.0), 0);
        assert_eq!(encode_depth(f32::NAN), 0);
        assert_eq!(encode_depth(5.0), 255);
        assert_eq!(encode_depth(9.0), 255, "beyond 5 m saturates");
        assert_eq!(encode_depth(2.0), 102, "255 * 2 / 5 = 102");
        assert_eq!(encode_depth(0.5), 26, "255 * 0.5 / 5 = 25.5 rounds to 26");
        assert_eq!(encode_depth(1.0 / 51.0 * 10.4), 10);
    }

    #[test]
    fn frame_round_trips_through_bytes() {
        let bytes: Vec<u8> = (0..FRAME_LEN).map(|i| (i % 251) as u8).collect();
        let frame = Frame::from_bytes(&bytes).expect("exact length");
        assert_eq!(&frame.as_bytes()[..], &bytes[..]);
        assert_eq!(frame.get(1, 0), bytes[FRAME_WIDTH]);
        assert!(
            Frame::from_bytes(&bytes[1..]).is_none(),
            "a short buffer is refused"
        );
    }
}
