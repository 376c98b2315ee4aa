//! The Sharp GP2Y0A21YK's output curve: ADC counts → volts → metres, and back for an emulator
//! (KOBUKI.md; the paper's range sensors, section 4.1 and Figure 12b).
//!
//! The sensor's output voltage is close to linear in `1 / (L + 0.42 cm)` over its useful range
//! of 10 to 80 cm (the datasheet's own plot of output against inverse distance):
//! `V = k / (L + 0.42) + c`. The default constants fit the datasheet's typical curve, 2.3 V at
//! 10 cm and 0.4 V at 80 cm; each sensor differs a little, so the constants are public and a
//! calibrated robot can set its own.
//!
//! Outside 10 to 80 cm the reading means nothing: nearer than about 7 cm the output falls
//! again (a near object reads as far), farther the curve is flat under the noise. Such a
//! reading is [`IrRange::TooNear`] or [`IrRange::TooFar`], never a made-up distance.

/// What one sensor reading says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IrRange {
    /// A distance within the useful range, metres from the sensor's face.
    Metres(f32),
    /// Nearer than the useful range (or a voltage the curve never reaches).
    TooNear,
    /// Farther than the useful range, or nothing in front.
    TooFar,
}

impl IrRange {
    /// The distance, if the reading is in range.
    pub fn metres(self) -> Option<f32> {
        match self {
            IrRange::Metres(m) => Some(m),
            _ => None,
        }
    }

    /// The distance, or `too_near` / `too_far` for an out-of-range reading: what a body hands
    /// the fusion, which wants a number per sensor (e.g. `too_far` = the range sensors' max
    /// range, 2.0 m, so fusion leaves the band alone; `too_near` = 0, so it replaces it).
    pub fn metres_or(self, too_near: f32, too_far: f32) -> f32 {
        match self {
            IrRange::Metres(m) => m,
            IrRange::TooNear => too_near,
            IrRange::TooFar => too_far,
        }
    }
}

/// The constants of the curve and of the ADC that reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharpCurve {
    /// ADC reference voltage, volts (an Arduino Mega on USB: 5.0).
    pub adc_reference_v: f32,
    /// ADC steps (10 bits: 1024); volts = counts · reference / steps.
    pub adc_steps: f32,
    /// The curve's slope `k`, volt-centimetres.
    pub k_v_cm: f32,
    /// The distance offset in `1 / (L + offset)`, centimetres (datasheet: 0.42).
    pub offset_cm: f32,
    /// The voltage the curve tends to far away, volts.
    pub floor_v: f32,
    /// Nearest useful distance, metres.
    pub min_m: f32,
    /// Farthest useful distance, metres.
    pub max_m: f32,
}

impl Default for SharpCurve {
    fn default() -> Self {
        Self::GP2Y0A21YK
    }
}

impl SharpCurve {
    /// The typical GP2Y0A21YK on a 5 V, 10-bit ADC: k and the floor solve 2.3 V at 10 cm and
    /// 0.4 V at 80 cm (1.9 V apart, the datasheet's typical difference).
    pub const GP2Y0A21YK: SharpCurve = SharpCurve {
        adc_reference_v: 5.0,
        adc_steps: 1024.0,
        k_v_cm: 22.745,
        offset_cm: 0.42,
        floor_v: 0.1172,
        min_m: 0.10,
        max_m: 0.80,
    };

    /// Volts at the ADC input for `counts`.
    pub fn counts_to_volts(&self, counts: u16) -> f32 {
        counts as f32 * self.adc_reference_v / self.adc_steps
    }

    /// The reading a voltage means.
    pub fn volts_to_range(&self, volts: f32) -> IrRange {
        if !volts.is_finite() || volts <= self.floor_v {
            return IrRange::TooFar;
        }
        let metres = (self.k_v_cm / (volts - self.floor_v) - self.offset_cm) / 100.0;
        if metres < self.min_m {
            IrRange::TooNear
        } else if metres > self.max_m {
            IrRange::TooFar
        } else {
            IrRange::Metres(metres)
        }
    }

    /// The reading `counts` means.
    pub fn counts_to_range(&self, counts: u16) -> IrRange {
        self.volts_to_range(self.counts_to_volts(counts))
    }

    /// The voltage the curve gives at `metres` (for an emulator). The curve is used at every
    /// distance: the fold below 7 cm is not modelled, so very near objects read too near.
    /// Nothing in front (infinite or NaN distance) gives the floor voltage.
    pub fn metres_to_volts(&self, metres: f32) -> f32 {
        if metres.is_nan() || metres == f32::INFINITY {
            return self.floor_v;
        }
        let cm = (metres * 100.0).max(0.0);
        self.k_v_cm / (cm + self.offset_cm) + self.floor_v
    }

    /// The ADC counts the curve gives at `metres` (for an emulator), rounded and clamped to
    /// the ADC's range.
    pub fn metres_to_counts(&self, metres: f32) -> u16 {
        let counts = self.metres_to_volts(metres) * self.adc_steps / self.adc_reference_v;
        counts.round().clamp(0.0, self.adc_steps - 1.0) as u16
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curve_passes_through_the_datasheet_points() {
        let c = SharpCurve::GP2Y0A21YK;
        assert!((c.metres_to_volts(0.10) - 2.3).abs() < 0.01);
        assert!((c.metres_to_volts(0.80) - 0.4).abs() < 0.01);
        // Mid-range against the datasheet's typical plot (about 1.3 V at 20 cm, 0.9 V at
        // 30 cm): within a tenth of a volt.
        assert!((c.metres_to_volts(0.20) - 1.3).abs() < 0.1);
        assert!((c.metres_to_volts(0.30) - 0.9).abs() < 0.1);
    }

    #[test]
    fn counts_to_metres_inverts_metres_to_counts_within_one_count() {
        let c = SharpCurve::default();
        for cm in 10..=80 {
            let m = cm as f32 / 100.0;
            let counts = c.metres_to_counts(m);
            let back = c.counts_to_range(counts);
            // One count is 4.9 mV: about 2 mm at 10 cm and 2.7 cm at 80 cm.
            let tolerance = 0.0005 + 0.045 * m * m;
            match back {
                IrRange::Metres(b) => assert!((b - m).abs() < tolerance, "{m} m → {b} m"),
                other if cm == 10 || cm == 80 => {
                    let edge = if cm == 10 {
                        IrRange::TooNear
                    } else {
                        IrRange::TooFar
                    };
                    assert_eq!(other, edge, "rounding at the edge may fall just outside")
                }
                other => panic!("{m} m read as {other:?}"),
            }
        }
    }

    #[test]
    fn readings_outside_the_useful_range_are_not_distances() {
        let c = SharpCurve::default();
        assert_eq!(c.counts_to_range(0), IrRange::TooFar);
        assert_eq!(
            c.counts_to_range(20),
            IrRange::TooFar,
            "below the floor voltage"
        );
        assert_eq!(c.counts_to_range(c.metres_to_counts(1.5)), IrRange::TooFar);
        assert_eq!(
            c.counts_to_range(c.metres_to_counts(0.05)),
            IrRange::TooNear
        );
        assert_eq!(c.counts_to_range(1023), IrRange::TooNear);
        assert_eq!(c.volts_to_range(f32::NAN), IrRange::TooFar);
        assert_eq!(c.metres_to_counts(f32::INFINITY), 24);
        assert_eq!(c.metres_to_counts(0.0), 1023);
        assert_eq!(IrRange::TooFar.metres_or(0.0, 2.0), 2.0);
        assert_eq!(IrRange::TooNear.metres_or(0.0, 2.0), 0.0);
        assert_eq!(IrRange::Metres(0.3).metres(), Some(0.3));
    }
}
