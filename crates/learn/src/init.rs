//! Seeded weight initialisation from the run's own [`Rng`], so a run's networks depend on its
//! seed alone: burn's initialisers draw from one process-wide generator, which runs on other
//! threads (the server trains several runs at once) would advance in between.
//!
//! Every weight and bias is uniform in ±1/√fan_in, PyTorch's default for linear and
//! convolution layers, which keeps the reference benchmark comparable.

use burn::module::{Module, ModuleMapper, Param};
use burn::prelude::*;
use mdrl_core::Rng;

struct SeededInit<'a> {
    rng: &'a mut Rng,
    /// fan_in of the last weight seen: a layer's bias comes right after its weight.
    fan_in: usize,
}

impl ModuleMapper for SeededInit<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let shape = param.lazy_shape();
        let dims = shape.as_slice();
        self.fan_in = match dims.len() {
            4 => dims[1] * dims[2] * dims[3], // conv weight [out, in, kh, kw]
            2 => dims[0],                     // linear weight [in, out]
            _ => self.fan_in,                 // a bias: its layer's fan_in
        };
        let bound = 1.0 / (self.fan_in.max(1) as f32).sqrt();
        let count: usize = dims.iter().product();
        let values: Vec<f32> = (0..count)
            .map(|_| (2.0 * self.rng.next_f32() - 1.0) * bound)
            .collect();
        param.map(|tensor| {
            let fresh =
                Tensor::from_data(TensorData::new(values, tensor.shape()), &tensor.device());
            // A new tensor is a new leaf: it takes gradients only if asked again.
            if tensor.is_require_grad() {
                fresh.require_grad()
            } else {
                fresh
            }
        })
    }
}

/// `module` with every float parameter drawn afresh from `rng`.
pub fn seeded_init<M: Module>(module: M, rng: &mut Rng) -> M {
    module.map(&mut SeededInit { rng, fan_in: 1 })
}
