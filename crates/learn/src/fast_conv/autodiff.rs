//! [`FastConv`] under autodiff: the forward of the inner backend, and a backward pass that
//! computes the weight and bias gradients as one product each, and the input gradient only
//! when the input needs one (never for the first layer, whose input is the state).

use burn::backend::TensorMetadata;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::{Autodiff, NodeId};
use burn::backend::{Backend, tensor::FloatTensor};

use super::{FastConv, FastConvGrad};

#[derive(Debug)]
struct FastConvBackward;

/// What the backward pass keeps: the input and the weight (checkpointed), the kernel size, the
/// input's height and width, and the stride.
type State = (NodeId, NodeId, [usize; 2], [usize; 2], usize);

impl<B: Backend + FastConvGrad> Backward<B, 3> for FastConvBackward {
    type State = State;

    fn backward(
        self,
        ops: Ops<Self::State, 3>,
        grads: &mut Gradients,
        checkpointer: &mut Checkpointer,
    ) {
        let [node_x, node_weight, node_bias] = ops.parents;
        let out_grad = grads.consume::<B>(&ops.node);
        let (x_state, weight_state, kernel, input_hw, stride) = ops.state;
        let x = checkpointer.retrieve_node_output::<B::FloatTensorPrimitive>(x_state);
        let weight = checkpointer.retrieve_node_output::<B::FloatTensorPrimitive>(weight_state);

        if let Some(node) = node_x {
            let grad = B::fast_conv2d_input_grad(weight, out_grad.clone(), input_hw, stride);
            grads.register::<B>(node.id, grad);
        }
        if node_weight.is_some() || node_bias.is_some() {
            let (weight_grad, bias_grad) = B::fast_conv2d_weight_grad(x, out_grad, kernel, stride);
            if let Some(node) = node_weight {
                grads.register::<B>(node.id, weight_grad);
            }
            if let Some(node) = node_bias {
                grads.register::<B>(node.id, bias_grad);
            }
        }
    }
}

impl<B: Backend + FastConv + FastConvGrad, C: CheckpointStrategy> FastConv for Autodiff<B, C> {
    fn fast_conv2d(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        let (x_dims, weight_dims) = (x.shape(), weight.shape());
        let prep = FastConvBackward
            .prepare::<C>([x.node(), weight.node(), bias.node()])
            .compute_bound()
            .stateful();
        match prep {
            OpsKind::Tracked(mut prep) => {
                let state = (
                    prep.checkpoint(&x),
                    prep.checkpoint(&weight),
                    [weight_dims[2], weight_dims[3]],
                    [x_dims[2], x_dims[3]],
                    stride,
                );
                let out = B::fast_conv2d(
                    x.into_primitive(),
                    weight.into_primitive(),
                    bias.into_primitive(),
                    stride,
                );
                prep.finish(state, out)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::fast_conv2d(
                x.into_primitive(),
                weight.into_primitive(),
                bias.into_primitive(),
                stride,
            )),
        }
    }
}
