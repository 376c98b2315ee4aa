//! The paper's networks (SPEC section 7) as burn `Module` + `Config` pairs.

pub mod conv_trunk;
pub mod ddpg_nets;
pub mod dqn_net;
pub mod frame_gru;

use burn::prelude::*;
use mdrl_core::{FRAME_HEIGHT, FRAME_WIDTH};

pub use conv_trunk::{ConvTrunk, ConvTrunkConfig, TRUNK_FEATURES};
pub use ddpg_nets::{Actor, ActorConfig, Critic, CriticConfig};
pub use dqn_net::{DqnNet, DqnNetConfig};

/// One state (`n` frames of 60 × 80 floats, newest first) as a batch of one, `[1, n, 60, 80]`:
/// the input every network acts on.
pub fn state_input(state: &[f32], stack_frames: usize, device: &Device) -> Tensor<4> {
    Tensor::<4>::from_data(
        TensorData::new(state.to_vec(), [1, stack_frames, FRAME_HEIGHT, FRAME_WIDTH]),
        device,
    )
}
