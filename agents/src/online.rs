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
    terminals: Vec<bool>,
    truncated: Vec<bool>,
    cut_at_time_limit: bool,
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
            terminals: vec![],
            truncated: vec![],
            cut_at_time_limit: false,
        }
    }

    /// The same buffer, but a time-limit truncation stops the critics' bootstrapping as a
    /// termination does (OGBench's `terminate_at_end`); the exported replay keeps the env's flags.
    pub fn cutting_at_time_limits(mut self, cut: bool) -> Self {
        self.cut_at_time_limit = cut;
        self
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds (s, a, r, s', terminated, truncated), overwriting the oldest once full. The critics
    /// bootstrap from s' unless `terminated` (or `truncated`, for a buffer
    /// [`ReplayBuffer::cutting_at_time_limits`]).
    pub fn push(&mut self, obs: &[f64], action: &[f64], reward: f64, next_obs: &[f64], terminated: bool, truncated: bool) {
        let mask = if terminated || (truncated && self.cut_at_time_limit) { 0.0 } else { 1.0 };
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
        let (o, a) = (self.obs_dim, self.act_dim);
        if self.len < self.cap {
            self.obs.extend(f(obs));
            self.actions.extend(f(action));
            self.rewards.push(reward as f32);
            self.next_obs.extend(f(next_obs));
            self.masks.push(mask);
            self.terminals.push(terminated);
            self.truncated.push(truncated);
            self.len += 1;
        } else {
            let i = self.next;
            self.obs[i * o..(i + 1) * o].copy_from_slice(&f(obs));
            self.actions[i * a..(i + 1) * a].copy_from_slice(&f(action));
            self.rewards[i] = reward as f32;
            self.next_obs[i * o..(i + 1) * o].copy_from_slice(&f(next_obs));
            self.masks[i] = mask;
            self.terminals[i] = terminated;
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
        let terminals: Vec<bool> = order.iter().map(|&i| self.terminals[i]).collect();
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

    /// The buffer as named CPU tensors and its scalars (capacity, fill, write position), for a
    /// resumable run's checkpoint.
    fn to_tensors(&self) -> (Vec<(&'static str, Tensor)>, serde_json::Value) {
        let truncated: Vec<u8> = self.truncated.iter().map(|&t| u8::from(t)).collect();
        let terminals: Vec<u8> = self.terminals.iter().map(|&t| u8::from(t)).collect();
        let tensors = vec![
            ("obs", Tensor::from_slice(&self.obs)),
            ("actions", Tensor::from_slice(&self.actions)),
            ("rewards", Tensor::from_slice(&self.rewards)),
            ("next_obs", Tensor::from_slice(&self.next_obs)),
            ("masks", Tensor::from_slice(&self.masks)),
            ("truncated", Tensor::from_slice(&truncated)),
            ("terminals", Tensor::from_slice(&terminals)),
        ];
        let scalars =
            serde_json::json!({"cap": self.cap, "len": self.len, "next": self.next, "obs_dim": self.obs_dim, "act_dim": self.act_dim});
        (tensors, scalars)
    }

    /// Rebuilds a buffer from [`ReplayBuffer::to_tensors`]; every size is checked against the
    /// scalars, so a damaged checkpoint is an error naming the array, not a panic later.
    fn from_tensors(tensors: &BTreeMap<String, Tensor>, s: &serde_json::Value, obs_dim: usize, act_dim: usize) -> crate::Result<Self> {
        let num = |k: &str| -> crate::Result<usize> {
            s.get(k).and_then(serde_json::Value::as_u64).map(|v| v as usize).with_context(|| format!("the replay's '{k}' is missing"))
        };
        let (cap, len, next) = (num("cap")?, num("len")?, num("next")?);
        ensure!(
            num("obs_dim")? == obs_dim && num("act_dim")? == act_dim,
            "the replay holds obs_dim {}, act_dim {}; the env has {obs_dim} and {act_dim}",
            num("obs_dim")?,
            num("act_dim")?
        );
        ensure!(
            cap >= 1 && len <= cap && next < cap && (len == cap || next == len % cap),
            "the replay's cap {cap}, len {len}, next {next} disagree"
        );
        let f32s = |k: &str, per_row: usize| -> crate::Result<Vec<f32>> {
            let t = tensors.get(k).with_context(|| format!("the replay lacks '{k}'"))?;
            let v = Vec::<f32>::try_from(t.view([-1])).with_context(|| format!("the replay's '{k}' is not float32"))?;
            ensure!(v.len() == len * per_row, "the replay's '{k}' has {} values, not {len} rows of {per_row}", v.len());
            Ok(v)
        };
        let flags = |k: &str| -> crate::Result<Vec<bool>> {
            let t = tensors.get(k).with_context(|| format!("the replay lacks '{k}'"))?;
            let v = Vec::<u8>::try_from(t.view([-1])).with_context(|| format!("the replay's '{k}' is not uint8"))?;
            ensure!(v.len() == len, "the replay's '{k}' has {} values, not {len}", v.len());
            Ok(v.into_iter().map(|b| b != 0).collect())
        };
        Ok(Self {
            cut_at_time_limit: false,
            obs_dim,
            act_dim,
            cap,
            len,
            next,
            obs: f32s("obs", obs_dim)?,
            actions: f32s("actions", act_dim)?,
            rewards: f32s("rewards", 1)?,
            next_obs: f32s("next_obs", obs_dim)?,
            masks: f32s("masks", 1)?,
            terminals: flags("terminals")?,
            truncated: flags("truncated")?,
        })
    }

    /// Marks the newest transition as the end of its episode by time (a resumed run starts a new
    /// episode there, so the exported replay must not join the cut episode to the next).
    fn cut_last_episode(&mut self) {
        if self.len > 0 {
            let i = (self.next + self.cap - 1) % self.cap;
            self.truncated[i] = true;
        }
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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

/// The checkpoint a SAC run writes after each evaluation (`resume/` in its folder): the whole
/// training state, so that `--resume` continues from the last evaluation.
const RESUME_DIR: &str = "resume";

/// Seed of the collecting env's new episode and of libtorch when a run resumes at env step
/// `step` (a resumed run is reproducible, but its random streams are not those of an
/// uninterrupted run: the cut episode is not continued).
fn resume_seed(seed: u64, step: usize) -> u64 {
    seed ^ (step as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// The fields where two configs (as JSON) differ, as dotted paths.
fn config_diff(saved: &serde_json::Value, asked: &serde_json::Value, prefix: &str, out: &mut Vec<String>) {
    match (saved, asked) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let null = serde_json::Value::Null;
                let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                config_diff(a.get(k).unwrap_or(&null), b.get(k).unwrap_or(&null), &path, out);
            }
        }
        (a, b) if a != b => out.push(format!("{prefix} (the run has {a}, this call asks {b})")),
        _ => {}
    }
}

/// Writes the resume checkpoint of `out` atomically: a temporary folder swapped in for the old one.
fn save_resume(out: &Path, step: usize, agent: &SacAgent, buffer: &ReplayBuffer, rng: &Rng, summary: &SacSummary) -> crate::Result<()> {
    let dir = out.join(RESUME_DIR);
    let tmp = out.join(format!(".{RESUME_DIR}.tmp"));
    let _ = fs::remove_dir_all(&tmp);
    let written = (|| -> crate::Result<()> {
        fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let named = agent.named_tensors();
        let refs: Vec<(&str, &Tensor)> = named.iter().map(|(n, t)| (n.as_str(), t)).collect();
        Tensor::save_multi(&refs, tmp.join("agent.ot")).context("saving the agent")?;
        let (replay, replay_scalars) = buffer.to_tensors();
        let refs: Vec<(&str, &Tensor)> = replay.iter().map(|(n, t)| (*n, t)).collect();
        Tensor::save_multi(&refs, tmp.join("replay.ot")).context("saving the replay")?;
        let (rng_s, spare) = rng.state();
        let state = serde_json::json!({
            "env_step": step, "agent": agent.scalars(), "replay": replay_scalars,
            "rng": {"s": rng_s, "spare_normal_bits": spare}, "summary": summary,
        });
        crate::checkpoint::write_atomic(&tmp.join("state.json"), &serde_json::to_vec_pretty(&state)?)
    })();
    if let Err(e) = written {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    crate::checkpoint::replace_dir(&tmp, &dir, &out.join(format!(".{RESUME_DIR}.old")))
}

/// The training state read back from a resume checkpoint.
struct Resumed {
    step: usize,
    buffer: ReplayBuffer,
    rng: Rng,
    summary: SacSummary,
}

/// Reads `out`'s resume checkpoint into `agent`; every part is checked, so a damaged checkpoint
/// is an error naming the file and the part.
fn load_resume(out: &Path, agent: &mut SacAgent, obs_dim: usize, act_dim: usize) -> crate::Result<Resumed> {
    let dir = out.join(RESUME_DIR);
    let mut read = || -> crate::Result<Resumed> {
        let state: serde_json::Value = serde_json::from_slice(&fs::read(dir.join("state.json"))?).context("state.json is not JSON")?;
        let step = state["env_step"].as_u64().context("state.json lacks env_step")? as usize;
        let tensors: BTreeMap<String, Tensor> = Tensor::load_multi(dir.join("agent.ot")).context("reading agent.ot")?.into_iter().collect();
        agent.load(&tensors, &state["agent"])?;
        let replay: BTreeMap<String, Tensor> =
            Tensor::load_multi(dir.join("replay.ot")).context("reading replay.ot")?.into_iter().collect();
        let buffer = ReplayBuffer::from_tensors(&replay, &state["replay"], obs_dim, act_dim)?;
        let rng_s: [u64; 4] = serde_json::from_value(state["rng"]["s"].clone()).context("state.json's rng state")?;
        let spare: Option<u64> = serde_json::from_value(state["rng"]["spare_normal_bits"].clone()).context("state.json's rng state")?;
        let summary: SacSummary = serde_json::from_value(state["summary"].clone()).context("state.json's summary")?;
        ensure!(summary.evals.last().is_some_and(|e| e.0 == step), "state.json's evaluations do not end at its env_step {step}");
        Ok(Resumed { step, buffer, rng: Rng::from_state(rng_s, spare), summary })
    };
    read().with_context(|| format!("the resume checkpoint {} is unreadable", dir.display()))
}

/// Trains SAC online on envs made by `make_env` (one to collect, fresh ones to evaluate), writing
/// `metrics.jsonl`, `summary.json`, a policy snapshot `policies/step-<N>` per evaluation and,
/// with `save_replay`, `replay.hdf5` into `out`. After each evaluation the whole training state
/// goes to `out/resume` (replacing the last), and `resume` continues a run from there: the same
/// config is required except `steps` (which may grow) and `threads`/`save_replay`; the episode
/// running at the checkpoint is cut (a timeout in the replay) and a new one starts. `resume`
/// on a folder without a checkpoint starts the run. `on_eval` hears of each evaluation as it ends.
pub fn train_sac(
    make_env: &dyn Fn() -> crate::Result<Box<dyn Env>>,
    cfg: &SacRunConfig,
    out: &Path,
    resume: bool,
    on_eval: &mut dyn FnMut(&SacEval),
) -> crate::Result<SacSummary> {
    ensure!(cfg.steps > 0 && cfg.eval_every > 0 && cfg.eval_episodes > 0, "steps, eval_every and eval_episodes must be positive");
    let asked_resume = resume;
    let resume = resume && out.join(RESUME_DIR).join("state.json").is_file();
    // A finished or running SAC run is never overwritten (its metrics would be truncated): only
    // `--resume` on a run killed before its first evaluation (no rows yet) starts it again.
    let rows = fs::read_to_string(out.join("metrics.jsonl")).map(|t| t.lines().any(|l| !l.trim().is_empty()));
    ensure!(
        resume || rows.is_err() || (asked_resume && rows.as_ref().is_ok_and(|r| !r)),
        "{} already holds a SAC run (metrics.jsonl){}; choose another --out or remove it",
        out.display(),
        if asked_resume { " without a resume checkpoint to continue from" } else { "; pass --resume to continue it" }
    );
    cfg.agent.validate()?;
    if resume {
        let path = out.join("config.json");
        let saved: serde_json::Value = serde_json::from_slice(&fs::read(&path).with_context(|| format!("reading {}", path.display()))?)
            .with_context(|| format!("{} is not JSON", path.display()))?;
        let mut asked = serde_json::to_value(cfg)?;
        for k in ["steps", "threads", "save_replay"] {
            asked[k] = saved[k].clone();
        }
        let mut diff = vec![];
        config_diff(&saved, &asked, "", &mut diff);
        ensure!(diff.is_empty(), "--resume: {} was made with other settings: {}", out.display(), diff.join("; "));
    }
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
    let metrics_path = out.join("metrics.jsonl");
    let (first, mut buffer, mut rng, mut summary, mut obs);
    if resume {
        let r = load_resume(out, &mut agent, obs_dim, act_dim)?;
        ensure!(
            cfg.steps >= r.step,
            "--resume: {} already holds {} env steps; --steps {} would shorten it",
            out.display(),
            r.step,
            cfg.steps
        );
        crate::train::truncate_jsonl(&metrics_path, r.step as i64)?;
        tch::manual_seed(i64::try_from(resume_seed(cfg.seed, r.step) % (1 << 62)).unwrap_or(0));
        obs = state_obs(env.reset(Some(resume_seed(cfg.seed, r.step)), &ResetOptions::default())?.0)?;
        (first, buffer, rng, summary) = (r.step + 1, r.buffer.cutting_at_time_limits(cfg.agent.terminate_at_end), r.rng, r.summary);
        buffer.cut_last_episode();
    } else {
        let _ = fs::remove_dir_all(out.join(RESUME_DIR));
        let _ = fs::remove_file(&metrics_path);
        (first, buffer, rng) = (
            1,
            ReplayBuffer::new(cfg.agent.buffer_size, obs_dim, act_dim).cutting_at_time_limits(cfg.agent.terminate_at_end),
            Rng::seed_from_u64(cfg.seed ^ 0x5ac0_5ac0),
        );
        summary = SacSummary { steps: 0, evals: vec![], policies: vec![], train_returns: vec![] };
        obs = state_obs(env.reset(Some(cfg.seed), &ResetOptions::default())?.0)?;
    }
    crate::checkpoint::write_atomic(&out.join("config.json"), &serde_json::to_vec_pretty(cfg)?)?;
    let mut metrics = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&metrics_path)
        .with_context(|| format!("opening {}", metrics_path.display()))?;
    let (mut ret, mut last) = (0.0, BTreeMap::new());
    for step in first..=cfg.steps {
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
        if step > cfg.agent.learning_starts && step % cfg.agent.train_interval == 0 {
            let batch = buffer.sample(cfg.agent.batch_size as usize, &mut rng, device);
            last = agent.update(&batch);
            if let Some((k, v)) = last.iter().find(|(_, v)| !v.is_finite()) {
                crate::bail!("SAC diverged at step {step}: {k} = {v}");
            }
        }
        if step % cfg.eval_every == 0 || step == cfg.steps {
            let r = crate::eval::run_episodes_in_waves(
                &agent,
                make_env,
                cfg.eval_episodes,
                1_000_000 + cfg.seed,
                &ResetOptions::default(),
                Device::Cpu,
                &mut || (),
            )?
            .summary();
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
            metrics.flush()?;
            save_resume(out, step, &agent, &buffer, &rng, &summary)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminate_at_end_cuts_bootstrapping_at_the_time_limit_but_the_replay_keeps_the_env_s_flags() {
        for cut in [false, true] {
            let mut b = ReplayBuffer::new(10, 1, 1).cutting_at_time_limits(cut);
            b.push(&[0.0], &[0.0], 1.0, &[1.0], false, false);
            b.push(&[1.0], &[0.0], 1.0, &[2.0], false, true); // the time limit
            b.push(&[0.0], &[0.0], 1.0, &[1.0], true, false); // a real termination
            assert_eq!(b.masks, [1.0, if cut { 0.0 } else { 1.0 }, 0.0]);
            let arrays: BTreeMap<&str, nspg_datasets::Array> = b.to_arrays().expect("arrays").into_iter().collect();
            let flags = |k: &str| match &arrays[k] {
                nspg_datasets::Array::Bool(a) => a.iter().copied().collect::<Vec<bool>>(),
                _ => panic!("{k} is bool"),
            };
            assert_eq!(flags("terminals"), [false, false, true]);
            assert_eq!(flags("timeouts"), [false, true, false]);
            // The checkpoint keeps both: masks and the env's flags come back as they were.
            let (tensors, scalars) = b.to_tensors();
            let named: BTreeMap<String, Tensor> = tensors.into_iter().map(|(k, t)| (k.to_string(), t)).collect();
            let back = ReplayBuffer::from_tensors(&named, &scalars, 1, 1).expect("back");
            assert_eq!((back.masks, back.terminals, back.truncated), (b.masks.clone(), b.terminals.clone(), b.truncated.clone()));
        }
    }
}
