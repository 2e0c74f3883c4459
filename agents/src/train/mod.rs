//! The offline training loop (`nspg train`): updates, evaluation, metrics (JSONL, CSV), atomic
//! checkpoints of the whole training state, and a NaN/inf guard that stops with the step and the
//! last metrics while keeping the last good checkpoint. Progress goes to a callback
//! ([`Progress`]); the run folder's lifecycle (start, resume, replace, heartbeat) is [`RunDir`].

mod run_dir;

pub use run_dir::{HEARTBEAT_SECS, Heartbeat, HeartbeatRecord, RunDir, host_name, unix_now};

use std::collections::BTreeMap;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::Context as _;
use tch::Device;

use crate::algo::agent::Metrics;
use crate::checkpoint::{load_checkpoint, save_checkpoint, write_atomic};
use crate::config::{RunConfig, device_choice};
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

fn append_jsonl(path: &Path, row: &serde_json::Value) -> crate::Result<()> {
    let mut f = fs::OpenOptions::new().create(true).append(true).open(path)?;
    writeln!(f, "{row}")?;
    Ok(())
}

/// Keeps only the JSONL rows with `step <= max_step` (after a resume).
pub(crate) fn truncate_jsonl(path: &Path, max_step: i64) -> crate::Result<()> {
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
pub fn jsonl_to_csv(jsonl: &Path, csv: &Path) -> crate::Result<()> {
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
    /// Continue the run in the run folder from its latest checkpoint; a folder without a
    /// checkpoint yet (a new folder, or a run killed before its first checkpoint) starts the run,
    /// unless its config.toml differs from the requested config.
    pub resume: bool,
    /// Replace a run already in the run folder (it is removed once the new run's first
    /// checkpoint is safely written). Without it (or `resume`), an existing run is an error.
    pub force: bool,
    /// libtorch intra-op threads for this call (overrides train.threads; not part of the run's
    /// config, so a resumed run may use another count).
    pub threads: Option<i32>,
    /// Stop (as if killed) after this step, without the end-of-run outputs (tests of `--resume`).
    pub stop_after: Option<i64>,
}

/// What [`train`] tells its caller as it goes (a progress bar, a log).
#[derive(Debug)]
pub enum Progress<'a> {
    /// A legal setting that is likely a mistake ([`RunConfig::warnings`]), before the loop.
    Warning(String),
    /// A line worth a user's eye before the loop: which device the run trains on, and why.
    Info(String),
    /// The loop starts at `step` of `steps` (0 for a new run).
    Start {
        /// The first step to do, minus one.
        step: i64,
        /// Steps in all.
        steps: i64,
    },
    /// A logging step: the last update's metrics and the last evaluation score.
    Log {
        /// Steps done.
        step: i64,
        /// The metrics of the last reporting update.
        metrics: &'a Metrics,
        /// The last evaluation score, if any yet.
        last_eval: Option<f64>,
    },
    /// A step is done.
    Step(i64),
    /// The loop is done (all steps or `stop_after`); the end-of-run files come next.
    Done,
    /// The run finished all its steps and `metrics.jsonl` is complete: figures of it can be
    /// drawn now (before `summary.json` marks the run finished).
    Finished {
        /// The run folder.
        run_dir: &'a Path,
    },
}

/// Refuses a dataset recorded in another env than the task's where the two are told apart for
/// sure: Adroit pen data (a Minari `D4RL/pen/*` folder's env spec is `AdroitHandPen-v1`; nspg's
/// files record `env_id`) trains only on a pen id, and a pen task only on pen data; and data of
/// another maze, scene or locomotion body ([`nspg_envs::registry::data_family`]) is refused. Ids
/// of one family share data (Hopper-v5 data may train hopper-medium-v2).
fn check_recorded_env(task: &str, path: &Path, attrs: &std::collections::BTreeMap<String, String>) -> crate::Result<()> {
    let Some(recorded) = attrs.get("env_id") else { return Ok(()) };
    let env = crate::config::task_env_id(task);
    let (pen_data, pen_task) = (nspg_envs::adroit::is_pen_id(recorded), nspg_envs::adroit::is_pen_id(&env));
    crate::ensure!(
        pen_data == pen_task,
        "{}: the dataset was recorded in '{recorded}' (its env_id / env spec), {}, but --task {task} is {}; \
         pen data (AdroitHandPen-v1, Minari's D4RL/pen/*) trains on pen-human-v1, pen-cloned-v1, pen-expert-v1 or AdroitHandPen-v1",
        path.display(),
        if pen_data { "an Adroit pen env" } else { "not an Adroit pen env" },
        if pen_task { "a pen env" } else { "not a pen env" },
    );
    // A maze, a manipulation scene or a locomotion body: the same observation size across its
    // sizes and object counts (or bodies) is no proof of the same env (antmaze-medium data trains
    // an antmaze-large task without a shape error, and evaluates where it never went).
    if let (Some(data), Some(want)) = (nspg_envs::registry::data_family(recorded), nspg_envs::registry::data_family(&env))
        && data != want
    {
        crate::bail!(
            "{}: the dataset was recorded in '{recorded}' ({data}), but --task {task} is a task of {want}; \
             train on data recorded in {want}, or pick a {data} task",
            path.display()
        );
    }
    Ok(())
}

/// Trains according to `cfg` in `run_dir` (created; with `opts.resume`, continued from its latest
/// checkpoint), telling `progress` how it goes.
pub fn train(cfg: &RunConfig, run_dir: &Path, opts: TrainOptions, progress: &mut dyn FnMut(Progress)) -> crate::Result<RunSummary> {
    let TrainOptions { resume: resume_asked, force, threads, stop_after } = opts;
    cfg.validate()?;
    if let Some(n) = threads {
        crate::ensure!((1..=1024).contains(&n), "--threads {n}: must be in 1..=1024");
    }
    // The dataset is opened once: its layout, arrays and attributes; a pixel agent's frames
    // stored uncompressed are mapped from the file, not read.
    let pixels = cfg.agent.encoder != EncoderKind::None;
    let dataset = if pixels {
        nspg_datasets::Dataset::open_for_training(&cfg.train.dataset)?
    } else {
        nspg_datasets::Dataset::open(&cfg.train.dataset)?
    };
    check_recorded_env(&cfg.train.task, &cfg.train.dataset, &dataset.attrs)?;
    let ogbench = dataset.format == nspg_datasets::DatasetFormat::Ogbench;
    // The evaluation env's kwargs are part of the run: the requested ones, else the dataset's.
    let cfg = &resolve_env_kwargs(cfg, &dataset.attrs)?;
    let t = &cfg.train;
    let mut dir = RunDir::prepare(run_dir, cfg, resume_asked, force)?;
    let resume = dir.resuming();
    let (device, device_line) = device_choice(t);
    if let Some(n) = threads {
        tch::set_num_threads(n);
    }
    let env_kwargs = serde_json::to_value(&t.env_kwargs)?;
    // Only ReBRAC's critic penalty reads the dataset's next actions: other runs never gather them.
    let next_actions = cfg.agent.algo == crate::algo::Algo::Rebrac && cfg.agent.rebrac.alpha_critic > 0.0;
    let opts = PixelOptions { frame_stack: t.frame_stack, p_aug: t.p_aug, next_actions, ..PixelOptions::default() };
    let mut data = if ogbench {
        singletask_data(&t.task, dataset, pixels, opts, t.seed)?
    } else if pixels {
        TrainData::Pixels(PixelData::from_dataset(dataset, opts, t.seed)?)
    } else {
        TrainData::State(from_arrays(&t.dataset, &dataset.arrays)?)
    };
    if t.eval_episodes > 0 {
        let env = nspg_envs::make(&t.task, &env_kwargs)?;
        data.check_env(&t.dataset, env.as_ref(), &t.task)?;
    }
    let reward_factor = data.tune_rewards(t.reward_tune);
    let batches = data.into_batches(device, next_actions);
    dir.create(cfg)?;
    let built =
        or_out_of_memory(cfg, || Ok(crate::algo::build(cfg.agent.clone(), &batches.obs_shape(), batches.act_dim(), device, t.seed)?));
    let mut agent = built.inspect_err(|_| dir.abandon())?;
    agent.set_frame_stack(t.frame_stack);
    let mut sampler = EpochSampler::new(batches.len(), t.seed);
    let mut evals: Vec<(i64, f64)> = Vec::new();
    if resume {
        evals = load_checkpoint(dir.path(), agent.as_mut(), &mut sampler)?;
        truncate_jsonl(&dir.path().join("metrics.jsonl"), agent.steps_done())?;
        append_jsonl(&dir.path().join("run.jsonl"), &serde_json::json!({"event": "resume", "step": agent.steps_done()}))?;
    } else {
        let _ = fs::remove_file(dir.path().join("metrics.jsonl"));
        append_jsonl(
            &dir.path().join("run.jsonl"),
            &serde_json::json!({"event": "start", "reward_factor": reward_factor,
            "device": format!("{device:?}"), "transitions": batches.len()}),
        )?;
    }
    progress(Progress::Info(device_line));
    for w in cfg.warnings() {
        progress(Progress::Warning(w));
    }
    progress(Progress::Start { step: agent.steps_done(), steps: t.steps });
    let heartbeat = Heartbeat::start(dir.path(), agent.steps_done());
    let mut last = Metrics::new();
    let mut last_eval = None;
    let mut last_good: Option<PathBuf> = None;
    while agent.steps_done() < t.steps {
        // Metrics are read from the device only where they are used: logging, evaluation and
        // checkpoint steps (the NaN guard checks them there, before a checkpoint is written).
        let next = agent.steps_done() + 1;
        let every = |n: i64| n > 0 && next % n == 0;
        let report = next == t.steps || every(t.log_every) || every(t.checkpoint_every) || (t.eval_episodes > 0 && every(t.eval_every));
        let stepped = or_out_of_memory(cfg, || {
            let batch = batches.batch(&sampler.next_batch(t.batch_size), agent.steps_done(), device);
            Ok(agent.update_reporting(&batch, report)?)
        });
        let m = match stepped {
            Ok(m) => m,
            Err(e) => {
                // The heartbeat stops first, so that it writes nothing into a folder removed.
                drop(heartbeat);
                if last_good.is_none() && is_out_of_memory(&e) {
                    dir.abandon();
                }
                return Err(e);
            }
        };
        if let Some((k, v)) = m.iter().find(|(_, v)| !v.is_finite()) {
            let ck = last_good.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "none yet".into());
            crate::bail!(
                "non-finite {k} = {v} at step {}; training stopped. Last metrics: {}. Last good checkpoint: {ck}",
                agent.steps_done(),
                serde_json::to_string(&last)?
            );
        }
        if report {
            last = m;
        }
        let step = agent.steps_done();
        let metrics_path = dir.path().join("metrics.jsonl");
        if step % t.log_every.max(1) == 0 || step == t.steps {
            let mut row = serde_json::to_value(&last)?;
            row["step"] = step.into();
            append_jsonl(&metrics_path, &row)?;
            progress(Progress::Log { step, metrics: &last, last_eval });
        }
        let eval_now = t.eval_episodes > 0 && ((t.eval_every > 0 && step % t.eval_every == 0) || step == t.steps);
        if eval_now {
            let r = evaluate(
                agent.as_ref(),
                &t.task,
                &env_kwargs,
                t.eval_episodes,
                t.seed.wrapping_mul(1_000_003).wrapping_add(step as u64),
                device,
            )?;
            evals.push((step, r.score()));
            last_eval = Some(r.score());
            let mut row = serde_json::json!({"step": step, "eval/score": r.score(),
                "eval/return": r.mean_return, "eval/length": r.mean_length});
            if let Some(s) = r.success_rate {
                row["eval/success"] = s.into();
            }
            append_jsonl(&metrics_path, &row)?;
        }
        if (t.checkpoint_every > 0 && step % t.checkpoint_every == 0) || step == t.steps {
            let ck = save_checkpoint(dir.path(), agent.as_ref(), &sampler, &evals)?;
            last_good = Some(dir.checkpointed(ck, &heartbeat)?);
        }
        progress(Progress::Step(step));
        heartbeat.step(step);
        if stop_after.is_some_and(|s| step >= s) {
            progress(Progress::Done);
            return Ok(RunSummary { run_dir: dir.path().to_path_buf(), steps: step, final_score: None, evals, last_metrics: last });
        }
    }
    progress(Progress::Done);
    let run_dir = dir.path().to_path_buf();
    let metrics_path = run_dir.join("metrics.jsonl");
    jsonl_to_csv(&metrics_path, &run_dir.join("metrics.csv"))?;
    progress(Progress::Finished { run_dir: &run_dir });
    let window_start = t.steps - t.final_window;
    let in_window: Vec<f64> = evals.iter().filter(|(s, _)| *s > window_start).map(|(_, v)| *v).collect();
    let final_score = (!in_window.is_empty()).then(|| in_window.iter().sum::<f64>() / in_window.len() as f64);
    let summary = RunSummary { run_dir: run_dir.clone(), steps: agent.steps_done(), final_score, evals, last_metrics: last };
    write_atomic(&run_dir.join("summary.json"), &serde_json::to_vec_pretty(&summary)?)?;
    Ok(summary)
}

/// What libtorch says when an allocation fails: tch unwraps that error into a panic.
const ALLOCATION_FAILURE: [&str; 2] = ["can't allocate memory", "out of memory"];

/// Whether a panic's message is libtorch's allocation failure (the CLI keeps it off stderr, as
/// `or_out_of_memory` turns it into an error).
pub fn is_allocation_failure(payload: &(dyn std::any::Any + Send)) -> bool {
    let msg = payload.downcast_ref::<String>().map(String::as_str).or_else(|| payload.downcast_ref::<&str>().copied());
    msg.is_some_and(|m| ALLOCATION_FAILURE.iter().any(|f| m.contains(f)))
}

/// Whether `e` is the error [`or_out_of_memory`] makes.
fn is_out_of_memory(e: &crate::Error) -> bool {
    e.to_string().starts_with("out of memory")
}

/// Runs `f`, turning libtorch's allocation failure (a panic inside tch) into an error that names
/// what sets the memory: the batch size and the networks' widths. Any other panic goes on.
fn or_out_of_memory<T>(cfg: &RunConfig, f: impl FnOnce() -> crate::Result<T>) -> crate::Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) if is_allocation_failure(p.as_ref()) => {
            let msg = p.downcast_ref::<String>().cloned().unwrap_or_default();
            let asked = msg.split("tried to allocate ").nth(1).and_then(|r| r.split(" bytes").next()).and_then(|n| n.parse::<u64>().ok());
            let asked = asked.map_or_else(String::new, |n| format!(" ({:.1} GiB asked for one tensor)", n as f64 / f64::from(1u32 << 30)));
            crate::bail!(
                "out of memory: libtorch could not allocate{asked}; lower train.batch_size (now {}) or the networks' widths \
                 (agent.hidden_dims = {:?}, or the algorithm's own hidden_dims)",
                cfg.train.batch_size,
                cfg.agent.hidden_dims
            )
        }
        Err(p) => std::panic::resume_unwind(p),
    }
}

/// An OGBench file (no rewards) for the singletask id `task`: `load_dataset`'s transitions with
/// `relabel_dataset`'s rewards and masks (`ogbench.make_env_and_datasets`), frames kept once.
fn singletask_data(task: &str, dataset: nspg_datasets::Dataset, pixels: bool, opts: PixelOptions, seed: u64) -> crate::Result<TrainData> {
    use nspg_datasets::ogbench::{LoadOptions, ObsKind, Observations, relabel};
    let path = &dataset.path.clone();
    // The suggestion is the file's own dataset name where it records one (an nspg-made file
    // does), else the task's when it is an OGBench name; never a D4RL id with a suffix.
    let base = dataset.attrs.get("dataset").map(String::as_str).or(task.strip_suffix("-v0").map(|_| task));
    let such_as = base.map_or_else(String::new, |b| format!(" such as {}-singletask-task1-v0", b.trim_end_matches("-v0")));
    crate::ensure!(
        task.contains("-singletask"),
        "{} is an OGBench dataset (no rewards): train on a singletask id{such_as}, or OGBench's name \
         …-play-singletask-task1-v0 (got --task {task})",
        path.display(),
    );
    let goal = nspg_envs::singletask_goal(task)?;
    let expect = if pixels { ObsKind::Pixels } else { ObsKind::State };
    let ds = dataset.into_ogbench(&LoadOptions { compact: false, add_info: true, expect })?;
    let labels = relabel(&ds, &goal)?;
    let n = ds.file_rows;
    crate::ensure!(!ds.rows.is_empty(), "{}: no transitions", path.display());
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
            crate::ensure!(s.len() == 3, "{}: frames of shape {s:?}, expected (H, W, C)", path.display());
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
pub fn resolve_env_kwargs(cfg: &RunConfig, attrs: &BTreeMap<String, String>) -> crate::Result<RunConfig> {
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
            crate::ensure!(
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
    fn check_env(&self, path: &Path, env: &dyn nspg_envs::Env, task: &str) -> crate::Result<()> {
        let space = env.observation_space();
        match self {
            TrainData::State(d) => Ok(check_dims(d, path, space.size(), env.action_space().size(), task)?),
            TrainData::Pixels(d) => {
                let env_shape: Vec<i64> = space.shape.iter().map(|&s| s as i64).collect();
                crate::ensure!(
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

    fn into_batches(self, device: Device, next_actions: bool) -> Batches {
        match self {
            TrainData::State(d) => {
                let dev = DeviceData::new(&d, device);
                let dev = if next_actions { dev.with_next_actions(&d) } else { dev };
                Batches::State { dev, obs_dim: d.obs_dim, act_dim: d.act_dim, len: d.len() }
            }
            TrainData::Pixels(d) => Batches::Pixels(Box::new(d)),
        }
    }
}

/// Where training batches come from.
enum Batches {
    State { dev: DeviceData, obs_dim: usize, act_dim: usize, len: usize },
    Pixels(Box<PixelData>),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_of_another_maze_or_scene_is_refused_naming_both() {
        let attrs = |id: &str| std::collections::BTreeMap::from([("env_id".to_string(), id.to_string())]);
        let path = Path::new("data.npz");
        let e = check_recorded_env("antmaze-large-singletask-task1-v0", path, &attrs("antmaze-medium-v0")).expect_err("maze").to_string();
        assert!(e.contains("'antmaze-medium-v0' (antmaze-medium)") && e.contains("is a task of antmaze-large"), "{e}");
        let e = check_recorded_env("cube-double-singletask-task2-v0", path, &attrs("cube-single-v0")).expect_err("cubes").to_string();
        assert!(e.contains("cube-single") && e.contains("cube-double"), "{e}");
        // Locomotion bodies with the same shapes: HalfCheetah and Walker2d (17 and 6).
        let e = check_recorded_env("halfcheetah-medium-v2", path, &attrs("walker2d-random-v2")).expect_err("bodies").to_string();
        assert!(e.contains("(walker2d)") && e.contains("is a task of halfcheetah"), "{e}");
        // The same maze or scene under another dataset type, task or observation: accepted.
        for (task, recorded) in [
            ("antmaze-medium-diverse-v0", "antmaze-medium-play-v0"),
            ("antmaze-medium-singletask-task2-v0", "antmaze-medium-v0"),
            ("visual-cube-single-singletask-task1-v0", "visual-cube-single-v0"),
            ("hopper-medium-v2", "Hopper-v5"),
            ("puzzle-3x3-singletask-task4-v0", "puzzle-3x3-v0"),
        ] {
            check_recorded_env(task, path, &attrs(recorded)).unwrap_or_else(|e| panic!("{task} on {recorded}: {e}"));
        }
    }
}
