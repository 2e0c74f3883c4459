//! `nspg rollout`: replay a fixed action sequence in an env and record the trajectory, so that
//! anyone can compare an nspg env with another implementation from outside.

use nspg_envs::Observation;
use std::path::{Path, PathBuf};

use ndarray::{Array1, ArrayD, IxDyn};
use nspg_datasets::{Array, read_npy_f64, read_npz, write_npz};
use nspg_envs::{InitState, ResetOptions, State, Trajectory, make, run_episode_with};
use serde_json::Value;

/// What to replay (the arguments of `nspg rollout`).
#[derive(Debug, Clone, clap::Args)]
pub struct RolloutArgs {
    /// The registered env id, e.g. Hopper-v5.
    #[arg(long)]
    pub env: String,
    /// Keyword arguments as a JSON object, e.g. '{"ctrl_cost_weight": 0.1}'.
    #[arg(long, default_value = "{}", value_parser = crate::cmd::parse_json)]
    pub kwargs: Value,
    /// The reset seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A float64 `.npy` file of shape (steps, action_dim).
    #[arg(long)]
    pub actions: PathBuf,
    /// An optional `.npz` to start from instead of the seeded reset state: `qpos` and `qvel`,
    /// or the full state (`init/<key>` as this command writes it, or the same keys unprefixed).
    #[arg(long)]
    pub init_state: Option<PathBuf>,
    /// Gymnasium's reset `options` as a JSON object, e.g. '{"task_id": 3}'.
    #[arg(long, default_value = "{}", value_parser = parse_reset_options)]
    pub reset_options: ResetOptions,
    /// Where to write the trajectory `.npz` (keys obs, reward, terminated, truncated, qpos, qvel, info/*).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the full state after every step (`state/<key>`, the keys of `init/` with a
    /// leading steps axis), so that a reference can be re-synced to it before each step.
    #[arg(long)]
    pub full_state: bool,
}

/// Observations as one array: float64 `(steps + 1, obs_dim)`, or uint8 `(steps + 1, H, W, 3)` frames.
fn obs_to_array(rows: &[Observation]) -> anyhow::Result<Array> {
    match rows.first() {
        Some(Observation::Pixels(first)) => {
            let mut flat = Vec::with_capacity(rows.len() * first.rgb.len());
            for o in rows {
                let img = o.as_pixels().ok_or_else(|| anyhow::anyhow!("an episode mixes pixel and state observations"))?;
                flat.extend_from_slice(&img.rgb);
            }
            Ok(Array::U8(ArrayD::from_shape_vec(IxDyn(&[rows.len(), first.height, first.width, 3]), flat)?))
        }
        _ => {
            let states: Vec<Vec<f64>> = rows.iter().map(Observation::to_f64).collect();
            rows_to_array(&states)
        }
    }
}

fn rows_to_array(rows: &[Vec<f64>]) -> anyhow::Result<Array> {
    let cols = rows.first().map_or(0, Vec::len);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Ok(Array::F64(ArrayD::from_shape_vec(IxDyn(&[rows.len(), cols]), flat)?))
}

/// Writes a trajectory with the keys documented in the README.
pub fn write_trajectory(path: &Path, t: &Trajectory) -> anyhow::Result<()> {
    let mut arrays: Vec<(String, Array)> = vec![
        ("obs".into(), obs_to_array(&t.obs)?),
        ("reward".into(), Array::F64(Array1::from(t.reward.clone()).into_dyn())),
        ("terminated".into(), Array::Bool(Array1::from(t.terminated.clone()).into_dyn())),
        ("truncated".into(), Array::Bool(Array1::from(t.truncated.clone()).into_dyn())),
        ("qpos".into(), rows_to_array(&t.qpos)?),
        ("qvel".into(), rows_to_array(&t.qvel)?),
    ];
    for (k, col) in &t.info {
        arrays.push((format!("info/{k}"), Array::F64(Array1::from(col.clone()).into_dyn())));
    }
    for (k, x) in &t.reset_info {
        arrays.push((format!("reset_info/{k}"), Array::F64(Array1::from(vec![*x]).into_dyn())));
    }
    for (k, v) in &t.init {
        arrays.push((format!("init/{k}"), state_array(k, &[v.as_slice()], false)?));
    }
    if let Some(first) = t.states.first() {
        for (i, (k, _)) in first.iter().enumerate() {
            let rows: Vec<&[f64]> = t.states.iter().map(|s| s.get(i).map_or(&[][..], |(_, v)| v.as_slice())).collect();
            arrays.push((format!("state/{k}"), state_array(k, &rows, true)?));
        }
    }
    let named: Vec<(&str, Array)> = arrays.iter().map(|(k, a)| (k.as_str(), a.clone())).collect();
    write_npz(path, &named, false)?;
    Ok(())
}

/// One full-state entry as an array: the integer, boolean and (n, 3) / (n, 4) / (n, 6) shapes
/// of the references' own arrays; `stacked` puts the rows on a leading steps axis (`state/`),
/// else the one row has the entry's own shape (`init/`).
fn state_array(key: &str, rows: &[&[f64]], stacked: bool) -> anyhow::Result<Array> {
    let lead: Vec<usize> = if stacked { vec![rows.len()] } else { vec![] };
    let flat: Vec<f64> = rows.iter().flat_map(|r| r.iter().copied()).collect();
    let per_row = rows.first().map_or(0, |r| r.len());
    anyhow::ensure!(rows.iter().all(|r| r.len() == per_row), "the full state's '{key}' changed length during the episode");
    let shape = |inner: &[usize]| IxDyn(&[lead.as_slice(), inner].concat());
    Ok(match key {
        "task_id" | "elapsed_steps" | "target_block" | "target_button" | "teleport_key" | "teleports" => {
            Array::I64(ArrayD::from_shape_vec(shape(&[]), flat.iter().map(|&x| x as i64).collect())?)
        }
        "success" => Array::Bool(ArrayD::from_shape_vec(shape(&[]), flat.iter().map(|&x| x != 0.0).collect())?),
        "substep_time" => Array::F64(ArrayD::from_shape_vec(shape(&[]), flat)?),
        "button_states" | "target_button_states" => {
            Array::I64(ArrayD::from_shape_vec(shape(&[per_row]), flat.iter().map(|&x| x as i64).collect())?)
        }
        "mocap_pos" => Array::F64(ArrayD::from_shape_vec(shape(&[per_row / 3, 3]), flat)?),
        "mocap_quat" => Array::F64(ArrayD::from_shape_vec(shape(&[per_row / 4, 4]), flat)?),
        "cfrc_ext" => Array::F64(ArrayD::from_shape_vec(shape(&[per_row / 6, 6]), flat)?),
        _ => Array::F64(ArrayD::from_shape_vec(shape(&[per_row]), flat)?),
    })
}

/// Reads a start state from an `.npz`: the full state when it has `init/qpos` (a trajectory of
/// `nspg rollout`; the `init/` keys are used) or `qacc_warmstart` (the same keys unprefixed),
/// else `qpos` and `qvel` (1-D arrays, or the first row of 2-D ones).
pub fn read_init_state(path: &Path) -> anyhow::Result<InitState> {
    let arrays = read_npz(path)?;
    let flat = |a: &Array| -> Vec<f64> { a.to_f64().iter().copied().collect() };
    if arrays.contains_key("init/qpos") {
        return Ok(InitState::Full(arrays.iter().filter_map(|(k, a)| k.strip_prefix("init/").map(|k| (k.to_string(), flat(a)))).collect()));
    }
    if arrays.contains_key("qacc_warmstart") {
        return Ok(InitState::Full(arrays.iter().map(|(k, a)| (k.clone(), flat(a))).collect()));
    }
    Ok(InitState::QposQvel(read_state(path)?))
}

/// Reads `qpos` and `qvel` from an `.npz` (1-D arrays, or the first row of 2-D ones).
fn read_state(path: &Path) -> anyhow::Result<State> {
    let arrays = read_npz(path)?;
    let get = |key: &str| -> anyhow::Result<Vec<f64>> {
        let a = arrays.get(key).ok_or_else(|| {
            anyhow::anyhow!(
                "{}: missing array '{key}' (file has: {})",
                path.display(),
                arrays.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })?;
        let v = a.to_f64();
        Ok(match v.ndim() {
            1 => v.iter().copied().collect(),
            2 => v.outer_iter().next().map(|r| r.iter().copied().collect()).unwrap_or_default(),
            n => anyhow::bail!("{}: '{key}' has {n} dimensions, expected 1", path.display()),
        })
    };
    Ok(State { qpos: get("qpos")?, qvel: get("qvel")? })
}

/// Gymnasium-style reset options from JSON: `{}`, `{"task_id": N}` (N ≥ 1), `{"render_goal": true}`.
pub fn parse_reset_options(json: &str) -> anyhow::Result<ResetOptions> {
    let v: Value = serde_json::from_str(json).map_err(|e| anyhow::anyhow!("--reset-options is not valid JSON: {e}"))?;
    let Value::Object(map) = v else { anyhow::bail!("--reset-options must be a JSON object, got {json}") };
    let mut out = ResetOptions::default();
    for (k, v) in map {
        match k.as_str() {
            "task_id" => {
                let t = v
                    .as_u64()
                    .filter(|&t| t >= 1)
                    .ok_or_else(|| anyhow::anyhow!("--reset-options task_id must be an integer >= 1, got {v}"))?;
                out.task_id = Some(t as usize);
            }
            "render_goal" => {
                out.render_goal =
                    v.as_bool().ok_or_else(|| anyhow::anyhow!("--reset-options render_goal must be true or false, got {v}"))?;
            }
            other => anyhow::bail!("--reset-options: unknown option '{other}' (valid: task_id, render_goal)"),
        }
    }
    Ok(out)
}

/// `nspg rollout`: replays the actions and reports what it wrote.
pub fn run(args: &RolloutArgs) -> anyhow::Result<()> {
    let t = rollout(args)?;
    eprintln!("wrote {} steps to {}", t.reward.len(), args.out.display());
    Ok(())
}

/// The whole `nspg rollout` command.
pub fn rollout(args: &RolloutArgs) -> anyhow::Result<Trajectory> {
    let mut env = make(&args.env, &args.kwargs)?;
    let actions = read_npy_f64(&args.actions)?;
    let expected = env.action_space().size();
    if actions.ncols() != expected {
        // A 1-D file is read as one action value per row, so its shape is said that way.
        let shape = if actions.ncols() == 1 {
            format!("one value per row ({} rows: a 1-D array or ({}, 1))", actions.nrows(), actions.nrows())
        } else {
            format!("shape ({}, {})", actions.nrows(), actions.ncols())
        };
        anyhow::bail!("{}: actions have {shape}, expected (steps, {expected}) for {}", args.actions.display(), args.env);
    }
    let init = args.init_state.as_deref().map(read_init_state).transpose()?;
    let rows: Vec<Vec<f64>> = actions.rows().into_iter().map(|r| r.to_vec()).collect();
    let t = run_episode_with(env.as_mut(), args.seed, &args.reset_options, init.as_ref(), &rows, args.full_state)?;
    write_trajectory(&args.out, &t)?;
    Ok(t)
}
