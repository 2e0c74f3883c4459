//! SAC (Haarnoja et al. 2018, CleanRL's `sac_continuous_action.py` layout) for the behaviour
//! policies that make D4RL-style `medium`/`expert` datasets here: a tanh-squashed Gaussian
//! actor, twin Q critics with Polyak targets, and a learned temperature α towards the target
//! entropy −|A|. Online training lives in [`crate::online::train_sac`]; a saved snapshot (actor only) is a
//! policy for `nspg dataset generate --policy` and `nspg render --policy`.
//!
//! Differences from CleanRL, all deliberate: Flax-style initialisation (the nets module; ReLU as
//! CleanRL, Mish selectable), the two critics as one 2-head ensemble (one batched matmul), and a
//! seeded replay sampler of our own so a run is reproducible.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::Context as _;
use serde::{Deserialize, Serialize};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::eval::policy::Policy;
use crate::nn::nets::{Activation, Critic, Mlp};
use crate::nn::optim::{AdamW, AdamWConfig, ema_update};

/// SAC hyperparameters (CleanRL's defaults where it has them; `nspg sac` sets `hidden_dims`,
/// `learning_starts` and `reward_scale` from its flags).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    /// Hidden widths of the actor and of each critic, comma separated.
    pub hidden_dims: Vec<i64>,
    /// Hidden widths of each critic where they differ from the actor's (OGBench's humanoid:
    /// 1024×3 critics beside a 256×256 actor); `None` uses `hidden_dims`.
    pub critic_hidden_dims: Option<Vec<i64>>,
    /// Actor learning rate.
    pub actor_lr: f64,
    /// Critic learning rate.
    pub critic_lr: f64,
    /// Temperature learning rate.
    pub alpha_lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Polyak rate τ of the target critics.
    pub tau: f64,
    /// Minibatch size.
    pub batch_size: i64,
    /// Replay capacity (transitions).
    pub buffer_size: usize,
    /// Uniform random actions before the first update.
    pub learning_starts: usize,
    /// One update every this many env steps (OGBench's `train_interval`; CleanRL: 1).
    pub train_interval: usize,
    /// Store a time-limit truncation as a termination, so the critics do not bootstrap past the
    /// episode's end (OGBench's `terminate_at_end`, used for its dribbling ant).
    pub terminate_at_end: bool,
    /// The critics' value is the minimum of the two heads (true: CleanRL, OGBench's default) or
    /// their mean (OGBench's humanoid: `min_q=False`), in the target and in the actor's loss.
    pub min_q: bool,
    /// Actor (and α) updates every this many critic updates, each time this many of them (CleanRL's delayed update).
    pub policy_frequency: usize,
    /// Initial temperature α.
    pub init_alpha: f64,
    /// Learn α towards the target entropy (false keeps `init_alpha`).
    pub autotune: bool,
    /// The entropy α is tuned towards; `None` is CleanRL's −|A|. Lower values make a less noisy
    /// policy: on the 24-joint Adroit hand −|A| keeps every finger shaking enough to drop the pen.
    pub target_entropy: Option<f64>,
    /// log σ bounds of the actor's Gaussian.
    pub log_std_range: (f64, f64),
    /// LayerNorm in the critics' hidden layers (RLPD's critics; CleanRL has none).
    pub critic_layer_norm: bool,
    /// The nonlinearity of both networks (CleanRL: ReLU).
    pub activation: Activation,
    /// Rewards are multiplied by this in the TD target (the replay keeps the env's rewards):
    /// `online-ant-xy-v0` pays the displacement of a 0.1 s step, so 10 makes it a velocity.
    pub reward_scale: f64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            hidden_dims: vec![256, 256],
            critic_hidden_dims: None,
            actor_lr: 3e-4,
            critic_lr: 1e-3,
            alpha_lr: 1e-3,
            gamma: 0.99,
            tau: 0.005,
            batch_size: 256,
            buffer_size: 1_000_000,
            learning_starts: 5000,
            train_interval: 1,
            terminate_at_end: false,
            min_q: true,
            policy_frequency: 2,
            init_alpha: 0.2,
            autotune: true,
            target_entropy: None,
            log_std_range: (-5.0, 2.0),
            critic_layer_norm: false,
            activation: Activation::Relu,
            reward_scale: 1.0,
        }
    }
}

impl SacConfig {
    /// Checks the settings a user can give (`nspg sac`'s flags, a `sac.json`): an error names the field.
    pub fn validate(&self) -> crate::Result<()> {
        crate::ensure!(self.batch_size > 0, "SAC needs batch_size > 0");
        crate::ensure!(self.policy_frequency > 0, "policy_frequency must be at least 1");
        crate::ensure!(self.train_interval > 0, "train_interval (`nspg sac --train-interval`) must be at least 1");
        for (name, lr) in [("actor_lr", self.actor_lr), ("critic_lr", self.critic_lr), ("alpha_lr", self.alpha_lr)] {
            crate::ensure!(lr.is_finite() && lr > 0.0, "{name} (`nspg sac --lr`) = {lr}: must be a finite number > 0");
        }
        crate::ensure!(
            self.reward_scale.is_finite() && self.reward_scale > 0.0,
            "reward_scale = {}: must be a finite number > 0",
            self.reward_scale
        );
        crate::ensure!(
            self.init_alpha.is_finite() && self.init_alpha > 0.0,
            "init_alpha (`nspg sac --alpha`) = {}: the temperature must be a finite number > 0",
            self.init_alpha
        );
        if let Some(h) = self.target_entropy {
            crate::ensure!(h.is_finite(), "target_entropy = {h}: must be a finite number");
        }
        self.check_widths()
    }

    /// Checks the hidden widths (`--hidden`, `--critic-hidden`, a snapshot's `sac.json`): at least
    /// one layer, each in 1..=65536.
    fn check_widths(&self) -> crate::Result<()> {
        for (name, dims) in [("hidden_dims", Some(&self.hidden_dims)), ("critic_hidden_dims", self.critic_hidden_dims.as_ref())] {
            let Some(dims) = dims else { continue };
            crate::ensure!(!dims.is_empty(), "{name} is empty: SAC needs at least one hidden layer");
            for (i, &h) in dims.iter().enumerate() {
                crate::ensure!((1..=65_536).contains(&h), "{name}[{i}] = {h}: must be in 1..=65536");
            }
        }
        Ok(())
    }
}

/// The tanh-Gaussian actor: mean and log σ heads of one MLP.
#[derive(Debug)]
struct Actor {
    net: Mlp,
    act_dim: i64,
    log_std_range: (f64, f64),
}

impl Actor {
    fn new(p: &tch::nn::Path, obs_dim: i64, act_dim: i64, cfg: &SacConfig) -> Self {
        let net = Mlp::with_activation(p, obs_dim, &cfg.hidden_dims, 2 * act_dim, cfg.activation);
        Self { net, act_dim, log_std_range: cfg.log_std_range }
    }

    /// Mean and log σ (squashed into the configured range as CleanRL does).
    fn dist(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let out = self.net.forward(obs);
        let parts = out.split(self.act_dim, -1);
        let (lo, hi) = self.log_std_range;
        let log_std = lo + 0.5 * (hi - lo) * (parts[1].tanh() + 1.0);
        (parts[0].shallow_clone(), log_std)
    }

    /// A reparameterised sample in (−1, 1) and its log-probability (B,).
    fn sample(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let (mean, log_std) = self.dist(obs);
        let std = log_std.exp();
        let eps = mean.randn_like();
        let x = &mean + &std * &eps;
        let y = x.tanh();
        let normal_lp: Tensor = eps.square() * -0.5 - &log_std - 0.5 * (2.0 * std::f64::consts::PI).ln();
        let squash: Tensor = (y.square().neg() + (1.0 + 1e-6)).log();
        let lp = (normal_lp - squash).sum_dim_intlist(&[-1i64][..], false, Kind::Float);
        (y, lp)
    }

    /// The deterministic action tanh(mean).
    fn mode(&self, obs: &Tensor) -> Tensor {
        self.dist(obs).0.tanh()
    }
}

/// A SAC learner: actor, twin critics and their targets, temperature, optimisers.
#[derive(Debug)]
pub struct SacAgent {
    /// The hyperparameters.
    pub cfg: SacConfig,
    /// State dimension.
    pub obs_dim: i64,
    /// Action dimension.
    pub act_dim: i64,
    /// Updates done.
    pub step: i64,
    device: Device,
    actor_vs: VarStore,
    actor: Actor,
    critic_vs: VarStore,
    critic: Critic,
    target_vs: VarStore,
    target: Critic,
    alpha_vs: VarStore,
    log_alpha: Tensor,
    actor_opt: AdamW,
    critic_opt: AdamW,
    alpha_opt: AdamW,
}

/// One SAC minibatch (float32 tensors on the agent's device).
#[derive(Debug)]
pub struct SacBatch {
    /// States (B, obs).
    pub obs: Tensor,
    /// Actions (B, act) in [-1, 1].
    pub actions: Tensor,
    /// Rewards (B,).
    pub rewards: Tensor,
    /// Next states (B, obs).
    pub next_obs: Tensor,
    /// 1 − terminated (B,): time-limit truncations keep bootstrapping.
    pub masks: Tensor,
}

fn adam(lr: f64) -> AdamWConfig {
    AdamWConfig { lr, weight_decay: 0.0, max_grad_norm: 0.0, ..AdamWConfig::default() }
}

/// Checks the sizes networks are built from (a corrupt `sac.json` or a bad `--hidden` must be an
/// error naming the field, not a panic inside libtorch or a gigabyte allocation).
fn check_sizes(cfg: &SacConfig, obs_dim: i64, act_dim: i64) -> crate::Result<()> {
    let max = crate::checkpoint::MAX_OBS_SIZE;
    crate::ensure!((1..=max).contains(&obs_dim), "obs_dim = {obs_dim}: must be in 1..={max}");
    crate::ensure!((1..=max).contains(&act_dim), "act_dim = {act_dim}: must be in 1..={max}");
    cfg.check_widths()
}

impl SacAgent {
    /// Fresh networks for (obs_dim, act_dim) on `device`; the target critics start equal to the online ones.
    pub fn new(cfg: SacConfig, obs_dim: i64, act_dim: i64, device: Device, seed: u64) -> crate::Result<Self> {
        check_sizes(&cfg, obs_dim, act_dim)?;
        cfg.validate()?;
        tch::manual_seed(i64::try_from(seed % (1 << 62)).unwrap_or(0));
        let actor_vs = VarStore::new(device);
        let actor = Actor::new(&(actor_vs.root() / "actor"), obs_dim, act_dim, &cfg);
        let critic_vs = VarStore::new(device);
        let critic_dims = cfg.critic_hidden_dims.clone().unwrap_or_else(|| cfg.hidden_dims.clone());
        let critic = Critic::with_activation(&(critic_vs.root() / "critic"), 2, obs_dim, act_dim, &critic_dims, cfg.activation)
            .with_layer_norm(cfg.critic_layer_norm);
        let mut target_vs = VarStore::new(device);
        let target = Critic::with_activation(&(target_vs.root() / "critic"), 2, obs_dim, act_dim, &critic_dims, cfg.activation)
            .with_layer_norm(cfg.critic_layer_norm);
        crate::nn::optim::hard_copy(&mut target_vs, &critic_vs)?;
        target_vs.freeze();
        let alpha_vs = VarStore::new(device);
        let log_alpha = alpha_vs.root().var("log_alpha", &[1], tch::nn::Init::Const(cfg.init_alpha.ln()));
        let (actor_opt, critic_opt, alpha_opt) = (
            AdamW::new(&actor_vs, adam(cfg.actor_lr)),
            AdamW::new(&critic_vs, adam(cfg.critic_lr)),
            AdamW::new(&alpha_vs, adam(cfg.alpha_lr)),
        );
        Ok(Self {
            cfg,
            obs_dim,
            act_dim,
            step: 0,
            device,
            actor_vs,
            actor,
            critic_vs,
            critic,
            target_vs,
            target,
            alpha_vs,
            log_alpha,
            actor_opt,
            critic_opt,
            alpha_opt,
        })
    }

    /// The two critic heads (2, B) as one value per row: their minimum, or their mean without `min_q`.
    fn reduce_heads(&self, q: &Tensor) -> Tensor {
        if self.cfg.min_q { q.min_dim(0, false).0 } else { q.mean_dim(0, false, Kind::Float) }
    }

    /// The entropy α is tuned towards: the configured one, else −|A|.
    pub fn target_entropy(&self) -> f64 {
        self.cfg.target_entropy.unwrap_or(-(self.act_dim as f64))
    }

    /// The current temperature α.
    pub fn alpha(&self) -> f64 {
        self.log_alpha.exp().double_value(&[0])
    }

    /// A stochastic action for each row of `obs` (exploration while collecting).
    pub fn sample_action(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.sample(&obs.to_device(self.device)).0)
    }

    /// One critic update, and (every `policy_frequency` steps) that many actor/α updates and
    /// a target update; returns the losses.
    pub fn update(&mut self, b: &SacBatch) -> BTreeMap<String, f64> {
        let mut m = BTreeMap::new();
        let alpha = self.log_alpha.exp().detach();
        let target_q = tch::no_grad(|| {
            let (na, nlp) = self.actor.sample(&b.next_obs);
            let q = self.reduce_heads(&self.target.forward(&b.next_obs, &na));
            &b.rewards * self.cfg.reward_scale + self.cfg.gamma * &b.masks * (q - &alpha * nlp)
        });
        let q = self.critic.forward(&b.obs, &b.actions);
        let critic_loss = (&q - target_q.unsqueeze(0)).square().mean(Kind::Float) * 2.0;
        let _ = self.critic_opt.backward_step(&critic_loss);
        m.insert("losses/critic".into(), critic_loss.double_value(&[]));
        m.insert("stats/q_data".into(), q.mean(Kind::Float).double_value(&[]));
        if self.step % self.cfg.policy_frequency as i64 == 0 {
            for _ in 0..self.cfg.policy_frequency {
                let (a, lp) = self.actor.sample(&b.obs);
                let qpi = self.reduce_heads(&self.critic.forward(&b.obs, &a));
                let alpha = self.log_alpha.exp().detach();
                let actor_loss = (&alpha * &lp - qpi).mean(Kind::Float);
                let _ = self.actor_opt.backward_step(&actor_loss);
                // The critic's gradients from this pass are discarded by its next zero_grad.
                m.insert("losses/actor".into(), actor_loss.double_value(&[]));
                m.insert("stats/entropy".into(), -lp.mean(Kind::Float).double_value(&[]));
                if self.cfg.autotune {
                    let target_entropy = self.target_entropy();
                    let alpha_loss = (-self.log_alpha.exp() * (lp.detach() + target_entropy)).mean(Kind::Float);
                    let _ = self.alpha_opt.backward_step(&alpha_loss);
                    m.insert("losses/alpha".into(), alpha_loss.double_value(&[]));
                }
            }
        }
        ema_update(&self.target_vs, &self.critic_vs, self.cfg.tau);
        m.insert("stats/alpha".into(), self.alpha());
        self.step += 1;
        m
    }

    /// The networks' stores by checkpoint prefix.
    fn stores(&self) -> [(&'static str, &VarStore); 4] {
        [("actor", &self.actor_vs), ("critic", &self.critic_vs), ("critic_target", &self.target_vs), ("alpha", &self.alpha_vs)]
    }

    /// Every tensor of the training state, by name (actor, critics, targets, α, optimiser moments):
    /// what a resumable SAC run saves.
    pub fn named_tensors(&self) -> Vec<(String, Tensor)> {
        let mut out = crate::nn::named_vars(&self.stores());
        out.extend(self.actor_opt.state_tensors("opt_actor"));
        out.extend(self.critic_opt.state_tensors("opt_critic"));
        out.extend(self.alpha_opt.state_tensors("opt_alpha"));
        out
    }

    /// The scalar training state that goes beside [`SacAgent::named_tensors`].
    pub fn scalars(&self) -> serde_json::Value {
        serde_json::json!({
            "step": self.step, "obs_dim": self.obs_dim, "act_dim": self.act_dim,
            "actor_opt_step": self.actor_opt.step, "critic_opt_step": self.critic_opt.step, "alpha_opt_step": self.alpha_opt.step,
        })
    }

    /// Restores what [`SacAgent::named_tensors`] and [`SacAgent::scalars`] wrote; an error names
    /// every tensor that is missing or has another shape.
    pub fn load(&mut self, tensors: &BTreeMap<String, Tensor>, scalars: &serde_json::Value) -> crate::Result<()> {
        let num = |k: &str| scalars.get(k).and_then(serde_json::Value::as_i64);
        crate::ensure!(
            num("obs_dim") == Some(self.obs_dim) && num("act_dim") == Some(self.act_dim),
            "the checkpoint is for obs_dim {:?}, act_dim {:?}; this agent has {} and {}",
            num("obs_dim"),
            num("act_dim"),
            self.obs_dim,
            self.act_dim
        );
        let get = |k: &str| tensors.get(k).map(|t| t.to_device(self.device));
        let mut missing = crate::nn::load_vars(&self.stores(), &get);
        missing.extend(self.actor_opt.load_state("opt_actor", &get));
        missing.extend(self.critic_opt.load_state("opt_critic", &get));
        missing.extend(self.alpha_opt.load_state("opt_alpha", &get));
        crate::ensure!(missing.is_empty(), "the checkpoint lacks or mismatches: {}", missing.join(", "));
        self.step = num("step").unwrap_or(0);
        self.actor_opt.step = num("actor_opt_step").unwrap_or(0);
        self.critic_opt.step = num("critic_opt_step").unwrap_or(0);
        self.alpha_opt.step = num("alpha_opt_step").unwrap_or(0);
        Ok(())
    }

    /// Writes the actor (the policy) to `dir`: `actor.ot` and `sac.json` (config, dims, step).
    /// The snapshot is written into a temporary folder (removed on any error) and swapped in;
    /// an older snapshot in `dir` is moved aside first and removed only once the new one is in
    /// place, so a failed save never leaves `dir` without a policy.
    pub fn save_policy(&self, dir: &Path, note: &serde_json::Value) -> crate::Result<PathBuf> {
        let tmp = dir.with_extension("tmp");
        let _ = fs::remove_dir_all(&tmp);
        let written = (|| -> crate::Result<()> {
            fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
            self.actor_vs.save(tmp.join("actor.ot")).context("saving the actor")?;
            let meta = serde_json::json!({
                "kind": "sac-policy", "obs_dim": self.obs_dim, "act_dim": self.act_dim, "step": self.step,
                "config": self.cfg, "note": note,
            });
            crate::checkpoint::write_atomic(&tmp.join("sac.json"), &serde_json::to_vec_pretty(&meta)?)
        })();
        if let Err(e) = written {
            let _ = fs::remove_dir_all(&tmp);
            return Err(e);
        }
        crate::checkpoint::replace_dir(&tmp, dir, &dir.with_extension("old"))?;
        Ok(dir.to_path_buf())
    }
}

/// A saved SAC actor, for acting only (CPU).
#[derive(Debug)]
pub struct SacPolicy {
    obs_dim: i64,
    act_dim: i64,
    _vs: VarStore,
    actor: Actor,
    /// Sample from the Gaussian (true) or act with tanh(mean) (false).
    pub stochastic: bool,
}

impl SacPolicy {
    /// Whether `dir` holds a saved SAC actor.
    pub fn is_sac_policy(dir: &Path) -> bool {
        dir.join("sac.json").is_file() && dir.join("actor.ot").is_file()
    }

    /// Loads a policy written by [`SacAgent::save_policy`].
    pub fn load(dir: &Path) -> crate::Result<Self> {
        let meta: serde_json::Value =
            serde_json::from_slice(&fs::read(dir.join("sac.json")).with_context(|| format!("reading {}", dir.join("sac.json").display()))?)
                .with_context(|| format!("{}: sac.json is not valid JSON", dir.display()))?;
        crate::ensure!(meta["kind"] == "sac-policy", "{}: sac.json is not a SAC policy", dir.display());
        let cfg: SacConfig = serde_json::from_value(meta["config"].clone()).context("sac.json config is invalid")?;
        let dim = |k: &str| meta[k].as_i64().with_context(|| format!("sac.json lacks {k}"));
        let (obs_dim, act_dim) = (dim("obs_dim")?, dim("act_dim")?);
        check_sizes(&cfg, obs_dim, act_dim).with_context(|| format!("{}: sac.json", dir.display()))?;
        let mut vs = VarStore::new(Device::Cpu);
        let actor = Actor::new(&(vs.root() / "actor"), obs_dim, act_dim, &cfg);
        vs.load(dir.join("actor.ot")).with_context(|| format!("loading {}", dir.join("actor.ot").display()))?;
        Ok(Self { obs_dim, act_dim, _vs: vs, actor, stochastic: true })
    }
}

impl Policy for SacPolicy {
    fn obs_dim(&self) -> i64 {
        self.obs_dim
    }

    fn act_dim(&self) -> i64 {
        self.act_dim
    }

    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| if self.stochastic { self.actor.sample(obs).0 } else { self.actor.mode(obs) })
    }
}

impl Policy for SacAgent {
    fn obs_dim(&self) -> i64 {
        self.obs_dim
    }

    fn act_dim(&self) -> i64 {
        self.act_dim
    }

    /// The deterministic action (evaluation).
    fn act(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.actor.mode(&obs.to_device(self.device))).to_device(Device::Cpu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(rows: i64, obs: i64, act: i64) -> SacBatch {
        SacBatch {
            obs: Tensor::randn([rows, obs], (Kind::Float, Device::Cpu)),
            actions: Tensor::rand([rows, act], (Kind::Float, Device::Cpu)) * 2.0 - 1.0,
            rewards: Tensor::randn([rows], (Kind::Float, Device::Cpu)),
            next_obs: Tensor::randn([rows, obs], (Kind::Float, Device::Cpu)),
            masks: Tensor::ones([rows], (Kind::Float, Device::Cpu)),
        }
    }

    #[test]
    fn a_loaded_learner_is_the_saved_one_and_a_mismatch_names_the_tensor() {
        let cfg = SacConfig { hidden_dims: vec![16, 16], ..SacConfig::default() };
        let mut a = SacAgent::new(cfg.clone(), 3, 2, Device::Cpu, 1).expect("agent");
        for _ in 0..5 {
            a.update(&batch(8, 3, 2));
        }
        let saved: BTreeMap<String, Tensor> = a.named_tensors().into_iter().map(|(n, t)| (n, t.copy())).collect();
        let mut b = SacAgent::new(cfg.clone(), 3, 2, Device::Cpu, 2).expect("agent");
        b.load(&saved, &a.scalars()).expect("load");
        assert_eq!((b.step, b.alpha()), (5, a.alpha()));
        for (n, t) in b.named_tensors() {
            assert!(t.equal(&saved[&n]), "{n} differs after load");
        }
        // The optimisers' step counts (Adam's bias correction) come back with their moments.
        let steps = |x: &SacAgent| (x.actor_opt.step, x.critic_opt.step, x.alpha_opt.step);
        assert_eq!(steps(&b), steps(&a));
        assert!(steps(&a).0 > 0 && steps(&a).1 == 5);
        let mut wide = SacAgent::new(SacConfig { hidden_dims: vec![32, 16], ..cfg.clone() }, 3, 2, Device::Cpu, 2).expect("agent");
        let err = wide.load(&saved, &a.scalars()).expect_err("other widths").to_string();
        assert!(err.contains("actor/") && err.contains("shape"), "{err}");
        let mut other = SacAgent::new(cfg, 4, 2, Device::Cpu, 2).expect("agent");
        let err = other.load(&saved, &a.scalars()).expect_err("other dims").to_string();
        assert!(err.contains("obs_dim Some(3)"), "{err}");
    }

    #[test]
    fn ogbench_s_options_shape_the_critics_and_bad_values_name_their_field() {
        // Critics of their own widths: three 8-wide hidden layers beside a 16×16 actor.
        let cfg = SacConfig { hidden_dims: vec![16, 16], critic_hidden_dims: Some(vec![8, 8, 8]), min_q: false, ..SacConfig::default() };
        let a = SacAgent::new(cfg.clone(), 3, 2, Device::Cpu, 1).expect("agent");
        let shapes: BTreeMap<String, Vec<i64>> = a.named_tensors().into_iter().map(|(n, t)| (n, t.size())).collect();
        let critic_widths: Vec<i64> = shapes
            .iter()
            .filter(|(n, _)| n.starts_with("critic/") && !n.starts_with("critic_target"))
            .map(|(_, s)| *s.last().unwrap_or(&0))
            .collect();
        assert!(critic_widths.contains(&8) && !critic_widths.contains(&16), "{shapes:?}");
        assert!(shapes.iter().any(|(n, s)| n.starts_with("actor/") && s.contains(&16)), "{shapes:?}");
        // min_q = false takes the mean of the two heads, true their minimum.
        let q = Tensor::from_slice(&[1.0f32, 4.0, 3.0, 2.0]).view([2, 2]);
        assert_eq!(Vec::<f32>::try_from(a.reduce_heads(&q)).expect("vec"), [2.0, 3.0]);
        let b = SacAgent::new(SacConfig { min_q: true, ..cfg.clone() }, 3, 2, Device::Cpu, 1).expect("agent");
        assert_eq!(Vec::<f32>::try_from(b.reduce_heads(&q)).expect("vec"), [1.0, 2.0]);
        let bad = [
            (SacConfig { critic_hidden_dims: Some(vec![8, 0]), ..cfg.clone() }, "critic_hidden_dims[1] = 0"),
            (SacConfig { critic_hidden_dims: Some(vec![]), ..cfg.clone() }, "critic_hidden_dims is empty"),
            (SacConfig { train_interval: 0, ..cfg.clone() }, "train_interval"),
            (SacConfig { critic_lr: 0.0, ..cfg.clone() }, "critic_lr (`nspg sac --lr`) = 0"),
            (SacConfig { actor_lr: f64::NAN, ..cfg.clone() }, "actor_lr"),
        ];
        for (c, needle) in bad {
            let err = c.validate().expect_err(needle).to_string();
            assert!(err.contains(needle), "{err}");
        }
    }
}
