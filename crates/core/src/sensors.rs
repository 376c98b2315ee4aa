//! What a body's sensors deliver each control period (SPEC section 2), before fusion.

use crate::frame::FRAME_LEN;

/// Index of the left range sensor (+30°) in [`RawSensors::ranges`].
pub const RANGE_LEFT: usize = 0;
/// Index of the centre range sensor (0°) in [`RawSensors::ranges`].
pub const RANGE_CENTRE: usize = 1;
/// Index of the right range sensor (−30°) in [`RawSensors::ranges`].
pub const RANGE_RIGHT: usize = 2;

/// One reading of the depth camera and the three IR range sensors.
///
/// The ranges are ordered left, centre, right, the same order as the image's column bands
/// (column 0 is the left edge), so fusion can pair band `i` with sensor `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct RawSensors {
    /// 80×60 z-depth in metres, row-major, row 0 at the top, column 0 at the left (+y) edge;
    /// 0 where the camera has no reading (nearer than 0.5 m, beyond 5 m, or dropped).
    pub depth: Vec<f32>,
    /// Range readings in metres, `[left, centre, right]`, each within `[0, max_range]`.
    pub ranges: [f32; 3],
    /// The Kobuki's three bumpers, `[left, centre, right]`: pressed while something touches
    /// the front half of the body on that side. The range sensors (±30°) and the camera (±29°)
    /// cannot see a contact at the body's side, yet it blocks a forward move; the bumpers are
    /// the only sensor that can. Fusion uses them only when asked ([`crate::FusionConfig`]).
    pub bumpers: [bool; 3],
}

impl RawSensors {
    /// Readings with no depth anywhere, the given ranges and no bumper pressed.
    pub fn blank(ranges: [f32; 3]) -> Self {
        Self {
            depth: vec![0.0; FRAME_LEN],
            ranges,
            bumpers: [false; 3],
        }
    }
}
