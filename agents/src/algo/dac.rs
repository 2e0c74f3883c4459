//! DAC's guidance (Fang et al., the closest baseline): the critic's gradient taken at the noisy
//! latent, g = ∇_x mean_h Q^tar_h(s, x)|_{x = x_k}, per sample, plus DAC's optional dual ascent
//! on the BC weight η. It runs on the same code path as NSAC (see `agent.rs`), so a comparison
//! changes nothing else.

use tch::Tensor;

use crate::nn::nets::Critic;

/// DAC-specific settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DacConfig {
    /// Step size of the dual ascent on η (0 keeps η fixed; DAC's locomotion runs use 0.001).
    pub eta_lr: f64,
    /// BC-loss level the dual ascent steers to.
    pub bc_threshold: f64,
    /// Lower clip of η.
    pub eta_min: f64,
    /// Upper clip of η.
    pub eta_max: f64,
}

impl Default for DacConfig {
    fn default() -> Self {
        Self { eta_lr: 0.0, bc_threshold: 1.0, eta_min: 0.001, eta_max: 100.0 }
    }
}

/// The critic gradient could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum DacError {
    /// Autograd returned no gradient for the latent (a zero guidance would hide this).
    #[error("the critic gave no gradient at the noisy latent (shape {0:?})")]
    NoGradient(Vec<i64>),
    /// A libtorch error from the backward pass.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
}

/// Per-sample ∂/∂x of the ensemble-mean target Q at x = `x_k`, shape (B, d). The critic's
/// parameters receive no gradient. Works inside a no_grad scope too (it enables grad itself).
pub fn critic_gradient_at_latent(critic_target: &Critic, s: &Tensor, x_k: &Tensor) -> Result<Tensor, DacError> {
    tch::with_grad(|| {
        let x = x_k.detach().set_requires_grad(true);
        let q = critic_target.forward(&s.detach(), &x).mean_dim(0, false, tch::Kind::Float);
        let grads = Tensor::f_run_backward(&[q.sum(tch::Kind::Float)], &[&x], false, false)?;
        match grads.into_iter().next() {
            Some(g) if g.defined() && g.size() == x_k.size() => Ok(g.detach()),
            _ => Err(DacError::NoGradient(x_k.size())),
        }
    })
}

/// DAC's dual-ascent step: η ← clip(η + lr·clip(bc − threshold, −1, 1), η_min, η_max).
pub fn dual_ascent(eta: f64, new_bc: f64, cfg: &DacConfig) -> f64 {
    (eta + cfg.eta_lr * (new_bc - cfg.bc_threshold).clamp(-1.0, 1.0)).clamp(cfg.eta_min, cfg.eta_max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind, nn};

    #[test]
    fn per_sample_gradient_matches_finite_differences() {
        tch::manual_seed(2);
        let vs = nn::VarStore::new(Device::Cpu);
        let critic = Critic::new(&vs.root(), 3, 2, 2, &[16, 16]);
        let s = Tensor::randn([5, 2], (Kind::Float, Device::Cpu)).to_kind(Kind::Float);
        let x = Tensor::randn([5, 2], (Kind::Float, Device::Cpu));
        let g = critic_gradient_at_latent(&critic, &s, &x).expect("gradient");
        let h = 1e-2;
        for j in 0..2 {
            let e = Tensor::zeros([5, 2], (Kind::Float, Device::Cpu));
            let _ = e.narrow(1, j, 1).fill_(h);
            let qp = tch::no_grad(|| critic.forward(&s, &(&x + &e)).mean_dim(0, false, Kind::Float));
            let qm = tch::no_grad(|| critic.forward(&s, &(&x - &e)).mean_dim(0, false, Kind::Float));
            let fd = (qp - qm) / (2.0 * h);
            let err = (fd - g.narrow(1, j, 1).squeeze_dim(1)).abs().max().double_value(&[]);
            assert!(err < 2e-3, "dim {j}: {err}");
        }
        assert!(vs.variables().values().all(|v| !v.grad().defined() || v.grad().abs().sum(Kind::Float).double_value(&[]) == 0.0));
    }

    #[test]
    fn gradient_is_the_same_when_called_under_no_grad() {
        // The actor step may run inside a no_grad scope; the critic gradient must not then be
        // lost (before the fix: a libtorch panic, or zeros from the silent fallback).
        tch::manual_seed(4);
        let vs = nn::VarStore::new(Device::Cpu);
        let critic = Critic::new(&vs.root(), 2, 2, 2, &[8]);
        let s = Tensor::randn([3, 2], (Kind::Float, Device::Cpu));
        let x = Tensor::randn([3, 2], (Kind::Float, Device::Cpu));
        let g = critic_gradient_at_latent(&critic, &s, &x).expect("gradient");
        let g_ng = tch::no_grad(|| critic_gradient_at_latent(&critic, &s, &x)).expect("gradient under no_grad");
        assert!(g.abs().max().double_value(&[]) > 1e-6, "a random critic has a non-zero gradient");
        assert!((g - g_ng).abs().max().double_value(&[]) < 1e-7);
    }

    #[test]
    fn dual_ascent_clips() {
        let cfg = DacConfig { eta_lr: 0.5, ..Default::default() };
        assert_eq!(dual_ascent(1.0, 10.0, &cfg), 1.5);
        assert_eq!(dual_ascent(1.0, 0.0, &cfg), 0.5);
        assert_eq!(dual_ascent(0.001, -5.0, &cfg), 0.001);
    }
}
