//! `nspg dataset`: make D4RL-style datasets here (the public dataset servers are out of reach),
//! describe dataset files, and convert them to `d4rl.qlearning_dataset`'s transitions.
//!
//! A generated file has D4RL's keys, dtypes and row alignment: one row per step, consecutive
//! within an episode, the reset observation of the next episode right after a terminal or
//! timeout row:
//!
//! ```text
//! observations[i]  actions[i]  rewards[i]  terminals[i]  timeouts[i]  infos/qpos[i]  infos/qvel[i]
//!      s_t            a_t       r(s_t,a_t)  s_{t+1} is     time limit    state of s_t (float64,
//!                                           terminal       or data end   exact: set_state(qpos, qvel)
//!                                                                        gives back observations[i])
//! ```
//!
//! Actions are rounded to float32 before the env steps with them, so replaying the stored
//! `(qpos, qvel, action)` of a row gives back its reward and flags exactly.
//!
//! `timeouts` is set on the last step of an episode the time limit cut, and on the last row of
//! the file when it ends mid-episode, so `qlearning_dataset` never pairs a row with the reset
//! observation of another episode unless the row is terminal (where the next state is masked).

use nspg_envs::Observation;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use ndarray::{Array1, ArrayD, IxDyn};
use nspg_datasets::{Array, read_arrays, write_hdf5, write_npz};
use nspg_envs::{Env, ResetOptions, Rng, make};
use serde::Serialize;

use crate::behaviour::load_any;
use crate::eval::policy::{Policy, act_one, check_dims};

/// The container format of a written dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// HDF5 with D4RL's flat keys (`infos/qpos` as a group).
    Hdf5,
    /// A compressed `.npz` with the same keys.
    Npz,
}

impl Format {
    /// The format a file name asks for: `.npz` → npz, anything else (`.hdf5`, `.h5`) → HDF5.
    pub fn from_path(path: &Path) -> Self {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npz")) { Format::Npz } else { Format::Hdf5 }
    }
}

/// What `nspg dataset generate` collects.
#[derive(Debug, Clone, clap::Args)]
pub struct GenerateArgs {
    /// The registered env id, e.g. hopper-random-v2 (D4RL ids apply their v2 variant) or Hopper-v5.
    #[arg(long)]
    pub env: String,
    /// Keyword arguments of the env as a JSON object.
    #[arg(long, default_value = "{}", value_parser = crate::cmd::parse_json)]
    pub kwargs: serde_json::Value,
    /// Steps (rows) to collect (default 100,000; AntMaze datasets 1,000,000 as D4RL's).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Seed of the first reset and of the behaviour's randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A trained agent: a SAC snapshot (OUT/policies/step-N of `nspg sac`, sampled from its
    /// Gaussian) or a `nspg train` run/checkpoint directory; uniform random actions without it.
    /// AntMaze ids: the goal-reaching ant, by default the committed agents/behaviour/ant-xy.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Standard deviation of Gaussian noise added to the policy's actions (then clipped to the
    /// action box); default 0. For OGBench oracle data, the plan oracle's noise (default 0.1).
    #[arg(long)]
    pub noise: Option<f64>,
    /// Output file: .hdf5 (D4RL layout) or .npz (same keys); for an OGBench dataset name the
    /// `.npz` training file, with `…-val.npz` written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// OGBench play/noisy datasets only.
    #[command(flatten)]
    pub play: PlayArgs,
}

/// The settings of OGBench play/noisy datasets (`--env cube-single-play-v0` and the other
/// OGBench dataset names), defaulting to OGBench's own.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PlayArgs {
    /// Training episodes (default 1000).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Validation episodes, written to `…-val.npz` (default episodes / 10).
    #[arg(long)]
    pub val_episodes: Option<usize>,
    /// Rows per episode (default 1001).
    #[arg(long)]
    pub episode_steps: Option<usize>,
    /// The plan oracle's noise smoothing (default 0.5).
    #[arg(long)]
    pub noise_smoothing: Option<f64>,
    /// Worker threads (default: all cores; the files do not depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Render preset of visual datasets: fast (default) or reference.
    #[arg(long)]
    pub render_quality: Option<String>,
    /// Store the arrays uncompressed (np.savez instead of np.savez_compressed).
    #[arg(long)]
    pub uncompressed: bool,
}

/// Whether `env` names an OGBench play/noisy dataset (`cube-single-play-v0`, ...).
pub fn is_play_dataset(env: &str) -> bool {
    nspg_envs::manipulation::play::PlayDataset::parse(env).is_ok()
}

/// Generates an OGBench play/noisy dataset with the scripted oracles (`args.env` is its name),
/// with a progress bar (episodes/s, ETA, the oracle's success so far).
pub fn generate_play(args: &GenerateArgs) -> anyhow::Result<nspg_envs::manipulation::play::PlaySummary> {
    use nspg_envs::manipulation::oracle::OracleNoise;
    use nspg_envs::manipulation::play::{PlayConfig, generate_play};
    anyhow::ensure!(args.policy.is_none(), "--policy does not apply to {}: OGBench datasets are made by its scripted oracles", args.env);
    anyhow::ensure!(
        args.kwargs.is_null() || args.kwargs.as_object().is_some_and(|o| o.is_empty()),
        "--kwargs does not apply to {} (its env settings are OGBench's; use --render-quality for visual data)",
        args.env
    );
    let p = &args.play;
    let mut cfg = PlayConfig::new(&args.env, &args.out);
    cfg.seed = args.seed;
    if let Some(e) = p.episodes {
        anyhow::ensure!(e >= 1, "--episodes must be at least 1");
        cfg.episodes = e;
        cfg.val_episodes = e / 10;
    }
    if let Some(v) = p.val_episodes {
        cfg.val_episodes = v;
    }
    if let Some(s) = p.episode_steps {
        anyhow::ensure!(s >= 2, "--episode-steps must be at least 2");
        cfg.episode_steps = s;
    }
    if let Some(t) = p.threads {
        anyhow::ensure!(t >= 1, "--threads must be at least 1");
        cfg.threads = t;
    }
    let defaults = OracleNoise::default();
    cfg.noise = OracleNoise { noise: args.noise.unwrap_or(defaults.noise), smoothing: p.noise_smoothing.unwrap_or(defaults.smoothing) };
    for (flag, v) in [("--noise", cfg.noise.noise), ("--noise-smoothing", cfg.noise.smoothing)] {
        anyhow::ensure!(v.is_finite() && v >= 0.0, "{flag} must be a finite number >= 0, got {v}");
    }
    if let Some(q) = &p.render_quality {
        cfg.render_quality = nspg_envs::Quality::parse(q)?;
    }
    cfg.compress = !p.uncompressed;
    check_output(&args.out)?;
    let bar = indicatif::ProgressBar::new((cfg.episodes + cfg.val_episodes) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {per_sec} eta {eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let summary = generate_play(&cfg, &mut |pr| {
        bar.set_position(pr.episodes_done as u64);
        if pr.subgoals > 0 {
            bar.set_message(format!("oracle success {:.0}%", 100.0 * pr.subgoals_succeeded as f64 / pr.subgoals as f64));
        }
    })?;
    bar.finish_and_clear();
    Ok(summary)
}

/// What was collected.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetSummary {
    /// The env id.
    pub env: String,
    /// Rows written.
    pub transitions: usize,
    /// Episodes begun (the last may be cut by the end of the data).
    pub episodes: usize,
    /// Mean return of the episodes that ended (terminal or time limit); of the cut one if none did.
    pub mean_return: f64,
    /// D4RL-normalised mean return (×100) where the id has reference scores.
    pub normalized_score: Option<f64>,
    /// The behaviour: `random` or `policy:<path>` (with noise).
    pub behaviour: String,
    /// The file written.
    pub dataset: PathBuf,
    /// Its format.
    pub format: Format,
    /// AntMaze data: (episodes whose ant came within 0.5 of its own goal, episodes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_reached: Option<(usize, usize)>,
}

/// The behaviour that picks actions.
enum Behaviour {
    Random,
    Policy { agent: Box<dyn Policy>, noise: f64 },
}

impl Behaviour {
    fn act(&self, env: &dyn Env, obs: &Observation, rng: &mut Rng) -> anyhow::Result<Vec<f64>> {
        let space = env.action_space();
        match self {
            Behaviour::Random => Ok(space.sample(rng)),
            Behaviour::Policy { agent, noise } => {
                let state = obs.as_state().ok_or_else(|| anyhow::anyhow!("--policy acts on state observations; this env gives pixels"))?;
                let a = act_one(agent.as_ref(), state)?;
                Ok(a.iter()
                    .zip(space.low.iter().zip(&space.high))
                    .map(|(&x, (&lo, &hi))| {
                        let n = if *noise > 0.0 { noise * rng.standard_normal() } else { 0.0 };
                        (x + n).clamp(lo, hi)
                    })
                    .collect())
            }
        }
    }
}

/// Checks before any work that `out` can be written: not a directory, in a folder that exists (or
/// can be made) and takes a new file. Collecting a large dataset and then failing to write it
/// would lose the work.
pub fn check_output(out: &std::path::Path) -> anyhow::Result<()> {
    anyhow::ensure!(!out.is_dir(), "--out {} is a directory; name a file such as {}/data.hdf5", out.display(), out.display());
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("--out {}: cannot create the folder {}", out.display(), dir.display()))?;
    let probe = tempfile::NamedTempFile::new_in(&dir)
        .with_context(|| format!("--out {}: the folder {} cannot be written", out.display(), dir.display()))?;
    drop(probe);
    Ok(())
}

/// The most rows `nspg dataset generate` collects into one file (its arrays are sized up front).
pub const MAX_STEPS: usize = 20_000_000;

/// Rows of a generated dataset when `--steps` is not given (AntMaze: [`super::antmaze::DEFAULT_ANTMAZE_STEPS`]).
pub const DEFAULT_STEPS: usize = 100_000;

/// Collects `args.steps` rows in D4RL's layout and writes them (see the module docs).
pub fn generate(args: &GenerateArgs) -> anyhow::Result<DatasetSummary> {
    let n = args.steps.unwrap_or(DEFAULT_STEPS);
    anyhow::ensure!((1..=MAX_STEPS).contains(&n), "--steps {n} is outside 1..={MAX_STEPS} (D4RL's largest dataset has 2M rows)");
    check_output(&args.out)?;
    let noise = args.noise.unwrap_or(0.0);
    anyhow::ensure!(noise.is_finite() && noise >= 0.0, "--noise must be a finite number >= 0, got {noise}");
    let mut env = make(&args.env, &args.kwargs)?;
    let behaviour = match &args.policy {
        None => Behaviour::Random,
        Some(p) => {
            let agent = load_any(p)?;
            check_dims(agent.as_ref(), p, &args.env, env.observation_space().size(), env.action_space().size())?;
            // A SAC actor samples from its Gaussian, as D4RL's behaviour policies did.
            tch::manual_seed((args.seed % (1 << 62)) as i64);
            Behaviour::Policy { agent, noise }
        }
    };
    let mut rng = Rng::seed_from_u64(args.seed ^ 0x0d47_a5e7);
    let mut cols = Columns::new(n, env.observation_space(), env.action_space().size());
    let (mut obs, _) = env.reset(Some(args.seed), &ResetOptions::default())?;
    let (mut ret, mut returns, mut episodes) = (0.0, Vec::new(), 1usize);
    // Drawn on stderr only when it is a terminal (indicatif hides it otherwise).
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} steps {per_sec} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for i in 0..n {
        let state = env.state();
        // The env is stepped with the float32 action the file stores, so a replay of the file's
        // states and actions reproduces its rewards and flags exactly.
        let a: Vec<f64> = behaviour.act(env.as_ref(), &obs, &mut rng)?.iter().map(|&x| f64::from(x as f32)).collect();
        let s = env.step(&a)?;
        let last = i + 1 == n;
        cols.push(&obs, &a, s.reward, s.terminated, s.truncated || (last && !s.terminated), &state.qpos, &state.qvel)?;
        ret += s.reward;
        obs = s.obs;
        if i % 1000 == 999 {
            bar.inc(1000);
        }
        if s.terminated || s.truncated {
            returns.push(ret);
            ret = 0.0;
            if !last {
                episodes += 1;
                obs = env.reset(None, &ResetOptions::default())?.0;
            }
        }
    }
    bar.finish_and_clear();
    if returns.is_empty() {
        returns.push(ret);
    }
    let mean_return = returns.iter().sum::<f64>() / returns.len() as f64;
    let format = Format::from_path(&args.out);
    let behaviour_name = match &args.policy {
        None => "random".to_string(),
        Some(p) => format!("policy:{} (noise {noise})", p.display()),
    };
    let arrays = cols.into_arrays()?;
    let seed = args.seed.to_string();
    // The env's kwargs (render preset included), so training evaluates in the same env.
    let env_kwargs = if args.kwargs.is_null() { "{}".to_string() } else { args.kwargs.to_string() };
    let attrs = [
        ("env_id", args.env.as_str()),
        ("env_kwargs", env_kwargs.as_str()),
        ("behaviour", behaviour_name.as_str()),
        ("generator", concat!("nspg ", env!("CARGO_PKG_VERSION"), " dataset generate")),
        ("seed", seed.as_str()),
    ];
    write_dataset(&args.out, format, &arrays, &attrs)?;
    Ok(DatasetSummary {
        env: args.env.clone(),
        transitions: n,
        episodes,
        mean_return,
        normalized_score: nspg_envs::normalized_score(&args.env, mean_return)?,
        behaviour: behaviour_name,
        dataset: args.out.clone(),
        format,
        goal_reached: None,
    })
}

/// Writes a generated dataset: HDF5 with its attributes, or npz (deflated; npz has no attributes).
pub fn write_dataset(out: &Path, format: Format, arrays: &[(&str, Array)], attrs: &[(&str, &str)]) -> anyhow::Result<()> {
    match format {
        Format::Hdf5 => write_hdf5(out, arrays, attrs, true)?,
        Format::Npz => write_npz(out, arrays, true)?,
    }
    Ok(())
}

/// Observations as stored: float32 state vectors, or the exact bytes of pixel observations.
enum ObsColumn {
    /// State observations.
    F32(Vec<f32>),
    /// `obs_type="pixels"` frames.
    U8(Vec<u8>),
}

/// The columns of a dataset being collected.
struct Columns {
    n: usize,
    obs_shape: Vec<usize>,
    act_dim: usize,
    nq: usize,
    nv: usize,
    obs: ObsColumn,
    act: Vec<f32>,
    rew: Vec<f32>,
    term: Vec<bool>,
    tout: Vec<bool>,
    qpos: Vec<f64>,
    qvel: Vec<f64>,
}

impl Columns {
    fn new(n: usize, obs_space: &nspg_envs::BoxSpace, act_dim: usize) -> Self {
        let size = obs_space.size();
        let obs = if obs_space.dtype == nspg_envs::DType::Uint8 {
            ObsColumn::U8(Vec::with_capacity(n * size))
        } else {
            ObsColumn::F32(Vec::with_capacity(n * size))
        };
        Self {
            n: 0,
            obs_shape: obs_space.shape.clone(),
            act_dim,
            nq: 0,
            nv: 0,
            obs,
            act: Vec::with_capacity(n * act_dim),
            rew: Vec::with_capacity(n),
            term: Vec::with_capacity(n),
            tout: Vec::with_capacity(n),
            qpos: Vec::new(),
            qvel: Vec::new(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn push(&mut self, obs: &Observation, a: &[f64], r: f64, term: bool, tout: bool, qpos: &[f64], qvel: &[f64]) -> anyhow::Result<()> {
        self.n += 1;
        (self.nq, self.nv) = (qpos.len(), qvel.len());
        match (&mut self.obs, obs) {
            (ObsColumn::F32(v), Observation::State(o)) => v.extend(o.iter().map(|&x| x as f32)),
            (ObsColumn::U8(v), Observation::Pixels(img)) => v.extend_from_slice(&img.rgb),
            (ObsColumn::F32(v), Observation::Pixels(img)) => v.extend(img.rgb.iter().map(|&b| f32::from(b))),
            (ObsColumn::U8(_), Observation::State(_)) => anyhow::bail!("a state observation for a uint8 observation column"),
        }
        self.act.extend(a.iter().map(|&x| x as f32));
        self.rew.push(r as f32);
        self.term.push(term);
        self.tout.push(tout);
        self.qpos.extend_from_slice(qpos);
        self.qvel.extend_from_slice(qvel);
        Ok(())
    }

    fn into_arrays(self) -> anyhow::Result<Vec<(&'static str, Array)>> {
        let n = self.n;
        let shape: Vec<usize> = std::iter::once(n).chain(self.obs_shape.iter().copied()).collect();
        Ok(vec![
            (
                "observations",
                match self.obs {
                    ObsColumn::F32(v) => Array::F32(ArrayD::from_shape_vec(IxDyn(&shape), v)?),
                    ObsColumn::U8(v) => Array::U8(ArrayD::from_shape_vec(IxDyn(&shape), v)?),
                },
            ),
            ("actions", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, self.act_dim]), self.act)?)),
            ("rewards", Array::F32(Array1::from(self.rew).into_dyn())),
            ("terminals", Array::Bool(Array1::from(self.term).into_dyn())),
            ("timeouts", Array::Bool(Array1::from(self.tout).into_dyn())),
            ("infos/qpos", Array::F64(ArrayD::from_shape_vec(IxDyn(&[n, self.nq]), self.qpos)?)),
            ("infos/qvel", Array::F64(ArrayD::from_shape_vec(IxDyn(&[n, self.nv]), self.qvel)?)),
        ])
    }
}

/// A text description of a dataset file: every array's shape and dtype, the root attributes,
/// and what training would see (transitions, episodes, returns, normalised score with `env`).
pub fn describe(path: &Path, env: Option<&str>) -> anyhow::Result<String> {
    let mut out = String::new();
    let _ = writeln!(out, "{}", path.display());
    let (arrays, attrs, skipped) = if nspg_datasets::minari::data_dir(path).is_some() {
        (nspg_datasets::minari::read_minari(path)?, nspg_datasets::minari::attributes(path)?, Vec::new())
    } else if nspg_datasets::is_hdf5(path) {
        let c = nspg_datasets::read_hdf5(path)?;
        (c.arrays, c.attrs, c.skipped)
    } else {
        (nspg_datasets::read_npz(path)?, Default::default(), Vec::new())
    };
    for (k, a) in &arrays {
        let _ = writeln!(out, "  {k:<24} {:<14} {}", format!("{:?}", a.shape()), a.dtype_name());
    }
    for s in &skipped {
        let _ = writeln!(out, "  {s} (not read)");
    }
    for (k, v) in &attrs {
        let _ = writeln!(out, "  @{k} = {v}");
    }
    let frames = matches!(arrays.get("observations"), Some(Array::U8(o)) if o.ndim() >= 3);
    let (len, returns, terminals) = if frames {
        // Pixel files: the frames stay uint8 (no float copy for a summary).
        let data = crate::data::pixels::PixelData::from_arrays(path, arrays, Default::default(), 0)?;
        (data.len(), data.trajectory_returns(), data.terminal_transitions())
    } else {
        let data = crate::data::from_arrays(path, &arrays)?;
        (data.len(), data.trajectory_returns(), data.terminals.iter().filter(|&&t| t).count())
    };
    let mean = returns.iter().sum::<f64>() / returns.len().max(1) as f64;
    let (lo, hi) = returns.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    let _ = writeln!(
        out,
        "transitions (qlearning_dataset): {len}, terminals: {terminals}, trajectories: {}, return mean {mean:.2} min {lo:.2} max {hi:.2}",
        returns.len()
    );
    let env = env.or_else(|| attrs.get("env_id").map(String::as_str));
    if let Some(id) = env
        && let Some(score) = nspg_envs::normalized_score(id, mean)?
    {
        let _ = writeln!(out, "D4RL-normalised mean return ({id}): {score:.1}");
    }
    Ok(out)
}

/// Writes the transitions training uses (`d4rl.qlearning_dataset`'s five arrays plus
/// `episode_ends`) of any dataset file as a compressed `.npz`.
pub fn convert_qlearning(input: &Path, out: &Path) -> anyhow::Result<usize> {
    // The file's own action values: no training-time clipping in an export.
    let d = nspg_datasets::d4rl::qlearning(input, &read_arrays(input)?)?;
    let n = d.len();
    let f32_2d = |v: Vec<f32>, dim: usize| -> anyhow::Result<Array> { Ok(Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, dim]), v)?)) };
    let list = vec![
        ("observations", f32_2d(d.observations, d.obs_dim)?),
        ("actions", f32_2d(d.actions, d.act_dim)?),
        ("next_observations", f32_2d(d.next_observations, d.obs_dim)?),
        ("rewards", Array::F32(Array1::from(d.rewards).into_dyn())),
        ("terminals", Array::Bool(Array1::from(d.terminals).into_dyn())),
        ("episode_ends", Array::Bool(Array1::from(d.episode_ends).into_dyn())),
    ];
    write_npz(out, &list, true).with_context(|| format!("writing {}", out.display()))?;
    Ok(n)
}

/// The Python reference of `nspg bench dataset` (Gymnasium + h5py doing the same collection).
const PY_DATASET_SCRIPT: &str = include_str!("../../benches/dataset_python.py");

/// One row of `nspg bench dataset`.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetBenchRow {
    /// The nspg env id (a D4RL id, or a v5 id).
    pub env: String,
    /// The Gymnasium id the Python side runs (same dynamics).
    pub reference_env: String,
    /// Steps collected.
    pub steps: usize,
    /// nspg: collect + write, steps per second (best of the repeats).
    pub nspg_steps_per_s: f64,
    /// Gymnasium + h5py: the same work, steps per second (best of the repeats), if it ran.
    pub python_steps_per_s: Option<f64>,
}

/// Times `nspg dataset generate` (random actions, HDF5) against Gymnasium + h5py doing the same
/// collection and write, in the same run; `envs` pairs an nspg id with its Gymnasium twin.
pub fn bench_dataset(envs: &[(&str, &str)], steps: usize, repeats: usize, with_python: bool) -> anyhow::Result<Vec<DatasetBenchRow>> {
    let dir = tempfile::tempdir()?;
    let mut rows = Vec::new();
    for &(id, reference) in envs {
        let out = dir.path().join(format!("{id}.hdf5"));
        let mut best = 0.0f64;
        for r in 0..repeats.max(1) {
            let t0 = std::time::Instant::now();
            generate(&GenerateArgs {
                env: id.into(),
                kwargs: serde_json::Value::Null,
                steps: Some(steps),
                seed: r as u64,
                policy: None,
                noise: None,
                play: Default::default(),
                out: out.clone(),
            })?;
            best = best.max(steps as f64 / t0.elapsed().as_secs_f64());
        }
        let python = if with_python {
            let py_out = dir.path().join(format!("{id}-py.hdf5")).display().to_string();
            let args = [reference.to_string(), steps.to_string(), py_out];
            let mut best_py: Option<f64> = None;
            for _ in 0..repeats.max(1) {
                match crate::python::run_json_script(PY_DATASET_SCRIPT, &args, &[], "steps_per_s") {
                    Ok(v) => best_py = Some(best_py.map_or(v, |b: f64| b.max(v))),
                    Err(e) => {
                        eprintln!("Gymnasium + h5py reference failed: {e}");
                        break;
                    }
                }
            }
            best_py
        } else {
            None
        };
        rows.push(DatasetBenchRow {
            env: id.into(),
            reference_env: reference.into(),
            steps,
            nspg_steps_per_s: best,
            python_steps_per_s: python,
        });
    }
    Ok(rows)
}

/// The rows of `nspg bench dataset` as a Markdown table.
pub fn dataset_table(rows: &[DatasetBenchRow]) -> String {
    let mut s =
        String::from("| env (reference) | steps | nspg steps/s | Gymnasium + h5py steps/s | nspg / Python |\n|---|---|---|---|---|\n");
    for r in rows {
        let (py, ratio) = match r.python_steps_per_s {
            Some(p) => (format!("{p:.0}"), format!("{:.2}×", r.nspg_steps_per_s / p)),
            None => ("n/a".into(), "n/a".into()),
        };
        let _ = writeln!(s, "| {} ({}) | {} | {:.0} | {py} | {ratio} |", r.env, r.reference_env, r.steps, r.nspg_steps_per_s);
    }
    s
}
