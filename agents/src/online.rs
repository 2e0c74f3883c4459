//! SAC's online training (the behaviour policies of the D4RL-style datasets): a replay buffer,
//! the collect-update-evaluate loop, policy snapshots and the replay as a dataset.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use nspg_envs::{Env, ResetOptions, Rng};
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use crate::algo::sac::{SacAgent, SacBatch, SacConfig};
use crate::eval::policy::state_obs;
use crate::{Context as _, ensure};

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
    pub fn to_arrays(&self) -> crate::Result<Vec<(&'static str, nspg_datasets::Array)>> {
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
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacRunConfig {
    /// Env steps in all.
    pub steps: usize,
    /// Seed of the env, the replay sampler and libtorch.
    pub seed: u64,
    /// Evaluate (deterministic actor) and save a policy snapshot every this many steps.
    pub eval_every: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// libtorch CPU threads.
    pub threads: i32,
    /// Also write the whole replay buffer as `replay.hdf5` (D4RL keys plus `next_observations`):
    /// the material of D4RL's `medium-replay`/`full-replay` datasets.
    pub save_replay: bool,
    /// The agent.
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

/// One evaluation of a SAC run, as [`train_sac`] reports it.
#[derive(Debug, Clone, Copy)]
pub struct SacEval {
    /// Env steps taken.
    pub step: usize,
    /// Mean return of the deterministic actor.
    pub eval_return: f64,
    /// The temperature α.
    pub alpha: f64,
}

/// Trains SAC online on envs made by `make_env` (one to collect, fresh ones to evaluate), writing
/// `metrics.jsonl`, `summary.json`, a policy snapshot `policies/step-<N>` per evaluation and,
/// with `save_replay`, `replay.hdf5` into `out`. `on_eval` hears of each evaluation as it ends.
pub fn train_sac(
    make_env: &dyn Fn() -> crate::Result<Box<dyn Env>>,
    cfg: &SacRunConfig,
    out: &Path,
    on_eval: &mut dyn FnMut(&SacEval),
) -> crate::Result<SacSummary> {
    ensure!(cfg.steps > 0 && cfg.eval_every > 0 && cfg.eval_episodes > 0, "steps, eval_every and eval_episodes must be positive");
    // A finished or running SAC run is never overwritten (its metrics would be truncated).
    ensure!(
        !out.join("metrics.jsonl").exists(),
        "{} already holds a SAC run (metrics.jsonl); choose another --out or remove it",
        out.display()
    );
    cfg.agent.validate()?;
    tch::set_num_threads(cfg.threads.max(1));
    // The env is checked before anything is written: a bad id or action box leaves no folder.
    let mut env = make_env()?;
    let (obs_dim, act_dim) = (env.observation_space().size(), env.action_space().size());
    ensure!(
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
                crate::bail!("SAC diverged at step {step}: {k} = {v}");
            }
        }
        if step % cfg.eval_every == 0 || step == cfg.steps {
            let envs = (0..cfg.eval_episodes).map(|_| make_env()).collect::<crate::Result<Vec<_>>>()?;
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
            on_eval(&SacEval { step, eval_return: r.mean_return, alpha: agent.alpha() });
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
