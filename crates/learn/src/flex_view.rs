//! The flex `f32` buffer inside a burn tensor, for the fused loops that work on it directly
//! ([`crate::fused_adam`], [`crate::fused_blend`]), and the way back to a tensor.

use burn::backend::{BackendTensor, DType, DispatchTensor, DispatchTensorKind};
use burn::tensor::Tensor;
use burn_flex::FlexTensor;

/// The flex `f32` tensor inside `tensor`, contiguous, with what rebuilds the tensor around it;
/// `Err(tensor)` for any other tensor.
pub(crate) fn flex_f32<const D: usize>(
    tensor: Tensor<D>,
) -> Result<(FlexTensor, impl FnOnce(FlexTensor) -> Tensor<D>), Box<Tensor<D>>> {
    let dispatch = tensor.into_dispatch();
    match dispatch.kind {
        DispatchTensorKind::Flex(BackendTensor::Float(inner)) if inner.dtype() == DType::F32 => {
            let autodiff = dispatch.autodiff;
            let inner = if inner.as_slice::<f32>().is_some() {
                inner
            } else {
                inner.to_contiguous()
            };
            let rebuild = move |inner: FlexTensor| {
                Tensor::from_dispatch(DispatchTensor {
                    kind: DispatchTensorKind::Flex(BackendTensor::Float(inner)),
                    autodiff,
                })
            };
            Ok((inner, rebuild))
        }
        kind => Err(Box::new(Tensor::from_dispatch(DispatchTensor {
            kind,
            autodiff: dispatch.autodiff,
        }))),
    }
}

/// The tensor [`flex_f32`] took apart, whole again.
pub(crate) fn back<const D: usize, F: FnOnce(FlexTensor) -> Tensor<D>>(
    part: Result<(FlexTensor, F), Box<Tensor<D>>>,
) -> Tensor<D> {
    match part {
        Ok((inner, rebuild)) => rebuild(inner),
        Err(tensor) => *tensor,
    }
}
