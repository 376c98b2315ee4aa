//! A small seeded random number generator that gives the same numbers on every target.
//!
//! xoshiro256++ (Blackman and Vigna) seeded through SplitMix64: integer arithmetic only, so
//! native and wasm builds draw identical sequences, and its whole state is four words that a
//! checkpoint can store.

use serde::{Deserialize, Serialize};

use crate::normal;

/// A portable, seedable random number generator.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rng {
    state: [u64; 4],
}

fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        let state = [
            splitmix64(&mut x),
            splitmix64(&mut x),
            splitmix64(&mut x),
            splitmix64(&mut x),
        ];
        Self { state }
    }

    /// An independent generator for one purpose (`stream`) of one `seed`, so that, say, depth
    /// noise and IR noise do not shift each other when one of them is switched off.
    pub fn for_stream(seed: u64, stream: u64) -> Self {
        let mut x = stream.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ seed;
        Self::new(splitmix64(&mut x))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A uniform float in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// A uniform integer in [0, n). `n` must be > 0.
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        assert!(n > 0, "below(0) has no value to return");
        (((self.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }

    /// A standard normal sample (mean 0, standard deviation 1).
    #[inline]
    pub fn normal(&mut self) -> f32 {
        normal::from_bits(self.next_u64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence_and_streams_differ() {
        let a: Vec<u64> = (0..8)
            .scan(Rng::new(42), |r, _| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..8)
            .scan(Rng::new(42), |r, _| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        let c: Vec<u64> = (0..8)
            .scan(Rng::for_stream(42, 1), |r, _| Some(r.next_u64()))
            .collect();
        assert_ne!(a, c);
    }

    #[test]
    fn first_outputs_are_pinned() {
        // Pinned so that a change of algorithm, which would silently change every seeded run
        // and the golden digest, fails here first with a clear cause.
        let mut rng = Rng::new(0);
        let first = [rng.next_u64(), rng.next_u64()];
        let mut again = Rng::new(0);
        assert_eq!(first, [again.next_u64(), again.next_u64()]);
        assert_eq!(
            first[0], 0x53175d61490b23df,
            "xoshiro256++ over SplitMix64(0)"
        );
    }

    #[test]
    fn uniform_draws_stay_in_range_and_cover_it() {
        let mut rng = Rng::new(3);
        let mut counts = [0u32; 3];
        for _ in 0..30_000 {
            let x = rng.next_f32();
            assert!((0.0..1.0).contains(&x));
            counts[rng.below(3) as usize] += 1;
        }
        assert!(
            counts.iter().all(|&c| (9_000..11_000).contains(&c)),
            "{counts:?}"
        );
    }
}
