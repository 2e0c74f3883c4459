//! `nspg train`: the offline training loop with evaluation, run directory, metrics (JSONL, CSV,
//! PNG curves), progress bar, atomic checkpoints of the whole training state, `--resume`, and a
//! NaN/inf guard that stops with the step and the last metrics while keeping the last good
//! checkpoint.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use tch::Device;

use crate::algo::agent::{DiffusionAgent, Metrics};
use crate::checkpoint::{load_checkpoint, save_checkpoint, write_atomic};
use crate::config::{RunConfig, device_for};
use crate::data::pixels::{PixelData, PixelOptions};
use crate::data::{DeviceData, EpochSampler, check_dims, from_arrays, tune_rewards};
use crate::eval::evaluate;
use crate::nn::encoder::EncoderKind;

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
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct TrainOptions {
    /// Continue the run in --out from its latest checkpoint; a folder without a checkpoint yet (a
    /// new folder, or a run killed before its first checkpoint) starts the run, unless its
    /// config.toml differs from the requested config.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace a run already in the run directory (it is removed once the new run's first
    /// checkpoint is safely written). Without it (or `resume`), an existing run is an error.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// libtorch intra-op threads for this call (overrides train.threads; not part of the run's
    /// config, so a resumed run may use another count).
    #[arg(long)]
    pub threads: Option<i32>,
    /// Stop (as if killed) after this step, without the end-of-run outputs (tests of `--resume`).
    #[arg(skip)]
    pub stop_after: Option<i64>,
}

/// Trains according to `cfg` in `run_dir` (created; with `opts.resume`, continued from its latest
/// checkpoint).
pub fn train(cfg: &RunConfig, run_dir: &Path, opts: TrainOptions) -> anyhow::Result<RunSummary> {
    let TrainOptions { resume: resume_asked, force, quiet, threads, stop_after } = opts;
    cfg.validate()?;
    if let Some(n) = threads {
        anyhow::ensure!(n >= 1, "--threads {n}: must be at least 1");
    }
    let ogbench = nspg_datasets::DatasetFormat::guess(&cfg.train.dataset)? == nspg_datasets::DatasetFormat::Ogbench;
    let (arrays, attrs) = if ogbench {
        (BTreeMap::new(), nspg_datasets::info::npz_attributes(&cfg.train.dataset)?)
    } else {
        read_dataset(&cfg.train.dataset)?
    };
    // The evaluation env's kwargs are part of the run: the requested ones, else the dataset's.
    let cfg = &resolve_env_kwargs(cfg, &attrs)?;
    let t = &cfg.train;
    let existing = run_files(run_dir);
    // Resume-or-start: without a checkpoint there is nothing to resume, so the run starts (a sweep
    // cell that was never started, or was killed before its first checkpoint), provided the folder
    // holds no other run's config.
    let resume = resume_asked && has_checkpoint(run_dir, cfg)?;
    if !resume_asked && !force && !existing.is_empty() {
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
    if let Some(n) = threads {
        tch::set_num_threads(n);
    }
    let env_kwargs = serde_json::to_value(&t.env_kwargs)?;
    let opts = PixelOptions { frame_stack: t.frame_stack, p_aug: t.p_aug, ..PixelOptions::default() };
    let pixels = cfg.agent.encoder != EncoderKind::None;
    let mut data = if ogbench {
        singletask_data(&t.task, &t.dataset, pixels, opts, t.seed)?
    } else if pixels {
        TrainData::Pixels(PixelData::from_arrays(&t.dataset, arrays, opts, t.seed)?)
    } else {
        TrainData::State(from_arrays(&t.dataset, &arrays)?)
    };
    if t.eval_episodes > 0 {
        let env = nspg_envs::make(&t.task, &env_kwargs)?;
        data.check_env(&t.dataset, env.as_ref(), &t.task)?;
    }
    let reward_factor = data.tune_rewards(t.reward_tune);
    let batches = data.into_batches(device);
    fs::create_dir_all(&run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
    let cfg_path = run_dir.join("config.toml");
    if resume {
        let saved: RunConfig = toml::from_str(&fs::read_to_string(&cfg_path).context("resume: config.toml missing")?)?;
        anyhow::ensure!(saved == *cfg, "resume: {} differs from the requested config", cfg_path.display());
    } else {
        write_atomic(&cfg_path, toml::to_string_pretty(cfg)?.as_bytes())?;
    }
    let mut agent = DiffusionAgent::with_obs_shape(cfg.agent.clone(), &batches.obs_shape(), batches.act_dim(), device, t.seed)?;
    agent.frame_stack = t.frame_stack;
    let mut sampler = EpochSampler::new(batches.len(), t.seed);
    let mut metrics_path = run_dir.join("metrics.jsonl");
    let mut evals: Vec<(i64, f64)> = Vec::new();
    if resume {
        evals = load_checkpoint(&run_dir, &mut agent, &mut sampler)?;
        truncate_jsonl(&metrics_path, agent.step)?;
        append_jsonl(&run_dir.join("run.jsonl"), &serde_json::json!({"event": "resume", "step": agent.step}))?;
    } else {
        let _ = fs::remove_file(&metrics_path);
        append_jsonl(
            &run_dir.join("run.jsonl"),
            &serde_json::json!({"event": "start", "reward_factor": reward_factor,
            "device": format!("{device:?}"), "transitions": batches.len()}),
        )?;
    }
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(t.steps as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {per_sec} eta {eta} {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(agent.step as u64);
    let heartbeat = Heartbeat::start(&run_dir, agent.step);
    let mut last = Metrics::new();
    let mut last_eval = String::from("-");
    let mut last_good: Option<PathBuf> = None;
    while agent.step < t.steps {
        let batch = batches.batch(&sampler.next_batch(t.batch_size), agent.step, device);
        // Metrics are read from the device only where they are used: logging, evaluation and
        // checkpoint steps (the NaN guard checks them there, before a checkpoint is written).
        let next = agent.step + 1;
        let every = |n: i64| n > 0 && next % n == 0;
        let report = next == t.steps || every(t.log_every) || every(t.checkpoint_every) || (t.eval_episodes > 0 && every(t.eval_every));
        let m = agent.update_reporting(&batch, report)?;
        if let Some((k, v)) = m.iter().find(|(_, v)| !v.is_finite()) {
            let ck = last_good.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "none yet".into());
            anyhow::bail!(
                "non-finite {k} = {v} at step {}; training stopped. Last metrics: {}. Last good checkpoint: {ck}",
                agent.step,
                serde_json::to_string(&last)?
            );
        }
        if report {
            last = m;
        }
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
            let r =
                evaluate(&agent, &t.task, &env_kwargs, t.eval_episodes, t.seed.wrapping_mul(1_000_003).wrapping_add(step as u64), device)?;
            evals.push((step, r.score()));
            last_eval = format!("{:.1}", r.score());
            let mut row = serde_json::json!({"step": step, "eval/score": r.score(),
                "eval/return": r.mean_return, "eval/length": r.mean_length});
            if let Some(s) = r.success_rate {
                row["eval/success"] = s.into();
            }
            append_jsonl(&metrics_path, &row)?;
        }
        if (t.checkpoint_every > 0 && step % t.checkpoint_every == 0) || step == t.steps {
            let ck = save_checkpoint(&run_dir, &agent, &sampler, &evals)?;
            last_good = Some(ck.clone());
            if let Some(st) = staging.as_ref().filter(|st| **st == run_dir) {
                swap_in(st, &final_dir)?;
                run_dir = final_dir.clone();
                heartbeat.move_to(&run_dir);
                metrics_path = run_dir.join("metrics.jsonl");
                last_good = ck.file_name().map(|n| run_dir.join("checkpoints").join(n));
            }
        }
        bar.set_position(step as u64);
        heartbeat.step(step);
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

/// A dataset file's arrays and (HDF5) root attributes, read once.
fn read_dataset(path: &Path) -> anyhow::Result<(BTreeMap<String, nspg_datasets::Array>, BTreeMap<String, String>)> {
    if nspg_datasets::is_hdf5(path) {
        let c = nspg_datasets::read_hdf5(path)?;
        Ok((c.arrays, c.attrs))
    } else {
        Ok((nspg_datasets::read_arrays(path)?, BTreeMap::new()))
    }
}

/// An OGBench file (no rewards) for the singletask id `task`: `load_dataset`'s transitions with
/// `relabel_dataset`'s rewards and masks (`ogbench.make_env_and_datasets`), frames kept once.
fn singletask_data(task: &str, path: &Path, pixels: bool, opts: PixelOptions, seed: u64) -> anyhow::Result<TrainData> {
    use nspg_datasets::ogbench::{LoadOptions, ObsKind, Observations, load, relabel};
    anyhow::ensure!(
        task.contains("-singletask"),
        "{} is an OGBench dataset (no rewards): train on a singletask id such as {}-singletask-task1-v0, or OGBench's name \
         …-play-singletask-task1-v0 (got --task {task})",
        path.display(),
        task.trim_end_matches("-v0")
    );
    let goal = match nspg_envs::maze::ogbench::singletask_goal(task) {
        Some(g) => g,
        None => nspg_envs::manipulation::singletask_goal(task)?,
    };
    let expect = if pixels { ObsKind::Pixels } else { ObsKind::State };
    let ds = load(path, &LoadOptions { compact: false, add_info: true, expect })?;
    let labels = relabel(&ds, &goal)?;
    let n = ds.file_rows;
    anyhow::ensure!(!ds.rows.is_empty(), "{}: no transitions", path.display());
    let mut rewards = vec![0.0f32; n];
    let mut masks = vec![1.0f32; n];
    let mut valid = vec![false; n];
    let mut ends = vec![false; n];
    for (i, &r) in ds.rows.iter().enumerate() {
        rewards[r] = labels.rewards[i];
        masks[r] = labels.masks[i];
        valid[r] = true;
        if ds.terminals[i] != 0.0 {
            // The trajectory's last transition: the row after it is its last stored observation.
            ends[r + 1] = true;
        }
    }
    match ds.observations {
        Observations::U8(frames) => {
            let s = &ds.obs_shape;
            anyhow::ensure!(s.len() == 3, "{}: frames of shape {s:?}, expected (H, W, C)", path.display());
            let data =
                PixelData::from_parts(frames, [n, s[0], s[1], s[2]], ds.act_dim, ds.actions, rewards, masks, &valid, &ends, opts, seed)?;
            Ok(TrainData::Pixels(data))
        }
        Observations::F32(obs) => {
            let d = ds.obs_shape.iter().product::<usize>();
            let row = |r: usize| &obs[r * d..(r + 1) * d];
            let mut t = crate::data::Transitions {
                obs_dim: d,
                act_dim: ds.act_dim,
                observations: ds.rows.iter().flat_map(|&r| row(r).iter().copied()).collect(),
                actions: ds.rows.iter().flat_map(|&r| ds.actions[r * ds.act_dim..(r + 1) * ds.act_dim].iter().copied()).collect(),
                rewards: labels.rewards.clone(),
                next_observations: ds.rows.iter().flat_map(|&r| row(r + 1).iter().copied()).collect(),
                terminals: labels.masks.iter().map(|&m| m == 0.0).collect(),
                episode_ends: ds.terminals.iter().map(|&x| x != 0.0).collect(),
            };
            t.clip_actions(1e-5);
            Ok(TrainData::State(t))
        }
    }
}

/// The render preset of env kwargs (`reference` when not given, the envs' default).
fn preset_of(kwargs: &toml::Table) -> String {
    kwargs.get("render_quality").and_then(|v| v.as_str()).unwrap_or("reference").to_string()
}

/// `cfg` with `train.env_kwargs` filled from the dataset's `env_kwargs` record when the run asks
/// for none; a run asking for another render preset than the data's is an error unless
/// `train.allow_preset_mismatch`.
pub fn resolve_env_kwargs(cfg: &RunConfig, attrs: &BTreeMap<String, String>) -> anyhow::Result<RunConfig> {
    let mut out = cfg.clone();
    let path = cfg.train.dataset.display();
    let recorded: Option<toml::Table> = match attrs.get("env_kwargs") {
        // OGBench data made here records its render preset (visual files; "none" for states).
        None => attrs.get("render_preset").filter(|p| *p == "fast" || *p == "reference").map(|p| {
            let mut t = toml::Table::new();
            t.insert("render_quality".into(), toml::Value::String(p.clone()));
            t
        }),
        Some(s) => {
            let v: serde_json::Value = serde_json::from_str(s).with_context(|| format!("{path}: attribute env_kwargs is not JSON: {s}"))?;
            Some(toml::Table::try_from(v).with_context(|| format!("{path}: attribute env_kwargs is not a JSON object: {s}"))?)
        }
    };
    match recorded {
        Some(rec) if cfg.train.env_kwargs.is_empty() => out.train.env_kwargs = rec,
        Some(rec) => {
            let (want, have) = (preset_of(&cfg.train.env_kwargs), preset_of(&rec));
            anyhow::ensure!(
                want == have || cfg.train.allow_preset_mismatch,
                "train.env_kwargs asks for render preset '{want}', but {path} was made with '{have}' (env_kwargs {}); \
                 pass --allow-preset-mismatch to train anyway",
                attrs.get("env_kwargs").map_or("", String::as_str)
            );
        }
        None => {}
    }
    Ok(out)
}

/// The training data: state transitions or uint8 frames.
enum TrainData {
    State(crate::data::Transitions),
    Pixels(PixelData),
}

impl TrainData {
    fn check_env(&self, path: &Path, env: &dyn nspg_envs::Env, task: &str) -> anyhow::Result<()> {
        let space = env.observation_space();
        match self {
            TrainData::State(d) => Ok(check_dims(d, path, space.size(), env.action_space().size(), task)?),
            TrainData::Pixels(d) => {
                let env_shape: Vec<i64> = space.shape.iter().map(|&s| s as i64).collect();
                anyhow::ensure!(
                    env_shape == d.frame_shape && d.act_dim == env.action_space().size(),
                    "{}: frames {:?} and action dim {}, but {task} with these env_kwargs gives frames {:?} and action dim {} \
                     (set train.env_kwargs / --env-kwargs to the kwargs the data was made with)",
                    path.display(),
                    d.frame_shape,
                    d.act_dim,
                    space.shape,
                    env.action_space().size()
                );
                Ok(())
            }
        }
    }

    fn tune_rewards(&mut self, mode: crate::data::RewardTune) -> f64 {
        match self {
            TrainData::State(d) => tune_rewards(d, mode),
            TrainData::Pixels(d) => d.tune_rewards(mode),
        }
    }

    fn into_batches(self, device: Device) -> Batches {
        match self {
            TrainData::State(d) => {
                Batches::State { dev: DeviceData::new(&d, device), obs_dim: d.obs_dim, act_dim: d.act_dim, len: d.len() }
            }
            TrainData::Pixels(d) => Batches::Pixels(d),
        }
    }
}

/// Where training batches come from.
enum Batches {
    State { dev: DeviceData, obs_dim: usize, act_dim: usize, len: usize },
    Pixels(PixelData),
}

impl Batches {
    fn len(&self) -> usize {
        match self {
            Batches::State { len, .. } => *len,
            Batches::Pixels(d) => d.len(),
        }
    }

    fn obs_shape(&self) -> Vec<i64> {
        match self {
            Batches::State { obs_dim, .. } => vec![*obs_dim as i64],
            Batches::Pixels(d) => d.obs_shape().to_vec(),
        }
    }

    fn act_dim(&self) -> i64 {
        match self {
            Batches::State { act_dim, .. } => *act_dim as i64,
            Batches::Pixels(d) => d.act_dim as i64,
        }
    }

    fn batch(&self, idx: &[i64], step: i64, device: Device) -> crate::algo::agent::Batch {
        match self {
            Batches::State { dev, .. } => dev.batch(idx),
            Batches::Pixels(d) => d.batch(idx, step, device),
        }
    }
}

/// Whether `run_dir` holds a checkpoint to resume from. Without one, a `config.toml` that differs
/// from `cfg` is an error: the folder belongs to another run.
fn has_checkpoint(run_dir: &Path, cfg: &RunConfig) -> anyhow::Result<bool> {
    if run_dir.join("checkpoints").join("latest").is_file() {
        return Ok(true);
    }
    let cfg_path = run_dir.join("config.toml");
    if cfg_path.exists() {
        let text = fs::read_to_string(&cfg_path).with_context(|| format!("reading {}", cfg_path.display()))?;
        let saved: RunConfig = toml::from_str(&text).with_context(|| format!("resume: {} is not a run config", cfg_path.display()))?;
        anyhow::ensure!(
            saved == *cfg,
            "resume: {} has no checkpoint yet, and its config.toml differs from the requested config (another run's folder?)",
            run_dir.display()
        );
    }
    Ok(false)
}

/// Seconds between two heartbeats of a running `train` (`heartbeat.json` in its run folder).
pub const HEARTBEAT_SECS: u64 = 10;

/// What `heartbeat.json` says: a running `train` rewrites it every [`HEARTBEAT_SECS`], so an old
/// one tells a killed run from a running one (`nspg sweep status`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct HeartbeatRecord {
    /// Seconds since the Unix epoch at the write.
    pub time: f64,
    /// The last step done.
    pub step: i64,
    /// The process id of the run.
    pub pid: u32,
    /// The host it runs on.
    pub host: String,
}

/// The host name (for heartbeats), `unknown` where the kernel does not say.
pub fn host_name() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| "unknown".into())
}

/// Seconds since the Unix epoch.
pub fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// A thread that rewrites `heartbeat.json` every [`HEARTBEAT_SECS`] (also during a long
/// evaluation) until dropped.
/// The heartbeat thread's state: (run folder, last step, stop), and the condvar that wakes it.
type HeartbeatShared = std::sync::Arc<(std::sync::Mutex<(PathBuf, i64, bool)>, std::sync::Condvar)>;

struct Heartbeat {
    shared: HeartbeatShared,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Heartbeat {
    fn start(dir: &Path, step: i64) -> Self {
        let shared: HeartbeatShared =
            std::sync::Arc::new((std::sync::Mutex::new((dir.to_path_buf(), step, false)), std::sync::Condvar::new()));
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("nspg-heartbeat".into())
            .spawn(move || {
                let (lock, cv) = &*s;
                let host = host_name();
                let mut g = lock.lock().unwrap_or_else(|e| e.into_inner());
                // One last write after the stop, so the file records the last step.
                loop {
                    let rec = HeartbeatRecord { time: unix_now(), step: g.1, pid: std::process::id(), host: host.clone() };
                    if let Ok(bytes) = serde_json::to_vec(&rec) {
                        // A heartbeat that cannot be written only makes the run look stale.
                        let _ = write_atomic(&g.0.join("heartbeat.json"), &bytes);
                    }
                    if g.2 {
                        break;
                    }
                    g = cv.wait_timeout(g, std::time::Duration::from_secs(HEARTBEAT_SECS)).unwrap_or_else(|e| e.into_inner()).0;
                }
            })
            .ok();
        Self { shared, thread }
    }

    fn step(&self, step: i64) {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner()).1 = step;
    }

    fn move_to(&self, dir: &Path) {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner()).0 = dir.to_path_buf();
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner()).2 = true;
        self.shared.1.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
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
