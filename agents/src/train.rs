//! `nspg train`: the offline training loop with evaluation, run directory, metrics (JSONL, CSV,
//! PNG curves), progress bar, atomic checkpoints of the whole training state, `--resume`, and a
//! NaN/inf guard that stops with the step and the last metrics while keeping the last good
//! checkpoint.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use tch::{Device, Tensor};

use crate::agent::{AgentConfig, Algo, DiffusionAgent, Metrics};
use crate::data::{EpochSampler, OfflineData, RewardTune};
use crate::eval::evaluate;

/// Settings of a training run (the `[train]` table of a config file).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// The task (a registered env id used for evaluation, e.g. hopper-medium-v2).
    pub task: String,
    /// The dataset file (D4RL HDF5, or .npz with D4RL/OGBench key names).
    pub dataset: PathBuf,
    /// Gradient steps.
    pub steps: i64,
    /// Batch size.
    pub batch_size: usize,
    /// Seed of networks, sampler and evaluation.
    pub seed: u64,
    /// Evaluate every this many steps (0 = only at the end).
    pub eval_every: i64,
    /// Episodes per evaluation (0 = no evaluation).
    pub eval_episodes: usize,
    /// The final score is the mean of the evaluations in the last this-many steps.
    pub final_window: i64,
    /// Log metrics every this many steps.
    pub log_every: i64,
    /// Write a checkpoint every this many steps (0 = only at the end).
    pub checkpoint_every: i64,
    /// Reward rescaling applied to the dataset.
    pub reward_tune: RewardTune,
    /// Use CUDA when libtorch sees a GPU.
    pub cuda_if_available: bool,
    /// libtorch intra-op threads (0 = libtorch's default).
    pub threads: i32,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            task: String::new(),
            dataset: PathBuf::new(),
            steps: 2_000_000,
            batch_size: 256,
            seed: 0,
            eval_every: 10_000,
            eval_episodes: 10,
            final_window: 50_000,
            log_every: 1000,
            checkpoint_every: 50_000,
            reward_tune: RewardTune::IqlLocomotion,
            cuda_if_available: true,
            threads: 0,
        }
    }
}

/// A whole run's configuration: `[train]` and `[agent]`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Loop settings.
    pub train: TrainConfig,
    /// Agent settings.
    pub agent: AgentConfig,
}

macro_rules! presets {
    ($($algo:literal / $task:literal),* $(,)?) => {
        /// The per-task presets shipped under `agents/configs/<algo>/<task>.toml`.
        pub fn preset(algo: Algo, task: &str) -> Option<&'static str> {
            let a = match algo { Algo::Nsac => "nsac", Algo::Dac => "dac", Algo::Bc => "bc" };
            match (a, task) {
                $(($algo, $task) => Some(include_str!(concat!("../configs/", $algo, "/", $task, ".toml"))),)*
                _ => None,
            }
        }
        /// (algo, task) pairs that have presets.
        pub fn preset_names() -> Vec<(&'static str, &'static str)> {
            vec![$(($algo, $task)),*]
        }
    };
}

presets! {
    "nsac" / "halfcheetah-medium-v2", "nsac" / "hopper-medium-v2", "nsac" / "walker2d-medium-v2",
    "nsac" / "halfcheetah-medium-replay-v2", "nsac" / "hopper-medium-replay-v2", "nsac" / "walker2d-medium-replay-v2",
    "nsac" / "halfcheetah-medium-expert-v2", "nsac" / "hopper-medium-expert-v2", "nsac" / "walker2d-medium-expert-v2",
    "nsac" / "antmaze-medium-play-v0", "nsac" / "antmaze-medium-diverse-v0",
    "nsac" / "antmaze-large-play-v0", "nsac" / "antmaze-large-diverse-v0",
    "dac" / "halfcheetah-medium-v2", "dac" / "hopper-medium-v2", "dac" / "walker2d-medium-v2",
    "dac" / "halfcheetah-medium-replay-v2", "dac" / "hopper-medium-replay-v2", "dac" / "walker2d-medium-replay-v2",
    "dac" / "halfcheetah-medium-expert-v2", "dac" / "hopper-medium-expert-v2", "dac" / "walker2d-medium-expert-v2",
}

/// Sets `path` (dotted, e.g. `agent.lambda`) in a TOML document to `value` (a TOML literal, or a
/// bare string).
pub fn set_override(doc: &mut toml::Value, path: &str, value: &str) -> anyhow::Result<()> {
    let parsed: toml::Value = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let mut cur = doc;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let table = cur.as_table_mut().with_context(|| format!("--set {path}: '{p}' is not inside a table"))?;
        if i + 1 == parts.len() {
            table.insert(p.to_string(), parsed);
            return Ok(());
        }
        cur = table.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    anyhow::bail!("--set needs KEY=VALUE with a non-empty key")
}

/// Resolves a run config: defaults ← preset of (algo, task) ← `--config` file ← `--set` overrides.
pub fn resolve_config(algo: Algo, task: &str, file: Option<&Path>, overrides: &[String]) -> anyhow::Result<RunConfig> {
    let mut doc = toml::Value::try_from(RunConfig::default())?;
    let mut layers: Vec<(String, String)> = Vec::new();
    if let Some(p) = preset(algo, task) {
        layers.push((format!("preset {algo:?}/{task}"), p.to_string()));
    }
    if let Some(f) = file {
        layers.push((f.display().to_string(), fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?));
    }
    for (name, text) in layers {
        let layer: toml::Table = text.parse().with_context(|| format!("{name} is not valid TOML"))?;
        merge(&mut doc, toml::Value::Table(layer));
    }
    for o in overrides {
        let (k, v) = o.split_once('=').with_context(|| format!("--set '{o}': expected KEY=VALUE"))?;
        set_override(&mut doc, k.trim(), v.trim())?;
    }
    set_override(&mut doc, "agent.algo", &format!("\"{}\"", format!("{algo:?}").to_lowercase()))?;
    set_override(&mut doc, "train.task", &format!("\"{task}\""))?;
    let cfg: RunConfig = doc.try_into().context("invalid configuration")?;
    cfg.validate()?;
    Ok(cfg)
}

impl RunConfig {
    /// Checks every count, size and rate against its allowed range, naming the field, so a bad
    /// value is an error before any run folder is touched (not a panic inside libtorch).
    pub fn validate(&self) -> anyhow::Result<()> {
        let (t, a) = (&self.train, &self.agent);
        at_least("train.steps", t.steps, 1)?;
        at_least("train.batch_size", t.batch_size as i64, 1)?;
        at_least("train.eval_every", t.eval_every, 0)?;
        at_least("train.log_every", t.log_every, 1)?;
        at_least("train.checkpoint_every", t.checkpoint_every, 0)?;
        at_least("train.final_window", t.final_window, 0)?;
        at_least("train.threads", i64::from(t.threads), 0)?;
        validate_agent(a)
    }
}

fn at_least(field: &str, v: i64, min: i64) -> anyhow::Result<()> {
    anyhow::ensure!(v >= min, "{field} = {v}: must be at least {min}");
    Ok(())
}

fn in_unit(field: &str, v: f64, open_low: bool) -> anyhow::Result<()> {
    let ok = v.is_finite() && v <= 1.0 && if open_low { v > 0.0 } else { v >= 0.0 };
    anyhow::ensure!(ok, "{field} = {v}: must be in {}0, 1]", if open_low { "(" } else { "[" });
    Ok(())
}

fn non_negative(field: &str, v: f64) -> anyhow::Result<()> {
    anyhow::ensure!(v.is_finite() && v >= 0.0, "{field} = {v}: must be a finite number >= 0");
    Ok(())
}

/// Checks the agent's sizes, counts and rates (see [`RunConfig::validate`]).
pub fn validate_agent(a: &AgentConfig) -> anyhow::Result<()> {
    anyhow::ensure!(!a.hidden_dims.is_empty(), "agent.hidden_dims is empty: give at least one layer width");
    for (i, &w) in a.hidden_dims.iter().enumerate() {
        anyhow::ensure!((1..=1 << 16).contains(&w), "agent.hidden_dims[{i}] = {w}: must be in 1..=65536");
    }
    anyhow::ensure!(
        a.time_dim >= 2 && a.time_dim % 2 == 0,
        "agent.time_dim = {}: must be an even number >= 2 (sin and cos halves)",
        a.time_dim
    );
    at_least("agent.time_hidden", a.time_hidden, 1)?;
    anyhow::ensure!((1..=1000).contains(&a.diffusion_steps), "agent.diffusion_steps = {}: must be in 1..=1000", a.diffusion_steps);
    at_least("agent.num_critics", a.num_critics, 1)?;
    at_least("agent.num_target_samples", a.num_target_samples, 1)?;
    at_least("agent.eval_candidates", a.eval_candidates, 1)?;
    at_least("agent.actor_ema_every", a.actor_ema_every, 1)?;
    at_least("agent.actor_ema_start", a.actor_ema_start, 0)?;
    at_least("agent.lr_decay_steps", a.lr_decay_steps, 0)?;
    at_least("agent.nsac.mc_samples", a.nsac.mc_samples, 1)?;
    in_unit("agent.gamma", a.gamma, false)?;
    in_unit("agent.tau", a.tau, true)?;
    for (field, v) in [
        ("agent.rho", a.rho),
        ("agent.eta", a.eta),
        ("agent.lambda", a.lambda),
        ("agent.weight_decay", a.weight_decay),
        ("agent.grad_clip", a.grad_clip),
    ] {
        non_negative(field, v)?;
    }
    for (field, v) in [("agent.actor_lr", a.actor_lr), ("agent.critic_lr", a.critic_lr)] {
        anyhow::ensure!(v.is_finite() && v > 0.0, "{field} = {v}: must be a finite number > 0");
    }
    Ok(())
}

fn merge(base: &mut toml::Value, layer: toml::Value) {
    match (base, layer) {
        (toml::Value::Table(b), toml::Value::Table(l)) => {
            for (k, v) in l {
                match b.get_mut(&k) {
                    Some(slot @ toml::Value::Table(_)) if v.is_table() => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, l) => *b = l,
    }
}

/// Picks the device and thread count of a run.
pub fn device_for(cfg: &TrainConfig) -> Device {
    if cfg.threads > 0 {
        tch::set_num_threads(cfg.threads);
    }
    if cfg.cuda_if_available { Device::cuda_if_available() } else { Device::Cpu }
}

/// What a finished run reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    /// The run directory.
    pub run_dir: PathBuf,
    /// Steps done.
    pub steps: i64,
    /// Mean of the evaluation scores in the final window (None without evaluation).
    pub final_score: Option<f64>,
    /// All (step, score) evaluations.
    pub evals: Vec<(i64, f64)>,
    /// Metrics of the last update.
    pub last_metrics: Metrics,
}

/// Writes a run file atomically (temporary file removed on every error path, fsync of the file
/// and its folder), naming the path in the error.
fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    nspg_datasets::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Writes a checkpoint directory atomically (temporary directory + rename) and points `latest` at it.
pub fn save_checkpoint(run_dir: &Path, agent: &DiffusionAgent, sampler: &EpochSampler, evals: &[(i64, f64)]) -> anyhow::Result<PathBuf> {
    let ck_root = run_dir.join("checkpoints");
    fs::create_dir_all(&ck_root)?;
    let name = format!("step-{:09}", agent.step);
    let tmp = ck_root.join(format!(".{name}.tmp"));
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp)?;
    let named = agent.named_tensors();
    let refs: Vec<(&str, &Tensor)> = named.iter().map(|(n, t)| (n.as_str(), t)).collect();
    Tensor::save_multi(&refs, tmp.join("tensors.ot")).context("saving tensors")?;
    let state = serde_json::json!({
        "agent": agent.scalars(), "sampler": sampler.state(), "evals": evals, "config": agent.cfg,
    });
    fs::write(tmp.join("state.json"), serde_json::to_vec_pretty(&state)?)?;
    let dst = ck_root.join(&name);
    let _ = fs::remove_dir_all(&dst);
    fs::rename(&tmp, &dst)?;
    write_atomic(&ck_root.join("latest"), name.as_bytes())?;
    // Keep the checkpoint just written and the newest one before it.
    let mut older: Vec<PathBuf> = fs::read_dir(&ck_root)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && *p != dst && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("step-")))
        .collect();
    older.sort();
    older.retain(|p| p.file_name() < dst.file_name());
    for old in older.iter().rev().skip(1) {
        let _ = fs::remove_dir_all(old);
    }
    Ok(dst)
}

/// The checkpoint folder that `checkpoints/latest` names: it must be a `step-N` folder inside
/// `ck_root` (never a path elsewhere on the machine).
pub fn latest_checkpoint(ck_root: &Path) -> anyhow::Result<PathBuf> {
    let latest = ck_root.join("latest");
    let name = fs::read_to_string(&latest).with_context(|| format!("reading {}", latest.display()))?;
    let name = name.trim();
    let ok = name.strip_prefix("step-").is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
    anyhow::ensure!(ok, "{}: '{name}' is not a checkpoint name (step-N)", latest.display());
    let dir = ck_root.join(name);
    anyhow::ensure!(dir.is_dir(), "{} names {name}, which is not a folder in {}", latest.display(), ck_root.display());
    Ok(dir)
}

/// Loads the latest checkpoint of `run_dir` into `agent` and `sampler`; returns the evaluations so far.
pub fn load_checkpoint(run_dir: &Path, agent: &mut DiffusionAgent, sampler: &mut EpochSampler) -> anyhow::Result<Vec<(i64, f64)>> {
    let ck_root = run_dir.join("checkpoints");
    anyhow::ensure!(ck_root.join("latest").is_file(), "{} has no checkpoint to resume from", run_dir.display());
    let dir = latest_checkpoint(&ck_root)?;
    let tensors = Tensor::load_multi(dir.join("tensors.ot")).with_context(|| format!("reading {}", dir.display()))?;
    let state: serde_json::Value = serde_json::from_slice(&fs::read(dir.join("state.json"))?)?;
    agent.load(&tensors.into_iter().collect(), &state["agent"])?;
    sampler.restore(&state["sampler"]).context("checkpoint sampler state is invalid")?;
    let evals = serde_json::from_value(state["evals"].clone()).unwrap_or_default();
    Ok(evals)
}

fn append_jsonl(path: &Path, row: &serde_json::Value) -> anyhow::Result<()> {
    let mut f = fs::OpenOptions::new().create(true).append(true).open(path)?;
    writeln!(f, "{row}")?;
    Ok(())
}

/// Keeps only the JSONL rows with `step <= max_step` (after a resume).
fn truncate_jsonl(path: &Path, max_step: i64) -> anyhow::Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let text = fs::read_to_string(path)?;
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| serde_json::from_str::<serde_json::Value>(l).ok().and_then(|v| v["step"].as_i64()).is_some_and(|s| s <= max_step))
        .collect();
    write_atomic(path, (kept.join("\n") + if kept.is_empty() { "" } else { "\n" }).as_bytes())
}

/// Rewrites metrics.jsonl as metrics.csv (union of keys, sorted).
pub fn jsonl_to_csv(jsonl: &Path, csv: &Path) -> anyhow::Result<()> {
    let rows: Vec<serde_json::Map<String, serde_json::Value>> = fs::read_to_string(jsonl)?
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok()?.as_object().cloned())
        .collect();
    let mut keys: Vec<String> = rows.iter().flat_map(|r| r.keys().cloned()).collect();
    keys.sort();
    keys.dedup();
    if let Some(pos) = keys.iter().position(|k| k == "step") {
        let k = keys.remove(pos);
        keys.insert(0, k);
    }
    let mut out = keys.join(",") + "\n";
    for r in &rows {
        let line: Vec<String> = keys.iter().map(|k| r.get(k).map(|v| v.to_string()).unwrap_or_default()).collect();
        out += &(line.join(",") + "\n");
    }
    write_atomic(csv, out.as_bytes())
}

/// How a training call runs (not part of the run's config).
#[derive(Debug, Clone, Copy, Default)]
pub struct TrainOptions {
    /// Continue from the latest checkpoint of the run directory.
    pub resume: bool,
    /// Replace a run already in the run directory (it is removed once the new run's first
    /// checkpoint is safely written). Without it (or `resume`), an existing run is an error.
    pub force: bool,
    /// No progress bar.
    pub quiet: bool,
    /// Stop (as if killed) after this step, without the end-of-run outputs (tests of `--resume`).
    pub stop_after: Option<i64>,
}

/// Trains according to `cfg` in `run_dir` (created; with `opts.resume`, continued from its latest
/// checkpoint).
pub fn train(cfg: &RunConfig, run_dir: &Path, opts: TrainOptions) -> anyhow::Result<RunSummary> {
    let TrainOptions { resume, force, quiet, stop_after } = opts;
    cfg.validate()?;
    let t = &cfg.train;
    let existing = run_files(run_dir);
    if !resume && !force && !existing.is_empty() {
        anyhow::bail!(
            "{} already holds a run ({}); pass --resume to continue it or --force to replace it",
            run_dir.display(),
            existing.join(", ")
        );
    }
    // --force trains into a sibling folder and swaps it in after its first checkpoint, so the old
    // run is lost only once the new one has something to show.
    let final_dir = run_dir.to_path_buf();
    let replacing = force && !resume && !existing.is_empty();
    let staging = replacing.then(|| sibling(run_dir, "replacing"));
    if let Some(st) = &staging {
        let _ = fs::remove_dir_all(st);
    }
    let mut run_dir: PathBuf = staging.clone().unwrap_or_else(|| final_dir.clone());
    let device = device_for(t);
    let mut data = OfflineData::from_file(&t.dataset)?;
    if t.eval_episodes > 0 {
        let env = nspg_envs::make(&t.task, &serde_json::Value::Null)?;
        data.check_dims(&t.dataset, env.observation_space().size(), env.action_space().size(), &t.task)?;
    }
    let reward_factor = data.tune_rewards(t.reward_tune);
    let dev_data = data.to_device(device);
    fs::create_dir_all(&run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
    let cfg_path = run_dir.join("config.toml");
    if resume {
        let saved: RunConfig = toml::from_str(&fs::read_to_string(&cfg_path).context("resume: config.toml missing")?)?;
        anyhow::ensure!(saved == *cfg, "resume: {} differs from the requested config", cfg_path.display());
    } else {
        write_atomic(&cfg_path, toml::to_string_pretty(cfg)?.as_bytes())?;
    }
    let mut agent = DiffusionAgent::new(cfg.agent.clone(), data.obs_dim as i64, data.act_dim as i64, device, t.seed)?;
    let mut sampler = EpochSampler::new(data.len(), t.seed);
    let mut metrics_path = run_dir.join("metrics.jsonl");
    let mut evals: Vec<(i64, f64)> = Vec::new();
    if resume {
        evals = load_checkpoint(&run_dir, &mut agent, &mut sampler)?;
        truncate_jsonl(&metrics_path, agent.step)?;
    } else {
        let _ = fs::remove_file(&metrics_path);
        append_jsonl(
            &run_dir.join("run.jsonl"),
            &serde_json::json!({"event": "start", "reward_factor": reward_factor,
            "device": format!("{device:?}"), "transitions": data.len()}),
        )?;
    }
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(t.steps as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {per_sec} eta {eta} {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(agent.step as u64);
    let mut last = Metrics::new();
    let mut last_eval = String::from("-");
    let mut last_good: Option<PathBuf> = None;
    while agent.step < t.steps {
        let batch = dev_data.batch(&sampler.next_batch(t.batch_size));
        let m = agent.update(&batch)?;
        if let Some((k, v)) = m.iter().find(|(_, v)| !v.is_finite()) {
            let ck = last_good.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "none yet".into());
            anyhow::bail!(
                "non-finite {k} = {v} at step {}; training stopped. Last metrics: {}. Last good checkpoint: {ck}",
                agent.step,
                serde_json::to_string(&last)?
            );
        }
        last = m;
        let step = agent.step;
        if step % t.log_every.max(1) == 0 || step == t.steps {
            let mut row = serde_json::to_value(&last)?;
            row["step"] = step.into();
            append_jsonl(&metrics_path, &row)?;
            bar.set_message(format!(
                "critic {:.3} actor {:.3} eval {last_eval}",
                last.get("losses/critic").copied().unwrap_or(f64::NAN),
                last.get("losses/actor").copied().unwrap_or(f64::NAN)
            ));
        }
        let eval_now = t.eval_episodes > 0 && ((t.eval_every > 0 && step % t.eval_every == 0) || step == t.steps);
        if eval_now {
            let r = evaluate(&agent, &t.task, t.eval_episodes, t.seed.wrapping_mul(1_000_003).wrapping_add(step as u64), device)?;
            evals.push((step, r.score()));
            last_eval = format!("{:.1}", r.score());
            append_jsonl(
                &metrics_path,
                &serde_json::json!({"step": step, "eval/score": r.score(),
                "eval/return": r.mean_return, "eval/length": r.mean_length}),
            )?;
        }
        if (t.checkpoint_every > 0 && step % t.checkpoint_every == 0) || step == t.steps {
            let ck = save_checkpoint(&run_dir, &agent, &sampler, &evals)?;
            last_good = Some(ck.clone());
            if let Some(st) = staging.as_ref().filter(|st| **st == run_dir) {
                swap_in(st, &final_dir)?;
                run_dir = final_dir.clone();
                metrics_path = run_dir.join("metrics.jsonl");
                last_good = ck.file_name().map(|n| run_dir.join("checkpoints").join(n));
            }
        }
        bar.set_position(step as u64);
        if stop_after.is_some_and(|s| step >= s) {
            bar.finish_and_clear();
            return Ok(RunSummary { run_dir, steps: step, final_score: None, evals, last_metrics: last });
        }
    }
    bar.finish_and_clear();
    jsonl_to_csv(&metrics_path, &run_dir.join("metrics.csv"))?;
    let _ = crate::plot::learning_curves(&metrics_path, &run_dir.join("curves.png"));
    let window_start = t.steps - t.final_window;
    let in_window: Vec<f64> = evals.iter().filter(|(s, _)| *s > window_start).map(|(_, v)| *v).collect();
    let final_score = (!in_window.is_empty()).then(|| in_window.iter().sum::<f64>() / in_window.len() as f64);
    let summary = RunSummary { run_dir: run_dir.clone(), steps: agent.step, final_score, evals, last_metrics: last };
    write_atomic(&run_dir.join("summary.json"), &serde_json::to_vec_pretty(&summary)?)?;
    Ok(summary)
}

/// The files of a run that `run_dir` already holds (empty for a new or empty folder).
fn run_files(run_dir: &Path) -> Vec<String> {
    ["config.toml", "metrics.jsonl", "checkpoints", "summary.json", "run.jsonl"]
        .iter()
        .filter(|f| run_dir.join(f).exists())
        .map(|f| f.to_string())
        .collect()
}

/// `DIR` → `.DIR.<tag>` beside it.
fn sibling(dir: &Path, tag: &str) -> PathBuf {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    dir.with_file_name(format!(".{name}.{tag}"))
}

/// Replaces `dst` (an old run) by `staged` (the new run, which has a checkpoint now): the old
/// folder is moved aside first and removed only after the new one is in place.
fn swap_in(staged: &Path, dst: &Path) -> anyhow::Result<()> {
    let trash = sibling(dst, "old");
    let _ = fs::remove_dir_all(&trash);
    fs::rename(dst, &trash).with_context(|| format!("moving the old run {} aside", dst.display()))?;
    fs::rename(staged, dst).with_context(|| format!("moving the new run into {}", dst.display()))?;
    fs::remove_dir_all(&trash).with_context(|| format!("removing the old run {}", trash.display()))?;
    Ok(())
}

/// Loads a trained agent for acting: `path` is a run directory (its latest checkpoint) or a
/// `checkpoints/step-*` directory. The agent lives on the CPU.
pub fn load_policy(path: &Path) -> anyhow::Result<DiffusionAgent> {
    let dir = if path.join("tensors.ot").is_file() {
        path.to_path_buf()
    } else {
        let ck_root = path.join("checkpoints");
        anyhow::ensure!(
            ck_root.join("latest").is_file(),
            "{}: not a checkpoint (no tensors.ot) nor a run directory (no checkpoints/latest)",
            path.display()
        );
        latest_checkpoint(&ck_root)?
    };
    let state: serde_json::Value = serde_json::from_slice(
        &fs::read(dir.join("state.json")).with_context(|| format!("reading {}", dir.join("state.json").display()))?,
    )?;
    let cfg: AgentConfig = serde_json::from_value(state["config"].clone()).context("checkpoint config is invalid")?;
    validate_agent(&cfg).with_context(|| format!("{}: checkpoint config", dir.display()))?;
    let dim = |k: &str| -> anyhow::Result<i64> {
        let v = state["agent"][k].as_i64().with_context(|| format!("checkpoint lacks agent.{k}"))?;
        anyhow::ensure!((1..=1 << 24).contains(&v), "{}: agent.{k} = {v} is not a dimension", dir.display());
        Ok(v)
    };
    let seed = state["agent"]["seed"].as_u64().unwrap_or(0);
    let mut agent = DiffusionAgent::new(cfg, dim("obs_dim")?, dim("act_dim")?, Device::Cpu, seed)?;
    let tensors = Tensor::load_multi(dir.join("tensors.ot")).with_context(|| format!("reading {}", dir.display()))?;
    agent.load(&tensors.into_iter().collect(), &state["agent"])?;
    Ok(agent)
}
