//! Sensor noise models (SPEC section 2), seeded and switchable off.

use mdrl_core::normal;
use serde::{Deserialize, Serialize};

/// How noisy the simulated sensors are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Whether any noise is added; off gives exact readings, for tests and world authoring.
    pub enabled: bool,
    /// Kinect axial noise σ(z) = a + b · (z − z0)² metres (Nguyen, Izadi and Lovell, 2012):
    /// the constant a (0.0012).
    pub depth_sigma_base_m: f32,
    /// The quadratic coefficient b (0.0019 per metre).
    pub depth_sigma_quadratic: f32,
    /// The offset z0 (0.4 m).
    pub depth_sigma_offset_m: f32,
    /// Fraction of depth pixels that read 0 at random, as on a real structured-light sensor
    /// (0.005).
    pub depth_dropout: f32,
    /// σ of the Gaussian noise on each IR reading, metres (0.01).
    pub range_sigma_m: f32,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            depth_sigma_base_m: 0.0012,
            depth_sigma_quadratic: 0.0019,
            depth_sigma_offset_m: 0.4,
            depth_dropout: 0.005,
            range_sigma_m: 0.01,
        }
    }
}

impl NoiseConfig {
    /// No noise at all.
    pub fn off() -> Self {
        Self {
            enabled: false,
            ..Self::default()
        }
    }

    /// Checks that every field can work.
    pub fn validate(&self) -> Result<(), mdrl_core::ConfigError> {
        use mdrl_core::ConfigError;
        for (field, v) in [
            ("depth_sigma_base_m", self.depth_sigma_base_m),
            ("depth_sigma_quadratic", self.depth_sigma_quadratic),
            ("depth_sigma_offset_m", self.depth_sigma_offset_m),
            ("range_sigma_m", self.range_sigma_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::new(
                    field,
                    format!("must be a number ≥ 0, got {v}"),
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.depth_dropout) {
            return Err(ConfigError::new(
                "depth_dropout",
                format!("must be a fraction in [0, 1], got {}", self.depth_dropout),
            ));
        }
        Ok(())
    }

    /// A true z-depth with axial noise and dropout applied, from 64 random bits: the high bits
    /// make the Gaussian, the low 16 decide dropout. Returns 0 for a dropped pixel.
    #[inline]
    pub(crate) fn noisy_depth(&self, z: f32, bits: u64) -> f32 {
        if ((bits & 0xFFFF) as f32) < self.depth_dropout * 65536.0 {
            return 0.0;
        }
        let dz = z - self.depth_sigma_offset_m;
        let sigma = self.depth_sigma_base_m + self.depth_sigma_quadratic * dz * dz;
        z + sigma * normal::from_bits(bits)
    }
}
