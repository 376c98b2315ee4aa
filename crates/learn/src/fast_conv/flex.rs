//! [`FastConv`] and [`FastConvGrad`] on flex: the tensors' `f32` storage handed to
//! [`kernels`]. Other element types (f16, bf16) take burn's own convolution.

use burn::backend::ops::{ConvOptions, ModuleOps};
use burn::backend::{DType, Flex, TensorMetadata};
use burn::tensor::TensorData;
use burn_flex::FlexTensor;

use super::kernels::{self, ConvShape};
use super::{FastConv, FastConvGrad};

impl FastConv for Flex {
    fn fast_conv2d(
        x: FlexTensor,
        weight: FlexTensor,
        bias: FlexTensor,
        stride: usize,
    ) -> FlexTensor {
        if [&x, &weight, &bias].iter().any(|t| t.dtype() != DType::F32) {
            let options = ConvOptions::new([stride; 2], [0; 2], [1; 2], 1);
            return Flex::conv2d(x, weight, Some(bias), options);
        }
        let shape = conv_shape(&x.shape(), &weight.shape(), stride);
        let mut out = vec![0.0; shape.output_len()];
        kernels::forward(
            &shape,
            f32s(&as_f32(x)),
            f32s(&as_f32(weight)),
            f32s(&as_f32(bias)),
            &mut out,
        );
        tensor(
            out,
            [
                shape.batch,
                shape.out_channels,
                shape.out_h(),
                shape.out_w(),
            ],
        )
    }
}

impl FastConvGrad for Flex {
    fn fast_conv2d_weight_grad(
        x: FlexTensor,
        out_grad: FlexTensor,
        kernel: [usize; 2],
        stride: usize,
    ) -> (FlexTensor, FlexTensor) {
        let x_dims = x.shape();
        let filters = out_grad.shape()[1];
        let weight_dims = [filters, x_dims[1], kernel[0], kernel[1]];
        let shape = conv_shape(&x_dims, &weight_dims, stride);
        let mut weight_grad = vec![0.0; shape.weight_len()];
        let mut bias_grad = vec![0.0; filters];
        kernels::weight_grad(
            &shape,
            f32s(&as_f32(x)),
            f32s(&as_f32(out_grad)),
            &mut weight_grad,
            &mut bias_grad,
        );
        (
            tensor(weight_grad, weight_dims),
            tensor(bias_grad, [filters]),
        )
    }

    fn fast_conv2d_input_grad(
        weight: FlexTensor,
        out_grad: FlexTensor,
        input_hw: [usize; 2],
        stride: usize,
    ) -> FlexTensor {
        let weight_dims = weight.shape();
        let batch = out_grad.shape()[0];
        let x_dims = [batch, weight_dims[1], input_hw[0], input_hw[1]];
        let shape = conv_shape(&x_dims, &weight_dims, stride);
        let mut input_grad = vec![0.0; shape.input_len()];
        kernels::input_grad(
            &shape,
            f32s(&as_f32(weight)),
            f32s(&as_f32(out_grad)),
            &mut input_grad,
        );
        tensor(input_grad, x_dims)
    }
}

fn conv_shape(x: &[usize], weight: &[usize], stride: usize) -> ConvShape {
    assert!(x.len() == 4 && weight.len() == 4, "4-d input and weight");
    assert_eq!(x[1], weight[1], "input channels agree with the weight");
    ConvShape {
        batch: x[0],
        in_channels: x[1],
        in_h: x[2],
        in_w: x[3],
        out_channels: weight[0],
        kernel_h: weight[2],
        kernel_w: weight[3],
        stride,
    }
}

/// A tensor whose values [`f32s`] can read in order: `t` itself where it already is a
/// contiguous `f32` view, a contiguous `f32` copy otherwise (a gradient may arrive in another
/// float type under mixed precision).
///
/// Why not `to_contiguous` alone: flex copies any view that does not start its buffer or does
/// not fill it, and each half of a data-parallel update is such a view of the batch
/// (`data_parallel.rs`), so every convolution copied its 2.5 MB input state, forward and again
/// backward, into freshly allocated (page-faulting) memory.
fn as_f32(t: FlexTensor) -> FlexTensor {
    if t.dtype() == DType::F32 && t.as_slice::<f32>().is_some() {
        return t;
    }
    let t = t.to_contiguous();
    if t.dtype() == DType::F32 {
        t
    } else {
        FlexTensor::from_data(t.into_data().convert::<f32>())
    }
}

fn f32s(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().expect("a contiguous f32 tensor")
}

fn tensor<const D: usize>(values: Vec<f32>, dims: [usize; D]) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, dims))
}
