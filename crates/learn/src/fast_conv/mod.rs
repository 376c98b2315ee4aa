//! The networks' convolutions as a custom burn operation: on the flex backend (natively and in
//! wasm) forward and backward run the batch-wide kernels of [`kernels`]; on every other backend
//! (wgpu, libtorch) the layer runs burn's own `conv2d`, which is already fast there.
//!
//! It goes through burn's backend-extension mechanism: [`FastConv`] is implemented for `Flex`
//! and, with its backward pass written by hand, for `Autodiff<B>` (`fast_conv/autodiff.rs`). The layer's
//! parameters stay burn's `Conv2d` module, so records and weights files do not change.

mod autodiff;
mod flex;
pub mod kernels;

use burn::backend::{Backend, backend_extension, tensor::FloatTensor};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::prelude::*;

/// A convolution with bias, no padding, no dilation, one group, the same stride on both axes:
/// the layers of SPEC section 7.
#[backend_extension(Flex, Autodiff)]
pub trait FastConv: Backend {
    /// `y = conv(x, weight) + bias`; shapes as burn's `conv2d`.
    fn fast_conv2d(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self>;
}

/// The gradients of [`FastConv::fast_conv2d`], on a backend without autodiff: what the
/// autodiff implementation calls in its backward pass.
pub trait FastConvGrad: Backend {
    /// The gradients of the weight and of the bias.
    fn fast_conv2d_weight_grad(
        x: FloatTensor<Self>,
        out_grad: FloatTensor<Self>,
        kernel: [usize; 2],
        stride: usize,
    ) -> (FloatTensor<Self>, FloatTensor<Self>);

    /// The gradient of the input, whose height and width are `input_hw`.
    fn fast_conv2d_input_grad(
        weight: FloatTensor<Self>,
        out_grad: FloatTensor<Self>,
        input_hw: [usize; 2],
        stride: usize,
    ) -> FloatTensor<Self>;
}

/// `layer.forward(x)`, through [`FastConv`] where the backend has it.
pub fn conv2d(layer: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    let fits = layer.stride[0] == layer.stride[1]
        && layer.dilation == [1, 1]
        && layer.groups == 1
        && matches!(layer.padding, PaddingConfig2d::Valid)
        && layer.bias.is_some()
        && is_flex(&x.device());
    let Some(bias) = layer.bias.as_ref().filter(|_| fits) else {
        return layer.forward(x);
    };
    let out = <burn::backend::Dispatch as FastConv>::fast_conv2d(
        x.into_dispatch(),
        layer.weight.val().into_dispatch(),
        bias.val().into_dispatch(),
        layer.stride[0],
    );
    Tensor::from_dispatch(out)
}

/// Whether `device` is flex, with or without autodiff.
fn is_flex(device: &Device) -> bool {
    matches!(
        device.clone().inner().as_dispatch(),
        burn::backend::DispatchDevice::Flex(_)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::Distribution;

    fn close(a: Tensor<4>, b: Tensor<4>) {
        let (a, b): (Vec<f32>, Vec<f32>) = (
            a.into_data().try_to_vec::<f32>().unwrap(),
            b.into_data().try_to_vec::<f32>().unwrap(),
        );
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-4 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }

    /// The first layer of the DQN, on its real input size.
    #[test]
    fn forward_equals_burns_conv2d() {
        let device = Device::flex();
        let layer = Conv2dConfig::new([8, 32], [8, 8])
            .with_stride([4, 4])
            .init(&device);
        let x = Tensor::<4>::random([3, 8, 60, 80], Distribution::Uniform(0.0, 1.0), &device);
        close(conv2d(&layer, x.clone()), layer.forward(x));
    }

    /// A half of a batch, as a data-parallel update hands it over, is a view that starts inside
    /// its buffer (the second half) or stops short of its end (the first): both are read from
    /// where they start, forward and for the weight gradient, not copied and not misread.
    #[test]
    fn a_view_into_a_batch_is_read_where_it_starts() {
        let device = Device::flex().autodiff();
        let layer = Conv2dConfig::new([5, 6], [4, 4])
            .with_stride([2, 2])
            .init(&device);
        let batch = Tensor::<4>::random([5, 5, 14, 19], Distribution::Uniform(-1.0, 1.0), &device);
        for (start, rows) in [(0, 3), (3, 2)] {
            let view = || batch.clone().narrow(0, start, rows);
            close(conv2d(&layer, view()), layer.forward(view()));
            let weight_grad = |y: Tensor<4>| layer.weight.val().grad(&y.sum().backward()).unwrap();
            close(
                weight_grad(conv2d(&layer, view())),
                weight_grad(layer.forward(view())),
            );
        }
    }

    /// Gradients of weight, bias and input through autodiff equal those of burn's conv2d.
    #[test]
    fn gradients_equal_burns_conv2d() {
        let device = Device::flex().autodiff();
        let layer = Conv2dConfig::new([5, 6], [4, 4])
            .with_stride([2, 2])
            .init(&device);
        let x = Tensor::<4>::random([2, 5, 14, 19], Distribution::Uniform(-1.0, 1.0), &device)
            .require_grad();
        let weights = Tensor::<4>::random([2, 6, 6, 8], Distribution::Uniform(-1.0, 1.0), &device);
        let grads_of = |y: Tensor<4>| {
            let grads = (y * weights.clone()).sum().backward();
            let weight = layer.weight.val().grad(&grads).unwrap();
            let bias = layer.bias.as_ref().unwrap().val().grad(&grads).unwrap();
            let input = x.grad(&grads).unwrap();
            (weight, bias.reshape([1, 1, 1, 6]), input)
        };
        let ours = grads_of(conv2d(&layer, x.clone()));
        let burns = grads_of(layer.forward(x.clone()));
        close(ours.0, burns.0);
        close(ours.1, burns.1);
        close(ours.2, burns.2);
    }
}
