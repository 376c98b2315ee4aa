//! Fast, portable standard normal samples for sensor noise.
//!
//! The depth camera draws one Gaussian per pixel, 4,800 a frame, so Box–Muller's log and
//! cosine per sample would cost more than the ray casting. Instead one 64-bit draw picks a
//! point on a table of the inverse normal CDF and interpolates linearly. The table is built
//! once with `libm`'s `erf`, so it is bit-identical on every target. Samples reach ±3.84σ.

use std::sync::OnceLock;

const TABLE_BITS: u32 = 12;
const TABLE_SIZE: usize = 1 << TABLE_BITS;

fn standard_normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + libm::erf(x / core::f64::consts::SQRT_2))
}

/// The x with Φ(x) = p, by bisection: slow but exact to f32 precision, and it runs once.
fn inverse_cdf(p: f64) -> f64 {
    let (mut lo, mut hi) = (-10.0_f64, 10.0_f64);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if standard_normal_cdf(mid) < p {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

fn table() -> &'static [f32; TABLE_SIZE + 1] {
    static TABLE: OnceLock<Box<[f32; TABLE_SIZE + 1]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut table = Box::new([0.0f32; TABLE_SIZE + 1]);
        // Knots at p = i / N; the two end knots, Φ⁻¹(0) and Φ⁻¹(1), are infinite, so they sit
        // at the quantile a quarter of a cell in, which keeps the variance at 0.9998 (checked by a test).
        let n = TABLE_SIZE as f64;
        for (i, knot) in table.iter_mut().enumerate() {
            let p = (i as f64 / n).clamp(0.25 / n, 1.0 - 0.25 / n);
            *knot = inverse_cdf(p) as f32;
        }
        // Exact antisymmetry, so the mean is 0 by construction.
        for i in 0..=TABLE_SIZE / 2 {
            let v = 0.5 * (table[TABLE_SIZE - i] - table[i]);
            table[i] = -v;
            table[TABLE_SIZE - i] = v;
        }
        table
    })
}

/// A standard normal sample from 64 random bits (12 pick the cell, 24 the point in it).
#[inline]
pub fn from_bits(bits: u64) -> f32 {
    let table = table();
    let cell = (bits >> (64 - TABLE_BITS)) as usize;
    let frac = ((bits >> (64 - TABLE_BITS - 24)) & 0xFF_FFFF) as f32 * (1.0 / (1u32 << 24) as f32);
    let (a, b) = (table[cell], table[cell + 1]);
    a + (b - a) * frac
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn samples_have_mean_zero_and_unit_variance() {
        let mut rng = Rng::new(9);
        let n = 200_000;
        let samples: Vec<f64> = (0..n).map(|_| f64::from(rng.normal())).collect();
        let mean = samples.iter().sum::<f64>() / n as f64;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
        let within_one = samples.iter().filter(|x| x.abs() < 1.0).count() as f64 / n as f64;
        assert!(
            (within_one - 0.6827).abs() < 0.01,
            "P(|x| < 1) = {within_one}"
        );
    }

    #[test]
    fn the_interpolated_distribution_has_variance_one_exactly_enough() {
        // Each cell is hit with probability 1/N and spreads uniformly between its knots a and
        // b, so E[x²] = Σ (a² + ab + b²) / 3N: the sampler's variance, without sampling error.
        let t = table();
        let variance: f64 = t
            .windows(2)
            .map(|w| {
                let (a, b) = (f64::from(w[0]), f64::from(w[1]));
                (a * a + a * b + b * b) / 3.0
            })
            .sum::<f64>()
            / TABLE_SIZE as f64;
        assert!((variance - 1.0).abs() < 5e-4, "variance {variance}");
    }

    #[test]
    fn table_is_monotone_and_centred() {
        let t = table();
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(t[TABLE_SIZE / 2], 0.0);
        assert!(
            (t[TABLE_SIZE] - 3.8).abs() < 0.2,
            "end knot {}",
            t[TABLE_SIZE]
        );
    }
}
