//! A gated recurrent unit (Cho et al. 2014) that folds per-frame features over the frames of
//! a state, oldest to newest: the recurrent layer of the DQN's `dqn.recurrent` option (DRQN,
//! Hausknecht and Stone 2015), our extension, off in every preset.
//!
//! The gates are PyTorch's `nn.GRU` formulation (the reset gate applied after the hidden
//! product), with the three gates' products fused into one matrix each for the input and the
//! hidden state:
//!
//! - r = σ(W_ir x + b_ir + W_hr h + b_hr)
//! - z = σ(W_iz x + b_iz + W_hz h + b_hz)
//! - c = tanh(W_ic x + b_ic + r ⊙ (W_hc h + b_hc))
//! - h′ = (1 − z) ⊙ c + z ⊙ h, from h = 0 before the oldest frame.
//!
//! burn's own `Gru` takes six products a step and writes every step's state into a sequence
//! tensor; only the last state is read here, and the input products of all frames are one
//! matrix product.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{sigmoid, tanh};

/// Configuration of a [`FrameGru`].
#[derive(Config, Debug)]
pub struct FrameGruConfig {
    /// Features per frame in.
    pub input: usize,
    /// Size of the hidden state, and of the features out.
    pub hidden: usize,
}

/// The GRU over a state's frames.
#[derive(Module, Debug)]
pub struct FrameGru {
    /// x to the reset, update and candidate gates' input terms, side by side: `[input, 3h]`.
    input: Linear,
    /// h to the same gates' hidden terms: `[hidden, 3h]`.
    hidden: Linear,
}

impl FrameGruConfig {
    /// A GRU with freshly initialised weights on `device`.
    pub fn init(&self, device: &Device) -> FrameGru {
        FrameGru {
            input: LinearConfig::new(self.input, 3 * self.hidden).init(device),
            hidden: LinearConfig::new(self.hidden, 3 * self.hidden).init(device),
        }
    }
}

impl FrameGru {
    /// The hidden state after the last frame.
    ///
    /// # Shapes
    /// - frames: `[batch, n, input]`, newest first (the order of a state's frames)
    /// - output: `[batch, hidden]`, each value in (−1, 1)
    pub fn forward(&self, frames: Tensor<3>) -> Tensor<2> {
        let [batch, n, input] = frames.dims();
        let size = self.hidden_size();
        let gates_in = self
            .input
            .forward(frames.reshape([batch * n, input]))
            .reshape([batch, n, 3 * size]);
        // Gate k's share of a `[batch, 3h]` product: reset, update, candidate.
        let part = |t: &Tensor<2>, k: usize| t.clone().narrow(1, k * size, size);
        let mut h = Tensor::<2>::zeros([batch, size], &gates_in.device());
        // Oldest frame first: frame n − 1 of a state is the oldest.
        for frame in (0..n).rev() {
            let x = gates_in
                .clone()
                .narrow(1, frame, 1)
                .reshape([batch, 3 * size]);
            let hh = self.hidden.forward(h.clone());
            let reset = sigmoid(part(&x, 0) + part(&hh, 0));
            let update = sigmoid(part(&x, 1) + part(&hh, 1));
            let candidate = tanh(part(&x, 2) + reset * part(&hh, 2));
            h = candidate * update.clone().neg().add_scalar(1.0) + update * h;
        }
        h
    }

    /// Size of the hidden state.
    fn hidden_size(&self) -> usize {
        self.hidden.weight.val().dims()[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu_device;

    fn values<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
        tensor.into_data().try_to_vec::<f32>().unwrap()
    }

    fn sigmoid_f(x: f32) -> f32 {
        1.0 / (1.0 + (-x).exp())
    }

    /// The weights of a `Linear` as `[in][out]` and its bias.
    fn linear(layer: &Linear) -> (Vec<Vec<f32>>, Vec<f32>) {
        let [inputs, outputs] = layer.weight.val().dims();
        let w = values(layer.weight.val());
        let b = values(layer.bias.as_ref().unwrap().val());
        (
            (0..inputs)
                .map(|i| w[i * outputs..(i + 1) * outputs].to_vec())
                .collect(),
            b,
        )
    }

    fn affine(x: &[f32], (w, b): &(Vec<Vec<f32>>, Vec<f32>)) -> Vec<f32> {
        (0..b.len())
            .map(|o| b[o] + x.iter().zip(w).map(|(x, row)| x * row[o]).sum::<f32>())
            .collect()
    }

    #[test]
    fn it_folds_the_frames_oldest_first_by_the_gru_equations() {
        let device = cpu_device();
        let gru = FrameGruConfig::new(4, 3).init(&device);
        let (batch, n) = (2, 3);
        let input: Vec<f32> = (0..batch * n * 4)
            .map(|i| ((i * 37) % 11) as f32 / 5.0 - 1.0)
            .collect();
        let got = values(
            gru.forward(Tensor::<1>::from_floats(input.as_slice(), &device).reshape([batch, n, 4])),
        );

        let (wi, wh) = (linear(&gru.input), linear(&gru.hidden));
        for row in 0..batch {
            let mut h = vec![0.0f32; 3];
            for frame in (0..n).rev() {
                let x = &input[(row * n + frame) * 4..(row * n + frame + 1) * 4];
                let (gi, gh) = (affine(x, &wi), affine(&h, &wh));
                h = (0..3)
                    .map(|k| {
                        let r = sigmoid_f(gi[k] + gh[k]);
                        let z = sigmoid_f(gi[3 + k] + gh[3 + k]);
                        let c = (gi[6 + k] + r * gh[6 + k]).tanh();
                        (1.0 - z) * c + z * h[k]
                    })
                    .collect();
            }
            for k in 0..3 {
                let got = got[row * 3 + k];
                assert!((got - h[k]).abs() < 1e-5, "{got} against {}", h[k]);
            }
        }
    }

    #[test]
    fn the_order_of_the_frames_matters() {
        let device = cpu_device();
        let gru = FrameGruConfig::new(4, 3).init(&device);
        let frames: Vec<f32> = (0..8).map(|i| i as f32 / 4.0 - 1.0).collect();
        let forward = Tensor::<1>::from_floats(frames.as_slice(), &device).reshape([1, 2, 4]);
        let swapped: Vec<f32> = frames[4..].iter().chain(&frames[..4]).copied().collect();
        let swapped = Tensor::<1>::from_floats(swapped.as_slice(), &device).reshape([1, 2, 4]);
        assert_ne!(values(gru.forward(forward)), values(gru.forward(swapped)));
    }
}
