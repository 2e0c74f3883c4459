//! ReBRAC (Tarasov et al. 2023) as FQL's repository implements it (`baselines.md` §3): TD3 + BC
//! with LayerNorm critics. A deterministic actor π(s) = tanh(μ(s)), two critic heads, target
//! policy smoothing, BC penalties in the actor's loss (α_a) and in the critic's target (α_c), and
//! an actor update (with the EMA of both targets) every `actor_freq`-th iteration only.
//!
//! Per iteration i = 1, 2, … (one Adam step on the sum, every term from the pre-step weights):
//! - critic: ã = clip(tanh(μ̄(s')) + clip(σ·ε, −c, c), −1, 1),
//!   y = r + γ·m·(min_h Q̄_h(s', ã) − α_c·Σ_j (ã_j − a'_j)²) with a' the dataset's next action,
//!   L_Q = mean_{h,b} (Q_h(s, a) − y)²;
//! - actor (i mod actor_freq = 0): a_π = tanh(μ(s)), q = min_h Q_h(s, a_π) (critic frozen),
//!   L_π = −mean(q)/sg(mean|q|) + α_a·mean_b Σ_j (a_π − a)²;
//! - targets (the same iterations): θ̄ ← τ·θ + (1 − τ)·θ̄ for the critic and the actor.
//!
//! Evaluation: tanh(μ(s)), deterministic.

use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::algo::agent::{AgentConfig, AgentError, Batch, Meter, Metrics};
use crate::algo::baseline::{Base, MeanActor, OnlineNets, QNet, baseline_policy};

/// ReBRAC's settings (`agent.rebrac`), with the reference's defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RebracConfig {
    /// α_a: weight of the actor's BC penalty, a squared error summed over action dimensions (the
    /// default 0 is plain TD3 with LayerNorm: set it per task).
    pub alpha_actor: f64,
    /// α_c: weight of the critic target's BC penalty on the next action (0 by default).
    pub alpha_critic: f64,
    /// The actor and the targets update every this many iterations.
    pub actor_freq: i64,
    /// σ of the target policy's smoothing noise.
    pub actor_noise: f64,
    /// c: the smoothing noise is clipped to [−c, c].
    pub actor_noise_clip: f64,
    /// Hidden widths of the actor and of each critic head.
    pub hidden_dims: Vec<i64>,
    /// LayerNorm in the critic.
    pub layer_norm: bool,
    /// Adam's learning rate.
    pub lr: f64,
}

impl Default for RebracConfig {
    fn default() -> Self {
        Self {
            alpha_actor: 0.0,
            alpha_critic: 0.0,
            actor_freq: 2,
            actor_noise: 0.2,
            actor_noise_clip: 0.5,
            hidden_dims: vec![512; 4],
            layer_norm: true,
            lr: 3e-4,
        }
    }
}

/// The critic's target r + γ·m·(min_h q_h − α_c·Σ_j (ã_j − a'_j)²) from the target critic's
/// heads `q` (H, B) at the smoothed next actions `a_tilde` (B, d); `a_next_data` (B, d) is the
/// dataset's next action, read only when `alpha_critic` > 0.
pub fn critic_target(
    q: &Tensor,
    a_tilde: &Tensor,
    a_next_data: Option<&Tensor>,
    rewards: &Tensor,
    masks: &Tensor,
    gamma: f64,
    alpha_critic: f64,
) -> Tensor {
    let mut v = q.amin(0, false);
    if let Some(a) = a_next_data.filter(|_| alpha_critic > 0.0) {
        v -= (a_tilde - a).square().sum_dim_intlist(-1, false, Kind::Float) * alpha_critic;
    }
    rewards + masks * v * gamma
}

/// The actor's loss −mean(q)/sg(mean|q|) + α_a·mean_b Σ_j (a_π − a)², and its BC term, from the
/// online critic's min over heads `q_pi` (B) at the policy's actions `a_pi` (B, d).
pub fn actor_loss(q_pi: &Tensor, a_pi: &Tensor, a_data: &Tensor, alpha_actor: f64) -> (Tensor, Tensor) {
    let lam = tch::no_grad(|| q_pi.abs().mean(Kind::Float).reciprocal());
    let bc = (a_pi - a_data).square().sum_dim_intlist(-1, false, Kind::Float).mean(Kind::Float);
    (-(q_pi * &lam).mean(Kind::Float) + &bc * alpha_actor, bc)
}

/// The ReBRAC agent.
#[derive(Debug)]
pub struct Rebrac {
    base: Base,
    nets: OnlineNets,
    actor: MeanActor,
    critic: QNet,
    target_actor: MeanActor,
    target_critic: QNet,
}

impl Rebrac {
    /// Builds the networks (targets equal to the online ones).
    pub fn new(cfg: AgentConfig, obs_shape: &[i64], act_dim: i64, device: Device, seed: u64) -> Result<Self, AgentError> {
        let base = Base::new(cfg, obs_shape, act_dim, device, seed)?;
        let c = base.cfg.rebrac.clone();
        let (vs, tvs) = (VarStore::new(device), VarStore::new(device));
        let actor = MeanActor::new(&(vs.root() / "actor"), &base, &c.hidden_dims)?;
        let critic = QNet::new(&(vs.root() / "critic"), &base, &c.hidden_dims, c.layer_norm)?;
        let target_actor = MeanActor::new(&(tvs.root() / "actor"), &base, &c.hidden_dims)?;
        let target_critic = QNet::new(&(tvs.root() / "critic"), &base, &c.hidden_dims, c.layer_norm)?;
        let nets = OnlineNets::new(vs, tvs, c.lr)?;
        Ok(Self { base, nets, actor, critic, target_actor, target_critic })
    }

    /// Whether iteration `i` (1-based) updates the actor and the targets.
    pub fn is_actor_step(&self, i: i64) -> bool {
        i % self.base.cfg.rebrac.actor_freq.max(1) == 0
    }

    /// The Bellman target y (B) of `b` (no gradient).
    pub fn target(&self, b: &Batch) -> Result<Tensor, AgentError> {
        let c = &self.base.cfg.rebrac;
        tch::no_grad(|| {
            let a_next = self.target_actor.mean(&b.next_obs).tanh();
            let noise = (a_next.randn_like() * c.actor_noise).clamp(-c.actor_noise_clip, c.actor_noise_clip);
            let a_tilde = (a_next + noise).clamp(-1.0, 1.0);
            let q = self.target_critic.q(&self.target_critic.embed(&b.next_obs), &a_tilde);
            let a_data = match (c.alpha_critic > 0.0, b.next_actions.as_ref()) {
                (false, _) => None,
                (true, Some(a)) => Some(a),
                (true, None) => {
                    return Err(AgentError::Config("agent.rebrac.alpha_critic > 0 needs the dataset's next actions in the batch".into()));
                }
            };
            Ok(critic_target(&q, &a_tilde, a_data, &b.rewards, &b.masks, self.base.cfg.gamma, c.alpha_critic))
        })
    }

    /// One iteration; metrics when `report`.
    pub fn update_reporting(&mut self, b: &Batch, report: bool) -> Result<Metrics, AgentError> {
        self.base.begin_update(b)?;
        let mut m = Meter::new(report);
        let i = self.base.step + 1;
        let y = self.target(b)?;
        // The critic encodes obs once per update: its loss and the actor's Q term share it.
        let s_critic = self.critic.embed(&b.obs);
        let q = self.critic.q(&s_critic, &b.actions);
        let critic_loss = (&q - y.unsqueeze(0)).square().mean(Kind::Float);
        m.put_t("losses/critic", &critic_loss);
        m.put("stats/q_data", || q.mean(Kind::Float).double_value(&[]));
        m.put("stats/target_mean", || y.mean(Kind::Float).double_value(&[]));
        let actor_step = self.is_actor_step(i);
        let actor_loss = if actor_step {
            let a_pi = self.actor.mean(&b.obs).tanh();
            let q_pi = self.critic.q(&s_critic, &a_pi).amin(0, false);
            let (loss, bc) = actor_loss(&q_pi, &a_pi, &b.actions, self.base.cfg.rebrac.alpha_actor);
            m.put_t("losses/actor", &loss);
            m.put_t("losses/bc", &bc);
            m.put("stats/q_policy", || q_pi.mean(Kind::Float).double_value(&[]));
            Some(loss)
        } else {
            None
        };
        let mut terms = vec![(&critic_loss, "critic")];
        if let Some(l) = &actor_loss {
            terms.push((l, "actor"));
        }
        let grads = self.nets.gradients(&terms)?;
        let owners: &[&str] = if actor_step { &["actor", "critic"] } else { &[] };
        self.nets.step(grads, owners, self.base.cfg.tau);
        self.base.step += 1;
        Ok(m.m)
    }

    /// Evaluation actions tanh(μ(s)), (B, d).
    pub fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.mean(obs).tanh())
    }
}

baseline_policy!(Rebrac);
