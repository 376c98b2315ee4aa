//! Adam (Kingma & Ba 2015; SPEC section 8: learning rate 1e-3, β = (0.9, 0.999), ε = 1e-8)
//! whose update on flex is one pass over each parameter.
//!
//! Why: burn's Adam writes its update as thirteen tensor operations per parameter (scale the
//! moments, square the gradient, add, take the root, divide, scale, subtract), each a pass
//! over memory with a fresh allocation: for the DQN's first fully connected layer, 1.6 million
//! weights, thirteen passes over 6 MB tensors. The optimiser took a tenth of the training step
//! (docs/BENCHMARKS.md). Here each element's moments and weight are
//! updated in one loop that reads the weight, the gradient and the moments once.
//!
//! The arithmetic is burn's, operation for operation in the same order (see
//! `adam_element`), and so is the state ([`AdamState`]), so checkpoints written with burn's
//! Adam load here and the other way round. On other backends (libtorch, wgpu) each step is
//! burn's own Adam.

use burn::optim::{
    Adam, AdamConfig, AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer,
};
use burn::tensor::{Device, Tensor};

use crate::flex_view::{back, flex_f32};

/// β₁, the first moment's decay.
const BETA_1: f32 = 0.9;
/// β₂, the second moment's decay.
const BETA_2: f32 = 0.999;
/// ε, added to the root of the second moment.
const EPSILON: f32 = 1e-8;

/// The agents' optimiser (both DQN's and DDPG's two): Adam with SPEC's β and ε, no weight
/// decay, no AMSGrad, no clipping. The learning rate is given at each step.
///
/// In wasm it is burn's Adam: the browser acts and never trains, and the fused optimiser's
/// code, one copy per tensor rank, would cost the page's bundle (≤ 5 MB) tens of kilobytes.
/// The two share their state, so this changes nothing a checkpoint holds.
pub fn adam() -> ModuleOptimizer {
    if cfg!(target_arch = "wasm32") {
        return burns_adam().init();
    }
    ModuleOptimizer::from(FusedAdam {
        burns: burns_adam().build(),
    })
}

/// burn's Adam with the same settings.
fn burns_adam() -> AdamConfig {
    AdamConfig::new()
        .with_beta_1(BETA_1)
        .with_beta_2(BETA_2)
        .with_epsilon(EPSILON)
}

/// Adam with a fused update on flex; see the module's documentation.
#[derive(Clone)]
pub struct FusedAdam {
    /// The same optimiser as burn writes it, for tensors that are not flex `f32`.
    burns: Adam,
}

/// The step's constants: Adam's bias corrections for step `time` (counted from 1).
#[derive(Debug, Clone, Copy)]
struct StepFactors {
    /// `√(1 − β₂ᵗ) / (1 − β₁ᵗ)`.
    combined: f32,
    /// `ε · √(1 − β₂ᵗ)`.
    epsilon: f32,
    /// The learning rate, as `f32` like burn's `mul_scalar`.
    lr: f32,
}

impl StepFactors {
    fn new(time: usize, lr: LearningRate) -> Self {
        let time = time as i32;
        let bias_correction2_sqrt = (1.0 - BETA_2.powi(time)).sqrt();
        Self {
            combined: bias_correction2_sqrt / (1.0 - BETA_1.powi(time)),
            epsilon: EPSILON * bias_correction2_sqrt,
            lr: lr as f32,
        }
    }
}

/// One element of Adam's update, in the order of burn's tensor operations:
/// `m ← m·β₁ + g·(1 − β₁)`, `v ← v·β₂ + g²·(1 − β₂)`,
/// `p ← p − lr · (m · combined) / (√v + ε′)`, with the moments flushed to zero below the
/// smallest normal `f32` ([`flush_subnormal`]).
#[inline(always)]
fn adam_element(p: &mut f32, g: f32, m: &mut f32, v: &mut f32, k: StepFactors) {
    *m = flush_subnormal(*m * BETA_1 + g * (1.0 - BETA_1));
    *v = flush_subnormal(*v * BETA_2 + (g * g) * (1.0 - BETA_2));
    let update = (*m * k.combined) / (v.sqrt() + k.epsilon);
    *p -= update * k.lr;
}

/// `x`, or zero where `x` is subnormal (below 1.2 × 10⁻³⁸ in magnitude).
///
/// Why: a weight whose gradient is zero step after step (one fed by a dead unit) has its first
/// moment shrink by β₁ = 0.9 a step, and from 10⁻⁴ it is subnormal after about 800 steps. x86
/// CPUs take a slow path for subnormal operands: in a real run this loop took over a third of
/// the step's profile by step 4,500 and the steps per second fell from 31 to 18; with the flush,
/// 3 % and 27 to 33 steps/s (docs/DECISIONS.md). A moment of 10⁻³⁸ moves no weight: zero is the
/// same update.
#[inline(always)]
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE { 0.0 } else { x }
}

/// Applies [`adam_element`] to every element, on all cores where there are threads.
fn adam_slices(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: StepFactors) {
    const CHUNK: usize = 16 * 1024;
    let chunk = |i: usize, p: &mut [f32], m: &mut [f32], v: &mut [f32]| {
        let g = &g[i * CHUNK..][..p.len()];
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            adam_element(p, g, m, v, k);
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        p.par_chunks_mut(CHUNK)
            .zip(m.par_chunks_mut(CHUNK))
            .zip(v.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(i, ((p, m), v))| chunk(i, p, m, v));
    }
    #[cfg(target_arch = "wasm32")]
    p.chunks_mut(CHUNK)
        .zip(m.chunks_mut(CHUNK))
        .zip(v.chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(i, ((p, m), v))| chunk(i, p, m, v));
}

impl Optimizer for FusedAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        if state
            .as_ref()
            .is_some_and(|s| s.momentum.max_moment_2.is_some())
        {
            return self.burns.step(lr, tensor, grad, state); // an AMSGrad state: not ours
        }
        let (moment_1, moment_2, time) = match state {
            Some(s) => (
                s.momentum.moment_1,
                s.momentum.moment_2,
                s.momentum.time + 1,
            ),
            None => (grad.zeros_like(), grad.zeros_like(), 1),
        };
        let parts = (
            flex_f32(tensor),
            flex_f32(grad),
            flex_f32(moment_1),
            flex_f32(moment_2),
        );
        let (mut p, weight, g, mut m, first, mut v, second) = match parts {
            (Ok((p, weight)), Ok((g, _)), Ok((m, first)), Ok((v, second))) => {
                (p, weight, g, m, first, v, second)
            }
            (tensor, grad, moment_1, moment_2) => {
                let state = (time > 1).then(|| {
                    let momentum =
                        AdaptiveMomentumState::new(time - 1, back(moment_1), back(moment_2));
                    AdamState::new(momentum)
                });
                return self.burns.step(lr, back(tensor), back(grad), state);
            }
        };
        let factors = StepFactors::new(time, lr);
        adam_slices(
            p.storage_mut::<f32>(),
            g.as_slice::<f32>().expect("contiguous"),
            m.storage_mut::<f32>(),
            v.storage_mut::<f32>(),
            factors,
        );
        let momentum = AdaptiveMomentumState::new(time, first(m), second(v));
        (weight(p), Some(AdamState::new(momentum)))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        let momentum = state.momentum;
        state.momentum = AdaptiveMomentumState {
            time: momentum.time,
            moment_1: momentum.moment_1.to_device(device),
            moment_2: momentum.moment_2.to_device(device),
            max_moment_2: momentum.max_moment_2.map(|t| t.to_device(device)),
        };
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::GradientsParams;
    use burn::tensor::Distribution;

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// Five steps of a linear layer on one batch: the fused Adam and burn's give the same
    /// weights and biases, to the last bit or nearly.
    #[test]
    fn five_steps_equal_burns_adam() {
        let device = Device::flex().autodiff();
        let layer: Linear = LinearConfig::new(70, 40).init(&device);
        let x = Tensor::<2>::random([8, 70], Distribution::Uniform(-1.0, 1.0), &device);
        let target = Tensor::<2>::random([8, 40], Distribution::Uniform(-1.0, 1.0), &device);
        let run = |mut optimizer: ModuleOptimizer| {
            let mut layer = layer.clone();
            for _ in 0..5 {
                let loss = (layer.forward(x.clone()) - target.clone())
                    .powi_scalar(2)
                    .mean();
                let grads = GradientsParams::from_grads(loss.backward(), &layer);
                layer = optimizer.step(1e-2, layer, grads);
            }
            (
                values(layer.weight.val()),
                values(layer.bias.unwrap().val().unsqueeze()),
            )
        };
        let ours = run(adam());
        let burns = run(burns_adam().init());
        let initial = values(layer.weight.val());
        for (mine, theirs) in ours.0.iter().zip(&burns.0) {
            assert!((mine - theirs).abs() <= 1e-6, "{mine} vs {theirs}");
        }
        let moved = ours.0.iter().zip(&initial).map(|(a, b)| (a - b).abs());
        let mean_move = moved.sum::<f32>() / initial.len() as f32;
        assert!(
            mean_move > 2e-3,
            "the weights moved, by {mean_move} on average"
        );
        for (mine, theirs) in ours.1.iter().zip(&burns.1) {
            assert!((mine - theirs).abs() <= 1e-6, "{mine} vs {theirs}");
        }
    }

    /// A moment that only decays reaches zero and is never subnormal on the way.
    #[test]
    fn decaying_moments_flush_to_zero() {
        let factors = StepFactors::new(10, 1e-3);
        let (mut p, mut m, mut v) = (0.5, 1e-30, 1e-30);
        let mut steps_to_zero = None;
        for step in 0..2_000 {
            adam_element(&mut p, 0.0, &mut m, &mut v, factors);
            assert!(
                !m.is_subnormal() && !v.is_subnormal(),
                "step {step}: {m}, {v}"
            );
            if m == 0.0 && steps_to_zero.is_none() {
                steps_to_zero = Some(step);
            }
        }
        // 1e-30 · 0.9^k falls below 1.18e-38 at k = 174, the 174th step (index 173).
        assert_eq!(steps_to_zero, Some(173));
        assert!(
            v > 0.0,
            "v decays by only 0.999 a step, and stays normal: {v}"
        );
    }

    /// A state saved by burn's Adam continues under the fused one as it would under burn's.
    #[test]
    fn continues_from_burns_state() {
        let device = Device::flex().autodiff();
        let layer: Linear = LinearConfig::new(30, 20).init(&device);
        let x = Tensor::<2>::random([4, 30], Distribution::Uniform(-1.0, 1.0), &device);
        let step = |optimizer: &mut ModuleOptimizer, layer: Linear| {
            let loss = layer.forward(x.clone()).powi_scalar(2).mean();
            let grads = GradientsParams::from_grads(loss.backward(), &layer);
            optimizer.step(1e-2, layer, grads)
        };
        let mut burns = burns_adam().init();
        let layer = step(&mut burns, layer);
        let layer = step(&mut burns, layer);
        let bytes = burns.into_bytes().unwrap();
        let mut ours = adam().from_bytes(bytes).unwrap();
        let by_ours = values(step(&mut ours, layer.clone()).weight.val());
        let by_burns = values(step(&mut burns, layer).weight.val());
        for (mine, theirs) in by_ours.iter().zip(&by_burns) {
            assert!((mine - theirs).abs() <= 1e-6, "{mine} vs {theirs}");
        }
    }
}
