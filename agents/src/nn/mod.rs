//! Neural-network building blocks: MLPs, ensembles and the noise-prediction net (`nets`), the VP
//! schedule and reverse sampler (`diffusion`), AdamW and EMA (`optim`).

pub mod diffusion;
pub mod encoder;
pub mod nets;
pub mod optim;

use tch::{Device, Tensor};

/// Moves a host tensor to `device` without making the host wait for the device: on CUDA through
/// pinned memory and a non-blocking copy (a blocking host-to-device copy waits for every kernel
/// already queued, which would serialise the host's next update with the device's current one);
/// on the CPU it is `t` itself. Falls back to the blocking copy if pinning fails.
pub fn to_device_async(t: &Tensor, device: Device) -> Tensor {
    if t.device() == device {
        return t.shallow_clone();
    }
    if device.is_cuda()
        && t.device() == Device::Cpu
        && let Ok(moved) = t.f_pin_memory(device).and_then(|pinned| pinned.f_to_device_(device, t.kind(), true, false))
    {
        return moved;
    }
    t.to_device(device)
}

/// The variables of each `(prefix, store)` by name, `prefix/name`, sorted within each store (the
/// layout of a checkpoint's tensors).
pub fn named_vars(stores: &[(&str, &tch::nn::VarStore)]) -> Vec<(String, Tensor)> {
    let mut out = Vec::new();
    for (prefix, vs) in stores {
        let mut vars: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        out.extend(vars.into_iter().map(|(n, t)| (format!("{prefix}/{n}"), t)));
    }
    out
}

/// Copies the tensors [`named_vars`] wrote (looked up by `get`) into the stores; returns the keys
/// that are missing or have another shape.
pub fn load_vars(stores: &[(&str, &tch::nn::VarStore)], get: &dyn Fn(&str) -> Option<Tensor>) -> Vec<String> {
    let mut missing = Vec::new();
    tch::no_grad(|| {
        for (prefix, vs) in stores {
            for (n, mut t) in vs.variables() {
                let key = format!("{prefix}/{n}");
                match get(&key) {
                    Some(src) if src.size() == t.size() => t.copy_(&src),
                    Some(src) => missing.push(format!("{key} (shape {:?} vs {:?})", src.size(), t.size())),
                    None => missing.push(key),
                }
            }
        }
    });
    missing
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn async_moves_keep_the_values() {
        let t = Tensor::from_slice(&[3i64, 1, 2]);
        assert!(to_device_async(&t, Device::Cpu).equal(&t));
        // On a machine whose libtorch sees a GPU, the pinned non-blocking copy is checked too.
        if tch::Cuda::is_available() {
            let moved = to_device_async(&t, Device::Cuda(0));
            assert_eq!(moved.device(), Device::Cuda(0));
            assert!(moved.to_device(Device::Cpu).equal(&t));
        }
    }
}
