//! The convolutional trunk shared by the DQN, the actor and the critic: the DQN paper's three
//! layers (SPEC section 7, decided; the MDRL paper says only "three convolutional layers").

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use crate::fast_conv::conv2d;

/// Features out of the trunk for a 60×80 input: 64 channels × 4 × 6.
pub const TRUNK_FEATURES: usize = 64 * 4 * 6;

/// Configuration of a [`ConvTrunk`].
#[derive(Config, Debug)]
pub struct ConvTrunkConfig {
    /// Input channels: n, the frames of the state (1 to 16).
    pub in_channels: usize,
}

/// conv 32 8×8 stride 4 → conv 64 4×4 stride 2 → conv 64 3×3 stride 1, ReLU after each.
#[derive(Module, Debug)]
pub struct ConvTrunk {
    conv1: Conv2d,
    conv2: Conv2d,
    conv3: Conv2d,
}

impl ConvTrunkConfig {
    /// A trunk with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> ConvTrunk {
        ConvTrunk {
            conv1: Conv2dConfig::new([self.in_channels, 32], [8, 8])
                .with_stride([4, 4])
                .init(device),
            conv2: Conv2dConfig::new([32, 64], [4, 4])
                .with_stride([2, 2])
                .init(device),
            conv3: Conv2dConfig::new([64, 64], [3, 3]).init(device),
        }
    }
}

impl ConvTrunk {
    /// # Shapes
    /// - input: `[batch, n, 60, 80]`, values in [0, 1]
    /// - output: `[batch, 1536]`
    pub fn forward(&self, input: Tensor<4>) -> Tensor<2> {
        // Through the custom operation of `fast_conv` (burn's own conv2d off flex).
        let x = relu(conv2d(&self.conv1, input)); // [batch, 32, 14, 19]
        let x = relu(conv2d(&self.conv2, x)); // [batch, 64, 6, 8]
        let x = relu(conv2d(&self.conv3, x)); // [batch, 64, 4, 6]
        let [batch, channels, height, width] = x.dims();
        x.reshape([batch, channels * height * width])
    }
}
