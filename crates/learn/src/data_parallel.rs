//! Data parallelism for one update on the CPU (issue 16): the batch is split in two halves, each
//! half's forward and backward pass runs at once on a thread of its own with single-threaded
//! kernels, and the two gradients are added in a fixed order before one optimiser step.
//!
//! Why: on these 2-core machines flex parallelises each operation over both cores, and a DQN
//! step is hundreds of small operations, each forking and joining; a profile of a real run had
//! 13 % of the time in rayon and the scheduler, and the run used 1.4 of its 2 cores. Two
//! whole half-batch passes, one per core, keep both busy and each half's data in its core's
//! cache. Why it stays deterministic for a seed, on any machine: each half always runs on one
//! thread, whatever the core count (on a 1-core machine, or in the browser, the halves run one
//! after the other), and the halves' gradients are summed in one order.
//!
//! Each half takes its gradient through its own copy of the network, whose parameters are new
//! leaves of the autodiff graph with the same parameter ids ([`fresh_leaves`]): burn's autodiff
//! keeps graphs that share a node under one lock, which would serialise the two backward passes.

use std::ops::Range;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::Tensor;

use crate::fused_blend::blend;

/// How an agent runs its updates: as one pass over the whole batch (the backend's own
/// parallelism: libtorch, a GPU), or as two half-batch passes at once (flex on the CPU).
#[derive(Clone)]
pub struct Halves {
    /// One single-threaded pool per half; `None` for one pass.
    #[cfg(not(target_arch = "wasm32"))]
    pools: Option<std::sync::Arc<[rayon::ThreadPool; 2]>>,
    #[cfg(target_arch = "wasm32")]
    split: bool,
}

impl core::fmt::Debug for Halves {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Halves({})", if self.split() { "two" } else { "one" })
    }
}

impl Halves {
    /// Two half-batch passes at once when `split`, else one pass.
    pub fn new(split: bool) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let pool = |k: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .thread_name(move |_| format!("update half {k}"))
                    .build()
                    .expect("a thread for one half of an update")
            };
            Self {
                pools: split.then(|| std::sync::Arc::new([pool(0), pool(1)])),
            }
        }
        #[cfg(target_arch = "wasm32")]
        Self { split }
    }

    /// Two halves for flex's CPU device, one pass for every other device.
    pub fn for_device(device: &burn::prelude::Device) -> Self {
        Self::new(*device == burn::prelude::Device::flex())
    }

    /// Whether updates run as two halves.
    pub fn split(&self) -> bool {
        #[cfg(not(target_arch = "wasm32"))]
        return self.pools.is_some();
        #[cfg(target_arch = "wasm32")]
        return self.split;
    }

    /// The rows of each part of a batch of `size`: two halves (the first the larger when `size`
    /// is odd) when split and `size` ≥ 2, else the whole batch.
    pub fn parts(&self, size: usize) -> Vec<Range<usize>> {
        if self.split() && size >= 2 {
            let first = size.div_ceil(2);
            vec![0..first, first..size]
        } else {
            std::iter::once(0..size).collect()
        }
    }

    /// `work(k)` for each of `parts` parts, in order. Two parts run at once, each on its own
    /// single-threaded pool (one after the other in the browser); one part runs on the caller's
    /// thread, with the backend's own parallelism.
    pub fn run<T: Send>(&self, parts: usize, work: impl Fn(usize) -> T + Sync) -> Vec<T> {
        #[cfg(not(target_arch = "wasm32"))]
        if let (2, Some(pools)) = (parts, &self.pools) {
            let work = &work;
            return std::thread::scope(|scope| {
                let second = scope.spawn(move || pools[1].install(|| work(1)));
                let first = pools[0].install(|| work(0));
                vec![first, second.join().expect("an update half panicked")]
            });
        }
        (0..parts).map(work).collect()
    }
}

/// Makes every float parameter a new leaf of the autodiff graph, with its id kept.
struct FreshLeaves;

impl ModuleMapper for FreshLeaves {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let require_grad = param.is_require_grad();
        param.map(|tensor| {
            let leaf = tensor.detach();
            if require_grad {
                leaf.require_grad()
            } else {
                leaf
            }
        })
    }
}

/// A copy of `module` whose gradients are taken on a graph of its own (same parameter ids, same
/// values), so that two copies can run their backward passes at once.
pub fn fresh_leaves<M: Module>(module: &M) -> M {
    module.clone().map(&mut FreshLeaves)
}

/// Adds the gradients of one part, scaled by its weight, into a sum.
///
/// The first part's gradients are kept unscaled, with their weight pending, so that the sum of
/// two parts is one pass over each parameter: (g₁·w₁) + (g₂·w₂) ([`blend`]).
struct AddScaled<'a> {
    sum: &'a mut GradientsParams,
    /// The weight the sum still has to be multiplied by: the first part's, until a second is
    /// added.
    pending: f32,
    part: &'a GradientsParams,
    weight: f32,
}

impl ModuleVisitor for AddScaled<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(grad) = self.part.get::<D>(param.id) {
            let total = match self.sum.remove::<D>(param.id) {
                Some(sum) => blend(sum, self.pending, &grad, self.weight),
                None => grad,
            };
            self.sum.register::<D>(param.id, total);
        }
    }
}

/// Multiplies every gradient of the sum by its pending weight (a sum of one part).
struct Scale<'a> {
    sum: &'a mut GradientsParams,
    weight: f32,
}

impl ModuleVisitor for Scale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(grad) = self.sum.remove::<D>(param.id) {
            self.sum
                .register::<D>(param.id, grad.mul_scalar(self.weight));
        }
    }
}

/// Σ weight × gradient over `parts`, in their order, for `module`'s parameters. A mean loss over
/// the whole batch has the gradient Σ (rows of the part / rows) × the part's mean-loss gradient.
/// Each element is (g₁·w₁) + (g₂·w₂) (+ g₃·w₃ …, each sum times an exact 1), as the tensor
/// operations would give it.
pub fn weighted_sum<M: Module>(module: &M, parts: Vec<(f32, GradientsParams)>) -> GradientsParams {
    let mut parts = parts.into_iter();
    let Some((first_weight, first)) = parts.next() else {
        return GradientsParams::new();
    };
    if parts.len() == 0 {
        if first_weight == 1.0 {
            return first;
        }
        let mut sum = first;
        module.visit(&mut Scale {
            sum: &mut sum,
            weight: first_weight,
        });
        return sum;
    }
    let mut sum = first;
    let mut pending = first_weight;
    for (weight, part) in parts {
        module.visit(&mut AddScaled {
            sum: &mut sum,
            pending,
            part: &part,
            weight,
        });
        pending = 1.0;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_splits_into_two_halves_only_when_split() {
        let two = Halves::new(true);
        assert_eq!(two.parts(32), vec![0..16, 16..32]);
        assert_eq!(two.parts(5), vec![0..3, 3..5]);
        assert_eq!(two.parts(1), std::iter::once(0..1).collect::<Vec<_>>());
        assert_eq!(
            Halves::new(false).parts(32),
            std::iter::once(0..32).collect::<Vec<_>>()
        );
    }

    #[test]
    fn the_halves_gradients_weighted_and_summed_are_the_whole_batchs() {
        use burn::nn::{Linear, LinearConfig};
        use burn::prelude::Device;
        use burn::tensor::Distribution;
        let device = Device::flex().autodiff();
        let layer: Linear = LinearConfig::new(30, 4).init(&device);
        let x = Tensor::<2>::random([8, 30], Distribution::Uniform(-1.0, 1.0), &device);
        let loss = |layer: &Linear, x: Tensor<2>| layer.forward(x).powi_scalar(2).mean();
        let whole = GradientsParams::from_grads(loss(&layer, x.clone()).backward(), &layer);
        let halves = Halves::new(true);
        let parts = halves.parts(8);
        let grads = halves.run(2, |k| {
            let copy = fresh_leaves(&layer);
            let rows = &parts[k];
            let grads = loss(&copy, x.clone().narrow(0, rows.start, rows.len())).backward();
            (0.5, GradientsParams::from_grads(grads, &copy))
        });
        let summed = weighted_sum(&layer, grads);
        let close = |a: Tensor<2>, b: Tensor<2>| {
            let gap: f32 = (a.clone() - b).abs().max().into_scalar();
            let size: f32 = a.abs().max().into_scalar();
            assert!(size > 0.0 && gap <= 1e-5 * size, "gap {gap} of {size}");
        };
        let weight = layer.weight.id;
        close(
            whole.get::<2>(weight).unwrap(),
            summed
                .get::<2>(weight)
                .expect("summed under the weight's id"),
        );
        let bias = layer.bias.as_ref().unwrap().id;
        close(
            whole.get::<1>(bias).unwrap().unsqueeze(),
            summed
                .get::<1>(bias)
                .expect("summed under the bias's id")
                .unsqueeze(),
        );
    }

    #[test]
    fn halves_run_in_order_and_each_on_one_thread() {
        let results = Halves::new(true).run(2, |k| (k, rayon::current_num_threads()));
        assert_eq!(results, vec![(0, 1), (1, 1)]);
        let single = Halves::new(true).run(1, |k| k);
        assert_eq!(single, vec![0]);
    }
}
