//! IQL (Kostrikov et al. 2022) as FQL's repository implements it (`baselines.md` §4): an
//! expectile value V(s), a two-head critic regressed on r + γ·m·V(s'), and an actor extracted by
//! advantage-weighted regression (AWR) with a Gaussian of unit std (no tanh).
//!
//! Per iteration (one Adam step on the sum, every term from the pre-step weights):
//! - value: u = min_h Q̄_h(s, a) − V(s) with the **target** critic, L_V = mean(|τ_e − 𝟙(u < 0)|·u²);
//! - critic: y = r + γ·m·V(s') (value frozen), L_Q = mean_b Σ_h (Q_h(s, a) − y)² (a sum over the
//!   two heads, as the reference);
//! - actor: A = min_h Q_h(s, a) − V(s) with the **online** critic (frozen),
//!   w = min(exp(α·A), 100), L_π = −mean(w·log π(a|s)), log π = −½‖a − μ(s)‖² − (d/2)·log 2π;
//! - the critic's target: an EMA every iteration.
//!
//! α (`agent.iql.alpha`) is AWR's inverse temperature (0 is plain BC). Evaluation: clip(μ(s)).

use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::algo::agent::{AgentConfig, AgentError, Batch, Meter, Metrics};
use crate::algo::baseline::{Base, MeanActor, OnlineNets, QNet, VNet, baseline_policy};

/// IQL's settings (`agent.iql`), with the reference's defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IqlConfig {
    /// τ_e of the value's expectile regression, in (0, 1).
    pub expectile: f64,
    /// AWR's inverse temperature (β in the IQL paper); 0 is behaviour cloning.
    pub alpha: f64,
    /// Hidden widths of the actor, the value and each critic head.
    pub hidden_dims: Vec<i64>,
    /// LayerNorm in the critic and the value.
    pub layer_norm: bool,
    /// Adam's learning rate.
    pub lr: f64,
}

impl Default for IqlConfig {
    fn default() -> Self {
        Self { expectile: 0.9, alpha: 10.0, hidden_dims: vec![512; 4], layer_norm: true, lr: 3e-4 }
    }
}

/// The largest AWR weight (the reference clips exp(α·A) at 100).
pub const MAX_WEIGHT: f64 = 100.0;

/// The expectile loss mean(|τ − 𝟙(u < 0)|·u²) of residuals `u`.
pub fn expectile_loss(u: &Tensor, expectile: f64) -> Tensor {
    let w = u.lt(0.0).to_kind(Kind::Float) * (1.0 - 2.0 * expectile) + expectile;
    (w * u.square()).mean(Kind::Float)
}

/// AWR's loss −mean(w·log π(a|s)) with w = min(exp(α·A), 100) and log π of a unit-std Gaussian
/// at mean `mu` (B, d): −½‖a − μ‖² − (d/2)·log 2π. Returns the loss and the weights.
pub fn awr_loss(mu: &Tensor, actions: &Tensor, adv: &Tensor, alpha: f64) -> (Tensor, Tensor) {
    let w = tch::no_grad(|| (adv * alpha).exp().clamp_max(MAX_WEIGHT));
    let d = mu.size()[1] as f64;
    let log_prob = (mu - actions).square().sum_dim_intlist(-1, false, Kind::Float) * -0.5 - 0.5 * d * (2.0 * std::f64::consts::PI).ln();
    (-(&w * &log_prob).mean(Kind::Float), w)
}

/// The IQL agent.
#[derive(Debug)]
pub struct Iql {
    base: Base,
    nets: OnlineNets,
    actor: MeanActor,
    critic: QNet,
    value: VNet,
    target_critic: QNet,
}

impl Iql {
    /// Builds the networks (the target critic equal to the online one).
    pub fn new(cfg: AgentConfig, obs_shape: &[i64], act_dim: i64, device: Device, seed: u64) -> Result<Self, AgentError> {
        let base = Base::new(cfg, obs_shape, act_dim, device, seed)?;
        let c = base.cfg.iql.clone();
        let (vs, tvs) = (VarStore::new(device), VarStore::new(device));
        let actor = MeanActor::new(&(vs.root() / "actor"), &base, &c.hidden_dims)?;
        let critic = QNet::new(&(vs.root() / "critic"), &base, &c.hidden_dims, c.layer_norm)?;
        let value = VNet::new(&(vs.root() / "value"), &base, &c.hidden_dims, c.layer_norm)?;
        let target_critic = QNet::new(&(tvs.root() / "critic"), &base, &c.hidden_dims, c.layer_norm)?;
        let nets = OnlineNets::new(vs, tvs, c.lr)?;
        Ok(Self { base, nets, actor, critic, value, target_critic })
    }

    /// One iteration; metrics when `report`.
    pub fn update_reporting(&mut self, b: &Batch, report: bool) -> Result<Metrics, AgentError> {
        self.base.begin_update(b)?;
        let c = &self.base.cfg.iql;
        let mut m = Meter::new(report);
        // Value: the target critic's min over heads against V(s).
        let q_tar = tch::no_grad(|| self.target_critic.q(&self.target_critic.embed(&b.obs), &b.actions).amin(0, false));
        let v = self.value.v(&b.obs);
        let value_loss = expectile_loss(&(&q_tar - &v), c.expectile);
        // Critic: r + γ·m·V(s') with the value frozen; summed over the heads.
        let y = tch::no_grad(|| &b.rewards + &b.masks * self.value.v(&b.next_obs) * self.base.cfg.gamma);
        let q = self.critic.q(&self.critic.embed(&b.obs), &b.actions);
        let critic_loss = (&q - y.unsqueeze(0)).square().sum_dim_intlist(0, false, Kind::Float).mean(Kind::Float);
        // Actor: AWR with the online critic and value, frozen.
        let adv = tch::no_grad(|| q.amin(0, false) - &v);
        let mu = self.actor.mean(&b.obs);
        let (actor_loss, w) = awr_loss(&mu, &b.actions, &adv, c.alpha);
        m.put_t("losses/value", &value_loss);
        m.put_t("losses/critic", &critic_loss);
        m.put_t("losses/actor", &actor_loss);
        m.put("stats/q_data", || q.mean(Kind::Float).double_value(&[]));
        m.put("stats/v_mean", || v.mean(Kind::Float).double_value(&[]));
        m.put("stats/adv_mean", || adv.mean(Kind::Float).double_value(&[]));
        m.put("stats/awr_weight_mean", || w.mean(Kind::Float).double_value(&[]));
        m.put("losses/bc", || (&mu - &b.actions).square().mean(Kind::Float).double_value(&[]));
        let grads = self.nets.gradients(&[(&value_loss, "value"), (&critic_loss, "critic"), (&actor_loss, "actor")])?;
        self.nets.step(grads, &["critic"], self.base.cfg.tau);
        self.base.step += 1;
        Ok(m.m)
    }

    /// Evaluation actions clip(μ(s), −1, 1), (B, d).
    pub fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.mean(obs).clamp(-1.0, 1.0))
    }
}

baseline_policy!(Iql);
