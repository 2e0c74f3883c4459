//! OGBench play (and noisy) datasets made here: `generate_manipspace.py --dataset_type=play` in
//! Rust, written in OGBench's file layout (envs.md §5.8, §5.10).
//!
//! Per episode: a data-collection env (`terminate_at_goal=False`), reset; an oracle picks
//! actions (clipped to ±1 and rounded to float32 before the env steps with them, so the stored
//! actions are exactly those the env was stepped with); when the oracle is done,
//! `set_new_target` and a new sub-goal. Every step stores the observation before it, its action, `terminals` (the episode's
//! last step), `qpos`/`qvel` of that observation's state, and for puzzles `button_states`.
//!
//! Reproducible where OGBench's generator is not: episode `e` draws everything from generators
//! seeded by `(seed, e)`, so the file depends only on the seed and the counts, never on the
//! number of threads. Episodes run on worker threads (one env each) and are written in order;
//! the observations stream to disk (the other arrays are small), so a visual dataset never sits
//! in memory. Attributes (env id, seed, render preset, generator) go in the npz's archive
//! comment as JSON, which `np.load` ignores.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, mpsc};

use nspg_datasets::DatasetError;
use nspg_datasets::npz_stream::{NpyDtype, NpzStreamWriter};

use crate::oracle::{CubeGoal, FixtureGoal, MarkovOracle, OracleNoise, OracleView, PlanKind, PlanOracle, info_vec};
use nspg_envs::manipulation::{ManipEnv, ManipId, make_manip, scene::FAMILIES, scene::Objects};
use nspg_envs::render::Quality;
use nspg_envs::{EnvError, Info, InfoValue, Observation, ResetOptions, Rng};

/// The version recorded in generated files.
pub const GENERATOR: &str = concat!("nspg ", env!("CARGO_PKG_VERSION"), " play generator (ogbench 1.2.2 generate_manipspace.py semantics)");

/// Everything that can go wrong making a dataset.
#[derive(Debug, thiserror::Error)]
pub enum PlayError {
    /// The env failed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// Writing the file failed.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The request is not valid.
    #[error("{0}")]
    Config(String),
}

/// The oracle kind of a dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DatasetType {
    /// `play`: plan oracles with smoothed plan noise.
    Play,
    /// `noisy`: Markov oracles with per-episode action noise and random actions.
    Noisy,
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayConfig {
    /// OGBench's dataset name: `{visual-}{cube-{single,double,triple,quadruple}|puzzle-{3x3,4x4,4x5,4x6}}-{play|noisy}-v0`.
    pub dataset: String,
    /// Training episodes (OGBench's: 1000, 3000 for cube-triple and puzzle-4x5, 5000 for
    /// cube-quadruple and puzzle-4x6).
    pub episodes: usize,
    /// Validation episodes (OGBench: episodes / 10), written to `…-val.npz`.
    pub val_episodes: usize,
    /// Rows per episode (OGBench: 1001).
    pub episode_steps: usize,
    /// The seed: the same seed and counts give byte-identical files.
    pub seed: u64,
    /// Worker threads (each runs one env); the result does not depend on it.
    pub threads: usize,
    /// Plan-oracle noise (play datasets; OGBench: 0.1 and 0.5).
    pub noise: OracleNoise,
    /// The render preset of visual datasets.
    pub render_quality: Quality,
    /// The training file; the val file goes beside it (`NAME-val.npz`).
    pub out: PathBuf,
    /// Deflate the arrays (as `np.savez_compressed`).
    pub compress: bool,
}

impl PlayConfig {
    /// OGBench's defaults for `dataset` written to `out`: its episode count (1000 for the
    /// smaller scenes, see [`PlayConfig::episodes`]) + a tenth as many validation episodes, of
    /// 1001 steps, noise 0.1 / 0.5, the `fast` preset, seed 0, compressed, all cores.
    pub fn new(dataset: &str, out: &Path) -> Self {
        let episodes = PlayDataset::parse(dataset).ok().and_then(|d| d.objects.dataset_episodes()).unwrap_or(1000);
        PlayConfig {
            dataset: dataset.to_string(),
            episodes,
            val_episodes: episodes / 10,
            episode_steps: 1001,
            seed: 0,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            noise: OracleNoise::default(),
            render_quality: Quality::Fast,
            out: out.to_path_buf(),
            compress: true,
        }
    }
}

/// A parsed play dataset name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlayDataset {
    /// The goal-conditioned env id (`visual-cube-single-v0`).
    pub env_id: String,
    /// Its scene.
    pub objects: Objects,
    /// Pixel observations.
    pub visual: bool,
    /// Play or noisy.
    pub kind: DatasetType,
}

impl PlayDataset {
    /// Whether `name` is shaped as an OGBench manipulation dataset name (`{family}-{play,noisy}-v0`
    /// of a cube or puzzle family), valid or not: [`PlayDataset::parse`] says what is wrong.
    pub fn names_manipulation(name: &str) -> bool {
        ["-play-v0", "-noisy-v0"].iter().any(|s| name.strip_suffix(s).is_some_and(|p| Objects::from_env_id(&format!("{p}-v0")).is_some()))
    }

    /// Parses `cube-single-play-v0`, `visual-puzzle-4x4-noisy-v0`, ... (the families OGBench
    /// publishes 1M-scale datasets of: every cube and puzzle family but cube-octuple).
    pub fn parse(name: &str) -> Result<Self, PlayError> {
        let bad = || {
            let families: Vec<&str> = FAMILIES.iter().filter(|f| f.dataset_episodes.is_some()).map(|f| f.name).collect();
            PlayError::Config(format!(
                "'{name}' is not an OGBench manipulation dataset name (such as cube-single-play-v0, visual-puzzle-4x4-noisy-v0; \
                 families {}; types play, noisy)",
                families.join(", ")
            ))
        };
        let (env_id, kind) = if let Some(p) = name.strip_suffix("-play-v0") {
            (format!("{p}-v0"), DatasetType::Play)
        } else if let Some(p) = name.strip_suffix("-noisy-v0") {
            (format!("{p}-v0"), DatasetType::Noisy)
        } else {
            return Err(bad());
        };
        let id = ManipId::parse(&env_id).map_err(|_| bad())?;
        if id.singletask.is_some() {
            return Err(bad());
        }
        if id.objects.dataset_episodes().is_none() {
            return Err(PlayError::Config(format!(
                "OGBench publishes no {name} ({} datasets exist only at 100M transitions); the env {env_id} itself is available",
                id.objects.family()
            )));
        }
        Ok(PlayDataset { env_id, objects: id.objects, visual: id.visual, kind })
    }
}

/// What was generated.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlaySummary {
    /// The dataset name.
    pub dataset: String,
    /// The env id of the data.
    pub env_id: String,
    /// The training file.
    pub train_path: PathBuf,
    /// The validation file.
    pub val_path: PathBuf,
    /// Rows written to the training file.
    pub train_rows: usize,
    /// Rows written to the validation file.
    pub val_rows: usize,
    /// Sub-goals the oracle finished (train + val).
    pub subgoals: usize,
    /// Of those, the ones whose target object was at its target when the oracle finished.
    pub subgoals_succeeded: usize,
    /// `subgoals_succeeded / subgoals` (0 when none finished).
    pub oracle_success_rate: f64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Env steps per second.
    pub steps_per_second: f64,
    /// Worker threads used.
    pub threads: usize,
    /// Seconds the workers spent inside the env's `step`, summed over workers (the rest of their
    /// time is the oracle, the copies and waiting for the writer).
    pub env_step_seconds: f64,
}

impl PlaySummary {
    /// The share of the workers' time spent stepping the env: `env_step_seconds / (threads ×
    /// seconds)`. Generation runs at `share × threads ×` the env's own rate under the same load,
    /// so the "≥ 0.9 × env × threads" target is `share ≥ 0.9`, measured inside one run.
    pub fn env_share(&self) -> f64 {
        self.env_step_seconds / (self.threads as f64 * self.seconds).max(1e-9)
    }
}

/// Progress reported after each episode written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayProgress {
    /// Episodes written so far (train + val).
    pub episodes_done: usize,
    /// Episodes in all.
    pub episodes_total: usize,
    /// Sub-goals finished so far.
    pub subgoals: usize,
    /// Of those, succeeded.
    pub subgoals_succeeded: usize,
}

/// One episode's rows.
#[derive(Debug, Default)]
struct Episode {
    /// Seconds inside `env.step`.
    env_seconds: f64,
    obs_f32: Vec<f32>,
    obs_u8: Vec<u8>,
    actions: Vec<f32>,
    terminals: Vec<bool>,
    qpos: Vec<f32>,
    qvel: Vec<f32>,
    buttons: Vec<i64>,
    subgoals: usize,
    succeeded: usize,
}

/// The generators of episode `e`: the env's (reset) and the oracle's.
fn episode_seeds(seed: u64, e: usize) -> (u64, u64) {
    let mut r = Rng::seed_from_u64(seed ^ 0x6f67_6265_6e63_6800);
    // Skip ahead deterministically by mixing the index (SplitMix-style), not by drawing e times.
    let mix = |x: u64| {
        let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let base = r.next_u64();
    (mix(base ^ mix(e as u64 * 2)), mix(base ^ mix(e as u64 * 2 + 1)))
}

/// The oracle of an episode.
enum Driver {
    Plan(PlanOracle),
    Markov(MarkovOracle),
}

fn arm_bounds(objects: Objects) -> [[f64; 3]; 2] {
    match objects {
        Objects::Cubes(_) => [[0.25, -0.35, 0.20], [0.6, 0.35, 0.35]],
        Objects::Buttons(..) => [[0.25, -0.2, 0.20], [0.6, 0.2, 0.25]],
        Objects::Scene => nspg_envs::manipulation::scene_env::ARM_BOUNDS,
    }
}

/// Starts a sub-goal from the current info dict. The scene picks the oracle by the target's
/// sub-task (`privileged/target_task`, as ogbench's generator picks from its four agents), the
/// others keep `kind`.
fn begin(driver: &mut Driver, kind: PlanKind, objects: Objects, info: &Info, rng: &mut Rng) -> Result<(), PlayError> {
    let kind = if objects == Objects::Scene {
        let task = match info.get("privileged/target_task") {
            Some(InfoValue::Text(t)) => t.as_str(),
            _ => return Err(PlayError::Config("the scene's info has no privileged/target_task (not in data-collection mode?)".into())),
        };
        PlanKind::for_scene_target(task).ok_or_else(|| PlayError::Config(format!("unknown scene sub-task '{task}'")))?
    } else {
        kind
    };
    match driver {
        Driver::Plan(o) => {
            o.set_kind(kind);
            let view = OracleView::from_info(info)?;
            match kind {
                PlanKind::Cube => o.reset_cube(&view, &CubeGoal::from_info(info)?, rng),
                PlanKind::Button | PlanKind::SceneButton => {
                    let top = info_vec(info, "privileged/target_button_top_pos")?;
                    let top = [top[0], top[1], top[2]];
                    o.reset_button(&view, top, rng);
                }
                PlanKind::Drawer | PlanKind::Window => o.reset_fixture(&view, &FixtureGoal::from_info(info, kind)?, rng),
            }
        }
        Driver::Markov(o) => {
            // generate_manipspace.py gives the scene's cube Markov oracle 100 steps.
            o.set_kind(kind, (objects == Objects::Scene && kind == PlanKind::Cube).then_some(100));
            o.reset(rng);
        }
    }
    Ok(())
}

/// `generate_manipspace.py`'s health check of a scene episode (rows of qpos; the cube is qpos
/// 14..17): the cube never goes too far right (y ≥ 0.29), nor too far left (y ≤ −0.3) unless
/// at the drawer's height (0.06 ≤ z ≤ 0.08), so that goal images never hide it.
fn scene_episode_is_healthy(qpos: &[f32], nq: usize) -> bool {
    qpos.chunks_exact(nq).all(|q| {
        let (y, z) = (q[15], q[16]);
        y < 0.29 && (y > -0.3 || (0.06..=0.08).contains(&z))
    })
}

/// How many times an unhealthy scene episode is drawn again (with new seeds) before giving up.
const SCENE_RETRIES: usize = 100;

/// Runs one episode; a scene episode that fails the health check is drawn again with new
/// seeds, as ogbench's generator does.
fn collect_episode(env: &mut ManipEnv, ds: &PlayDataset, cfg: &PlayConfig, e: usize) -> Result<Episode, PlayError> {
    for attempt in 0..=SCENE_RETRIES {
        let ep = run_episode(env, ds, cfg, e, attempt)?;
        let nq = ep.qpos.len().checked_div(cfg.episode_steps).unwrap_or(0);
        if ds.objects != Objects::Scene || nq <= 16 || scene_episode_is_healthy(&ep.qpos, nq) {
            return Ok(ep);
        }
    }
    Err(PlayError::Config(format!("episode {e}: {} draws in a row failed the scene's health check", SCENE_RETRIES + 1)))
}

/// The generators of draw `attempt` of episode `e` (a scene episode that fails the health check
/// is drawn again): draw 0 is [`episode_seeds`].
fn attempt_seeds(seed: u64, e: usize, attempt: usize) -> (u64, u64) {
    episode_seeds(seed ^ (attempt as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15), e)
}

/// Runs one episode of `steps` rows.
fn run_episode(env: &mut ManipEnv, ds: &PlayDataset, cfg: &PlayConfig, e: usize, attempt: usize) -> Result<Episode, PlayError> {
    let (env_seed, oracle_seed) = attempt_seeds(cfg.seed, e, attempt);
    let mut rng = Rng::seed_from_u64(oracle_seed);
    let kind = match ds.objects {
        Objects::Cubes(_) | Objects::Scene => PlanKind::Cube,
        Objects::Buttons(..) => PlanKind::Button,
    };
    let p_stack = match ds.objects {
        Objects::Cubes(1) | Objects::Buttons(..) | Objects::Scene => 0.0,
        Objects::Cubes(2) => rng.uniform(0.0, 0.25),
        Objects::Cubes(3) => rng.uniform(0.05, 0.35),
        Objects::Cubes(4) => rng.uniform(0.1, 0.5),
        Objects::Cubes(_) => 0.5,
    };
    // noisy: ξ ~ U(0, 0.1) per episode, noise N(0, [ξ, ξ, ξ, 3ξ, 10ξ]), random actions.
    let (xi, p_random) = match ds.kind {
        DatasetType::Play => (0.0, 0.0),
        // --p_random_action: 0.1 for the cubes and the scene, 0.2 for the puzzles.
        DatasetType::Noisy => (rng.uniform(0.0, 0.1), if kind == PlanKind::Cube { 0.1 } else { 0.2 }),
    };
    let mut driver = match ds.kind {
        DatasetType::Play => Driver::Plan(PlanOracle::new(kind, cfg.noise, arm_bounds(ds.objects))),
        DatasetType::Noisy => Driver::Markov(MarkovOracle::new(kind, arm_bounds(ds.objects))),
    };
    let (mut obs, mut info) = env.env().reset(Some(env_seed), &ResetOptions::default())?;
    begin(&mut driver, kind, ds.objects, &info, &mut rng)?;
    let mut ep = Episode::default();
    let n = cfg.episode_steps;
    for t in 0..n {
        match &obs {
            Observation::State(v) => ep.obs_f32.extend(v.iter().map(|&x| x as f32)),
            Observation::Pixels(img) => ep.obs_u8.extend_from_slice(&img.rgb),
        }
        let state = env.env().state();
        ep.qpos.extend(state.qpos.iter().map(|&x| x as f32));
        ep.qvel.extend(state.qvel.iter().map(|&x| x as f32));
        if let Objects::Buttons(..) | Objects::Scene = ds.objects {
            ep.buttons.extend(info_vec(&info, "button_states")?.iter().map(|&b| b as i64));
        }
        let mut a = match &mut driver {
            Driver::Plan(o) => o.select_action(&OracleView::from_info(&info)?),
            Driver::Markov(o) => o.select_action(&info)?,
        };
        if ds.kind == DatasetType::Noisy {
            let scale = [xi, xi, xi, 3.0 * xi, 10.0 * xi];
            for d in 0..5 {
                a[d] += scale[d] * rng.standard_normal();
            }
            if rng.next_f64() < p_random {
                a = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
            }
        }
        let a32: [f32; 5] = a.map(|x| x.clamp(-1.0, 1.0) as f32);
        ep.actions.extend_from_slice(&a32);
        ep.terminals.push(t + 1 == n);
        let t0 = std::time::Instant::now();
        let step = env.env().step(&a32.map(f64::from))?;
        ep.env_seconds += t0.elapsed().as_secs_f64();
        obs = step.obs;
        info = step.info;
        let done = match &driver {
            Driver::Plan(o) => o.done(),
            Driver::Markov(o) => o.done(),
        };
        if done && t + 1 < n {
            ep.subgoals += 1;
            ep.succeeded += usize::from(matches!(info.get("success"), Some(InfoValue::Bool(true))));
            info = env.set_new_target(&mut rng, p_stack);
            begin(&mut driver, kind, ds.objects, &info, &mut rng)?;
        }
    }
    Ok(ep)
}

/// The arrays of one file being written: observations stream, the rest wait in memory.
struct FileSink {
    writer: NpzStreamWriter,
    actions: Vec<f32>,
    terminals: Vec<bool>,
    qpos: Vec<f32>,
    qvel: Vec<f32>,
    buttons: Vec<i64>,
    rows: usize,
}

/// The dimensions of the env's arrays.
#[derive(Debug, Clone)]
struct Dims {
    obs: Vec<usize>,
    nq: usize,
    nv: usize,
    buttons: Option<usize>,
}

impl FileSink {
    fn create(path: &Path, rows: usize, dims: &Dims, compress: bool) -> Result<Self, PlayError> {
        let mut writer = NpzStreamWriter::create(path, compress)?;
        let mut shape = vec![rows];
        shape.extend(&dims.obs);
        let dtype = if dims.obs.len() == 3 { NpyDtype::U8 } else { NpyDtype::F32 };
        writer.start_array("observations", dtype, &shape)?;
        Ok(FileSink { writer, actions: vec![], terminals: vec![], qpos: vec![], qvel: vec![], buttons: vec![], rows })
    }

    fn push(&mut self, ep: Episode) -> Result<(), PlayError> {
        if ep.obs_u8.is_empty() {
            self.writer.write_f32(&ep.obs_f32)?;
        } else {
            self.writer.write_u8(&ep.obs_u8)?;
        }
        self.actions.extend(ep.actions);
        self.terminals.extend(ep.terminals);
        self.qpos.extend(ep.qpos);
        self.qvel.extend(ep.qvel);
        self.buttons.extend(ep.buttons);
        Ok(())
    }

    fn finish(mut self, dims: &Dims, comment: &str) -> Result<(), PlayError> {
        let n = self.rows;
        let w = &mut self.writer;
        w.start_array("actions", NpyDtype::F32, &[n, 5])?;
        w.write_f32(&self.actions)?;
        w.start_array("terminals", NpyDtype::Bool, &[n])?;
        w.write_bool(&self.terminals)?;
        w.start_array("qpos", NpyDtype::F32, &[n, dims.nq])?;
        w.write_f32(&self.qpos)?;
        w.start_array("qvel", NpyDtype::F32, &[n, dims.nv])?;
        w.write_f32(&self.qvel)?;
        if let Some(b) = dims.buttons {
            w.start_array("button_states", NpyDtype::I64, &[n, b])?;
            w.write_i64(&self.buttons)?;
        }
        self.writer.finish(comment)?;
        Ok(())
    }
}

/// The env of a worker.
fn collection_env(ds: &PlayDataset, cfg: &PlayConfig) -> Result<ManipEnv, PlayError> {
    let mut kw = serde_json::json!({
        "mode": "data_collection",
        "terminate_at_goal": false,
        "max_episode_steps": cfg.episode_steps,
    });
    if ds.visual {
        kw["render_quality"] = serde_json::Value::from(cfg.render_quality.name());
    }
    Ok(make_manip(&ds.env_id, &kw)?)
}

/// Env steps/s of the collection env alone on the states of a generated file (`path`, made with
/// `cfg`): each episode is reset with its seed and stepped with the file's actions, so the physics
/// is generation's (the oracle's grasps and pushes cost more than random actions) without the
/// oracle, the writer or env construction. The replay must reproduce the file's `qpos` (the
/// target the oracle picks does not touch the physics), which is checked.
pub fn replay_rate(cfg: &PlayConfig, path: &Path) -> Result<f64, PlayError> {
    let ds = PlayDataset::parse(&cfg.dataset)?;
    let arrays = nspg_datasets::read_arrays(path)?;
    let f32s = |key: &str| -> Result<(Vec<f32>, usize), PlayError> {
        match arrays.get(key) {
            Some(nspg_datasets::Array::F32(a)) => Ok((a.iter().copied().collect(), a.shape().get(1).copied().unwrap_or(1))),
            _ => Err(PlayError::Config(format!("{}: no float32 '{key}' array", path.display()))),
        }
    };
    let ((actions, act_dim), (qpos, nq)) = (f32s("actions")?, f32s("qpos")?);
    let n = cfg.episode_steps;
    let episodes = actions.len() / act_dim / n;
    let mut env = collection_env(&ds, cfg)?;
    let mut seconds = 0.0;
    for e in 0..episodes {
        // The draw whose reset state is the episode's first row (draw 0 unless a scene
        // episode was drawn again).
        let first = &qpos[e * n * nq..(e * n + 1) * nq];
        let mut found = false;
        for attempt in 0..=SCENE_RETRIES {
            env.env().reset(Some(attempt_seeds(cfg.seed, e, attempt).0), &ResetOptions::default())?;
            if env.env().state().qpos.iter().zip(first).all(|(a, b)| *a as f32 == *b) || ds.objects != Objects::Scene {
                found = true;
                break;
            }
        }
        if !found {
            return Err(PlayError::Config(format!("replay of {} left the file's states at row {}", path.display(), e * n)));
        }
        for t in 0..n {
            let row = e * n + t;
            let q = env.env().state().qpos;
            if q.iter().zip(&qpos[row * nq..(row + 1) * nq]).any(|(a, b)| *a as f32 != *b) {
                return Err(PlayError::Config(format!("replay of {} left the file's states at row {row}", path.display())));
            }
            let a: Vec<f64> = actions[row * act_dim..(row + 1) * act_dim].iter().map(|&x| f64::from(x)).collect();
            let t0 = std::time::Instant::now();
            env.env().step(&a)?;
            seconds += t0.elapsed().as_secs_f64();
        }
    }
    Ok((episodes * n) as f64 / seconds.max(1e-9))
}

/// The JSON archive comment of a generated file.
fn attributes(ds: &PlayDataset, cfg: &PlayConfig, split: &str, episodes: usize) -> String {
    let mut m = BTreeMap::new();
    m.insert("dataset", serde_json::Value::from(cfg.dataset.clone()));
    m.insert("env_id", serde_json::Value::from(ds.env_id.clone()));
    m.insert("split", serde_json::Value::from(split));
    m.insert("seed", serde_json::Value::from(cfg.seed));
    m.insert("episodes", serde_json::Value::from(episodes));
    m.insert("episode_steps", serde_json::Value::from(cfg.episode_steps));
    m.insert("dataset_type", serde_json::to_value(ds.kind).unwrap_or_default());
    m.insert("noise", serde_json::Value::from(cfg.noise.noise));
    m.insert("noise_smoothing", serde_json::Value::from(cfg.noise.smoothing));
    m.insert("render_preset", serde_json::Value::from(if ds.visual { cfg.render_quality.name() } else { "none" }));
    m.insert("generator", serde_json::Value::from(GENERATOR));
    serde_json::to_string(&m).unwrap_or_default()
}

/// Generates the dataset `cfg.dataset` into `cfg.out` and its `-val` file (see the module docs);
/// `progress` is called after every episode written, in order.
pub fn generate_play(cfg: &PlayConfig, progress: &mut dyn FnMut(PlayProgress)) -> Result<PlaySummary, PlayError> {
    let ds = PlayDataset::parse(&cfg.dataset)?;
    if cfg.episodes == 0 {
        return Err(PlayError::Config("--episodes must be at least 1".into()));
    }
    if cfg.episode_steps < 2 {
        return Err(PlayError::Config("--episode-steps must be at least 2 (one transition and the trajectory's last row)".into()));
    }
    for (name, v) in [("--noise", cfg.noise.noise), ("--noise-smoothing", cfg.noise.smoothing)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(PlayError::Config(format!("{name} must be a finite number >= 0, got {v}")));
        }
    }
    let threads = cfg.threads.max(1);
    let start = std::time::Instant::now();
    let val_path = nspg_datasets::ogbench::val_path(&cfg.out);
    // Both files are checked before any work (the val file is opened only after the train file).
    for p in [&cfg.out, &val_path] {
        if p.is_dir() {
            return Err(PlayError::Config(format!(
                "{} is a directory; name the dataset file, such as {}/{}.npz",
                p.display(),
                p.display(),
                cfg.dataset
            )));
        }
    }
    // The array sizes, from the first worker's env before any reset: nothing is rendered on this
    // thread (a GL context belongs to the thread that made it current).
    let mut probe = collection_env(&ds, cfg)?;
    let st = probe.env().state();
    let space = probe.env().observation_space().shape.clone();
    let dims = Dims {
        obs: space,
        nq: st.qpos.len(),
        nv: st.qvel.len(),
        buttons: match ds.objects {
            Objects::Buttons(r, c) => Some(r * c),
            Objects::Scene => Some(nspg_envs::manipulation::scene_env::NUM_BUTTONS),
            Objects::Cubes(_) => None,
        },
    };
    let total = cfg.episodes + cfg.val_episodes;
    // Workers take episodes in order, at most `window` ahead of the writer.
    let window = 2 * threads;
    let next = Arc::new(AtomicUsize::new(0));
    let written = Arc::new((Mutex::new(0usize), Condvar::new()));
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel::<(usize, Result<Episode, PlayError>)>();
    let mut summary = PlaySummary {
        dataset: cfg.dataset.clone(),
        env_id: ds.env_id.clone(),
        train_path: cfg.out.clone(),
        val_path: val_path.clone(),
        train_rows: cfg.episodes * cfg.episode_steps,
        val_rows: cfg.val_episodes * cfg.episode_steps,
        subgoals: 0,
        subgoals_succeeded: 0,
        oracle_success_rate: 0.0,
        seconds: 0.0,
        steps_per_second: 0.0,
        threads,
        env_step_seconds: 0.0,
    };
    let result = std::thread::scope(|scope| -> Result<(), PlayError> {
        let mut first_env = Some(probe);
        for _ in 0..threads {
            let (next, written, stop, tx) = (next.clone(), written.clone(), stop.clone(), tx.clone());
            let env = first_env.take();
            let ds = &ds;
            scope.spawn(move || {
                let mut env = match env {
                    Some(e) => e,
                    None => match collection_env(ds, cfg) {
                        Ok(e) => e,
                        Err(err) => {
                            let _ = tx.send((usize::MAX, Err(err)));
                            return;
                        }
                    },
                };
                loop {
                    let e = next.fetch_add(1, Ordering::SeqCst);
                    if e >= total || stop.load(Ordering::SeqCst) {
                        return;
                    }
                    {
                        let (lock, cv) = &*written;
                        let mut w = match lock.lock() {
                            Ok(w) => w,
                            Err(_) => return,
                        };
                        while e >= *w + window && !stop.load(Ordering::SeqCst) {
                            w = match cv.wait(w) {
                                Ok(w) => w,
                                Err(_) => return,
                            };
                        }
                    }
                    let r = collect_episode(&mut env, ds, cfg, e);
                    if tx.send((e, r)).is_err() {
                        return;
                    }
                }
            });
        }
        drop(tx);
        let mut pending: BTreeMap<usize, Episode> = BTreeMap::new();
        let mut sink = Some(FileSink::create(&cfg.out, summary.train_rows, &dims, cfg.compress)?);
        let mut next_write = 0usize;
        let fail = |err: PlayError| {
            stop.store(true, Ordering::SeqCst);
            written.1.notify_all();
            err
        };
        while next_write < total {
            let Ok((e, r)) = rx.recv() else {
                return Err(fail(PlayError::Config("the collection workers stopped early".into())));
            };
            pending.insert(e, r.map_err(&fail)?);
            while let Some(ep) = pending.remove(&next_write) {
                summary.subgoals += ep.subgoals;
                summary.env_step_seconds += ep.env_seconds;
                summary.subgoals_succeeded += ep.succeeded;
                if let Some(s) = sink.as_mut() {
                    s.push(ep).map_err(&fail)?;
                }
                next_write += 1;
                if next_write == cfg.episodes {
                    if let Some(s) = sink.take() {
                        s.finish(&dims, &attributes(&ds, cfg, "train", cfg.episodes)).map_err(&fail)?;
                    }
                    sink = Some(FileSink::create(&val_path, summary.val_rows, &dims, cfg.compress).map_err(&fail)?);
                }
                if let Ok(mut w) = written.0.lock() {
                    *w = next_write;
                }
                written.1.notify_all();
                progress(PlayProgress {
                    episodes_done: next_write,
                    episodes_total: total,
                    subgoals: summary.subgoals,
                    subgoals_succeeded: summary.subgoals_succeeded,
                });
            }
        }
        if let Some(s) = sink.take() {
            s.finish(&dims, &attributes(&ds, cfg, "val", cfg.val_episodes))?;
        }
        Ok(())
    });
    result?;
    summary.seconds = start.elapsed().as_secs_f64();
    summary.steps_per_second = (total * cfg.episode_steps) as f64 / summary.seconds.max(1e-9);
    summary.oracle_success_rate = if summary.subgoals > 0 { summary.subgoals_succeeded as f64 / summary.subgoals as f64 } else { 0.0 };
    Ok(summary)
}

/// Drives the plan oracles towards an evaluation task's goal in task mode (the check that the
/// oracles solve the tasks), re-planning from the current state whenever a plan ends:
/// - cubes: the lowest goal first among the cubes not at theirs (a cube stacked on another
///   waits for the one below), picked and placed;
/// - puzzles: the fewest presses that turn the board into the goal (a solve over GF(2)), the
///   first of them pressed; an accidental press is simply part of the next plan;
/// - the scene: `next_scene_step`'s order (the cube first, opening the drawer for it when it
///   goes in or comes out; then the drawer, the window, and the locks last), unlocking a fixture
///   before moving it.
///
/// Whether the task was solved (`info['success']`) within the env's time limit.
pub fn solve_task(env: &mut ManipEnv, task_id: usize, seed: u64, noise: OracleNoise) -> Result<bool, PlayError> {
    let (_, mut info) = env.env().reset(Some(seed), &ResetOptions { task_id: Some(task_id), ..Default::default() })?;
    let mut rng = Rng::seed_from_u64(seed ^ 0x000a_5c1e);
    let (kind, objects) = match env {
        ManipEnv::Cube(_) => {
            let n = (0..).take_while(|i| info.get(&format!("privileged/block_{i}_pos")).is_some()).count();
            (PlanKind::Cube, Objects::Cubes(n))
        }
        ManipEnv::Puzzle(_) => (PlanKind::Button, Objects::Buttons(0, 0)),
        ManipEnv::Scene(_) => (PlanKind::Cube, Objects::Scene),
    };
    // The targets after `permute_blocks` (which cube goes where is drawn at each reset).
    let cube_goals = env.cube_targets().unwrap_or_default();
    let mut oracle = PlanOracle::new(kind, noise, arm_bounds(objects));
    let limit = env.env().spec().max_episode_steps.unwrap_or(200);
    for _ in 0..limit {
        if oracle.done() {
            let view = OracleView::from_info(&info)?;
            match objects {
                Objects::Cubes(_) => {
                    let Some(g) = next_cube(&info, &cube_goals)? else { break };
                    oracle.reset_cube(&view, &g, &mut rng);
                }
                Objects::Scene => {
                    let board = env.scene_board().ok_or_else(|| PlayError::Config("not the scene env".into()))?;
                    let Some(next) = next_scene_step(&board) else { break };
                    begin_scene_step(&mut oracle, next, &board, &info, &view, &mut rng)?;
                }
                Objects::Buttons(..) => {
                    let board = env.puzzle_board().ok_or_else(|| PlayError::Config("not a puzzle env".into()))?;
                    let presses =
                        nspg_envs::manipulation::puzzle::lights_out_presses(board.shape.0, board.shape.1, &board.states, &board.targets)
                            .ok_or_else(|| PlayError::Config(format!("task {task_id}: no presses reach the goal")))?;
                    let Some(&b) = presses.first() else { break };
                    oracle.reset_button(&view, board.tops[b], &mut rng);
                }
            }
        }
        let a = oracle.select_action(&OracleView::from_info(&info)?);
        let step = env.env().step(&a.map(|x| f64::from(x as f32)))?;
        if matches!(step.info.get("success"), Some(InfoValue::Bool(true))) {
            return Ok(true);
        }
        info = step.info;
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(false)
}

/// One sub-goal of a scene task.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SceneStep {
    /// Press this lock button.
    Press(usize),
    /// Move the drawer to this joint position.
    Drawer(f64),
    /// Move the window to this joint position.
    Window(f64),
    /// Put the cube at its target.
    Cube,
}

/// The next sub-goal towards the scene's targets, or None when everything is there. A fixture
/// (button 0 locks the drawer, button 1 the window) is unlocked before it moves; the cube goes
/// first, through the open drawer when it goes in or comes out; the locks are set last.
fn next_scene_step(b: &nspg_envs::manipulation::scene_env::SceneBoard) -> Option<SceneStep> {
    use nspg_envs::manipulation::scene_env::{DRAWER_RANGE, FIXTURE_RADIUS};
    let dist = (0..3).map(|k| (b.cube[k] - b.cube_target[k]).powi(2)).sum::<f64>().sqrt();
    let target = scene_cube_target(b);
    let cube_ok = dist <= nspg_envs::manipulation::cube::SUCCESS_RADIUS / 2.0
        || (0..3).map(|k| (b.cube[k] - target[k]).powi(2)).sum::<f64>().sqrt() <= nspg_envs::manipulation::cube::SUCCESS_RADIUS / 2.0;
    let unlock_or = |button: usize, then: SceneStep| if b.states[button] == 0 { SceneStep::Press(button) } else { then };
    if !cube_ok {
        if (in_drawer(b.cube, b.drawer) || in_drawer(b.cube_target, b.target_drawer)) && b.drawer > DRAWER_RANGE[0] + FIXTURE_RADIUS / 2.0 {
            return Some(unlock_or(0, SceneStep::Drawer(DRAWER_RANGE[0])));
        }
        return Some(SceneStep::Cube);
    }
    if (b.drawer - b.target_drawer).abs() > FIXTURE_RADIUS / 2.0 {
        return Some(unlock_or(0, SceneStep::Drawer(b.target_drawer)));
    }
    if (b.window - b.target_window).abs() > FIXTURE_RADIUS / 2.0 {
        return Some(unlock_or(1, SceneStep::Window(b.target_window)));
    }
    (0..2).find(|&i| b.states[i] != b.target_states[i]).map(SceneStep::Press)
}

/// Whether a point is inside the drawer when the drawer joint is at `drawer`: the drawer body
/// moves to −y as the joint closes, so `y + drawer` is the point's y with the drawer closed,
/// where its inside lies behind y = −0.3 (the closed drawer's centre is at −0.356).
fn in_drawer(pos: [f64; 3], drawer: f64) -> bool {
    pos[1] + drawer < -0.3
}

/// Where the cube goes now: its target, or, for a target inside the drawer, the same place in
/// the drawer as it is now (it then rides to the target as the drawer moves to its own).
fn scene_cube_target(b: &nspg_envs::manipulation::scene_env::SceneBoard) -> [f64; 3] {
    let mut t = b.cube_target;
    if in_drawer(b.cube_target, b.target_drawer) {
        t[1] += b.target_drawer - b.drawer;
    }
    t
}

/// Starts the plan oracle on a scene sub-goal. A fixture's handle target is the task's target
/// handle site when the fixture goes to its target, else the handle moved by the joint's change
/// (the drawer's along +y as it opens, the window's along +x).
fn begin_scene_step(
    oracle: &mut PlanOracle,
    step: SceneStep,
    b: &nspg_envs::manipulation::scene_env::SceneBoard,
    info: &Info,
    view: &OracleView,
    rng: &mut Rng,
) -> Result<(), PlayError> {
    match step {
        SceneStep::Press(i) => {
            oracle.set_kind(PlanKind::SceneButton);
            oracle.reset_button(view, b.button_tops[i], rng);
        }
        SceneStep::Cube => {
            oracle.set_kind(PlanKind::Cube);
            let pos = info_vec(info, "privileged/block_0_pos")?;
            let yaw = info_vec(info, "privileged/block_0_yaw")?;
            let g = CubeGoal { block_pos: [pos[0], pos[1], pos[2]], block_yaw: yaw[0], target_pos: scene_cube_target(b), target_yaw: 0.0 };
            oracle.reset_cube(view, &g, rng);
        }
        SceneStep::Drawer(t) | SceneStep::Window(t) => {
            let drawer = matches!(step, SceneStep::Drawer(_));
            let kind = if drawer { PlanKind::Drawer } else { PlanKind::Window };
            oracle.set_kind(kind);
            let what = if drawer { "drawer" } else { "window" };
            let handle = info_vec(info, &format!("privileged/{what}_handle_pos"))?;
            let handle = [handle[0], handle[1], handle[2]];
            // The drawer opens (its joint goes negative) as its handle moves to +y; the window
            // opens (positive) to +x.
            let (now, target, target_handle, axis, sign) = if drawer {
                (b.drawer, b.target_drawer, b.drawer_target_handle, 1, -1.0)
            } else {
                (b.window, b.target_window, b.window_target_handle, 0, 1.0)
            };
            let target_pos = if (t - target).abs() < 1e-12 {
                target_handle
            } else {
                let mut h = handle;
                h[axis] += sign * (t - now);
                h
            };
            let yaw = info_vec(info, &format!("privileged/{what}_handle_yaw"))?;
            oracle.reset_fixture(view, &FixtureGoal { handle_pos: handle, handle_yaw: yaw[0], target_pos }, rng);
        }
    }
    Ok(())
}

/// The next cube to move: among the cubes not within half the success radius of their goal,
/// the one whose goal is lowest (so a stack is built from the bottom), placed at its goal; but if
/// another unplaced cube sits on that goal (a swap), that one is first parked on a free spot.
/// None if all are placed.
fn next_cube(info: &Info, goals: &[[f64; 3]]) -> Result<Option<CubeGoal>, PlayError> {
    let pos: Vec<[f64; 3]> = (0..goals.len())
        .map(|i| info_vec(info, &format!("privileged/block_{i}_pos")).map(|p| [p[0], p[1], p[2]]))
        .collect::<Result<_, _>>()?;
    let dist = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
    let flat = |a: [f64; 3], b: [f64; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let placed = |i: usize| dist(pos[i], goals[i]) <= nspg_envs::manipulation::cube::SUCCESS_RADIUS / 2.0;
    let Some(c) = (0..goals.len()).filter(|&i| !placed(i)).min_by(|&a, &b| goals[a][2].total_cmp(&goals[b][2]).then(a.cmp(&b))) else {
        return Ok(None);
    };
    let goal_of = |i: usize, target: [f64; 3]| -> Result<CubeGoal, PlayError> {
        let yaw = info_vec(info, &format!("privileged/block_{i}_yaw"))?;
        Ok(CubeGoal { block_pos: pos[i], block_yaw: yaw[0], target_pos: target, target_yaw: 0.0 })
    };
    if let Some(j) = (0..goals.len()).find(|&j| j != c && !placed(j) && flat(pos[j], goals[c]) < 0.04) {
        // The first spot on a 5 cm grid over the table, 7 cm from every cube and goal.
        let spot = (0..6)
            .flat_map(|ix| (0..11).map(move |iy| [0.3 + 0.05 * f64::from(ix), -0.25 + 0.05 * f64::from(iy), 0.02]))
            .find(|s| pos.iter().chain(goals).all(|q| flat(*s, *q) > 0.07));
        if let Some(spot) = spot {
            return goal_of(j, spot).map(Some);
        }
    }
    goal_of(c, goals[c]).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_health_check_is_ogbenchs() {
        // Rows of 25 qpos entries; the cube's x, y, z are entries 14, 15, 16.
        let row = |y: f32, z: f32| {
            let mut q = vec![0.0f32; 25];
            q[14] = 0.4;
            q[15] = y;
            q[16] = z;
            q
        };
        let ok = [row(0.0, 0.02), row(0.28, 0.02), row(-0.35, 0.066), row(-0.29, 0.02)].concat();
        assert!(scene_episode_is_healthy(&ok, 25));
        for (y, z, why) in
            [(0.29, 0.02, "too far right"), (-0.3, 0.02, "left of the table, not in the drawer"), (-0.35, 0.09, "above the drawer")]
        {
            let bad = [row(0.0, 0.02), row(y, z)].concat();
            assert!(!scene_episode_is_healthy(&bad, 25), "{why}");
        }
        // A redrawn episode gets other generators than the first draw.
        assert_ne!(attempt_seeds(7, 3, 1), attempt_seeds(7, 3, 0));
        assert_eq!(attempt_seeds(7, 3, 0), episode_seeds(7, 3));
    }
}
