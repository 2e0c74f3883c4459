//! What ReBRAC, IQL and FQL share, as FQL's repository builds them (`baselines.md` §1): GELU +
//! LayerNorm MLPs with Xavier kernels and zero biases ([`LnMlp`]), a two-head critic and a value
//! net each with its own encoder ([`QNet`], [`VNet`]), the Gaussian actor's mean ([`MeanActor`]),
//! and one rule of optimisation: every loss is computed from the same pre-step parameters, summed,
//! and stepped by **one** Adam (3e-4, no weight decay, no clipping) over all online networks;
//! targets are EMAs of the *pre-step* online weights. A cross-network term (the critic inside an
//! actor loss) passes gradient to its inputs only: [`OnlineNets::gradients`] differentiates each
//! term with respect to its own network's parameters.

use std::collections::BTreeMap;

use tch::nn::{Path, VarStore};
use tch::{Device, Kind, Tensor};

use crate::algo::agent::{AgentConfig, AgentError, Batch, step_seed};
use crate::nn::encoder::Encoder;
use crate::nn::nets::{Dense, LnHeads, LnMlp};
use crate::nn::optim::{AdamW, AdamWConfig};
use crate::nn::{load_vars, named_vars};

/// Critic heads of every baseline (FQL's `num_ensembles = 2`).
pub const CRITIC_HEADS: i64 = 2;

/// The shapes, counters and settings every baseline carries.
#[derive(Debug)]
pub struct Base {
    /// The settings.
    pub cfg: AgentConfig,
    /// Observation shape: `[ds]` or `[H, W, C]`.
    pub obs_shape: Vec<i64>,
    /// Action dimension.
    pub act_dim: i64,
    /// Where the tensors live.
    pub device: Device,
    /// Seed of the per-step generator.
    pub seed: u64,
    /// Updates done.
    pub step: i64,
    /// Frames stacked on the channel axis when acting (1 for states).
    pub frame_stack: usize,
}

impl Base {
    /// Checks the shapes; the agent's generator starts from `seed`.
    pub fn new(cfg: AgentConfig, obs_shape: &[i64], act_dim: i64, device: Device, seed: u64) -> Result<Self, AgentError> {
        if obs_shape.is_empty() || obs_shape.iter().any(|&d| d < 1) || act_dim < 1 {
            return Err(AgentError::Config(format!("observation shape {obs_shape:?} and action dim {act_dim} must be positive")));
        }
        tch::manual_seed(step_seed(seed, -1));
        Ok(Self { cfg, obs_shape: obs_shape.to_vec(), act_dim, device, seed, step: 0, frame_stack: 1 })
    }

    /// An encoder for this agent's observations under `p` (`p / "encoder"`).
    pub fn encoder(&self, p: &Path) -> Result<Encoder, AgentError> {
        Encoder::new(&(p / "encoder"), self.cfg.encoder, &self.obs_shape).map_err(AgentError::Config)
    }

    /// The observation size (the product of the shape).
    pub fn obs_dim(&self) -> i64 {
        self.obs_shape.iter().product()
    }

    /// Rejects a batch whose shapes do not fit, naming both; seeds this update's draws.
    pub fn begin_update(&self, b: &Batch) -> Result<(), AgentError> {
        let (o, a) = (b.obs.size(), b.actions.size());
        if o.len() != self.obs_shape.len() + 1 || o[1..] != self.obs_shape[..] || a.len() != 2 || a[1] != self.act_dim || o[0] != a[0] {
            return Err(AgentError::Shape(format!(
                "batch obs {o:?} / actions {a:?}, agent expects (B, {:?}) / (B, {})",
                self.obs_shape, self.act_dim
            )));
        }
        tch::manual_seed(step_seed(self.seed, self.step));
        Ok(())
    }

    /// The scalars of a checkpoint, with the optimiser's step counter.
    pub fn scalars(&self, opt_step: i64) -> serde_json::Value {
        serde_json::json!({
            "step": self.step, "seed": self.seed, "opt_step": opt_step, "obs_dim": self.obs_dim(),
            "obs_shape": self.obs_shape, "frame_stack": self.frame_stack, "act_dim": self.act_dim,
        })
    }

    /// Restores the counters of [`Base::scalars`]; returns the optimiser's step.
    pub fn load_scalars(&mut self, s: &serde_json::Value) -> i64 {
        let num = |k: &str| s.get(k).and_then(|v| v.as_f64());
        self.step = num("step").unwrap_or(0.0) as i64;
        self.frame_stack = num("frame_stack").map_or(1, |s| s.max(1.0) as usize);
        num("opt_step").unwrap_or(0.0) as i64
    }
}

/// A critic Q_h(s, a), h = 1, 2: its own encoder (shared by the heads) and two independent
/// [`LnMlp`] heads over [enc(s), a].
#[derive(Debug)]
pub struct QNet {
    enc: Encoder,
    heads: LnHeads,
}

impl QNet {
    /// A critic under `p` with `hidden` widths.
    pub fn new(p: &Path, base: &Base, hidden: &[i64], layer_norm: bool) -> Result<Self, AgentError> {
        let enc = base.encoder(p)?;
        let feat = enc.features(&base.obs_shape);
        Ok(Self { heads: LnHeads::new(&(p / "heads"), CRITIC_HEADS, feat + base.act_dim, hidden, layer_norm), enc })
    }

    /// The encoder's embedding of `obs`.
    pub fn embed(&self, obs: &Tensor) -> Tensor {
        self.enc.forward(obs)
    }

    /// Both heads at (embedded s, a): (2, B).
    pub fn q(&self, s: &Tensor, a: &Tensor) -> Tensor {
        self.heads.forward(&Tensor::cat(&[s, a], 1))
    }

    /// Forward passes of its encoder so far.
    pub fn encoder_calls(&self) -> usize {
        self.enc.calls()
    }
}

/// A state value V(s): its own encoder and one [`LnMlp`] head.
#[derive(Debug)]
pub struct VNet {
    enc: Encoder,
    head: LnHeads,
}

impl VNet {
    /// A value net under `p` with `hidden` widths.
    pub fn new(p: &Path, base: &Base, hidden: &[i64], layer_norm: bool) -> Result<Self, AgentError> {
        let enc = base.encoder(p)?;
        let feat = enc.features(&base.obs_shape);
        Ok(Self { head: LnHeads::new(&(p / "head"), 1, feat, hidden, layer_norm), enc })
    }

    /// V(obs), (B).
    pub fn v(&self, obs: &Tensor) -> Tensor {
        self.head.forward(&self.enc.forward(obs)).squeeze_dim(0)
    }
}

/// The mean μ(s) of FQL's Gaussian `Actor` (ReBRAC squashes it with tanh, IQL does not): its own
/// encoder, an MLP trunk with the activation on every layer (no LayerNorm), and a mean head whose
/// kernel bound is 0.1 × Xavier's (`final_fc_init_scale = 0.01`). The std is the constant 1.
#[derive(Debug)]
pub struct MeanActor {
    enc: Encoder,
    trunk: LnMlp,
    head: Dense,
}

impl MeanActor {
    /// An actor under `p` with `hidden` widths.
    pub fn new(p: &Path, base: &Base, hidden: &[i64]) -> Result<Self, AgentError> {
        let enc = base.encoder(p)?;
        let feat = enc.features(&base.obs_shape);
        let last = hidden.last().copied().unwrap_or(feat);
        Ok(Self {
            trunk: LnMlp::new(&(p / "trunk"), feat, hidden, true, false),
            head: Dense::scaled(&(p / "mean"), last, base.act_dim, 0.01),
            enc,
        })
    }

    /// μ(obs), (B, d), unsquashed.
    pub fn mean(&self, obs: &Tensor) -> Tensor {
        self.head.forward(&self.trunk.forward(&self.enc.forward(obs)))
    }
}

/// The online networks of a baseline in one `VarStore`, each under its own top-level name
/// (`actor.…`, `critic.…`, `value.…`), stepped by one Adam; and the EMA targets in another
/// `VarStore` under the same names.
#[derive(Debug)]
pub struct OnlineNets {
    /// The online networks.
    pub vs: VarStore,
    /// Their EMA targets (a subset of the names).
    pub target: VarStore,
    /// The one optimiser.
    pub opt: AdamW,
}

impl OnlineNets {
    /// Wraps built stores: the targets are made equal to the online networks they shadow and
    /// frozen; Adam at `lr` with FQL's settings (β 0.9/0.999, ε 1e-8, no decay, no clipping).
    pub fn new(vs: VarStore, mut target: VarStore, lr: f64) -> Result<Self, AgentError> {
        let online = vs.variables();
        tch::no_grad(|| -> Result<(), AgentError> {
            for (name, mut t) in target.variables() {
                let src = online.get(&name).ok_or_else(|| AgentError::Config(format!("target {name} has no online network")))?;
                t.copy_(src);
            }
            Ok(())
        })?;
        target.freeze();
        let opt = AdamW::new(&vs, AdamWConfig { lr, weight_decay: 0.0, max_grad_norm: 0.0, ..AdamWConfig::default() });
        Ok(Self { vs, target, opt })
    }

    /// The gradients of `terms`, each (loss, the network it trains: a top-level name): each
    /// term's gradient is taken with respect to its own network's parameters only, so a term
    /// that runs through another network (the critic inside an actor loss) trains its owner
    /// alone, and the other network is frozen there (its inputs still carry gradient).
    pub fn gradients(&self, terms: &[(&Tensor, &str)]) -> Result<Vec<Tensor>, AgentError> {
        let (names, params) = (self.opt.names(), self.opt.params());
        let mut grads: Vec<Option<Tensor>> = (0..params.len()).map(|_| None).collect();
        for (loss, owner) in terms {
            let prefix = format!("{owner}.");
            let idx: Vec<usize> = (0..names.len()).filter(|&i| names[i].starts_with(&prefix)).collect();
            if idx.is_empty() {
                continue;
            }
            let inputs: Vec<&Tensor> = idx.iter().map(|&i| &params[i]).collect();
            // A loss outside autograd's graph would crash libtorch's engine: refuse it instead.
            if !loss.requires_grad() {
                return Err(AgentError::Config(format!("the loss of {owner} has no gradient graph")));
            }
            let got = Tensor::f_run_backward(&[*loss], &inputs, true, false)?;
            for (&i, g) in idx.iter().zip(got) {
                if g.defined() {
                    grads[i] = Some(match grads[i].take() {
                        Some(acc) => acc + g,
                        None => g,
                    });
                }
            }
        }
        Ok(grads.into_iter().zip(params).map(|(g, p)| g.unwrap_or_else(|| p.zeros_like())).collect())
    }

    /// Target ← τ·(pre-step online) + (1 − τ)·target for the targets under `ema_owners`, then
    /// one Adam step with `grads` ([`OnlineNets::gradients`]) on every online parameter (a
    /// network without a term this step still moves by Adam's momentum, as in the reference).
    pub fn step(&mut self, grads: Vec<Tensor>, ema_owners: &[&str], tau: f64) {
        let online = self.vs.variables();
        tch::no_grad(|| {
            for (name, mut t) in self.target.variables() {
                if ema_owners.iter().any(|o| name.starts_with(&format!("{o}.")))
                    && let Some(o) = online.get(&name)
                {
                    let _ = t.lerp_(o, tau);
                }
            }
        });
        let _ = self.opt.apply_given(grads);
    }

    /// Every tensor: `online/…`, `target/…`, `opt/m|v/…`.
    pub fn named_tensors(&self) -> Vec<(String, Tensor)> {
        let mut out = named_vars(&[("online", &self.vs), ("target", &self.target)]);
        out.extend(self.opt.state_tensors("opt"));
        out
    }

    /// Restores [`OnlineNets::named_tensors`] and the optimiser's step; names what is missing.
    pub fn load(&mut self, tensors: &BTreeMap<String, Tensor>, opt_step: i64) -> Result<(), AgentError> {
        let device = self.vs.device();
        let get = |k: &str| tensors.get(k).map(|t| t.to_device(device));
        let mut missing = load_vars(&[("online", &self.vs), ("target", &self.target)], &get);
        missing.extend(self.opt.load_state("opt", &get));
        if !missing.is_empty() {
            return Err(AgentError::Shape(format!("checkpoint lacks or mismatches: {}", missing.join(", "))));
        }
        self.opt.step = opt_step;
        Ok(())
    }
}

/// Mean of a tensor as f64 (for metrics).
pub fn mean_f64(t: &Tensor) -> f64 {
    t.mean(Kind::Float).double_value(&[])
}

/// Implements [`crate::eval::policy::Policy`] for a baseline with a `base: Base` field and an
/// inherent `act(&self, obs) -> Tensor`.
macro_rules! baseline_policy {
    ($t:ty) => {
        impl crate::eval::policy::Policy for $t {
            fn obs_dim(&self) -> i64 {
                self.base.obs_dim()
            }

            fn act_dim(&self) -> i64 {
                self.base.act_dim
            }

            fn obs_shape(&self) -> Vec<i64> {
                self.base.obs_shape.clone()
            }

            fn frame_stack(&self) -> usize {
                self.base.frame_stack
            }

            fn act(&self, obs: &tch::Tensor) -> tch::Tensor {
                <$t>::act(self, obs)
            }
        }

        impl crate::algo::Agent for $t {
            fn config(&self) -> &crate::algo::AgentConfig {
                &self.base.cfg
            }

            fn steps_done(&self) -> i64 {
                self.base.step
            }

            fn update_reporting(&mut self, b: &crate::algo::Batch, report: bool) -> Result<crate::algo::Metrics, crate::algo::AgentError> {
                <$t>::update_reporting(self, b, report)
            }

            fn named_tensors(&self) -> Vec<(String, tch::Tensor)> {
                self.nets.named_tensors()
            }

            fn scalars(&self) -> serde_json::Value {
                self.base.scalars(self.nets.opt.step)
            }

            fn load(
                &mut self,
                tensors: &std::collections::BTreeMap<String, tch::Tensor>,
                scalars: &serde_json::Value,
            ) -> Result<(), crate::algo::AgentError> {
                let opt_step = self.base.load_scalars(scalars);
                self.nets.load(tensors, opt_step)
            }

            fn set_frame_stack(&mut self, frames: usize) {
                self.base.frame_stack = frames;
            }
        }
    };
}

pub(crate) use baseline_policy;
