//! SAC (Haarnoja et al. 2018, CleanRL's `sac_continuous_action.py` layout) for the behaviour
//! policies that make D4RL-style `medium`/`expert` datasets here: a tanh-squashed Gaussian
//! actor, twin Q critics with Polyak targets, and a learned temperature α towards the target
//! entropy −|A|. Online training lives in [`train_sac`]; a saved snapshot (actor only) is a
//! policy for `nspg dataset generate --policy` and `nspg render --policy`.
//!
//! Differences from CleanRL, all deliberate: Flax-style initialisation (the nets module; ReLU as
//! CleanRL, Mish selectable), the two critics as one 2-head ensemble (one batched matmul), and a
//! seeded replay sampler of our own so a run is reproducible.

use crate::eval::policy::state_obs;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Context;
use nspg_envs::{Env, ResetOptions, Rng};
use serde::{Deserialize, Serialize};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::eval::policy::Policy;
use crate::nn::nets::{Activation, Critic, Mlp};
use crate::nn::optim::{AdamW, AdamWConfig, ema_update};

/// SAC hyperparameters (CleanRL's defaults where it has them; those with a flag are `nspg sac`'s arguments).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    /// Hidden widths of the actor and of each critic, comma separated.
    #[arg(long = "hidden", value_delimiter = ',', default_values_t = SacConfig::default().hidden_dims)]
    pub hidden_dims: Vec<i64>,
    /// Actor learning rate.
    #[arg(skip = SacConfig::default().actor_lr)]
    pub actor_lr: f64,
    /// Critic learning rate.
    #[arg(skip = SacConfig::default().critic_lr)]
    pub critic_lr: f64,
    /// Temperature learning rate.
    #[arg(skip = SacConfig::default().alpha_lr)]
    pub alpha_lr: f64,
    /// Discount γ.
    #[arg(skip = SacConfig::default().gamma)]
    pub gamma: f64,
    /// Polyak rate τ of the target critics.
    #[arg(skip = SacConfig::default().tau)]
    pub tau: f64,
    /// Minibatch size.
    #[arg(skip = SacConfig::default().batch_size)]
    pub batch_size: i64,
    /// Replay capacity (transitions).
    #[arg(skip = SacConfig::default().buffer_size)]
    pub buffer_size: usize,
    /// Uniform random actions before the first update.
    #[arg(long, default_value_t = SacConfig::default().learning_starts)]
    pub learning_starts: usize,
    /// Actor (and α) updates every this many critic updates, each time this many of them (CleanRL's delayed update).
    #[arg(skip = SacConfig::default().policy_frequency)]
    pub policy_frequency: usize,
    /// Initial temperature α.
    #[arg(skip = SacConfig::default().init_alpha)]
    pub init_alpha: f64,
    /// Learn α towards the target entropy −|A| (false keeps `init_alpha`).
    #[arg(skip = SacConfig::default().autotune)]
    pub autotune: bool,
    /// log σ bounds of the actor's Gaussian.
    #[arg(skip = SacConfig::default().log_std_range)]
    pub log_std_range: (f64, f64),
    /// The nonlinearity of both networks (CleanRL: ReLU).
    #[arg(skip = SacConfig::default().activation)]
    pub activation: Activation,
    /// Rewards are multiplied by this in the TD target (the replay keeps the env's rewards):
    /// `online-ant-xy-v0` pays the displacement of a 0.1 s step, so 10 makes it a velocity.
    #[arg(long, default_value_t = SacConfig::default().reward_scale)]
    pub reward_scale: f64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            hidden_dims: vec![256, 256],
            actor_lr: 3e-4,
            critic_lr: 1e-3,
            alpha_lr: 1e-3,
            gamma: 0.99,
            tau: 0.005,
            batch_size: 256,
            buffer_size: 1_000_000,
            learning_starts: 5000,
            policy_frequency: 2,
            init_alpha: 0.2,
            autotune: true,
            log_std_range: (-5.0, 2.0),
            activation: Activation::Relu,
            reward_scale: 1.0,
        }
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
    _alpha_vs: VarStore,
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
fn check_sizes(cfg: &SacConfig, obs_dim: i64, act_dim: i64) -> anyhow::Result<()> {
    let max = crate::checkpoint::MAX_OBS_SIZE;
    anyhow::ensure!((1..=max).contains(&obs_dim), "obs_dim = {obs_dim}: must be in 1..={max}");
    anyhow::ensure!((1..=max).contains(&act_dim), "act_dim = {act_dim}: must be in 1..={max}");
    anyhow::ensure!(!cfg.hidden_dims.is_empty(), "hidden_dims is empty: SAC needs at least one hidden layer");
    for (i, &h) in cfg.hidden_dims.iter().enumerate() {
        anyhow::ensure!((1..=65_536).contains(&h), "hidden_dims[{i}] = {h}: must be in 1..=65536");
    }
    Ok(())
}

impl SacAgent {
    /// Fresh networks for (obs_dim, act_dim) on `device`; the target critics start equal to the online ones.
    pub fn new(cfg: SacConfig, obs_dim: i64, act_dim: i64, device: Device, seed: u64) -> anyhow::Result<Self> {
        check_sizes(&cfg, obs_dim, act_dim)?;
        anyhow::ensure!(cfg.batch_size > 0, "SAC needs batch_size > 0");
        anyhow::ensure!(cfg.policy_frequency > 0, "policy_frequency must be at least 1");
        anyhow::ensure!(
            cfg.reward_scale.is_finite() && cfg.reward_scale > 0.0,
            "reward_scale = {}: must be a finite number > 0",
            cfg.reward_scale
        );
        tch::manual_seed(i64::try_from(seed % (1 << 62)).unwrap_or(0));
        let actor_vs = VarStore::new(device);
        let actor = Actor::new(&(actor_vs.root() / "actor"), obs_dim, act_dim, &cfg);
        let critic_vs = VarStore::new(device);
        let critic = Critic::with_activation(&(critic_vs.root() / "critic"), 2, obs_dim, act_dim, &cfg.hidden_dims, cfg.activation);
        let mut target_vs = VarStore::new(device);
        let target = Critic::with_activation(&(target_vs.root() / "critic"), 2, obs_dim, act_dim, &cfg.hidden_dims, cfg.activation);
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
            _alpha_vs: alpha_vs,
            log_alpha,
            actor_opt,
            critic_opt,
            alpha_opt,
        })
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
            let q = self.target.forward(&b.next_obs, &na).min_dim(0, false).0;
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
                let qpi = self.critic.forward(&b.obs, &a).min_dim(0, false).0;
                let alpha = self.log_alpha.exp().detach();
                let actor_loss = (&alpha * &lp - qpi).mean(Kind::Float);
                let _ = self.actor_opt.backward_step(&actor_loss);
                // The critic's gradients from this pass are discarded by its next zero_grad.
                m.insert("losses/actor".into(), actor_loss.double_value(&[]));
                m.insert("stats/entropy".into(), -lp.mean(Kind::Float).double_value(&[]));
                if self.cfg.autotune {
                    let target_entropy = -(self.act_dim as f64);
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

    /// Writes the actor (the policy) to `dir`: `actor.ot` and `sac.json` (config, dims, step).
    /// The snapshot is written into a temporary folder (removed on any error) and swapped in;
    /// an older snapshot in `dir` is moved aside first and removed only once the new one is in
    /// place, so a failed save never leaves `dir` without a policy.
    pub fn save_policy(&self, dir: &Path, note: &serde_json::Value) -> anyhow::Result<PathBuf> {
        let tmp = dir.with_extension("tmp");
        let _ = fs::remove_dir_all(&tmp);
        let written = (|| -> anyhow::Result<()> {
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
        let old = dir.with_extension("old");
        let had_old = dir.exists();
        if had_old {
            let _ = fs::remove_dir_all(&old);
            fs::rename(dir, &old).with_context(|| format!("moving the old snapshot {} aside", dir.display()))?;
        }
        if let Err(e) = fs::rename(&tmp, dir) {
            if had_old {
                let _ = fs::rename(&old, dir);
            }
            let _ = fs::remove_dir_all(&tmp);
            return Err(e).with_context(|| format!("renaming {} to {}", tmp.display(), dir.display()));
        }
        if had_old {
            let _ = fs::remove_dir_all(&old);
        }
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
    pub fn load(dir: &Path) -> anyhow::Result<Self> {
        let meta: serde_json::Value =
            serde_json::from_slice(&fs::read(dir.join("sac.json")).with_context(|| format!("reading {}", dir.join("sac.json").display()))?)
                .with_context(|| format!("{}: sac.json is not valid JSON", dir.display()))?;
        anyhow::ensure!(meta["kind"] == "sac-policy", "{}: sac.json is not a SAC policy", dir.display());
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

/// A fixed-capacity ring buffer of transitions, sampled uniformly with a seeded generator.
#[derive(Debug)]
pub struct ReplayBuffer {
    obs_dim: usize,
    act_dim: usize,
    cap: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    masks: Vec<f32>,
    truncated: Vec<bool>,
}

impl ReplayBuffer {
    /// An empty buffer for `cap` transitions.
    pub fn new(cap: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self {
            obs_dim,
            act_dim,
            cap: cap.max(1),
            len: 0,
            next: 0,
            obs: vec![],
            actions: vec![],
            rewards: vec![],
            next_obs: vec![],
            masks: vec![],
            truncated: vec![],
        }
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds (s, a, r, s', terminated, truncated), overwriting the oldest once full.
    pub fn push(&mut self, obs: &[f64], action: &[f64], reward: f64, next_obs: &[f64], terminated: bool, truncated: bool) {
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
        let (o, a) = (self.obs_dim, self.act_dim);
        if self.len < self.cap {
            self.obs.extend(f(obs));
            self.actions.extend(f(action));
            self.rewards.push(reward as f32);
            self.next_obs.extend(f(next_obs));
            self.masks.push(if terminated { 0.0 } else { 1.0 });
            self.truncated.push(truncated);
            self.len += 1;
        } else {
            let i = self.next;
            self.obs[i * o..(i + 1) * o].copy_from_slice(&f(obs));
            self.actions[i * a..(i + 1) * a].copy_from_slice(&f(action));
            self.rewards[i] = reward as f32;
            self.next_obs[i * o..(i + 1) * o].copy_from_slice(&f(next_obs));
            self.masks[i] = if terminated { 0.0 } else { 1.0 };
            self.truncated[i] = truncated;
        }
        self.next = (self.next + 1) % self.cap;
    }

    /// The stored transitions, oldest first, in D4RL's keys with explicit `next_observations`
    /// (`timeouts` marks time-limit truncations; the last row also ends the data).
    pub fn to_arrays(&self) -> anyhow::Result<Vec<(&'static str, nspg_datasets::Array)>> {
        use ndarray::{Array1, ArrayD, IxDyn};
        use nspg_datasets::Array;
        let (n, o, a) = (self.len, self.obs_dim, self.act_dim);
        let start = if self.len < self.cap { 0 } else { self.next };
        let order: Vec<usize> = (0..n).map(|k| (start + k) % n.max(1)).collect();
        let rows = |src: &[f32], d: usize| -> Vec<f32> { order.iter().flat_map(|&i| src[i * d..(i + 1) * d].iter().copied()).collect() };
        let terminals: Vec<bool> = order.iter().map(|&i| self.masks[i] == 0.0).collect();
        let mut timeouts: Vec<bool> = order.iter().map(|&i| self.truncated[i]).collect();
        if let (Some(t), Some(&term)) = (timeouts.last_mut(), terminals.last()) {
            *t = *t || !term;
        }
        Ok(vec![
            ("observations", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, o]), rows(&self.obs, o))?)),
            ("actions", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, a]), rows(&self.actions, a))?)),
            ("rewards", Array::F32(Array1::from(order.iter().map(|&i| self.rewards[i]).collect::<Vec<_>>()).into_dyn())),
            ("terminals", Array::Bool(Array1::from(terminals).into_dyn())),
            ("timeouts", Array::Bool(Array1::from(timeouts).into_dyn())),
            ("next_observations", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, o]), rows(&self.next_obs, o))?)),
        ])
    }

    /// `b` transitions drawn uniformly (with replacement) as tensors on `device`.
    pub fn sample(&self, b: usize, rng: &mut Rng, device: Device) -> SacBatch {
        let (o, a) = (self.obs_dim, self.act_dim);
        let idx: Vec<usize> = (0..b).map(|_| (rng.next_f64() * self.len as f64) as usize % self.len.max(1)).collect();
        let rows = |src: &[f32], d: usize| -> Tensor {
            let v: Vec<f32> = idx.iter().flat_map(|&i| src[i * d..(i + 1) * d].iter().copied()).collect();
            Tensor::from_slice(&v).view([b as i64, d as i64]).to_device(device)
        };
        let col = |src: &[f32]| Tensor::from_slice(&idx.iter().map(|&i| src[i]).collect::<Vec<f32>>()).to_device(device);
        SacBatch {
            obs: rows(&self.obs, o),
            actions: rows(&self.actions, a),
            rewards: col(&self.rewards),
            next_obs: rows(&self.next_obs, o),
            masks: col(&self.masks),
        }
    }
}

/// Settings of one online SAC run.
#[derive(Debug, Clone, Serialize, Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct SacRunConfig {
    /// Env steps in all.
    #[arg(long, default_value_t = SacRunConfig::default().steps)]
    pub steps: usize,
    /// Seed of the env, the replay sampler and libtorch.
    #[arg(long, default_value_t = SacRunConfig::default().seed)]
    pub seed: u64,
    /// Evaluate (deterministic actor) and save a policy snapshot every this many steps.
    #[arg(long, default_value_t = SacRunConfig::default().eval_every)]
    pub eval_every: usize,
    /// Episodes per evaluation.
    #[arg(long, default_value_t = SacRunConfig::default().eval_episodes)]
    pub eval_episodes: usize,
    /// libtorch CPU threads.
    #[arg(long, default_value_t = SacRunConfig::default().threads)]
    pub threads: i32,
    /// Also write the whole replay buffer as `replay.hdf5` (D4RL keys plus `next_observations`):
    /// the material of D4RL's `medium-replay`/`full-replay` datasets.
    #[arg(long)]
    pub save_replay: bool,
    /// The agent.
    #[command(flatten)]
    pub agent: SacConfig,
}

impl Default for SacRunConfig {
    fn default() -> Self {
        Self { steps: 300_000, seed: 0, eval_every: 10_000, eval_episodes: 5, threads: 1, save_replay: false, agent: SacConfig::default() }
    }
}

/// What a SAC run produced.
#[derive(Debug, Clone, Serialize)]
pub struct SacSummary {
    /// Env steps taken.
    pub steps: usize,
    /// (step, mean evaluation return) at each evaluation.
    pub evals: Vec<(usize, f64)>,
    /// The policy snapshot directory of each evaluation, in order.
    pub policies: Vec<PathBuf>,
    /// Mean return of the training episodes that ended.
    pub train_returns: Vec<f64>,
}

/// Trains SAC online on envs made by `make_env` (one to collect, fresh ones to evaluate), writing
/// `metrics.jsonl`, `summary.json`, a policy snapshot `policies/step-<N>` per evaluation and,
/// with `save_replay`, `replay.hdf5` into `out`.
pub fn train_sac(
    make_env: &dyn Fn() -> anyhow::Result<Box<dyn Env>>,
    cfg: &SacRunConfig,
    out: &Path,
    quiet: bool,
) -> anyhow::Result<SacSummary> {
    anyhow::ensure!(cfg.steps > 0 && cfg.eval_every > 0 && cfg.eval_episodes > 0, "steps, eval_every and eval_episodes must be positive");
    // A finished or running SAC run is never overwritten (its metrics would be truncated).
    anyhow::ensure!(
        !out.join("metrics.jsonl").exists(),
        "{} already holds a SAC run (metrics.jsonl); choose another --out or remove it",
        out.display()
    );
    tch::set_num_threads(cfg.threads.max(1));
    // The env is checked before anything is written: a bad id or action box leaves no folder.
    let mut env = make_env()?;
    let (obs_dim, act_dim) = (env.observation_space().size(), env.action_space().size());
    anyhow::ensure!(
        env.action_space().low.iter().all(|&x| x == -1.0) && env.action_space().high.iter().all(|&x| x == 1.0),
        "SAC here acts in [-1, 1]; {} has another action box",
        env.spec().id
    );
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let device = if tch::Cuda::is_available() { Device::Cuda(0) } else { Device::Cpu };
    let mut agent = SacAgent::new(cfg.agent.clone(), obs_dim as i64, act_dim as i64, device, cfg.seed)?;
    let mut buffer = ReplayBuffer::new(cfg.agent.buffer_size, obs_dim, act_dim);
    let mut rng = Rng::seed_from_u64(cfg.seed ^ 0x5ac0_5ac0);
    crate::checkpoint::write_atomic(&out.join("config.json"), &serde_json::to_vec_pretty(cfg)?)?;
    let metrics_path = out.join("metrics.jsonl");
    let mut metrics = fs::File::create(&metrics_path).with_context(|| format!("creating {}", metrics_path.display()))?;
    let mut obs = state_obs(env.reset(Some(cfg.seed), &ResetOptions::default())?.0)?;
    let mut summary = SacSummary { steps: 0, evals: vec![], policies: vec![], train_returns: vec![] };
    let (mut ret, mut last) = (0.0, BTreeMap::new());
    for step in 1..=cfg.steps {
        let action: Vec<f64> = if step <= cfg.agent.learning_starts {
            env.action_space().sample(&mut rng)
        } else {
            let t = agent.sample_action(&crate::data::obs_tensor(std::slice::from_ref(&obs), device)).to_device(Device::Cpu);
            Vec::<f32>::try_from(t.view([-1]))?.into_iter().map(f64::from).collect()
        };
        let s = env.step(&action)?;
        let next = state_obs(s.obs)?;
        buffer.push(&obs, &action, s.reward, &next, s.terminated, s.truncated);
        ret += s.reward;
        obs = next;
        if s.terminated || s.truncated {
            summary.train_returns.push(ret);
            ret = 0.0;
            obs = state_obs(env.reset(None, &ResetOptions::default())?.0)?;
        }
        if step > cfg.agent.learning_starts {
            let batch = buffer.sample(cfg.agent.batch_size as usize, &mut rng, device);
            last = agent.update(&batch);
            if let Some((k, v)) = last.iter().find(|(_, v)| !v.is_finite()) {
                anyhow::bail!("SAC diverged at step {step}: {k} = {v}");
            }
        }
        if step % cfg.eval_every == 0 || step == cfg.steps {
            let envs = (0..cfg.eval_episodes).map(|_| make_env()).collect::<anyhow::Result<Vec<_>>>()?;
            let r = crate::eval::evaluate_envs(&agent, envs, 1_000_000 + cfg.seed, Device::Cpu)?;
            let dir = out.join("policies").join(format!("step-{step:09}"));
            agent.save_policy(&dir, &serde_json::json!({"eval_return": r.mean_return, "env_step": step}))?;
            summary.evals.push((step, r.mean_return));
            summary.policies.push(dir);
            let mut row = serde_json::json!({"step": step, "eval/return": r.mean_return, "eval/length": r.mean_length});
            for (k, v) in &last {
                row[k] = serde_json::json!(v);
            }
            if let Some(tr) = summary.train_returns.last() {
                row["stats/episode_return"] = serde_json::json!(tr);
            }
            use std::io::Write as _;
            writeln!(metrics, "{row}")?;
            if !quiet {
                eprintln!("sac step {step}: eval return {:.1} (alpha {:.3})", r.mean_return, agent.alpha());
            }
        }
    }
    summary.steps = cfg.steps;
    if cfg.save_replay {
        let id = env.spec().id.clone();
        let steps = cfg.steps.to_string();
        let attrs = [("env_id", id.as_str()), ("behaviour", "sac replay buffer"), ("env_steps", steps.as_str())];
        nspg_datasets::write_hdf5(&out.join("replay.hdf5"), &buffer.to_arrays()?, &attrs, true)?;
    }
    crate::checkpoint::write_atomic(&out.join("summary.json"), &serde_json::to_vec_pretty(&summary)?)?;
    Ok(summary)
}
