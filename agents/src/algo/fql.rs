//! FQL (Park et al. 2025, flow Q-learning) as its repository implements it (`baselines.md` §2): a
//! flow-matching BC policy v_θ(s, x, t), a one-step policy μ_ω(s, z) distilled from it and
//! steered by the critic, and a two-head critic whose target uses the one-step policy.
//!
//! Per iteration (one Adam step on the sum, every term from the pre-step weights):
//! - critic: a' = clip(μ_ω(s', z'), −1, 1) with fresh z', y = r + γ·m·agg_h Q̄_h(s', a')
//!   (agg = mean, or min with `q_agg = "min"`), L_Q = mean_{h,b} (Q_h(s, a) − y)²;
//! - BC flow: x_t = (1 − t)·x₀ + t·a with x₀ ~ 𝒩(0, I), t ~ U[0, 1), L_flow = mean‖v_θ(s, x_t, t) − (a − x₀)‖²;
//! - one-step policy: â = sg(ODE_θ(s, z)) (Euler, `flow_steps` steps on the grid k/K, clipped at the
//!   end), L_distill = mean‖μ_ω(s, z) − â‖², L_q = −mean_b mean_h Q_h(s, clip(μ_ω(s, z))) (critic
//!   frozen; divided by sg(mean|Q|) with `normalize_q_loss`);
//!   L_actor = L_flow + α·L_distill + L_q;
//! - the critic's target: an EMA every iteration.
//!
//! Evaluation: clip(μ_ω(s, z), −1, 1) with z drawn afresh at every step (stochastic).

use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::algo::agent::{AgentConfig, AgentError, Batch, Meter, Metrics};
use crate::algo::baseline::{Base, OnlineNets, QNet, baseline_policy};
use crate::nn::encoder::Encoder;
use crate::nn::nets::LnMlp;

/// How the target's two heads are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QAgg {
    /// Mean of the heads (the default).
    Mean,
    /// Min of the heads.
    Min,
}

/// FQL's settings (`agent.fql`), with the reference's defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FqlConfig {
    /// α: weight of the distillation loss (0: no distillation, the one-step policy follows Q only).
    pub alpha: f64,
    /// Euler steps of the BC flow's sampler (the distillation target).
    pub flow_steps: i64,
    /// How the target critic's heads are combined in the TD target.
    pub q_agg: QAgg,
    /// Divide the actor's Q term by the batch mean of |Q| (off in the paper).
    pub normalize_q_loss: bool,
    /// Hidden widths of both policies and of each critic head.
    pub hidden_dims: Vec<i64>,
    /// LayerNorm in the critic.
    pub layer_norm: bool,
    /// LayerNorm in the two policies.
    pub actor_layer_norm: bool,
    /// Adam's learning rate.
    pub lr: f64,
}

impl Default for FqlConfig {
    fn default() -> Self {
        Self {
            alpha: 10.0,
            flow_steps: 10,
            q_agg: QAgg::Mean,
            normalize_q_loss: false,
            hidden_dims: vec![512; 4],
            layer_norm: true,
            actor_layer_norm: false,
            lr: 3e-4,
        }
    }
}

/// The point x_t = (1 − t)·x₀ + t·a of the linear path from noise `x0` to actions `a` at `t` (B, 1).
pub fn flow_path(x0: &Tensor, a: &Tensor, t: &Tensor) -> Tensor {
    (1.0 - t) * x0 + t * a
}

/// Flow matching's loss mean‖v − (a − x₀)‖² (over the batch and the action dimensions).
pub fn flow_matching_loss(v: &Tensor, x0: &Tensor, a: &Tensor) -> Tensor {
    (v - (a - x0)).square().mean(Kind::Float)
}

/// A policy network with its own encoder: v(s, x, t) for the BC flow, μ(s, z) for the one-step
/// policy (no time input).
#[derive(Debug)]
struct FlowNet {
    enc: Encoder,
    mlp: LnMlp,
}

impl FlowNet {
    fn new(p: &tch::nn::Path, base: &Base, with_time: bool, c: &FqlConfig) -> Result<Self, AgentError> {
        let enc = base.encoder(p)?;
        let inp = enc.features(&base.obs_shape) + base.act_dim + i64::from(with_time);
        let mut widths = c.hidden_dims.clone();
        widths.push(base.act_dim);
        Ok(Self { mlp: LnMlp::new(&(p / "mlp"), inp, &widths, false, c.actor_layer_norm), enc })
    }

    /// The network at (embedded s, x[, t]).
    fn forward(&self, s: &Tensor, x: &Tensor, t: Option<&Tensor>) -> Tensor {
        match t {
            Some(t) => self.mlp.forward(&Tensor::cat(&[s, x, t], 1)),
            None => self.mlp.forward(&Tensor::cat(&[s, x], 1)),
        }
    }
}

/// The FQL agent.
#[derive(Debug)]
pub struct Fql {
    base: Base,
    nets: OnlineNets,
    flow: FlowNet,
    onestep: FlowNet,
    critic: QNet,
    target_critic: QNet,
}

impl Fql {
    /// Builds the networks (the target critic equal to the online one).
    pub fn new(cfg: AgentConfig, obs_shape: &[i64], act_dim: i64, device: Device, seed: u64) -> Result<Self, AgentError> {
        let base = Base::new(cfg, obs_shape, act_dim, device, seed)?;
        let c = base.cfg.fql.clone();
        let (vs, tvs) = (VarStore::new(device), VarStore::new(device));
        let flow = FlowNet::new(&(vs.root() / "flow"), &base, true, &c)?;
        let onestep = FlowNet::new(&(vs.root() / "onestep"), &base, false, &c)?;
        let critic = QNet::new(&(vs.root() / "critic"), &base, &c.hidden_dims, c.layer_norm)?;
        let target_critic = QNet::new(&(tvs.root() / "critic"), &base, &c.hidden_dims, c.layer_norm)?;
        let nets = OnlineNets::new(vs, tvs, c.lr)?;
        Ok(Self { base, nets, flow, onestep, critic, target_critic })
    }

    /// ODE_θ(s, z): `flow_steps` Euler steps of the BC flow from `z` on the time grid k/K, the
    /// result clipped to [−1, 1] (no gradient). `s` is the flow encoder's embedding.
    pub fn flow_sample(&self, s: &Tensor, z: &Tensor) -> Tensor {
        tch::no_grad(|| {
            let k = self.base.cfg.fql.flow_steps.max(1);
            let rows = z.size()[0];
            let mut x = z.shallow_clone();
            for i in 0..k {
                let t = Tensor::full([rows, 1], i as f64 / k as f64, (Kind::Float, z.device()));
                x = &x + self.flow.forward(s, &x, Some(&t)) / k as f64;
            }
            x.clamp(-1.0, 1.0)
        })
    }

    /// Actions of the one-step policy for `obs` with noise `z`, clipped (no gradient).
    pub fn onestep_actions(&self, obs: &Tensor, z: &Tensor) -> Tensor {
        tch::no_grad(|| self.onestep.forward(&self.onestep.enc.forward(obs), z, None).clamp(-1.0, 1.0))
    }

    /// The Bellman target y (B) of `b` (no gradient).
    pub fn target(&self, b: &Batch) -> Tensor {
        tch::no_grad(|| {
            let z = Tensor::randn([b.obs.size()[0], self.base.act_dim], (Kind::Float, b.actions.device()));
            let a_next = self.onestep_actions(&b.next_obs, &z);
            let q = self.target_critic.q(&self.target_critic.embed(&b.next_obs), &a_next);
            let q = match self.base.cfg.fql.q_agg {
                QAgg::Mean => q.mean_dim(0, false, Kind::Float),
                QAgg::Min => q.amin(0, false),
            };
            &b.rewards + &b.masks * q * self.base.cfg.gamma
        })
    }

    /// One iteration; metrics when `report`.
    pub fn update_reporting(&mut self, b: &Batch, report: bool) -> Result<Metrics, AgentError> {
        self.base.begin_update(b)?;
        let c = &self.base.cfg.fql;
        let mut m = Meter::new(report);
        let (rows, d) = (b.obs.size()[0], self.base.act_dim);
        let f = (Kind::Float, b.actions.device());
        let y = self.target(b);
        let s_critic = self.critic.embed(&b.obs);
        let q = self.critic.q(&s_critic, &b.actions);
        let critic_loss = (&q - y.unsqueeze(0)).square().mean(Kind::Float);
        // BC flow matching on the linear path.
        let x0 = Tensor::randn([rows, d], f);
        let t = Tensor::rand([rows, 1], f);
        let s_flow = self.flow.enc.forward(&b.obs);
        let v = self.flow.forward(&s_flow, &flow_path(&x0, &b.actions, &t), Some(&t));
        let flow_loss = flow_matching_loss(&v, &x0, &b.actions);
        // Distillation into the one-step policy, and its Q term through the frozen critic.
        let z = Tensor::randn([rows, d], f);
        let target = self.flow_sample(&s_flow.detach(), &z);
        let mu = self.onestep.forward(&self.onestep.enc.forward(&b.obs), &z, None);
        let distill_loss = (&mu - &target).square().mean(Kind::Float);
        let q_pi = self.critic.q(&s_critic, &mu.clamp(-1.0, 1.0)).mean_dim(0, false, Kind::Float);
        let mut q_loss = -q_pi.mean(Kind::Float);
        if c.normalize_q_loss {
            q_loss *= tch::no_grad(|| q_pi.abs().mean(Kind::Float).reciprocal());
        }
        let onestep_loss = &distill_loss * c.alpha + &q_loss;
        m.put_t("losses/critic", &critic_loss);
        m.put_t("losses/bc", &flow_loss);
        m.put_t("losses/distill", &distill_loss);
        m.put_t("losses/q", &q_loss);
        m.put("losses/actor", || (&flow_loss + &onestep_loss).double_value(&[]));
        m.put("stats/q_data", || q.mean(Kind::Float).double_value(&[]));
        m.put("stats/q_policy", || q_pi.mean(Kind::Float).double_value(&[]));
        m.put("stats/target_mean", || y.mean(Kind::Float).double_value(&[]));
        let grads = self.nets.gradients(&[(&critic_loss, "critic"), (&flow_loss, "flow"), (&onestep_loss, "onestep")])?;
        self.nets.step(grads, &["critic"], self.base.cfg.tau);
        self.base.step += 1;
        Ok(m.m)
    }

    /// Evaluation actions: the one-step policy with fresh noise, clipped, (B, d).
    pub fn act(&self, obs: &Tensor) -> Tensor {
        let z = Tensor::randn([obs.size()[0], self.base.act_dim], (Kind::Float, self.base.device));
        self.onestep_actions(obs, &z)
    }
}

baseline_policy!(Fql);
