//! AdamW with decoupled weight decay and global-norm gradient clipping (optax's
//! `clip_by_global_norm` → `adamw`), with its moments exposed so checkpoints hold the whole state.

use tch::{Tensor, nn::VarStore};

/// Optimiser settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamWConfig {
    /// Learning rate.
    pub lr: f64,
    /// Decoupled weight decay (0 = Adam).
    pub weight_decay: f64,
    /// Global-norm clip (≤ 0 disables).
    pub max_grad_norm: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator epsilon.
    pub eps: f64,
}

impl Default for AdamWConfig {
    fn default() -> Self {
        Self { lr: 3e-4, weight_decay: 1e-4, max_grad_norm: 1.0, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// AdamW over the trainable variables of one `VarStore` (sorted by name for a stable order).
#[derive(Debug)]
pub struct AdamW {
    /// The settings (lr may be changed by a schedule).
    pub cfg: AdamWConfig,
    names: Vec<String>,
    params: Vec<Tensor>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Steps taken.
    pub step: i64,
}

impl AdamW {
    /// An optimiser for every variable of `vs`.
    pub fn new(vs: &VarStore, cfg: AdamWConfig) -> Self {
        let mut vars: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let m = vars.iter().map(|(_, p)| p.zeros_like()).collect();
        let v = vars.iter().map(|(_, p)| p.zeros_like()).collect();
        let (names, params) = vars.into_iter().unzip();
        Self { cfg, names, params, m, v, step: 0 }
    }

    /// Zeroes the gradients.
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.zero_grad();
        }
    }

    /// backward(loss), clip, update; returns the pre-clip global gradient norm (a 0-d tensor on
    /// the parameters' device: reading it is the caller's choice, the step itself never syncs).
    pub fn backward_step(&mut self, loss: &Tensor) -> Tensor {
        self.zero_grad();
        loss.backward();
        self.apply_gradients()
    }

    /// Applies the gradients currently stored in the parameters; returns the global norm (0-d).
    pub fn apply_gradients(&mut self) -> Tensor {
        let grads: Vec<Tensor> = self
            .params
            .iter()
            .map(|p| {
                let g = p.grad();
                if g.defined() { g } else { p.zeros_like() }
            })
            .collect();
        self.apply_given(grads)
    }

    /// The parameters' names, sorted (the order of [`AdamW::params`] and of `apply_given`).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The parameters, in the order of [`AdamW::names`].
    pub fn params(&self) -> &[Tensor] {
        &self.params
    }

    /// Applies `grads` (one per parameter, in the order of [`AdamW::names`]); returns the global
    /// norm (0-d).
    pub fn apply_given(&mut self, grads: Vec<Tensor>) -> Tensor {
        tch::no_grad(|| {
            let sq: Vec<Tensor> = grads.iter().map(|g| g.square().sum(tch::Kind::Float)).collect();
            let norm = Tensor::stack(&sq, 0).sum(tch::Kind::Float).sqrt();
            // min(1, max / norm) on the device: clipping needs no host read.
            let scale = if self.cfg.max_grad_norm > 0.0 {
                (norm.reciprocal() * self.cfg.max_grad_norm).clamp_max(1.0)
            } else {
                Tensor::ones([], (tch::Kind::Float, norm.device()))
            };
            self.step += 1;
            let (b1, b2) = (self.cfg.beta1, self.cfg.beta2);
            let bc1 = 1.0 - b1.powi(self.step as i32);
            let bc2 = 1.0 - b2.powi(self.step as i32);
            // In-place fused ops (lerp, addcmul, addcdiv): the same AdamW step as
            // m/bc1 / (sqrt(v/bc2) + eps), with few temporaries.
            let inv_sqrt_bc2 = 1.0 / bc2.sqrt();
            for (((p, g), m), v) in self.params.iter_mut().zip(grads).zip(&mut self.m).zip(&mut self.v) {
                let mut g = g;
                let _ = g.g_mul_(&scale);
                let _ = m.lerp_(&g, 1.0 - b1);
                let _ = v.g_mul_scalar_(b2).addcmul_(&(&g * (1.0 - b2)), &g);
                if self.cfg.weight_decay > 0.0 {
                    let _ = p.g_mul_scalar_(1.0 - self.cfg.lr * self.cfg.weight_decay);
                }
                let mut denom = v.sqrt();
                let _ = denom.g_mul_scalar_(inv_sqrt_bc2).g_add_scalar_(self.cfg.eps);
                let _ = p.addcdiv_(&(&*m * (-self.cfg.lr / bc1)), &denom);
            }
            norm
        })
    }

    /// The moments as named tensors, for checkpoints.
    pub fn state_tensors(&self, prefix: &str) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.names.len());
        for ((n, m), v) in self.names.iter().zip(&self.m).zip(&self.v) {
            out.push((format!("{prefix}/m/{n}"), m.shallow_clone()));
            out.push((format!("{prefix}/v/{n}"), v.shallow_clone()));
        }
        out
    }

    /// Restores the moments written by [`AdamW::state_tensors`]; returns the names it could not find.
    pub fn load_state(&mut self, prefix: &str, get: &dyn Fn(&str) -> Option<Tensor>) -> Vec<String> {
        let mut missing = Vec::new();
        tch::no_grad(|| {
            for ((n, m), v) in self.names.iter().zip(&mut self.m).zip(&mut self.v) {
                for (kind, dst) in [("m", &mut *m), ("v", &mut *v)] {
                    let key = format!("{prefix}/{kind}/{n}");
                    match get(&key) {
                        Some(t) if t.size() == dst.size() => dst.copy_(&t),
                        _ => missing.push(key),
                    }
                }
            }
        });
        missing
    }
}

/// target ← τ·online + (1 − τ)·target over matching variables.
pub fn ema_update(target: &VarStore, online: &VarStore, tau: f64) {
    tch::no_grad(|| {
        let online_vars = online.variables();
        for (name, mut t) in target.variables() {
            if let Some(o) = online_vars.get(&name) {
                let _ = t.lerp_(o, tau);
            }
        }
    });
}

/// target ← online.
pub fn hard_copy(target: &mut VarStore, online: &VarStore) -> Result<(), tch::TchError> {
    target.copy(online)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind, nn};

    #[test]
    fn matches_a_hand_computed_adam_step_with_clipping() {
        let vs = nn::VarStore::new(Device::Cpu);
        let p = vs.root().var("w", &[2], nn::Init::Const(1.0));
        let cfg = AdamWConfig { lr: 0.1, weight_decay: 0.0, max_grad_norm: 1.0, ..Default::default() };
        let mut opt = AdamW::new(&vs, cfg);
        // loss = 3 w0 + 4 w1 → grad (3, 4), norm 5, clipped to (0.6, 0.8).
        let loss = (&p * Tensor::from_slice(&[3.0f32, 4.0])).sum(Kind::Float);
        let norm = opt.backward_step(&loss).double_value(&[]);
        assert!((norm - 5.0).abs() < 1e-5);
        // First Adam step moves each coordinate by lr·sign(g) (bias-corrected m/sqrt(v) = ±1).
        let w: Vec<f32> = Vec::try_from(&p).expect("vec");
        assert!((w[0] - 0.9).abs() < 1e-5 && (w[1] - 0.9).abs() < 1e-5, "{w:?}");
    }

    #[test]
    fn two_clipped_adamw_steps_with_weight_decay_match_hand_computed_values() {
        // lr 0.1, decoupled weight decay 0.1, clip at global norm 1; w starts at (1, 1).
        // Step 1: g = (3, 4), |g| = 5, clipped (0.6, 0.8); m = (0.06, 0.08), v = (3.6e-4, 6.4e-4);
        //   m̂/√v̂ = (1, 1); w = 0.99·1 − 0.1·1 = 0.89 for both coordinates.
        // Step 2: g = (6, −8), |g| = 10, clipped (0.6, −0.8); m = (0.114, −0.008), bias-corrected
        //   (0.6, −0.0421053); v̂ = (0.36, 0.64); update (1, −0.0526316);
        //   w = 0.89·0.99 − 0.1·update = (0.7811, 0.8863632).
        // Without clipping step 2 would be (0.7846, 0.9177); without weight decay (0.8, 0.9053).
        let vs = nn::VarStore::new(Device::Cpu);
        let p = vs.root().var("w", &[2], nn::Init::Const(1.0));
        let cfg = AdamWConfig { lr: 0.1, weight_decay: 0.1, max_grad_norm: 1.0, ..Default::default() };
        let mut opt = AdamW::new(&vs, cfg);
        let lin = |c: [f32; 2]| (&p * Tensor::from_slice(&c)).sum(Kind::Float);
        let n1 = opt.backward_step(&lin([3.0, 4.0])).double_value(&[]);
        let w1: Vec<f32> = Vec::try_from(&p).expect("vec");
        let n2 = opt.backward_step(&lin([6.0, -8.0])).double_value(&[]);
        let w2: Vec<f32> = Vec::try_from(&p).expect("vec");
        assert!((n1 - 5.0).abs() < 1e-5 && (n2 - 10.0).abs() < 1e-5, "pre-clip norms {n1} {n2}");
        assert!((w1[0] - 0.89).abs() < 1e-6 && (w1[1] - 0.89).abs() < 1e-6, "{w1:?}");
        assert!((w2[0] - 0.7811).abs() < 1e-6, "{w2:?}");
        assert!((w2[1] - 0.886_363_16).abs() < 1e-6, "{w2:?}");
        assert_eq!(opt.step, 2);
    }

    #[test]
    fn ema_moves_target_toward_online() {
        let online = nn::VarStore::new(Device::Cpu);
        let _ = online.root().var("w", &[1], nn::Init::Const(1.0));
        let target = nn::VarStore::new(Device::Cpu);
        let t = target.root().var("w", &[1], nn::Init::Const(0.0));
        ema_update(&target, &online, 0.25);
        assert!((t.double_value(&[0]) - 0.25).abs() < 1e-7);
    }
}
