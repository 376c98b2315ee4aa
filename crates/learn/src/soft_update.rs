//! Soft target updates θ′ ← τθ + (1 − τ)θ′ (paper Algorithm 1, lines 40 and 58).

use std::collections::HashMap;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::Tensor;

use crate::fused_blend::blend;

/// Collects every float parameter by its path (`trunk.conv1.weight`), flattened.
#[derive(Default)]
struct Collect {
    path: Vec<String>,
    tensors: HashMap<String, Tensor<1>>,
}

impl ModuleVisitor for Collect {
    fn enter_module(&mut self, name: &str, _container: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let tensor = param.val();
        let len = tensor.shape().num_elements();
        self.tensors
            .insert(self.path.join("."), tensor.reshape([len]));
    }
}

/// Blends each parameter of the target with the online parameter of the same path.
struct Blend<'a> {
    path: Vec<String>,
    online: &'a HashMap<String, Tensor<1>>,
    tau: f32,
}

impl ModuleMapper for Blend<'_> {
    fn enter_module(&mut self, name: &str, _container: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let online = self
            .online
            .get(&self.path.join("."))
            .expect("target and online nets have the same structure")
            .clone();
        let tau = self.tau;
        param.map(|target| {
            let online: Tensor<D> = online.reshape(target.shape());
            blend(target, 1.0 - tau, &online, tau)
        })
    }
}

/// θ′ ← τθ + (1 − τ)θ′, each parameter in one pass ([`blend`]), in place in the target's
/// buffers when `target` is their only holder (so pass it by value, not a clone of a net that is
/// kept). `online` should be a plain (non-autodiff) view, e.g. `net.valid()`, so no autodiff
/// graph reaches the target.
pub fn soft_update<M: Module>(target: M, online: &M, tau: f32) -> M {
    let mut collect = Collect::default();
    online.visit(&mut collect);
    target.map(&mut Blend {
        path: Vec::new(),
        online: &collect.tensors,
        tau,
    })
}
