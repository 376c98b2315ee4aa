//! Prioritised replay (Schaul et al. 2016, proportional variant; our extension, off in every
//! preset; docs/DECISIONS.md, "Prioritised replay"): transition i is drawn with probability
//! P(i) = p_i^α / Σ_k p_k^α, where p_i is the size of its last TD error, and its update is
//! weighted by w_i = (N · P(i))^−β / max_j w_j to undo the bias that drawing favourites brings.
//!
//! Why here: the robot covers its one training room many times over, so most of a replay of
//! 50,000 transitions repeats driving along floor it has seen, and the transitions that enter
//! new floor (the novelty bonus's) are few. Uniform draws give them a batch place now and
//! then; their TD errors are the large ones, and proportional draws give them more.
//!
//! The priorities sit beside the replay, in its slots (transition k at `k % capacity`), in a
//! sum tree: a draw and a change each take log₂ N steps. Every inner node is the sum of its two
//! children, recomputed (not adjusted by a difference) whenever a leaf changes, so the tree is
//! a function of its leaves alone and a checkpoint that stores the leaves restores it exactly.

use mdrl_core::Rng;

use crate::replay::Replay;

/// Added to every TD error before it is raised to α, so that no stored move is never drawn
/// again because its error came out 0 once (Schaul et al. 2016, eq. 1's ε).
pub const PRIORITY_FLOOR: f64 = 1e-6;

/// The priorities of a replay's transitions, and the draws they weigh.
#[derive(Debug, Clone, PartialEq)]
pub struct Priorities {
    capacity: usize,
    /// α: 0 draws uniformly, 1 in proportion to the TD error.
    alpha: f64,
    /// A binary tree in an array: node 1 the root, node i's children 2i and 2i + 1, leaf for
    /// slot s at `leaves + s`; nodes past the capacity's leaves stay 0.
    tree: Vec<f64>,
    leaves: usize,
    /// The largest p^α given so far, which a new transition gets, so that it is drawn at least
    /// once soon (Schaul et al. 2016, Algorithm 1, line 6).
    max_priority: f64,
}

/// The transitions a prioritised draw chose and their importance weights.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Draw {
    /// Absolute transition indices, one per batch row.
    pub indices: Vec<u64>,
    /// w_i = (N · P(i))^−β / max_j w_j over the batch, in (0, 1].
    pub weights: Vec<f32>,
}

impl Priorities {
    /// Priorities for a replay of `capacity` transitions, drawn with exponent `alpha`.
    pub fn new(capacity: usize, alpha: f32) -> Self {
        let leaves = capacity.next_power_of_two();
        Self {
            capacity,
            alpha: f64::from(alpha),
            tree: vec![0.0; 2 * leaves],
            leaves,
            max_priority: 1.0,
        }
    }

    /// The sum of every stored transition's p^α.
    pub fn total(&self) -> f64 {
        self.tree[1]
    }

    /// Transition `k`'s p^α (0 for a break, or a slot never written).
    pub fn priority(&self, k: u64) -> f64 {
        self.tree[self.leaves + self.slot(k)]
    }

    fn slot(&self, k: u64) -> usize {
        (k % self.capacity as u64) as usize
    }

    fn set(&mut self, k: u64, value: f64) {
        let mut node = self.leaves + self.slot(k);
        self.tree[node] = value;
        while node > 1 {
            node /= 2;
            self.tree[node] = self.tree[2 * node] + self.tree[2 * node + 1];
        }
    }

    /// Gives the replay's newest transition its first priority: the largest so far, or 0 for
    /// a break ([`Replay::push_break`]), which is no move and is never drawn. Call after each
    /// push; the slot's old transition has just fallen out with its priority.
    pub fn on_push(&mut self, replay: &Replay) {
        let k = replay.transitions() - 1;
        let value = if replay.is_break(k) {
            0.0
        } else {
            self.max_priority
        };
        self.set(k, value);
    }

    /// Sets each drawn transition's priority from its new TD error, (|δ| + ε)^α.
    pub fn update(&mut self, indices: &[u64], td_errors: &[f32]) {
        assert_eq!(
            indices.len(),
            td_errors.len(),
            "one error per drawn transition"
        );
        for (&k, &error) in indices.iter().zip(td_errors) {
            let value = (f64::from(error.abs()) + PRIORITY_FLOOR).powf(self.alpha);
            // A NaN error (a diverged network) must not poison the sums: keep the old value.
            if value.is_finite() {
                self.max_priority = self.max_priority.max(value);
                self.set(k, value);
            }
        }
    }

    /// The slot whose share of the total holds `mass` (0 ≤ mass < total): a walk from the root
    /// that never enters a subtree of sum 0, so it ends on a drawable transition even where
    /// rounding leaves `mass` at or past the total.
    fn find(&self, mut mass: f64) -> usize {
        let mut node = 1;
        while node < self.leaves {
            let (left, right) = (self.tree[2 * node], self.tree[2 * node + 1]);
            if mass < left || right <= 0.0 {
                node *= 2;
            } else {
                mass -= left;
                node = 2 * node + 1;
            }
        }
        node - self.leaves
    }

    /// Draws `size` transitions of `replay`, stratified: row j's from the j-th of `size` equal
    /// shares of the total (Schaul et al. 2016, appendix B.2.1), with importance weights for
    /// exponent `beta`. The replay must hold a transition that is not a break.
    pub fn draw(&self, rng: &mut Rng, size: usize, replay: &Replay, beta: f32) -> Draw {
        let total = self.total();
        assert!(total > 0.0, "no drawable transition in the replay");
        let share = total / size as f64;
        let stored = replay.len() as f64;
        let oldest_slot = self.slot(replay.absolute_index(0));
        let mut draw = Draw::default();
        let mut chances = Vec::with_capacity(size);
        for j in 0..size {
            let mass = (j as f64 + f64::from(rng.next_f32())) * share;
            let slot = self.find(mass.min(total));
            // The transition in `slot` is the replay's i-th oldest, counted from the oldest's.
            let i = (slot + self.capacity - oldest_slot) % self.capacity;
            draw.indices.push(replay.absolute_index(i));
            chances.push(self.tree[self.leaves + slot] / total);
        }
        // (N · P)^−β, divided by the batch's largest: the rarest draw's weight is 1.
        let rarest = chances.iter().copied().fold(f64::INFINITY, f64::min);
        let beta = f64::from(beta);
        draw.weights = chances
            .iter()
            .map(|&chance| ((stored * chance).powf(-beta) / (stored * rarest).powf(-beta)) as f32)
            .collect();
        draw
    }

    /// The leaves and the running maximum, for a checkpoint: α as an f64, the capacity, the
    /// maximum, then each slot's p^α.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(24 + 8 * self.capacity);
        out.extend_from_slice(&self.alpha.to_le_bytes());
        out.extend_from_slice(&(self.capacity as u64).to_le_bytes());
        out.extend_from_slice(&self.max_priority.to_le_bytes());
        for value in &self.tree[self.leaves..self.leaves + self.capacity] {
            out.extend_from_slice(&value.to_le_bytes());
        }
        out
    }

    /// Priorities from [`Priorities::to_bytes`], identical to the ones written, for a replay
    /// of `capacity` transitions drawn with `alpha` (the run's config, which they must match).
    pub fn from_bytes(bytes: &[u8], capacity: usize, alpha: f32) -> Result<Self, String> {
        let word = |i: usize| -> [u8; 8] { bytes[i * 8..i * 8 + 8].try_into().expect("8 bytes") };
        if bytes.len() != 24 + 8 * capacity {
            return Err(format!(
                "priorities: {} bytes where {} were expected for {capacity} transitions",
                bytes.len(),
                24 + 8 * capacity
            ));
        }
        let mut priorities = Self::new(capacity, alpha);
        if f64::from_le_bytes(word(0)) != priorities.alpha
            || u64::from_le_bytes(word(1)) != capacity as u64
        {
            return Err("priorities: written for another priority_alpha or capacity".into());
        }
        priorities.max_priority = f64::from_le_bytes(word(2));
        for slot in 0..capacity {
            let value = f64::from_le_bytes(word(3 + slot));
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!("priorities: slot {slot} holds {value}"));
            }
            priorities.set(slot as u64, value);
        }
        Ok(priorities)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrl_core::Frame;

    fn replay_of(moves: usize, capacity: usize) -> (Replay, Priorities) {
        let mut replay = Replay::new(capacity, 1).unwrap();
        let mut priorities = Priorities::new(capacity, 1.0);
        replay.push_first_frame(&Frame::zeros());
        for i in 0..moves {
            replay.push([0.0, 0.0], i as f32, &Frame::zeros());
            priorities.on_push(&replay);
        }
        (replay, priorities)
    }

    #[test]
    fn inner_nodes_sum_their_leaves() {
        let (mut replay, mut p) = replay_of(5, 5);
        p.update(&[0, 1, 2, 3, 4], &[1.0, 2.0, 3.0, 4.0, 5.0]);
        let expected: f64 = (1..=5).map(|e| e as f64 + PRIORITY_FLOOR).sum();
        assert!((p.total() - expected).abs() < 1e-9, "{}", p.total());
        // A new transition gets the largest priority so far, in the slot it overwrites.
        replay.push([0.0, 0.0], 0.0, &Frame::zeros());
        p.on_push(&replay);
        assert_eq!(p.priority(5), 5.0 + PRIORITY_FLOOR);
        assert_eq!(
            p.priority(0),
            p.priority(5),
            "transition 5 took transition 0's slot"
        );
    }

    #[test]
    fn draws_follow_the_priorities() {
        let (replay, mut p) = replay_of(4, 4);
        // Errors 0, 1, 0, 3 (α = 1): transition 3 three times as often as 1, 0 and 2 never
        // but for the floor.
        p.update(&[0, 1, 2, 3], &[0.0, 1.0, 0.0, 3.0]);
        let mut rng = Rng::new(7);
        let mut counts = [0usize; 4];
        for _ in 0..2_000 {
            for k in p.draw(&mut rng, 4, &replay, 0.0).indices {
                counts[k as usize] += 1;
            }
        }
        assert_eq!(counts[0] + counts[2], 0, "{counts:?}");
        let ratio = counts[3] as f64 / counts[1] as f64;
        assert!((ratio - 3.0).abs() < 0.1, "{counts:?}");
    }

    #[test]
    fn importance_weights_are_computed_as_by_hand() {
        let (replay, mut p) = replay_of(2, 2);
        p.update(&[0, 1], &[1.0, 3.0]);
        // Stratified over 2 rows: row 0 falls in the first half of the mass (transition 0 has
        // a quarter of it, so row 0 may land on either), row 1 on transition 1.
        let mut rng = Rng::new(1);
        let beta = 0.5;
        let p0 = (1.0 + PRIORITY_FLOOR) / (4.0 + 2.0 * PRIORITY_FLOOR);
        let p1 = 1.0 - p0;
        for _ in 0..20 {
            let draw = p.draw(&mut rng, 2, &replay, beta);
            assert_eq!(draw.indices[1], 1);
            if draw.indices[0] == 0 {
                // w = (N P)^−β / max w: transition 0 is the rarer, weight 1.
                let expected = ((2.0 * p1).powf(-0.5) / (2.0 * p0).powf(-0.5)) as f32;
                assert_eq!(draw.weights[0], 1.0);
                assert!((draw.weights[1] - expected).abs() < 1e-6, "{draw:?}");
                assert!((expected - 3f32.powf(-0.5)).abs() < 1e-5);
            } else {
                assert_eq!(draw.weights, vec![1.0, 1.0]);
            }
        }
    }

    #[test]
    fn breaks_are_never_drawn() {
        let mut replay = Replay::new(8, 1).unwrap();
        let mut p = Priorities::new(8, 0.6);
        replay.push_first_frame(&Frame::zeros());
        for i in 0..8 {
            if i % 2 == 0 {
                replay.push_break(&Frame::zeros());
            } else {
                replay.push([1.0, 0.0], 0.0, &Frame::zeros());
            }
            p.on_push(&replay);
        }
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            for k in p.draw(&mut rng, 8, &replay, 0.4).indices {
                assert_eq!(k % 2, 1, "drew break {k}");
            }
        }
    }

    #[test]
    fn indices_are_absolute_after_the_ring_wraps() {
        let (replay, p) = replay_of(11, 4);
        let mut rng = Rng::new(5);
        let draw = p.draw(&mut rng, 16, &replay, 0.4);
        assert!(
            draw.indices.iter().all(|&k| (7..11).contains(&k)),
            "{draw:?}"
        );
    }

    #[test]
    fn bytes_round_trip_exactly_and_bad_bytes_are_refused() {
        let (_, mut p) = replay_of(6, 8);
        p.update(&[1, 4], &[0.3, 2.5]);
        let bytes = p.to_bytes();
        assert_eq!(Priorities::from_bytes(&bytes, 8, 1.0).unwrap(), p);
        assert!(Priorities::from_bytes(&bytes, 9, 1.0).is_err());
        assert!(Priorities::from_bytes(&bytes, 8, 0.5).is_err());
        assert!(Priorities::from_bytes(&bytes[..bytes.len() - 1], 8, 1.0).is_err());
        let mut nan = bytes.clone();
        nan[24..32].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(Priorities::from_bytes(&nan, 8, 1.0).is_err());
    }
}
