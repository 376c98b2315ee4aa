//! The policy on the browser's GPU: burn's wgpu backend over WebGPU, chosen at run time where
//! the browser has an adapter (`web/app.js` asks `navigator.gpu` first; built with the
//! `webgpu` feature into the second bundle, `web/pkg-webgpu/`).
//!
//! Only the forward pass moves to the GPU. The simulator, fusion, the frame stack,
//! exploration and the metrics stay in the [`crate::Viewer`]'s trainer on the CPU: the page
//! takes the state from [`crate::Viewer::observe`], awaits [`GpuPolicy::outputs`] and hands
//! the result to [`crate::Viewer::step_with`]. A browser cannot block on the GPU, so the
//! read-back is a promise, where flex's forward pass returns at once.

use std::cell::RefCell;
use std::rc::Rc;

use mdrl_learn::{Device, Policy};
use wasm_bindgen::prelude::*;

// A workaround for two faults between cubecl-wgpu 0.11.3 and Chromium 156's WebGPU, where the
// adapter offers subgroups. cubecl then compiles its matmul kernels with `enable subgroups;`,
// but wgpu 30's WebGPU backend does not ask for the feature with the device, so the browser
// rejects them ("extension 'subgroups' is not allowed in the current environment"). And with the
// feature asked for, some kernels fail WGSL's uniformity analysis ("'subgroupShuffle' must only
// be called from subgroup uniform control flow"). Either way autotune may keep an invalid
// kernel, whose dispatch does nothing, so the outputs go stale. This shim, installed once before
// the runtime starts, asks for the feature with the device and turns that one analysis into no
// error (`diagnostic(off, subgroup_uniformity)`) in the shaders that enable subgroups. The
// kernels' results are then checked against flex's by the end-to-end test.
#[wasm_bindgen(inline_js = r#"
export function let_cubecl_use_subgroups() {
  if (typeof GPUAdapter === "undefined" || GPUAdapter.prototype.__mdrlSubgroups) return;
  const requestDevice = GPUAdapter.prototype.requestDevice;
  GPUAdapter.prototype.requestDevice = function (descriptor = {}) {
    const features = [...(descriptor.requiredFeatures ?? [])];
    if (this.features.has("subgroups") && !features.includes("subgroups")) features.push("subgroups");
    return requestDevice.call(this, { ...descriptor, requiredFeatures: features });
  };
  const createShaderModule = GPUDevice.prototype.createShaderModule;
  GPUDevice.prototype.createShaderModule = function (descriptor) {
    const code = descriptor.code;
    if (typeof code !== "string" || !code.includes("enable subgroups;")) {
      return createShaderModule.call(this, descriptor);
    }
    const relaxed = code.replace("enable subgroups;", "enable subgroups;\ndiagnostic(off, subgroup_uniformity);");
    return createShaderModule.call(this, { ...descriptor, code: relaxed });
  };
  GPUAdapter.prototype.__mdrlSubgroups = true;
}
"#)]
extern "C" {
    fn let_cubecl_use_subgroups();
}

thread_local! {
    /// burn's wgpu runtime, started once per page: it cannot be configured twice.
    static GPU: RefCell<Option<Device>> = const { RefCell::new(None) };
}

/// The WebGPU device, started on first use.
async fn gpu_device() -> Result<Device, JsError> {
    if let Some(device) = GPU.with(|gpu| gpu.borrow().clone()) {
        return Ok(device);
    }
    let_cubecl_use_subgroups();
    let device = Device::wgpu_options()
        .init_async()
        .await
        .map_err(|e| JsError::new(&format!("WebGPU: {e}")))?;
    GPU.with(|gpu| *gpu.borrow_mut() = Some(device.clone()));
    Ok(device)
}

/// A trained policy whose forward pass runs on WebGPU.
#[wasm_bindgen]
pub struct GpuPolicy {
    policy: Rc<Policy>,
}

/// Starts burn's wgpu runtime on the browser's WebGPU adapter (once per page) and loads the
/// weights file `weights` (the bytes of a `.mdrl`) onto it. Fails, for the page to fall back
/// to the CPU, where the browser has no usable adapter.
#[wasm_bindgen]
pub async fn gpu_policy(weights: Vec<u8>) -> Result<GpuPolicy, JsError> {
    let device = gpu_device().await?;
    let policy = Policy::from_bytes(&weights, &device)
        .map_err(|e| JsError::new(&format!("weights: {e}")))?;
    Ok(GpuPolicy {
        policy: Rc::new(policy),
    })
}

#[wasm_bindgen]
impl GpuPolicy {
    /// The policy's outputs for `state` (what `Viewer.observe()` returns): a promise of a
    /// Float32Array of the 3 Q values (Left, Right, Forward) or of the actor's turn and gas.
    pub fn outputs(&self, state: Vec<f32>) -> js_sys::Promise {
        let policy = Rc::clone(&self.policy);
        wasm_bindgen_futures::future_to_promise(async move {
            let outputs = policy
                .outputs_async(&state)
                .await
                .map_err(|e| JsError::new(&format!("policy on WebGPU: {e}")))?;
            Ok(js_sys::Float32Array::from(outputs.values().as_slice()).into())
        })
    }
}
