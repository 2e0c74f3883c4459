//! NSAC's guidance: the noisy-space policy gradient (NSPG).
//!
//! For a noisy latent x_k of a dataset action, NSAC draws N clean actions a_i by running the
//! reverse diffusion from (x_k, k) down to 0, scores them with the target critic (which only ever
//! sees clean actions), and estimates ∇_{x_k} Q_noisy(s, x_k, k) by the score-function estimator
//!
//! ĝ = (1/N) Σ_i A_i ∇_{x_k} log q_k(x_k | a_i),  A_i = Q(s, a_i) − (1/N) Σ_j Q(s, a_j),
//!
//! with ∇ log q_k(x_k | a) = −(x_k − sqrt(ᾱ_k) a) / (1 − ᾱ_k). Because Σ_i A_i = 0 the x_k term
//! cancels and ĝ = sqrt(ᾱ_k)/(1 − ᾱ_k) · (1/N) Σ_i A_i a_i (the "simplified" form; both forms are
//! implemented and tested to agree). The actor loss is then η‖ε̂ − ε‖² + λ·sqrt(1 − ᾱ_k)·ĝᵀε̂
//! (per-element means), see `agent.rs`.
//!
//! The reverse chain is DDPM's sampler with σ_t² = β_t and no noise at its last step (t = 1), so
//! from k = 1 all N draws coincide, every A_i = 0 and ĝ = 0, although p̃_1(a | x_1) is no point
//! mass. [`McLastStep::Beta`] adds σ² = β_1 noise at t = 1 in these Monte-Carlo passes
//! only (targets and evaluation keep the plain chain); the default stays the paper's.

use tch::Tensor;

use crate::nn::diffusion::{DiffusionError, ReverseOptions, VpSchedule, reverse_sorted};
use crate::nn::nets::{Critic, EpsNet};

/// Which form of ĝ to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GradientForm {
    /// sqrt(ᾱ)/(1 − ᾱ) · mean_i A_i a_i (the x_k term cancels exactly).
    Simplified,
    /// mean_i A_i · (−(x_k − sqrt(ᾱ) a_i)/(1 − ᾱ)), the score function written out.
    Score,
}

/// Which actor runs the Monte-Carlo reverse passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum McActor {
    /// The online actor π_θ (the theorem's choice), under no_grad.
    Online,
    /// The EMA target actor.
    Target,
}

/// The last reverse step (t = 1) of the Monte-Carlo passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum McLastStep {
    /// The paper's plain chain: x_0 = clip(x̂0), no noise (so ĝ = 0 for every row with k = 1).
    #[default]
    Deterministic,
    /// DDPM's other variance choice at t = 1: x_0 = clip(x̂0 + sqrt(β_1)·z).
    Beta,
}

/// NSAC-specific settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NsacConfig {
    /// N: clean actions drawn per noisy latent (the paper uses 4).
    pub mc_samples: i64,
    /// Which actor runs the reverse passes.
    pub mc_actor: McActor,
    /// Which algebraic form of ĝ to use.
    pub gradient_form: GradientForm,
    /// Noise at the last step of the Monte-Carlo passes (not of targets or evaluation).
    pub mc_last_step: McLastStep,
}

impl Default for NsacConfig {
    fn default() -> Self {
        Self { mc_samples: 4, mc_actor: McActor::Online, gradient_form: GradientForm::Simplified, mc_last_step: McLastStep::Deterministic }
    }
}

/// The NSPG estimate from scored samples.
///
/// `q`: (B, N) values of the samples, `a`: (B, N, d) the samples, `x_k`: (B, d) the latents,
/// `sqrt_ah` and `one_minus_ah`: (B, 1) schedule coefficients of each row's k.
pub fn nspg_estimate(q: &Tensor, a: &Tensor, x_k: &Tensor, sqrt_ah: &Tensor, one_minus_ah: &Tensor, form: GradientForm) -> Tensor {
    let adv = q - q.mean_dim(1, true, tch::Kind::Float);
    let w = adv.unsqueeze(-1);
    match form {
        GradientForm::Simplified => (w * a).mean_dim(1, false, tch::Kind::Float) * (sqrt_ah / one_minus_ah),
        GradientForm::Score => {
            let score = -(x_k.unsqueeze(1) - sqrt_ah.unsqueeze(1) * a) / one_minus_ah.unsqueeze(1);
            (w * score).mean_dim(1, false, tch::Kind::Float)
        }
    }
}

/// Diagnostics of one guidance computation.
#[derive(Debug)]
pub struct NspgStats {
    /// Mean |A_i| (0-d, on the device).
    pub adv_abs: Tensor,
    /// Mean Q of the sampled clean actions (0-d, on the device).
    pub q_mc: Tensor,
}

/// The N clean actions per latent of the Monte-Carlo passes, (B, N, d): the reverse process from
/// each (x_k, k) (rows sorted by k descending, `counts` as in [`reverse_sorted`]) with the last
/// step chosen by `cfg.mc_last_step`. Runs under no_grad.
pub fn mc_actions(
    actor: &EpsNet,
    sched: &VpSchedule,
    s: &Tensor,
    x_k: &Tensor,
    counts: &[i64],
    cfg: &NsacConfig,
    opts: ReverseOptions,
) -> Result<Tensor, DiffusionError> {
    tch::no_grad(|| {
        let n = cfg.mc_samples.max(1);
        let (b, d) = (x_k.size()[0], x_k.size()[1]);
        let s_rep = s.repeat_interleave_self_int(n, 0, None);
        let x_rep = x_k.repeat_interleave_self_int(n, 0, None);
        let counts_rep: Vec<i64> = counts.iter().map(|c| c * n).collect();
        let opts = ReverseOptions { last_step_noise: cfg.mc_last_step == McLastStep::Beta, ..opts };
        Ok(reverse_sorted(actor, sched, &s_rep, &x_rep, &counts_rep, opts)?.view([b, n, d]))
    })
}

/// ĝ for a batch of latents `x_k` at (sorted) steps `k` with row counts `counts` (see
/// [`crate::nn::diffusion::reverse_sorted`]), with the states as the actor's embedding `s_actor`
/// (for the Monte-Carlo passes) and the target critic's `s_critic` (for Q); for state vectors
/// both are the states. Runs under no_grad; the result is a constant for the actor.
#[allow(clippy::too_many_arguments)]
pub fn nspg_guidance(
    actor: &EpsNet,
    critic_target: &Critic,
    sched: &VpSchedule,
    s_actor: &Tensor,
    s_critic: &Tensor,
    x_k: &Tensor,
    k: &Tensor,
    counts: &[i64],
    cfg: &NsacConfig,
    opts: ReverseOptions,
) -> Result<(Tensor, NspgStats), DiffusionError> {
    tch::no_grad(|| {
        let n = cfg.mc_samples.max(1);
        let (b, d) = (x_k.size()[0], x_k.size()[1]);
        let a = mc_actions(actor, sched, s_actor, x_k, counts, cfg, opts)?;
        let s_rep = s_critic.repeat_interleave_self_int(n, 0, None);
        let q = critic_target.forward(&s_rep, &a.view([b * n, d])).mean_dim(0, false, tch::Kind::Float).view([b, n]);
        let sqrt_ah = sched.sqrt_alpha_hat(k);
        let one_minus_ah = sched.one_minus_alpha_hat(k);
        let g = nspg_estimate(&q, &a, x_k, &sqrt_ah, &one_minus_ah, cfg.gradient_form);
        let adv = &q - q.mean_dim(1, true, tch::Kind::Float);
        let stats = NspgStats { adv_abs: adv.abs().mean(tch::Kind::Float), q_mc: q.mean(tch::Kind::Float) };
        Ok((g, stats))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    #[test]
    fn plain_chain_gives_no_guidance_at_k1() {
        // The paper's reverse chain adds no noise at t = 1, so from k = 1 all N draws are the same
        // clean action: every advantage is 0 and ĝ = 0 exactly.
        tch::manual_seed(6);
        let vs = tch::nn::VarStore::new(Device::Cpu);
        let actor = EpsNet::new(&vs.root(), 2, 2, &[16], 16, 32);
        let critic = Critic::new(&vs.root(), 3, 2, 2, &[16]);
        let sched = VpSchedule::new(5);
        let (b, f) = (6, (Kind::Float, Device::Cpu));
        let (s, x) = (Tensor::randn([b, 2], f), Tensor::randn([b, 2], f));
        let k = Tensor::ones([b, 1], (Kind::Int64, Device::Cpu));
        let counts = [b, b, 0, 0, 0, 0];
        let opts = ReverseOptions::new(crate::nn::diffusion::Sampler::Ddpm, true, 1.0);
        let (g, stats) = nspg_guidance(&actor, &critic, &sched, &s, &s, &x, &k, &counts, &NsacConfig::default(), opts).expect("guidance");
        assert_eq!(g.abs().max().double_value(&[]), 0.0);
        assert_eq!(stats.adv_abs.double_value(&[]), 0.0);
        // With σ² = β_1 at the last step the N draws differ and ĝ is not 0.
        let cfg = NsacConfig { mc_last_step: McLastStep::Beta, mc_samples: 64, ..NsacConfig::default() };
        let a = mc_actions(&actor, &sched, &s, &x, &counts, &cfg, opts).expect("draws");
        assert_eq!(a.size(), vec![b, 64, 2]);
        let spread = a.std_dim(1, false, false).mean(Kind::Float).double_value(&[]);
        assert!(spread > 0.2, "draws from one x_1 spread like sqrt(β_1) = 0.44 (less where clipped): {spread}");
        assert!(a.abs().max().double_value(&[]) <= 1.0, "clipped to the action box");
        let (g, stats) = nspg_guidance(&actor, &critic, &sched, &s, &s, &x, &k, &counts, &cfg, opts).expect("guidance");
        assert!(g.abs().min().double_value(&[]) > 0.0 && stats.adv_abs.double_value(&[]) > 0.0);
    }

    #[test]
    fn both_forms_agree_and_advantages_sum_to_zero() {
        tch::manual_seed(0);
        let opts = (Kind::Float, Device::Cpu);
        let (b, n, d) = (64, 4, 3);
        let q = Tensor::randn([b, n], opts);
        let a = Tensor::randn([b, n, d], opts).clamp(-1.0, 1.0);
        let x = Tensor::randn([b, d], opts);
        let sched = VpSchedule::new(5);
        let k = Tensor::randint_low(1, 6, [b, 1], (Kind::Int64, Device::Cpu));
        let sqrt_ah = sched.sqrt_alpha_hat(&k);
        let oma = sched.gather(&k, |t| 1.0 - sched.alpha_hats[t]);
        let g1 = nspg_estimate(&q, &a, &x, &sqrt_ah, &oma, GradientForm::Simplified);
        let g2 = nspg_estimate(&q, &a, &x, &sqrt_ah, &oma, GradientForm::Score);
        let rel = (&g1 - &g2).abs().max().double_value(&[]) / g1.abs().max().double_value(&[]);
        assert!(rel < 1e-5, "{rel}");
        let adv = &q - q.mean_dim(1, true, Kind::Float);
        assert!(adv.sum_dim_intlist(1, false, Kind::Float).abs().max().double_value(&[]) < 1e-5);
    }
}
