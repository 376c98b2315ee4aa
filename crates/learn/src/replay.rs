//! Long-term memory: the replay of the last transitions (paper section 2.5; SPEC section 6).
//!
//! Learning is non-episodic, so the robot's life is one stream of fused frames f₀, f₁, … and
//! transition k is (s_k, a_k, r_k, s_k+1) where s_k stacks f_k, f_k−1, …, f_k−n+1 (frames before
//! f₀ are copies of f₀, as in [`mdrl_core::FrameStack`]). Each frame is stored once, as its 4,800
//! bytes, in a ring addressed by its absolute index; stacks are rebuilt from indices when a
//! batch is sampled. The ring holds the capacity's transitions plus the n frames of history
//! the oldest of them needs, so every frame a sampled stack uses is still there: no stack can
//! reach across the write position into frames that were overwritten.
//!
//! 50,000 transitions with n = 8 take 50,008 × 4,800 bytes ≈ 0.24 GB, where stacked f32 states
//! for s and s′ would take about 15 GB.
//!
//! The ring is kept in chunks of [`CHUNK_FRAMES`] frames, each shared copy-on-write, so that a
//! clone of the replay costs a pointer a chunk and the actions and rewards (0.6 MB at 50,000
//! transitions), not its 0.24 GB of frames. A checkpoint takes such a clone on the training
//! loop and makes its bytes on another thread (`Trainer::checkpoint_snapshot`): meanwhile the
//! loop's pushes copy only the chunk they write to, once, while the clone still holds it.
//!
//! The stream can break: a robot resumed from a checkpoint, or driving again after a battery
//! pause, sees a world that moved on without it. [`Replay::push_break`] marks that place, so no
//! transition pairs a frame from before with one from after, and no state stacks both.

use std::sync::Arc;

use mdrl_core::{ConfigError, FRAME_LEN, Frame, MAX_STACK_FRAMES, Rng};

/// Frames a chunk of the ring holds: 256 frames are 1.2 MB, the most a push copies while a
/// checkpoint's clone holds its chunk, and a full replay of 50,008 frames is 196 chunks.
pub const CHUNK_FRAMES: usize = 256;

/// The action stored for a break in the stream ([`Replay::push_break`]): no agent's action is
/// NaN, and the replay's bytes keep it as it is.
pub const BREAK_ACTION: [f32; 2] = [f32::NAN, f32::NAN];

/// The replay memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    capacity: usize,
    stack: usize,
    /// Frame `i` lives in slot `i % ring` (`ring = capacity + stack`), slot `j` at
    /// `chunks[j / CHUNK_FRAMES][(j % CHUNK_FRAMES) * FRAME_LEN..]`; chunks are shared with
    /// clones until written.
    chunks: Vec<Arc<Vec<u8>>>,
    /// Frames pushed so far (the first one, then one per transition).
    frames_pushed: u64,
    /// Action and reward of transition `k` at `k % capacity`. Discrete actions store their
    /// index in `[0]`; continuous ones store `[turn, gas]`.
    actions: Vec<[f32; 2]>,
    rewards: Vec<f32>,
}

/// A sampled batch, laid out as the networks take it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// `[batch, n, 60, 80]` values `byte / 255`.
    pub states: Vec<f32>,
    /// `[batch, n, 60, 80]`, the states after each action.
    pub next_states: Vec<f32>,
    /// `[batch]` actions (discrete index in `[0]`, or `[turn, gas]`).
    pub actions: Vec<[f32; 2]>,
    /// `[batch]` rewards: r_k, or the discounted sum of the m rewards from r_k on where the
    /// batch was sampled with multi-step returns ([`Replay::sample_returns`]).
    pub rewards: Vec<f32>,
    /// `[batch]` γ^m, the discount of each transition's bootstrap value from its s′ (which is
    /// s_k+m); empty for one-step returns, where it is γ for all.
    pub discounts: Vec<f32>,
    /// How many transitions the batch holds.
    pub size: usize,
    /// Per transition, whether Forward (DQN) or the gas (DDPG) is closed in s′
    /// (`actions.bumper_shield`): filled by [`Batch::mark_forward_closed`], empty when nothing
    /// is closed.
    pub next_forward_closed: Vec<bool>,
    /// The same for s, which DDPG's actor update needs (the action it scores there is the
    /// actor's, not the stored one).
    pub forward_closed: Vec<bool>,
    /// `[batch]` importance weights of a prioritised draw ([`crate::priorities::Draw`]), by
    /// which each transition's squared TD error is weighed; empty for a uniform draw, whose
    /// loss is the plain mean.
    pub weights: Vec<f32>,
}

impl Replay {
    /// An empty memory for `capacity` transitions of states stacking `stack` frames.
    pub fn new(capacity: usize, stack: usize) -> Result<Self, ConfigError> {
        if capacity < 2 {
            return Err(ConfigError::new(
                "replay_capacity",
                format!("must be at least 2, got {capacity}"),
            ));
        }
        if !(1..=MAX_STACK_FRAMES).contains(&stack) {
            return Err(ConfigError::new(
                "stack_frames",
                format!("must be from 1 to {MAX_STACK_FRAMES}, got {stack}"),
            ));
        }
        let ring = capacity + stack;
        let chunks = (0..ring.div_ceil(CHUNK_FRAMES))
            .map(|c| {
                let frames = CHUNK_FRAMES.min(ring - c * CHUNK_FRAMES);
                Arc::new(vec![0; frames * FRAME_LEN])
            })
            .collect();
        Ok(Self {
            capacity,
            stack,
            chunks,
            frames_pushed: 0,
            actions: vec![[0.0; 2]; capacity],
            rewards: vec![0.0; capacity],
        })
    }

    /// Transitions it can hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// n, frames per state.
    pub fn stack_frames(&self) -> usize {
        self.stack
    }

    /// Transitions stored now (at most the capacity).
    pub fn len(&self) -> usize {
        (self.transitions() as usize).min(self.capacity)
    }

    /// Whether no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Transitions pushed over the memory's life.
    pub fn transitions(&self) -> u64 {
        self.frames_pushed.saturating_sub(1)
    }

    /// Bytes the memory holds for its frames, actions and rewards.
    pub fn allocated_bytes(&self) -> usize {
        let frames: usize = self.chunks.iter().map(|chunk| chunk.capacity()).sum();
        frames + self.actions.capacity() * 8 + self.rewards.capacity() * 4
    }

    /// How many of the ring's chunks this replay and `other` share, not yet copied by a write.
    #[cfg(test)]
    fn chunks_shared_with(&self, other: &Replay) -> usize {
        self.chunks
            .iter()
            .zip(&other.chunks)
            .filter(|(a, b)| Arc::ptr_eq(a, b))
            .count()
    }

    /// Where ring slot `slot` lives: its chunk, and the byte range within it.
    fn locate(slot: usize) -> (usize, std::ops::Range<usize>) {
        let at = (slot % CHUNK_FRAMES) * FRAME_LEN;
        (slot / CHUNK_FRAMES, at..at + FRAME_LEN)
    }

    fn ring(&self) -> u64 {
        (self.capacity + self.stack) as u64
    }

    fn store_frame(&mut self, frame: &Frame) {
        let (chunk, bytes) = Self::locate((self.frames_pushed % self.ring()) as usize);
        // A chunk a clone still holds is copied here first, this once.
        Arc::make_mut(&mut self.chunks[chunk])[bytes].copy_from_slice(frame.as_bytes());
        self.frames_pushed += 1;
    }

    /// Starts the stream with the first frame the robot sees. Must be called once, before the
    /// first [`Replay::push`].
    pub fn push_first_frame(&mut self, frame: &Frame) {
        assert_eq!(self.frames_pushed, 0, "the first frame is pushed once");
        self.store_frame(frame);
    }

    /// Stores a transition: the `action` taken in the newest state, its `reward`, and the frame
    /// seen after it. The oldest transition falls out when the memory is full.
    pub fn push(&mut self, action: [f32; 2], reward: f32, next_frame: &Frame) {
        assert!(self.frames_pushed > 0, "push_first_frame comes first");
        let k = (self.transitions() % self.capacity as u64) as usize;
        self.actions[k] = action;
        self.rewards[k] = reward;
        self.store_frame(next_frame);
    }

    /// Marks a break in the stream: `frame` is the first of a new one (the robot resumed from a
    /// checkpoint, or drove again after a battery pause, and the world moved meanwhile). It is
    /// stored as a transition with [`BREAK_ACTION`], which [`Replay::sample`] never draws, and
    /// a state whose frames reach back across it repeats `frame` instead, as the stream's very
    /// first frame is repeated (`stack_of`).
    pub fn push_break(&mut self, frame: &Frame) {
        self.push(BREAK_ACTION, 0.0, frame);
    }

    /// Whether absolute transition `k` is a break, not a move (false once it has fallen out).
    pub fn is_break(&self, k: u64) -> bool {
        k >= self.oldest() && k < self.transitions() && self.action_reward(k).0[0].is_nan()
    }

    /// The absolute index of the oldest transition still stored.
    fn oldest(&self) -> u64 {
        self.transitions().saturating_sub(self.capacity as u64)
    }

    /// The bytes of absolute frame `index`, which must still be in the ring.
    fn frame(&self, index: u64) -> &[u8] {
        debug_assert!(
            index < self.frames_pushed && index + self.ring() >= self.frames_pushed,
            "frame {index} is not in the ring"
        );
        let (chunk, bytes) = Self::locate((index % self.ring()) as usize);
        &self.chunks[chunk][bytes]
    }

    /// The frames of the state whose newest frame is `newest`, newest first, with the start-up
    /// fill: indices before 0 repeat frame 0, and indices before a break (`push_break`) repeat
    /// the break's frame.
    pub fn stack_of(&self, newest: u64) -> impl Iterator<Item = &[u8]> + '_ {
        // The first frame of the stream this state belongs to, within its window: transition
        // i − 1 made frame i, so a break there starts the stream at i.
        let window_start = newest.saturating_sub(self.stack as u64 - 1);
        let floor = (window_start.max(1)..=newest)
            .rev()
            .find(|&i| self.is_break(i - 1))
            .unwrap_or(0);
        (0..self.stack as u64).map(move |age| self.frame(newest.saturating_sub(age).max(floor)))
    }

    /// Appends the state of transition `k` (absolute index) and the state `steps` transitions
    /// later, normalised, to `state` and `next` (n × 4,800 values each). Appended, not written
    /// into zeroed buffers: the batch's buffers leave with each update (`Batch::take_states`),
    /// and zeroing 2 × 4.9 MB before overwriting it took 1.4 % of a DQN step (a profile of the
    /// bench, docs/BENCHMARKS.md).
    fn append_transition(&self, k: u64, steps: u64, state: &mut Vec<f32>, next: &mut Vec<f32>) {
        for (frames, out) in [(self.stack_of(k), state), (self.stack_of(k + steps), next)] {
            for frame in frames {
                out.extend(frame.iter().map(|&byte| f32::from(byte) * (1.0 / 255.0)));
            }
        }
    }

    /// The absolute index of the `i`-th stored transition, 0 being the oldest.
    pub fn absolute_index(&self, i: usize) -> u64 {
        self.oldest() + i as u64
    }

    /// Action and reward of absolute transition `k`.
    pub fn action_reward(&self, k: u64) -> ([f32; 2], f32) {
        let slot = (k % self.capacity as u64) as usize;
        (self.actions[slot], self.rewards[slot])
    }

    /// Samples `size` stored transitions uniformly (with replacement) into `batch`. The memory
    /// must not be empty.
    pub fn sample(&self, rng: &mut Rng, size: usize, batch: &mut Batch) {
        self.sample_returns(rng, size, batch, 1, 1.0);
    }

    /// [`Replay::sample`] with `steps`-step returns (Sutton 1988; one of Rainbow's parts, Hessel
    /// et al. 2018): transition k's reward becomes r_k + γ r_k+1 + … + γ^(m−1) r_k+m−1 and its
    /// s′ becomes s_k+m, whose bootstrap value is discounted by γ^m (`batch.discounts`). m is
    /// `steps` except where the stream stops sooner: at the newest transition, or at a break
    /// (`push_break`), whose frame belongs to another stream; there m is what is left, at
    /// least 1. The draws from `rng` are [`Replay::sample`]'s, and `steps` = 1 is exactly it.
    /// The rewards were earned by the behaviour policy, uncorrected, as in Rainbow.
    pub fn sample_returns(
        &self,
        rng: &mut Rng,
        size: usize,
        batch: &mut Batch,
        steps: usize,
        gamma: f32,
    ) {
        assert!(!self.is_empty(), "cannot sample an empty replay");
        let len = self.len() as u32;
        let indices: Vec<u64> = (0..size)
            .map(|_| {
                let mut k = self.absolute_index(rng.below(len) as usize);
                // A break is no move: draw again (a bounded number of times, for a memory of
                // breaks alone, which no run reaches learning with).
                for _ in 0..64 {
                    if !self.is_break(k) {
                        break;
                    }
                    k = self.absolute_index(rng.below(len) as usize);
                }
                k
            })
            .collect();
        self.fill_returns(&indices, batch, steps, gamma);
    }

    /// Fills `batch` with the transitions at absolute `indices` (still stored, none a break),
    /// with `steps`-step returns as [`Replay::sample_returns`] makes them: the batch of a draw
    /// made elsewhere (prioritised replay, [`crate::priorities`]).
    pub fn fill_returns(&self, indices: &[u64], batch: &mut Batch, steps: usize, gamma: f32) {
        assert!(steps >= 1, "a return takes at least one step");
        let size = indices.len();
        let per_state = self.stack * FRAME_LEN;
        batch.states.clear();
        batch.next_states.clear();
        batch.states.reserve(size * per_state);
        batch.next_states.reserve(size * per_state);
        batch.actions.clear();
        batch.rewards.clear();
        batch.discounts.clear();
        batch.next_forward_closed.clear();
        batch.forward_closed.clear();
        batch.weights.clear();
        batch.size = size;
        for &k in indices {
            let (action, reward) = self.action_reward(k);
            let (mut ret, mut discount, mut m) = (reward, gamma, 1);
            while m < steps as u64 && k + m < self.transitions() && !self.is_break(k + m) {
                ret += discount * self.action_reward(k + m).1;
                discount *= gamma;
                m += 1;
            }
            self.append_transition(k, m, &mut batch.states, &mut batch.next_states);
            batch.actions.push(action);
            batch.rewards.push(ret);
            if steps > 1 {
                batch.discounts.push(discount);
            }
        }
    }
}

impl Batch {
    /// Marks the transitions whose s′, and whose s, show a contact in their newest frame, where
    /// the bumper shield closes Forward or the gas ([`mdrl_core::fusion::shows_contact`]).
    pub fn mark_forward_closed(&mut self, stack_frames: usize, fusion: &mdrl_core::FusionConfig) {
        let per_state = stack_frames * FRAME_LEN;
        let contacts = |states: &[f32]| -> Vec<bool> {
            states
                .chunks_exact(per_state)
                .map(|state| mdrl_core::fusion::shows_contact(&state[..FRAME_LEN], fusion))
                .collect()
        };
        self.next_forward_closed = contacts(&self.next_states);
        self.forward_closed = contacts(&self.states);
    }

    /// Moves the stacked states out as tensors: `s` on `train_device` (where gradients are
    /// taken) and `s′` on `target_device` (where the target networks run), each
    /// `[batch, n, 60, 80]`.
    pub fn take_states(
        &mut self,
        stack_frames: usize,
        train_device: &burn::prelude::Device,
        target_device: &burn::prelude::Device,
    ) -> (burn::prelude::Tensor<4>, burn::prelude::Tensor<4>) {
        use burn::prelude::{Tensor, TensorData};
        let shape = [
            self.size,
            stack_frames,
            mdrl_core::FRAME_HEIGHT,
            mdrl_core::FRAME_WIDTH,
        ];
        let states = Tensor::<4>::from_data(
            TensorData::new(std::mem::take(&mut self.states), shape),
            train_device,
        );
        let next = Tensor::<4>::from_data(
            TensorData::new(std::mem::take(&mut self.next_states), shape),
            target_device,
        );
        (states, next)
    }
}

impl Replay {
    /// The stored transitions and the frames they need, for a checkpoint: sizes and counters,
    /// then the live frames oldest first, then each live transition's action and reward.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for v in [self.capacity as u64, self.stack as u64, self.frames_pushed] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        let first_frame = self.frames_pushed.saturating_sub(self.ring());
        for index in first_frame..self.frames_pushed {
            out.extend_from_slice(self.frame(index));
        }
        for k in self.oldest()..self.transitions() {
            let (action, reward) = self.action_reward(k);
            for v in [action[0], action[1], reward] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    /// A replay from [`Replay::to_bytes`], identical to the one written.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let word = |i: usize| -> Result<u64, String> {
            let b = bytes
                .get(i * 8..i * 8 + 8)
                .ok_or("replay: truncated header")?;
            Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
        };
        let (capacity, stack, frames_pushed) = (word(0)?, word(1)?, word(2)?);
        // Everything is checked against the file's length before anything is allocated: the
        // header is the file's to claim, and a damaged one must not ask for terabytes.
        if capacity > mdrl_core::MAX_REPLAY_CAPACITY as u64 || stack > MAX_STACK_FRAMES as u64 {
            return Err(format!(
                "replay: a capacity of {capacity} with stacks of {stack} is beyond every config"
            ));
        }
        let (capacity, stack) = (capacity as usize, stack as usize);
        let ring = (capacity + stack) as u64;
        let first_frame = frames_pushed.saturating_sub(ring);
        let frames = frames_pushed - first_frame; // at most the ring
        let transitions = frames_pushed.saturating_sub(1);
        let oldest = transitions.saturating_sub(capacity as u64);
        let expected = 24 + frames * FRAME_LEN as u64 + (transitions - oldest) * 12;
        if bytes.len() as u64 != expected {
            return Err(format!(
                "replay: {} bytes where {expected} were expected",
                bytes.len()
            ));
        }
        let frames = frames as usize;
        let mut replay = Self::new(capacity, stack).map_err(|e| format!("replay: {e}"))?;
        let mut at = 24;
        replay.frames_pushed = first_frame;
        for _ in 0..frames {
            let frame = Frame::from_bytes(&bytes[at..at + FRAME_LEN]).expect("exact length");
            replay.store_frame(&frame);
            at += FRAME_LEN;
        }
        let float = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
        for k in oldest..transitions {
            let slot = (k % capacity as u64) as usize;
            replay.actions[slot] = [float(at), float(at + 4)];
            replay.rewards[slot] = float(at + 8);
            at += 12;
        }
        Ok(replay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame whose every byte tells its absolute index (mod 256).
    fn frame(index: u64) -> Frame {
        Frame::from_bytes(&[(index % 251) as u8; FRAME_LEN]).unwrap()
    }

    fn filled(capacity: usize, stack: usize, transitions: u64) -> Replay {
        let mut replay = Replay::new(capacity, stack).unwrap();
        replay.push_first_frame(&frame(0));
        for k in 0..transitions {
            replay.push([k as f32, 0.0], k as f32 * 0.5, &frame(k + 1));
        }
        replay
    }

    #[test]
    fn a_break_is_never_sampled_and_no_state_stacks_across_it() {
        // Frames 0..=10, a break whose first frame is 11, then frames 12..=20.
        let (capacity, n) = (50, 4);
        let mut replay = filled(capacity, n, 10);
        replay.push_break(&frame(11));
        for k in 11..20 {
            replay.push([k as f32, 0.0], 1.0, &frame(k + 1));
        }
        let round_trip = Replay::from_bytes(&replay.to_bytes()).unwrap();
        for replay in [&replay, &round_trip] {
            let stack =
                |newest: u64| -> Vec<u8> { replay.stack_of(newest).map(|f| f[0]).collect() };
            assert_eq!(
                stack(12),
                vec![12, 11, 11, 11],
                "the new stream's start repeats"
            );
            assert_eq!(stack(10), vec![10, 9, 8, 7], "the old stream is as it was");
            assert_eq!(stack(14), vec![14, 13, 12, 11]);
            assert_eq!(stack(15), vec![15, 14, 13, 12]);
            let mut rng = Rng::new(3);
            let mut batch = Batch::default();
            replay.sample(&mut rng, 2_000, &mut batch);
            assert!(
                batch.actions.iter().all(|a| !a[0].is_nan()),
                "the break is never drawn"
            );
            let drawn: std::collections::HashSet<i64> =
                batch.actions.iter().map(|a| a[0] as i64).collect();
            assert_eq!(drawn.len(), 19, "every other transition is");
            // No s′ stacks frame 10 with frame 11: the move into the break is the break itself.
            let per_state = n * FRAME_LEN;
            for (s, next) in batch
                .states
                .chunks_exact(per_state)
                .zip(batch.next_states.chunks_exact(per_state))
            {
                for state in [s, next] {
                    let firsts: Vec<u8> = state
                        .chunks_exact(FRAME_LEN)
                        .map(|f| (f[0] * 255.0).round() as u8)
                        .collect();
                    assert!(
                        !(firsts.contains(&10) && firsts.contains(&11)),
                        "{firsts:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn every_sampled_stack_is_right_frame_by_frame_across_the_wrap() {
        let (capacity, n) = (5, 8);
        for transitions in [1, 3, 5, 6, 13, 40, 41] {
            let replay = filled(capacity, n, transitions);
            assert_eq!(replay.len(), (transitions as usize).min(capacity));
            let mut rng = Rng::new(transitions);
            let mut batch = Batch::default();
            replay.sample(&mut rng, 64, &mut batch);
            for b in 0..batch.size {
                let k = batch.actions[b][0] as u64;
                assert!(
                    k >= transitions.saturating_sub(capacity as u64) && k < transitions,
                    "transition {k} is not stored"
                );
                assert_eq!(
                    batch.rewards[b],
                    k as f32 * 0.5,
                    "reward belongs to its transition"
                );
                for age in 0..n {
                    let expect_s = (k.saturating_sub(age as u64) % 251) as f32 * (1.0 / 255.0);
                    let expect_next =
                        ((k + 1).saturating_sub(age as u64) % 251) as f32 * (1.0 / 255.0);
                    let at = (b * n + age) * FRAME_LEN;
                    assert_eq!(
                        batch.states[at], expect_s,
                        "after {transitions} pushes: s of {k}, age {age}"
                    );
                    assert_eq!(batch.states[at + FRAME_LEN - 1], expect_s);
                    assert_eq!(batch.next_states[at], expect_next, "s' of {k}, age {age}");
                }
            }
        }
    }

    /// The n-step return of transition k, by hand: transition j's reward is j / 2 (`filled`).
    #[test]
    fn multi_step_returns_sum_the_next_rewards_and_look_m_states_ahead() {
        let (capacity, n, gamma) = (8, 2, 0.5_f32);
        // Frames 0..=10, a break whose first frame is 11, then frames 12..=15.
        let mut replay = filled(capacity, n, 10);
        replay.push_break(&frame(11));
        for k in 11..15 {
            replay.push([k as f32, 0.0], k as f32 * 0.5, &frame(k + 1));
        }
        let mut rng = Rng::new(11);
        let mut batch = Batch::default();
        replay.sample_returns(&mut rng, 400, &mut batch, 3, gamma);
        let mut seen = std::collections::HashSet::new();
        for b in 0..batch.size {
            let k = batch.actions[b][0] as u64;
            seen.insert(k);
            // Three steps, or up to the break (transition 10) or the newest transition (14).
            let end = if k < 10 { 10 } else { 15 };
            let m = 3.min(end - k);
            let expect: f32 = (0..m)
                .map(|j| gamma.powi(j as i32) * (k + j) as f32 * 0.5)
                .sum();
            assert!(
                (batch.rewards[b] - expect).abs() < 1e-6,
                "transition {k}: {} against {expect}",
                batch.rewards[b]
            );
            assert_eq!(batch.discounts[b], gamma.powi(m as i32), "transition {k}");
            let newest_next = (batch.next_states[b * n * FRAME_LEN] * 255.0).round() as u64;
            assert_eq!(newest_next, k + m, "s' of transition {k} is s_k+m");
        }
        // Every stored move but the break is drawn: 7 to 9 before it, 11 to 14 after.
        assert_eq!(seen.len(), 7, "{seen:?}");
    }

    #[test]
    fn one_step_returns_are_the_plain_sample_draw_for_draw() {
        let replay = filled(20, 4, 30);
        let (mut plain_rng, mut one_step_rng) = (Rng::new(5), Rng::new(5));
        let (mut plain, mut one_step) = (Batch::default(), Batch::default());
        replay.sample(&mut plain_rng, 50, &mut plain);
        replay.sample_returns(&mut one_step_rng, 50, &mut one_step, 1, 0.9);
        assert_eq!(plain, one_step);
        assert!(one_step.discounts.is_empty(), "γ applies to all");
        assert_eq!(plain_rng.next_u64(), one_step_rng.next_u64());
        // Longer returns draw the same transitions.
        let mut rng = Rng::new(5);
        let mut three_step = Batch::default();
        replay.sample_returns(&mut rng, 50, &mut three_step, 3, 0.9);
        assert_eq!(three_step.actions, plain.actions);
        assert_eq!(three_step.states, plain.states);
    }

    #[test]
    fn a_header_that_claims_more_than_any_config_is_refused_before_allocating() {
        let header = |capacity: u64, stack: u64, pushed: u64| {
            [capacity, stack, pushed]
                .iter()
                .flat_map(|w| w.to_le_bytes())
                .collect::<Vec<u8>>()
        };
        let error = Replay::from_bytes(&header(1 << 40, 8, 3)).unwrap_err();
        assert!(error.contains("beyond every config"), "{error}");
        assert!(Replay::from_bytes(&header(10, 99, 3)).is_err());
        // A capacity within bounds but a body far shorter than it claims: a length error,
        // found from the header alone.
        let error = Replay::from_bytes(&header(1_000_000, 16, u64::MAX)).unwrap_err();
        assert!(error.contains("were expected"), "{error}");
    }

    #[test]
    fn a_replay_survives_its_bytes_exactly() {
        for transitions in [0, 3, 13] {
            let replay = filled(5, 3, transitions);
            let back = Replay::from_bytes(&replay.to_bytes()).unwrap();
            let (mut a, mut b) = (Batch::default(), Batch::default());
            if transitions > 0 {
                replay.sample(&mut Rng::new(1), 16, &mut a);
                back.sample(&mut Rng::new(1), 16, &mut b);
                assert_eq!(a, b);
            }
            assert_eq!(back.len(), replay.len());
            assert_eq!(back.transitions(), replay.transitions());
        }
        assert!(Replay::from_bytes(&filled(5, 3, 4).to_bytes()[..30]).is_err());
    }

    #[test]
    fn oldest_transitions_fall_out() {
        let replay = filled(4, 2, 10);
        let stored: Vec<u64> = (0..replay.len())
            .map(|i| replay.absolute_index(i))
            .collect();
        assert_eq!(stored, vec![6, 7, 8, 9]);
        assert_eq!(replay.action_reward(6), ([6.0, 0.0], 3.0));
    }

    #[test]
    fn fifty_thousand_transitions_of_eight_frames_fit_in_a_third_of_a_gigabyte() {
        let replay = Replay::new(50_000, 8).unwrap();
        let bytes = replay.allocated_bytes();
        assert!(bytes <= 300_000_000, "{bytes} bytes");
        assert!(
            bytes >= 50_000 * FRAME_LEN,
            "every frame is really allocated: {bytes}"
        );
    }

    #[test]
    fn a_clone_shares_the_frames_until_a_push_copies_the_one_chunk_it_writes() {
        let (capacity, n) = (3 * CHUNK_FRAMES, 8);
        let mut replay = filled(capacity, n, 2 * capacity as u64);
        let chunks = replay.chunks.len();
        let snapshot = replay.clone();
        let bytes = snapshot.to_bytes();
        assert_eq!(replay.chunks_shared_with(&snapshot), chunks);
        // Five frames into one chunk: slots 761 to 765 of a ring of 776, in chunk 2.
        let slot = (replay.frames_pushed % replay.ring()) as usize;
        assert_eq!((slot / CHUNK_FRAMES, (slot + 4) / CHUNK_FRAMES), (2, 2));
        for k in 0..5 {
            replay.push([1.0, 0.0], 2.0, &frame(1_000 + k));
        }
        assert_eq!(replay.chunks_shared_with(&snapshot), chunks - 1);
        assert_eq!(snapshot.to_bytes(), bytes, "the clone is as it was");
        assert_ne!(replay.to_bytes(), bytes);
        assert_eq!(Replay::from_bytes(&bytes).unwrap(), snapshot);
    }

    #[test]
    fn bad_sizes_name_their_field() {
        assert_eq!(Replay::new(1, 8).unwrap_err().field, "replay_capacity");
        assert_eq!(Replay::new(100, 17).unwrap_err().field, "stack_frames");
    }
}
