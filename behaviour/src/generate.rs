//! D4RL-style datasets made here (the public dataset servers are out of reach): uniform random
//! actions, or a trained agent's plus noise, in D4RL's layout; and OGBench's play/noisy datasets
//! through the scripted oracles ([`generate_play`]).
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
//! The Adroit pen's files also have `infos/desired_orien[i]` (the target's orientation, part of
//! the model, not of qpos/qvel), as D4RL's pen files do.
//!
//! Actions are rounded to float32 before the env steps with them, so replaying the stored
//! `(qpos, qvel, action)` of a row gives back its reward and flags exactly.
//!
//! `timeouts` is set on the last step of an episode the time limit cut, and on the last row of
//! the file when it ends mid-episode, so `qlearning_dataset` never pairs a row with the reset
//! observation of another episode unless the row is terminal (where the next state is masked).

use nspg_envs::Observation;
use std::path::{Path, PathBuf};

use ndarray::{Array1, ArrayD, IxDyn};
use nspg_agents::Context as _;
use nspg_agents::{Error, Result, bail, ensure};
use nspg_datasets::{Array, write_hdf5, write_npz};
use nspg_envs::{Env, ResetOptions, Rng, make};
use serde::Serialize;

use crate::Progress;

use nspg_agents::checkpoint::load_any;
use nspg_agents::eval::policy::{Policy, act_one, check_dims};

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

/// What a generator collects (`nspg dataset generate`'s arguments).
#[derive(Debug, Clone)]
pub struct GenerateConfig {
    /// The registered env id, e.g. hopper-random-v2 (D4RL ids apply their v2 variant) or Hopper-v5.
    pub env: String,
    /// Keyword arguments of the env as a JSON object.
    pub kwargs: serde_json::Value,
    /// Steps (rows) to collect (default 100,000; AntMaze datasets 1,000,000 as D4RL's).
    pub steps: Option<usize>,
    /// Seed of the first reset and of the behaviour's randomness.
    pub seed: u64,
    /// A trained agent: a SAC snapshot (OUT/policies/step-N of `nspg sac`, sampled from its
    /// Gaussian) or a `nspg train` run/checkpoint directory; uniform random actions without it.
    /// AntMaze ids: the goal-reaching ant, by default the committed behaviour/policies/ant-xy;
    /// HumanoidMaze ids: the humanoid's (required); AntSoccer ids: the dribbler (required).
    pub policy: Option<PathBuf>,
    /// Standard deviation of Gaussian noise added to the policy's actions (then clipped to the
    /// action box); default 0. For OGBench oracle data, the plan oracle's noise (default 0.1).
    pub noise: Option<f64>,
    /// Output file: .hdf5 (D4RL layout) or .npz (same keys); for an OGBench dataset name the
    /// `.npz` training file, with `…-val.npz` written beside it.
    pub out: PathBuf,
    /// OGBench play/noisy datasets only.
    pub play: PlayOptions,
}

/// The settings of OGBench play/noisy datasets (`--env cube-single-play-v0` and the other
/// OGBench dataset names), defaulting to OGBench's own.
#[derive(Debug, Clone, Default)]
pub struct PlayOptions {
    /// Training episodes (default 1000).
    pub episodes: Option<usize>,
    /// Validation episodes, written to `…-val.npz` (default episodes / 10).
    pub val_episodes: Option<usize>,
    /// Rows per episode (default 1001).
    pub episode_steps: Option<usize>,
    /// The plan oracle's noise smoothing (default 0.5).
    pub noise_smoothing: Option<f64>,
    /// Worker threads (default: all cores; the files do not depend on it).
    pub threads: Option<usize>,
    /// Render preset of visual datasets: fast (default) or reference.
    pub render_quality: Option<String>,
    /// Store the arrays uncompressed (np.savez instead of np.savez_compressed).
    pub uncompressed: bool,
}

/// Whether `env` names an OGBench play/noisy dataset (`cube-single-play-v0`, ...), or one shaped
/// like it that [`generate_play`] refuses with the reason (`cube-octuple-play-v0`).
pub fn is_play_dataset(env: &str) -> bool {
    crate::play::PlayDataset::names_manipulation(env)
}

/// Generates an OGBench play/noisy dataset with the scripted oracles (`args.env` is its name),
/// telling `progress` the episodes done and the oracle's success so far.
pub fn generate_play(args: &GenerateConfig, progress: &mut dyn FnMut(Progress)) -> Result<crate::play::PlaySummary> {
    use crate::oracle::OracleNoise;
    use crate::play::{PlayConfig, generate_play};
    ensure!(args.policy.is_none(), "--policy does not apply to {}: OGBench datasets are made by its scripted oracles", args.env);
    ensure!(
        args.kwargs.is_null() || args.kwargs.as_object().is_some_and(|o| o.is_empty()),
        "--kwargs does not apply to {} (its env settings are OGBench's; use --render-quality for visual data)",
        args.env
    );
    let p = &args.play;
    let mut cfg = PlayConfig::new(&args.env, &args.out);
    cfg.seed = args.seed;
    if let Some(e) = p.episodes {
        ensure!(e >= 1, "--episodes must be at least 1");
        cfg.episodes = e;
        cfg.val_episodes = e / 10;
    }
    if let Some(v) = p.val_episodes {
        cfg.val_episodes = v;
    }
    if let Some(s) = p.episode_steps {
        ensure!(s >= 2, "--episode-steps must be at least 2");
        cfg.episode_steps = s;
    }
    if let Some(t) = p.threads {
        ensure!(t >= 1, "--threads must be at least 1");
        cfg.threads = t;
    }
    for (flag, n) in [("--episodes", cfg.episodes), ("--val-episodes", cfg.val_episodes)] {
        let rows = n.saturating_mul(cfg.episode_steps);
        ensure!(
            rows <= MAX_STEPS,
            "{flag} {n} with --episode-steps {} makes {rows} rows, more than {MAX_STEPS} for one file",
            cfg.episode_steps
        );
    }
    ensure!(
        p.render_quality.is_none() || args.env.starts_with("visual-"),
        "--render-quality applies to visual datasets (visual-…); {} stores states",
        args.env
    );
    let defaults = OracleNoise::default();
    cfg.noise = OracleNoise { noise: args.noise.unwrap_or(defaults.noise), smoothing: p.noise_smoothing.unwrap_or(defaults.smoothing) };
    for (flag, v) in [("--noise", cfg.noise.noise), ("--noise-smoothing", cfg.noise.smoothing)] {
        ensure!(v.is_finite() && v >= 0.0, "{flag} must be a finite number >= 0, got {v}");
    }
    if let Some(q) = &p.render_quality {
        cfg.render_quality = nspg_envs::Quality::parse(q).map_err(|e| Error::Other(Box::new(e)))?;
    }
    cfg.compress = !p.uncompressed;
    check_output(&args.out)?;
    progress(Progress::Start { total: (cfg.episodes + cfg.val_episodes) as u64, unit: "episodes" });
    let summary = generate_play(&cfg, &mut |pr| {
        progress(Progress::Position(pr.episodes_done as u64));
        if pr.subgoals > 0 {
            progress(Progress::Note(format!("oracle success {:.0}%", 100.0 * pr.subgoals_succeeded as f64 / pr.subgoals as f64)));
        }
    })?;
    progress(Progress::Done);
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
    fn act(&self, env: &dyn Env, obs: &Observation, rng: &mut Rng) -> Result<Vec<f64>> {
        let space = env.action_space();
        match self {
            Behaviour::Random => Ok(space.sample(rng)),
            Behaviour::Policy { agent, noise } => {
                let state = obs.as_state().ok_or_else(|| Error::msg("--policy acts on state observations; this env gives pixels"))?;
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
pub fn check_output(out: &std::path::Path) -> Result<()> {
    ensure!(!out.is_dir(), "--out {} is a directory; name a file such as {}/data.hdf5", out.display(), out.display());
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    ensure!(
        matches!(ext.as_deref(), Some("hdf5" | "h5" | "npz")),
        "--out {}: name a .hdf5 (or .h5) or .npz file; the format follows the extension",
        out.display()
    );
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

/// The fewest rows a D4RL-layout file may hold: a transition pairs a row with the next, so a
/// 1-row file has none and every reader refuses it.
pub const MIN_STEPS: usize = 2;

/// Rows of a generated dataset when `--steps` is not given (AntMaze: [`crate::antmaze::DEFAULT_ANTMAZE_STEPS`]).
pub const DEFAULT_STEPS: usize = 100_000;

/// Collects `args.steps` rows in D4RL's layout and writes them (see the module docs), telling
/// `progress` the steps done.
pub fn generate(args: &GenerateConfig, progress: &mut dyn FnMut(Progress)) -> Result<DatasetSummary> {
    let n = args.steps.unwrap_or(DEFAULT_STEPS);
    ensure!(
        (MIN_STEPS..=MAX_STEPS).contains(&n),
        "--steps {n} is outside {MIN_STEPS}..={MAX_STEPS} (a transition pairs a row with the next; D4RL's largest dataset has 2M rows)"
    );
    check_output(&args.out)?;
    let noise = args.noise.unwrap_or(0.0);
    ensure!(noise.is_finite() && noise >= 0.0, "--noise must be a finite number >= 0, got {noise}");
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
    progress(Progress::Start { total: n as u64, unit: "steps" });
    // The pen's target orientation is a model parameter, not in qpos/qvel: D4RL's pen files
    // carry it as infos/desired_orien so that a row's state can be set again.
    let desired = |env: &dyn nspg_envs::Env| env.full_state().into_iter().find(|(k, _)| k == "desired_orien").map(|(_, v)| v);
    if desired(env.as_ref()).is_some() {
        cols.desired_orien = Some(Vec::with_capacity(4 * n));
    }
    for i in 0..n {
        let state = env.state();
        let target = if cols.desired_orien.is_some() { desired(env.as_ref()).unwrap_or_default() } else { Vec::new() };
        // The env is stepped with the float32 action the file stores, so a replay of the file's
        // states and actions reproduces its rewards and flags exactly.
        let a: Vec<f64> = behaviour.act(env.as_ref(), &obs, &mut rng)?.iter().map(|&x| f64::from(x as f32)).collect();
        let s = env.step(&a)?;
        let last = i + 1 == n;
        cols.push(&obs, &a, s.reward, s.terminated, s.truncated || (last && !s.terminated), &state.qpos, &state.qvel)?;
        if let Some(d) = cols.desired_orien.as_mut() {
            d.extend_from_slice(&target);
        }
        ret += s.reward;
        obs = s.obs;
        if i % 1000 == 999 {
            progress(Progress::Position(i as u64 + 1));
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
    progress(Progress::Done);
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
pub fn write_dataset(out: &Path, format: Format, arrays: &[(&str, Array)], attrs: &[(&str, &str)]) -> Result<()> {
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
    /// The Adroit pen's target orientation per row (D4RL's `infos/desired_orien`), for envs
    /// whose full state has it.
    desired_orien: Option<Vec<f64>>,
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
            desired_orien: None,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn push(&mut self, obs: &Observation, a: &[f64], r: f64, term: bool, tout: bool, qpos: &[f64], qvel: &[f64]) -> Result<()> {
        self.n += 1;
        (self.nq, self.nv) = (qpos.len(), qvel.len());
        match (&mut self.obs, obs) {
            (ObsColumn::F32(v), Observation::State(o)) => v.extend(o.iter().map(|&x| x as f32)),
            (ObsColumn::U8(v), Observation::Pixels(img)) => v.extend_from_slice(&img.rgb),
            (ObsColumn::F32(v), Observation::Pixels(img)) => v.extend(img.rgb.iter().map(|&b| f32::from(b))),
            (ObsColumn::U8(_), Observation::State(_)) => bail!("a state observation for a uint8 observation column"),
        }
        self.act.extend(a.iter().map(|&x| x as f32));
        self.rew.push(r as f32);
        self.term.push(term);
        self.tout.push(tout);
        self.qpos.extend_from_slice(qpos);
        self.qvel.extend_from_slice(qvel);
        Ok(())
    }

    fn into_arrays(self) -> Result<Vec<(&'static str, Array)>> {
        let n = self.n;
        let shape: Vec<usize> = std::iter::once(n).chain(self.obs_shape.iter().copied()).collect();
        let mut out = vec![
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
        ];
        if let Some(d) = self.desired_orien {
            out.push(("infos/desired_orien", Array::F64(ArrayD::from_shape_vec(IxDyn(&[n, 4]), d)?)));
        }
        Ok(out)
    }
}
