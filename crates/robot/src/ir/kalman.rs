//! A 1-D Kalman filter per IR sensor (paper section 4.1: "a Kalman filter that mitigated the
//! effect of noise"). The paper gives no model; the decision here is the simplest that fits a
//! range that changes slowly next to the sensor noise: the state is the distance, constant
//! between readings up to a random walk of variance `q` per reading, and each reading is the
//! distance plus noise of variance `r`.
//!
//! A reading out of the sensor's range carries no distance, so the filter only predicts
//! through it (its variance grows, and the next real reading counts for more) and the output
//! for that cycle stays out of range: the filter never invents a distance.

use super::protocol::IrCounts;
use super::sharp::{IrRange, SharpCurve};

/// A scalar Kalman filter with a random-walk state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kalman1d {
    process_variance: f32,
    measurement_variance: f32,
    estimate: Option<(f32, f32)>,
}

impl Kalman1d {
    /// A filter whose state drifts by variance `process_variance` per step and whose
    /// measurements have noise of variance `measurement_variance` (both > 0, in the
    /// measurement's unit squared).
    pub fn new(process_variance: f32, measurement_variance: f32) -> Self {
        Self {
            process_variance,
            measurement_variance,
            estimate: None,
        }
    }

    /// Folds in measurement `z` and returns the new estimate. The first measurement sets the
    /// estimate with the measurement's own variance.
    pub fn update(&mut self, z: f32) -> f32 {
        let (x, p) = match self.estimate {
            None => (z, self.measurement_variance),
            Some((x, p)) => {
                let p = p + self.process_variance;
                let gain = p / (p + self.measurement_variance);
                (x + gain * (z - x), (1.0 - gain) * p)
            }
        };
        self.estimate = Some((x, p));
        x
    }

    /// A step with no measurement: the estimate stays, its variance grows by the process
    /// variance.
    pub fn predict(&mut self) {
        if let Some((x, p)) = self.estimate {
            self.estimate = Some((x, p + self.process_variance));
        }
    }

    /// The current estimate, once there has been a measurement.
    pub fn estimate(&self) -> Option<f32> {
        self.estimate.map(|(x, _)| x)
    }

    /// The variance of the current estimate (`None` before the first measurement).
    pub fn variance(&self) -> Option<f32> {
        self.estimate.map(|(_, p)| p)
    }

    /// Forgets the estimate.
    pub fn reset(&mut self) {
        self.estimate = None;
    }
}

/// Default measurement noise of a Sharp reading, m²: about 1 cm standard deviation.
pub const SHARP_MEASUREMENT_VARIANCE: f32 = 1.0e-4;

/// Default drift of the true range per 50 Hz reading, m²: at 0.25 m/s (the Forward action)
/// the range changes by 5 mm per reading.
pub const SHARP_PROCESS_VARIANCE: f32 = 2.5e-5;

/// The three IR sensors from counts to filtered ranges: the Sharp curve, then one
/// [`Kalman1d`] each.
#[derive(Debug, Clone, PartialEq)]
pub struct IrRangeFilter {
    curve: SharpCurve,
    /// Left, centre, right.
    filters: [Kalman1d; 3],
}

impl Default for IrRangeFilter {
    fn default() -> Self {
        Self::new(
            SharpCurve::default(),
            SHARP_PROCESS_VARIANCE,
            SHARP_MEASUREMENT_VARIANCE,
        )
    }
}

impl IrRangeFilter {
    /// Filters with `curve` and the given variances, in m².
    pub fn new(curve: SharpCurve, process_variance: f32, measurement_variance: f32) -> Self {
        Self {
            curve,
            filters: [Kalman1d::new(process_variance, measurement_variance); 3],
        }
    }

    /// Folds in one line's counts; returns `[left, centre, right]` (the order of
    /// [`RawSensors::ranges`](mdrl_core::RawSensors::ranges)), filtered where in range.
    pub fn update(&mut self, counts: IrCounts) -> [IrRange; 3] {
        let raw = counts.left_centre_right();
        core::array::from_fn(|i| match self.curve.counts_to_range(raw[i]) {
            IrRange::Metres(m) => IrRange::Metres(self.filters[i].update(m)),
            out_of_range => {
                self.filters[i].predict();
                out_of_range
            }
        })
    }

    /// The per-sensor filters, `[left, centre, right]`.
    pub fn filters(&self) -> &[Kalman1d; 3] {
        &self.filters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrl_core::Rng;

    #[test]
    fn converges_to_a_constant_under_noise_and_variance_shrinks() {
        let mut rng = Rng::new(7);
        let mut filter = Kalman1d::new(1e-6, 0.01);
        let truth = 0.42;
        let mut last_variance = f32::INFINITY;
        let mut raw_error = 0.0;
        for i in 0..500 {
            let z = truth + 0.1 * rng.normal();
            raw_error += (z - truth).abs();
            filter.update(z);
            let v = filter.variance().unwrap();
            assert!(v <= last_variance, "variance shrinks at step {i}");
            last_variance = v;
        }
        let estimate = filter.estimate().unwrap();
        assert!((estimate - truth).abs() < 0.02, "estimate {estimate}");
        assert!(last_variance < 0.01 / 20.0, "variance {last_variance}");
        assert!(raw_error / 500.0 > 0.05, "the measurements were noisy");
    }

    #[test]
    fn predict_widens_and_the_first_update_initialises() {
        let mut filter = Kalman1d::new(0.5, 1.0);
        assert_eq!(filter.estimate(), None);
        filter.predict();
        assert_eq!(filter.variance(), None);
        assert_eq!(filter.update(3.0), 3.0);
        assert_eq!(filter.variance(), Some(1.0));
        filter.predict();
        assert_eq!(filter.variance(), Some(1.5));
        // Gain (1.5 + 0.5) / (2 + 1) = 2/3.
        let x = filter.update(6.0);
        assert!((x - 5.0).abs() < 1e-6);
        filter.reset();
        assert_eq!(filter.estimate(), None);
    }

    #[test]
    fn ir_filter_orders_left_centre_right_and_passes_out_of_range_through() {
        let curve = SharpCurve::default();
        let mut filter = IrRangeFilter::default();
        let counts = IrCounts {
            right: curve.metres_to_counts(0.3),
            centre: 0,
            left: curve.metres_to_counts(0.6),
        };
        let mut out = filter.update(counts);
        for _ in 0..50 {
            out = filter.update(counts);
        }
        assert!((out[0].metres().unwrap() - 0.6).abs() < 0.02, "{out:?}");
        assert_eq!(out[1], IrRange::TooFar);
        assert!((out[2].metres().unwrap() - 0.3).abs() < 0.01, "{out:?}");
        assert_eq!(filter.filters()[1].estimate(), None);
    }
}
