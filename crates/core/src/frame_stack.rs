//! Short-term memory: the state is the last n fused frames, newest first (paper eq. 5,
//! Algorithm 1 GET_STATE; SPEC section 4).

use crate::config_error::ConfigError;
use crate::frame::{FRAME_LEN, Frame};

/// The largest n the system supports (the paper: "increasing n more than 16 can increase the
/// training time drastically").
pub const MAX_STACK_FRAMES: usize = 16;

/// The last n frames in a ring, read newest first.
#[derive(Debug, Clone)]
pub struct FrameStack {
    frames: Vec<Frame>,
    /// Slot of the newest frame; `None` until the first push.
    newest: Option<usize>,
}

impl FrameStack {
    /// An empty stack of `n` frames, 1 ≤ n ≤ 16.
    pub fn new(n: usize) -> Result<Self, ConfigError> {
        if !(1..=MAX_STACK_FRAMES).contains(&n) {
            return Err(ConfigError::new(
                "stack_frames",
                format!("must be from 1 to {MAX_STACK_FRAMES}, got {n}"),
            ));
        }
        Ok(Self {
            frames: vec![Frame::zeros(); n],
            newest: None,
        })
    }

    /// n, the number of frames in a state.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame has been pushed yet.
    pub fn is_empty(&self) -> bool {
        self.newest.is_none()
    }

    /// Makes `frame` the newest; the oldest falls out. The first push fills every slot with
    /// copies of it (SPEC section 4), so the first state is already complete.
    pub fn push(&mut self, frame: &Frame) {
        match self.newest {
            None => {
                for slot in &mut self.frames {
                    slot.clone_from(frame);
                }
                self.newest = Some(0);
            }
            Some(newest) => {
                let slot = (newest + 1) % self.frames.len();
                self.frames[slot].clone_from(frame);
                self.newest = Some(slot);
            }
        }
    }

    /// The frame `age` steps old: 0 is the newest. Panics if `age >= len()`.
    pub fn get(&self, age: usize) -> &Frame {
        assert!(
            age < self.frames.len(),
            "age {age} beyond a stack of {}",
            self.frames.len()
        );
        let newest = self.newest.unwrap_or(0);
        let n = self.frames.len();
        &self.frames[(newest + n - age) % n]
    }

    /// The frames, newest first.
    pub fn newest_first(&self) -> impl Iterator<Item = &Frame> + '_ {
        (0..self.frames.len()).map(|age| self.get(age))
    }

    /// Writes the state as the network sees it: `[n, 60, 80]` floats `byte / 255`, newest
    /// first. `out` must hold exactly n × 4,800 values.
    pub fn write_normalized(&self, out: &mut [f32]) {
        assert_eq!(
            out.len(),
            self.len() * FRAME_LEN,
            "state buffer must be n × 4800"
        );
        for (frame, chunk) in self.newest_first().zip(out.chunks_exact_mut(FRAME_LEN)) {
            for (value, &byte) in chunk.iter_mut().zip(frame.as_bytes().iter()) {
                *value = f32::from(byte) * (1.0 / 255.0);
            }
        }
    }
}

/// Two stacks are equal when they read the same frames newest first, wherever their rings
/// happen to start.
impl PartialEq for FrameStack {
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len()
            && self.is_empty() == other.is_empty()
            && self.newest_first().eq(other.newest_first())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame_of(value: u8) -> Frame {
        Frame::from_bytes(&[value; FRAME_LEN]).unwrap()
    }

    #[test]
    fn first_push_fills_the_stack_with_copies() {
        let mut stack = FrameStack::new(5).unwrap();
        assert!(stack.is_empty());
        stack.push(&frame_of(7));
        assert!(!stack.is_empty());
        assert!(
            stack.newest_first().all(|f| f.get(0, 0) == 7),
            "every slot holds the first frame"
        );
    }

    #[test]
    fn frames_come_out_newest_first() {
        let mut stack = FrameStack::new(3).unwrap();
        for value in 1..=5 {
            stack.push(&frame_of(value));
        }
        let order: Vec<u8> = stack.newest_first().map(|f| f.get(0, 0)).collect();
        assert_eq!(order, vec![5, 4, 3], "newest first, oldest dropped");
    }

    #[test]
    fn sixteen_frames_work_and_seventeen_do_not() {
        let mut stack = FrameStack::new(16).unwrap();
        for value in 0..40 {
            stack.push(&frame_of(value));
        }
        let order: Vec<u8> = stack.newest_first().map(|f| f.get(3, 3)).collect();
        assert_eq!(order, (24..40).rev().collect::<Vec<u8>>());
        assert_eq!(FrameStack::new(17).unwrap_err().field, "stack_frames");
        assert!(FrameStack::new(0).is_err());
    }

    #[test]
    fn normalized_state_is_bytes_over_255_newest_first() {
        let mut stack = FrameStack::new(2).unwrap();
        stack.push(&frame_of(0));
        stack.push(&frame_of(255));
        let mut state = vec![-1.0; 2 * FRAME_LEN];
        stack.write_normalized(&mut state);
        assert!(
            state[..FRAME_LEN].iter().all(|&v| v == 1.0),
            "newest (255) first"
        );
        assert!(state[FRAME_LEN..].iter().all(|&v| v == 0.0));
    }
}
