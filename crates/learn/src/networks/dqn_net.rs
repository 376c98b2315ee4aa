//! The discrete-action network (paper Fig. 4): the conv trunk, FC 512, FC 256, and one Q value
//! per action (Left, Right, Forward).

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::conv_trunk::{ConvTrunk, ConvTrunkConfig, TRUNK_FEATURES};

/// Configuration of a [`DqnNet`].
#[derive(Config, Debug)]
pub struct DqnNetConfig {
    /// n, the frames stacked in a state (1 to 16; the paper's choice is 8).
    pub stack_frames: usize,
    /// Actions, one Q output each.
    #[config(default = 3)]
    pub actions: usize,
}

/// Q(s, ·) for a stacked state.
#[derive(Module, Debug)]
pub struct DqnNet {
    trunk: ConvTrunk,
    fc1: Linear,
    fc2: Linear,
    out: Linear,
}

impl DqnNetConfig {
    /// A network with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> DqnNet {
        DqnNet {
            trunk: ConvTrunkConfig::new(self.stack_frames).init(device),
            fc1: LinearConfig::new(TRUNK_FEATURES, 512).init(device),
            fc2: LinearConfig::new(512, 256).init(device),
            out: LinearConfig::new(256, self.actions).init(device),
        }
    }
}

impl DqnNet {
    /// # Shapes
    /// - state: `[batch, n, 60, 80]`
    /// - output: `[batch, actions]`, Q values, no activation
    pub fn forward(&self, state: Tensor<4>) -> Tensor<2> {
        let x = self.trunk.forward(state); // [batch, 1536]
        let x = relu(self.fc1.forward(x)); // [batch, 512]
        let x = relu(self.fc2.forward(x)); // [batch, 256]
        self.out.forward(x)
    }
}
