//! Clipping a gradient by its global norm: when ‖g‖₂ over all of a network's parameters is over
//! a bound, every parameter's gradient is scaled by bound / ‖g‖₂, so the step keeps its
//! direction and loses only its length. This is PyTorch's `clip_grad_norm_`, which
//! Stable-Baselines3's DQN applies with a bound of 10 (`max_grad_norm`). burn's own
//! `GradientClipping::Norm` clips each parameter's tensor by its own norm, which turns the
//! step's direction.
//!
//! Why offer it: the TD targets here run to the hundreds when a run's reward is large (the
//! paper's preset at 100,000 steps, docs/EARLY_RUNS.md), and a batch of them can kick the
//! network far in one step. Off (0) in every preset, so no run changes.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// Adds up the squares of every float parameter's gradient.
struct SquaredNorm<'a> {
    grads: &'a GradientsParams,
    sum: f64,
}

impl ModuleVisitor for SquaredNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(grad) = self.grads.get::<D>(param.id) {
            self.sum += f64::from(grad.powi_scalar(2).sum().into_scalar::<f32>());
        }
    }
}

/// Scales every float parameter's gradient by one factor.
struct Scale<'a> {
    grads: &'a mut GradientsParams,
    factor: f32,
}

impl ModuleVisitor for Scale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(grad) = self.grads.remove::<D>(param.id) {
            self.grads
                .register::<D>(param.id, grad.mul_scalar(self.factor));
        }
    }
}

/// The global L2 norm of `grads` over `module`'s parameters.
pub fn global_norm<M: Module>(module: &M, grads: &GradientsParams) -> f32 {
    let mut norm = SquaredNorm { grads, sum: 0.0 };
    module.visit(&mut norm);
    norm.sum.sqrt() as f32
}

/// Scales `grads` so that their global norm is at most `max_norm` (nothing when `max_norm` is
/// 0, the option off); returns the norm before clipping.
pub fn clip_by_global_norm<M: Module>(
    module: &M,
    grads: &mut GradientsParams,
    max_norm: f32,
) -> f32 {
    if max_norm <= 0.0 {
        return 0.0;
    }
    let norm = global_norm(module, grads);
    // PyTorch's form: the small constant keeps a zero gradient finite.
    let factor = max_norm / (norm + 1e-6);
    if factor < 1.0 {
        module.visit(&mut Scale { grads, factor });
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::tensor::Device;
    use burn::tensor::Distribution;

    fn grads_of(layer: &Linear, scale: f32) -> GradientsParams {
        let device = Device::flex().autodiff();
        let x = Tensor::<2>::random([8, 30], Distribution::Uniform(-1.0, 1.0), &device);
        let loss = layer.forward(x).mul_scalar(scale).powi_scalar(2).mean();
        GradientsParams::from_grads(loss.backward(), layer)
    }

    fn weight_grad(layer: &Linear, grads: &GradientsParams) -> Vec<f32> {
        grads
            .get::<2>(layer.weight.id)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    }

    #[test]
    fn a_long_gradient_is_cut_to_the_bound_and_keeps_its_direction() {
        let device = Device::flex().autodiff();
        let layer: Linear = LinearConfig::new(30, 20).init(&device);
        let mut grads = grads_of(&layer, 100.0);
        let before = weight_grad(&layer, &grads);
        let norm = clip_by_global_norm(&layer, &mut grads, 1.0);
        assert!(norm > 10.0, "a long gradient: {norm}");
        let after = global_norm(&layer, &grads);
        assert!((after - 1.0).abs() < 1e-3, "cut to 1: {after}");
        // Every component scaled by the same factor: the weight's and the bias's alike.
        let scaled = weight_grad(&layer, &grads);
        let factor = 1.0 / norm;
        for (b, a) in before.iter().zip(&scaled) {
            assert!((b * factor - a).abs() <= 1e-5 * b.abs().max(1.0), "{b} {a}");
        }
    }

    #[test]
    fn a_short_gradient_and_the_option_off_leave_it_alone() {
        let device = Device::flex().autodiff();
        let layer: Linear = LinearConfig::new(30, 20).init(&device);
        let mut grads = grads_of(&layer, 1.0);
        let before = weight_grad(&layer, &grads);
        let norm = global_norm(&layer, &grads);
        clip_by_global_norm(&layer, &mut grads, norm * 2.0);
        assert_eq!(weight_grad(&layer, &grads), before);
        let mut grads = grads_of(&layer, 100.0);
        let before = weight_grad(&layer, &grads);
        assert_eq!(clip_by_global_norm(&layer, &mut grads, 0.0), 0.0);
        assert_eq!(weight_grad(&layer, &grads), before);
    }
}
