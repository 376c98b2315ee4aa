//! Mirror augmentation (`dqn.mirror`): every second transition of a DQN batch is learnt as its
//! left–right mirror image, each frame of s and s′ flipped column for column and Left swapped
//! for Right.
//!
//! Why it is a true transition and not noise: the robot is symmetric about its heading (the IR
//! sensors at −30°, 0° and +30°, the bumpers' left, centre and right, fusion's 27 | 26 | 27
//! bands, the camera's optical axis between columns 39 and 40), and so are the reward (paper
//! eq. 6 sums the ranges; the novelty bonus and the turning cost do not care which way) and
//! the bands drawn into the frame (the visit band per image column, the frontier band's
//! directions about the heading). So the mirrored transition is what the same robot would
//! have met in the mirror image of the room, turning the other way
//! (`tests/mirror.rs` checks the frames against the simulator in a mirrored `simple`). The
//! training world is one room; its mirror image is a second room the policy learns in at no
//! cost of driving, and a policy that had learnt "turn left here" from one room's layout must
//! now learn it from what the frame shows. The same use of symmetry as the horizontal flips of
//! image classifiers, for a control task whose action space flips with the image.
//!
//! Why every second and not a coin per transition: the batch is drawn uniformly with
//! replacement, so a transition's place in it says nothing about it, and taking the odd
//! places mirrors half the batch without a draw from the run's random stream; a run with the
//! option off is the run it was, and one with it on resumes exactly.

use mdrl_core::{DiscreteAction, FRAME_LEN, FRAME_WIDTH};

use crate::replay::Batch;

/// Mirrors the transitions at odd places of `batch` (1, 3, 5, …) in place: each row of each of
/// the `stack_frames` frames of s and of s′ is reversed, and a Left is stored as a Right and a
/// Right as a Left (Forward stays). Applying it twice gives back the batch.
pub fn mirror_odd_transitions(batch: &mut Batch, stack_frames: usize) {
    let per_state = stack_frames * FRAME_LEN;
    for i in (1..batch.size).step_by(2) {
        let span = i * per_state..(i + 1) * per_state;
        for states in [&mut batch.states, &mut batch.next_states] {
            for row in states[span.clone()].chunks_exact_mut(FRAME_WIDTH) {
                row.reverse();
            }
        }
        batch.actions[i][0] = mirrored_action_index(batch.actions[i][0]);
    }
}

/// The stored index of the mirror image of the discrete action stored as `index`.
fn mirrored_action_index(index: f32) -> f32 {
    match DiscreteAction::from_index(index as usize) {
        Some(action) => action.opposite_turn().unwrap_or(action).index() as f32,
        None => index,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrl_core::FRAME_HEIGHT;

    /// A batch of `size` transitions whose every value says where it sits: transition, frame,
    /// row and column, and whose actions run Left, Right, Forward, Left, …
    fn numbered_batch(size: usize, stack_frames: usize) -> Batch {
        let per_state = stack_frames * FRAME_LEN;
        let value = |offset: usize, i: usize| (offset + i) as f32;
        Batch {
            states: (0..size * per_state).map(|i| value(0, i)).collect(),
            next_states: (0..size * per_state).map(|i| value(1_000_000, i)).collect(),
            actions: (0..size).map(|i| [(i % 3) as f32, 0.0]).collect(),
            rewards: (0..size).map(|i| i as f32).collect(),
            size,
            ..Batch::default()
        }
    }

    #[test]
    fn odd_transitions_are_flipped_column_for_column_and_even_ones_are_untouched() {
        let (size, stack) = (5, 2);
        let before = numbered_batch(size, stack);
        let mut batch = before.clone();
        mirror_odd_transitions(&mut batch, stack);
        let per_state = stack * FRAME_LEN;
        for i in 0..size {
            for frame in 0..stack {
                for row in [0, 7, FRAME_HEIGHT - 1] {
                    for column in [0, 1, 39, 40, FRAME_WIDTH - 1] {
                        let at =
                            |c: usize| i * per_state + frame * FRAME_LEN + row * FRAME_WIDTH + c;
                        let source = if i % 2 == 1 {
                            FRAME_WIDTH - 1 - column
                        } else {
                            column
                        };
                        assert_eq!(batch.states[at(column)], before.states[at(source)]);
                        assert_eq!(
                            batch.next_states[at(column)],
                            before.next_states[at(source)]
                        );
                    }
                }
            }
        }
        assert_eq!(batch.rewards, before.rewards);
    }

    #[test]
    fn left_and_right_swap_in_mirrored_transitions_and_forward_stays() {
        let mut batch = numbered_batch(6, 1);
        mirror_odd_transitions(&mut batch, 1);
        let (left, right, forward) = (
            DiscreteAction::Left.index() as f32,
            DiscreteAction::Right.index() as f32,
            DiscreteAction::Forward.index() as f32,
        );
        // Stored: Left, Right, Forward, Left, Right, Forward; odd places mirrored.
        let actions: Vec<f32> = batch.actions.iter().map(|a| a[0]).collect();
        assert_eq!(actions, [left, left, forward, right, right, forward]);
    }

    #[test]
    fn mirroring_twice_gives_back_the_batch() {
        let before = numbered_batch(7, 3);
        let mut batch = before.clone();
        mirror_odd_transitions(&mut batch, 3);
        assert_ne!(batch, before);
        mirror_odd_transitions(&mut batch, 3);
        assert_eq!(batch, before);
    }
}
