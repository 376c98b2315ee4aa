//! `x·a + y·b` over two tensors of the same shape, in one pass on flex: the soft target update
//! (θ′·(1 − τ) + θ·τ, paper Algorithm 1, lines 40 and 58) and the sum of the two half-batch
//! gradients ([`crate::data_parallel::weighted_sum`]) are both this.
//!
//! Why: written as tensor operations, `x.mul_scalar(a) + y.mul_scalar(b)` is three passes over
//! memory, each into a fresh allocation. For the DQN's first fully connected layer (1.6 million
//! weights, 6.3 MB) that is three 6.3 MB buffers a blend, and an update blends every parameter
//! three times (the two gradients, then the target). Here each element is read once from each
//! side and written once, in place in `x` when nothing else holds its buffer.
//!
//! The arithmetic is the tensor operations', element for element: `(x·a) + (y·b)` in `f32`, two
//! products and one sum, never fused into a multiply-add. So the result is the same to the last
//! bit, and training results do not change (the tests check it). On other backends, and in
//! wasm (which never trains), it is the tensor operations.

use burn::tensor::Tensor;

use crate::flex_view::{back, flex_f32};

/// `x·a + y·b`, each element as `(x·a) + (y·b)` in `f32`. Writes into `x`'s buffer when it is
/// not shared; otherwise copies it first (flex's copy on write).
pub fn blend<const D: usize>(x: Tensor<D>, a: f32, y: &Tensor<D>, b: f32) -> Tensor<D> {
    assert_eq!(x.shape(), y.shape(), "blend: shapes differ");
    if cfg!(target_arch = "wasm32") {
        return by_tensor_ops(x, a, y.clone(), b);
    }
    match flex_f32(x) {
        // flex_f32 makes the tensor contiguous; a view into part of a larger buffer (never a
        // parameter or a gradient) takes the tensor operations.
        Ok((mut x, rebuild)) if x.storage::<f32>().len() == x.layout().num_elements() => {
            match flex_f32(y.clone()) {
                Ok((y, _)) => {
                    let y = y.as_slice::<f32>().expect("flex_f32 makes it contiguous");
                    blend_slices(x.storage_mut::<f32>(), a, y, b);
                    rebuild(x)
                }
                Err(y) => by_tensor_ops(rebuild(x), a, *y, b),
            }
        }
        x => by_tensor_ops(back(x), a, y.clone(), b),
    }
}

/// The same blend as tensor operations.
fn by_tensor_ops<const D: usize>(x: Tensor<D>, a: f32, y: Tensor<D>, b: f32) -> Tensor<D> {
    x.mul_scalar(a) + y.mul_scalar(b)
}

/// `out[i] ← (out[i]·a) + (y[i]·b)`, on all cores where there are threads.
fn blend_slices(out: &mut [f32], a: f32, y: &[f32], b: f32) {
    let chunk = |out: &mut [f32], y: &[f32]| {
        for (o, &y) in out.iter_mut().zip(y) {
            *o = *o * a + y * b;
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        const CHUNK: usize = 64 * 1024;
        out.par_chunks_mut(CHUNK)
            .zip(y.par_chunks(CHUNK))
            .for_each(|(out, y)| chunk(out, y));
    }
    #[cfg(target_arch = "wasm32")]
    chunk(out, y);
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::prelude::Device;
    use burn::tensor::Distribution;

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// The fused blend gives the tensor operations' result to the last bit, on a tensor large
    /// enough to be split into chunks, and on a rank-1 and a rank-4 tensor.
    #[test]
    fn equals_the_tensor_operations_bit_for_bit() {
        let device = Device::flex();
        let x = Tensor::<2>::random([700, 300], Distribution::Normal(0.0, 1.0), &device);
        let y = Tensor::<2>::random([700, 300], Distribution::Normal(0.0, 1.0), &device);
        let (a, b) = (0.995, 0.005);
        let fused = values(blend(x.clone(), a, &y, b));
        let plain = values(x.clone().mul_scalar(a) + y.clone().mul_scalar(b));
        assert_eq!(fused, plain);
        assert_ne!(fused, values(x.clone()), "the blend moved x");

        let x = Tensor::<4>::random([3, 5, 7, 2], Distribution::Default, &device);
        let y = Tensor::<4>::random([3, 5, 7, 2], Distribution::Default, &device);
        let fused = values(blend(x.clone(), 0.5, &y, 0.5));
        assert_eq!(fused, values(x.mul_scalar(0.5) + y.mul_scalar(0.5)));
    }

    /// A buffer shared with another tensor is copied, not overwritten: the other tensor keeps
    /// its values.
    #[test]
    fn leaves_a_shared_buffer_alone() {
        let device = Device::flex();
        let x = Tensor::<1>::random([1000], Distribution::Default, &device);
        let y = Tensor::<1>::random([1000], Distribution::Default, &device);
        let before = values(x.clone());
        let kept = x.clone();
        let blended = values(blend(x, 0.25, &y, 0.75));
        assert_eq!(values(kept), before);
        assert_ne!(blended, before);
    }

    /// A transposed (non-contiguous) input gives the same values as the tensor operations.
    #[test]
    fn a_transposed_input_blends_by_value() {
        let device = Device::flex();
        let x = Tensor::<2>::random([40, 30], Distribution::Default, &device).transpose();
        let y = Tensor::<2>::random([30, 40], Distribution::Default, &device);
        let fused = values(blend(x.clone(), 0.9, &y, 0.1));
        assert_eq!(fused, values(x.mul_scalar(0.9) + y.mul_scalar(0.1)));
    }
}
