//! The continuous-action networks (paper Fig. 5, pixel DDPG): an actor that maps a state to
//! (turn, gas) and a critic that scores a state and an action.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid, tanh};

use super::conv_trunk::{ConvTrunk, ConvTrunkConfig, TRUNK_FEATURES};

/// Hidden width of the DDPG layers (the DDPG paper's pixel networks: 200).
const HIDDEN: usize = 200;

/// Components of a continuous action: turn and gas.
pub const ACTION_DIMS: usize = 2;

/// Configuration of an [`Actor`].
#[derive(Config, Debug)]
pub struct ActorConfig {
    /// n, the frames stacked in a state (1 in the paper's continuous runs).
    #[config(default = 1)]
    pub stack_frames: usize,
}

/// μ(s): turn in [−1, 1] through tanh, gas in [0, 1] through sigmoid.
#[derive(Module, Debug)]
pub struct Actor {
    trunk: ConvTrunk,
    fc1: Linear,
    fc2: Linear,
    out: Linear,
}

impl ActorConfig {
    /// An actor with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> Actor {
        Actor {
            trunk: ConvTrunkConfig::new(self.stack_frames).init(device),
            fc1: LinearConfig::new(TRUNK_FEATURES, HIDDEN).init(device),
            fc2: LinearConfig::new(HIDDEN, HIDDEN).init(device),
            out: LinearConfig::new(HIDDEN, ACTION_DIMS).init(device),
        }
    }
}

impl Actor {
    /// # Shapes
    /// - state: `[batch, n, 60, 80]`
    /// - output: `[batch, 2]`, `[turn, gas]`
    pub fn forward(&self, state: Tensor<4>) -> Tensor<2> {
        let x = self.trunk.forward(state); // [batch, 1536]
        let x = relu(self.fc1.forward(x)); // [batch, 200]
        let x = relu(self.fc2.forward(x)); // [batch, 200]
        let raw = self.out.forward(x); // [batch, 2]
        let turn = tanh(raw.clone().narrow(1, 0, 1));
        let gas = sigmoid(raw.narrow(1, 1, 1));
        Tensor::cat(vec![turn, gas], 1)
    }
}

/// Configuration of a [`Critic`].
#[derive(Config, Debug)]
pub struct CriticConfig {
    /// n, the frames stacked in a state.
    #[config(default = 1)]
    pub stack_frames: usize,
}

/// Q(s, a): the action joins at the input of the second fully connected layer.
#[derive(Module, Debug)]
pub struct Critic {
    trunk: ConvTrunk,
    fc1: Linear,
    fc2: Linear,
    out: Linear,
}

impl CriticConfig {
    /// A critic with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> Critic {
        Critic {
            trunk: ConvTrunkConfig::new(self.stack_frames).init(device),
            fc1: LinearConfig::new(TRUNK_FEATURES, HIDDEN).init(device),
            fc2: LinearConfig::new(HIDDEN + ACTION_DIMS, HIDDEN).init(device),
            out: LinearConfig::new(HIDDEN, 1).init(device),
        }
    }
}

impl Critic {
    /// # Shapes
    /// - state: `[batch, n, 60, 80]`
    /// - action: `[batch, 2]`
    /// - output: `[batch, 1]`
    pub fn forward(&self, state: Tensor<4>, action: Tensor<2>) -> Tensor<2> {
        let x = self.trunk.forward(state); // [batch, 1536]
        let x = relu(self.fc1.forward(x)); // [batch, 200]
        let x = Tensor::cat(vec![x, action], 1); // [batch, 202]
        let x = relu(self.fc2.forward(x)); // [batch, 200]
        self.out.forward(x)
    }
}
