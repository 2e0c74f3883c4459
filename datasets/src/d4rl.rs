//! D4RL's dataset semantics over the arrays of a file: `get_dataset`'s checks (required keys,
//! equal lengths, `(N, 1)` columns squeezed) and `qlearning_dataset`'s transitions.

use std::collections::BTreeMap;
use std::path::Path;

use crate::{Array, DatasetError, Result};

/// The environment variable naming the folder where [`dataset_path`] looks for `<id>.hdf5`.
pub const DATA_DIR_VAR: &str = "NSPG_DATA_DIR";

/// The file D4RL's `env.get_dataset()` reads for `id`: `path` when given, else `<id>.hdf5` (or
/// `<id>.npz`) in `$NSPG_DATA_DIR`, default `~/.nspg/datasets`. Nothing is downloaded: a file
/// that is not there is an error naming the paths tried and how to make one.
pub fn dataset_path(id: &str, path: Option<&Path>) -> Result<std::path::PathBuf> {
    if let Some(p) = path {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(DatasetError::Io { path: p.to_path_buf(), source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file") })
        };
    }
    let dir = match std::env::var_os(DATA_DIR_VAR) {
        Some(d) if !d.is_empty() => std::path::PathBuf::from(d),
        _ => std::env::var_os("HOME").map_or_else(|| std::path::PathBuf::from("."), std::path::PathBuf::from).join(".nspg/datasets"),
    };
    dataset_path_in(id, &dir)
}

/// `<id>.hdf5` (else `<id>.npz`) in `dir`, or the error [`dataset_path`] gives.
pub fn dataset_path_in(id: &str, dir: &Path) -> Result<std::path::PathBuf> {
    let tried: Vec<std::path::PathBuf> = ["hdf5", "npz"].iter().map(|ext| dir.join(format!("{id}.{ext}"))).collect();
    tried.iter().find(|p| p.is_file()).cloned().ok_or_else(|| DatasetError::Io {
        path: tried[0].clone(),
        source: std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!(
                "no dataset for {id} (looked for {} and {}; set {DATA_DIR_VAR} to the folder that holds them, or make one with `nspg dataset generate --env {id} --out {}`; nothing is downloaded)",
                tried[0].display(),
                tried[1].display(),
                tried[0].display()
            ),
        ),
    })
}

/// D4RL's `env.get_dataset()`: every array of [`dataset_path`]'s file, checked as D4RL checks
/// it (`observations`, `actions`, `rewards`, `terminals` present with equal lengths).
pub fn get_dataset(id: &str, path: Option<&Path>) -> Result<BTreeMap<String, Array>> {
    let path = dataset_path(id, path)?;
    let arrays = crate::read_arrays(&path)?;
    qlearning(&path, &arrays)?;
    Ok(arrays)
}

/// Transitions (s, a, r, s', terminal) as flat float32 rows, with the episode boundaries.
#[derive(Debug, Clone, PartialEq)]
pub struct Transitions {
    /// State dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub act_dim: usize,
    /// States, n × obs_dim.
    pub observations: Vec<f32>,
    /// Actions, n × act_dim (the file's values, not clipped).
    pub actions: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// Next states, n × obs_dim.
    pub next_observations: Vec<f32>,
    /// Terminal flags (true MDP termination, not time limits).
    pub terminals: Vec<bool>,
    /// Episode ends (terminal, timeout or a discontinuity), for trajectory returns.
    pub episode_ends: Vec<bool>,
}

impl Transitions {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Clips actions to ±(1 − eps) (every offline-RL reference does before training: the
    /// diffusion targets live in (−1, 1)).
    pub fn clip_actions(&mut self, eps: f32) {
        let lim = 1.0 - eps;
        self.actions.iter_mut().for_each(|a| *a = a.clamp(-lim, lim));
    }

    /// Returns of the trajectories (split at episode ends; a last unfinished one counts if its
    /// return is not 0).
    pub fn trajectory_returns(&self) -> Vec<f64> {
        let mut out = Vec::new();
        let mut acc = 0.0;
        for (r, end) in self.rewards.iter().zip(&self.episode_ends) {
            acc += f64::from(*r);
            if *end {
                out.push(acc);
                acc = 0.0;
            }
        }
        if acc != 0.0 {
            out.push(acc);
        }
        out
    }
}

fn invalid(path: &Path, message: impl Into<String>) -> DatasetError {
    DatasetError::Invalid { path: path.to_path_buf(), message: message.into() }
}

fn as_2d(path: &Path, key: &str, a: &Array) -> Result<(usize, usize, Vec<f32>)> {
    let v = a.to_f64();
    match v.shape() {
        [n] => Ok((*n, 1, v.iter().map(|&x| x as f32).collect())),
        // (N, dim), or (N, H, W, C) pixel rows flattened in row-major order.
        [n, rest @ ..] if !rest.is_empty() => Ok((*n, rest.iter().product(), v.iter().map(|&x| x as f32).collect())),
        s => Err(invalid(path, format!("'{key}' has shape {s:?}, expected (N, dim)"))),
    }
}

fn as_1d(path: &Path, key: &str, a: &Array) -> Result<Vec<f64>> {
    let v = a.to_f64();
    match v.shape() {
        [_] | [_, 1] => Ok(v.iter().copied().collect()),
        s => Err(invalid(path, format!("'{key}' has shape {s:?}, expected (N,)"))),
    }
}

/// The transitions of D4RL-named arrays (`path` names them in errors). With
/// `next_observations`, every row is a transition (its end is marked where the next row does
/// not continue it); without it, `d4rl.qlearning_dataset`'s rule applies (`terminate_on_end =
/// False`): row i pairs with row i + 1, rows with `timeouts` set are dropped (the transition
/// would cross into the next episode), and so is the last row:
///
/// ```text
/// row:        0    1    2(T)  3    4(t/o) 5    6(last)
/// kept:       0→1  1→2  2→3*  3→4  -      5→6  -        (* terminal: next is masked)
/// ```
pub fn qlearning(path: &Path, f: &BTreeMap<String, Array>) -> Result<Transitions> {
    // The arrays, their row counts and shapes and finite values; what follows only converts.
    let n = check_layout(path, f)?;
    let need = |k: &str| f.get(k).ok_or_else(|| invalid(path, format!("missing array '{k}'")));
    let (_, obs_dim, obs) = as_2d(path, "observations", need("observations")?)?;
    let (_, act_dim, actions) = as_2d(path, "actions", need("actions")?)?;
    let rewards = as_1d(path, "rewards", need("rewards")?)?;
    let terminals = as_1d(path, "terminals", need("terminals")?)?;
    let timeouts = match f.get("timeouts") {
        Some(t) => as_1d(path, "timeouts", t)?,
        None => vec![0.0; n],
    };
    let term: Vec<bool> = terminals.iter().map(|&x| x != 0.0).collect();
    let data = if let Some(next) = f.get("next_observations") {
        let (_, _, next_obs) = as_2d(path, "next_observations", next)?;
        let ends = (0..n)
            .map(|i| {
                term[i]
                    || timeouts[i] != 0.0
                    || i + 1 == n
                    || obs[(i + 1) * obs_dim..(i + 2) * obs_dim]
                        .iter()
                        .zip(&next_obs[i * obs_dim..(i + 1) * obs_dim])
                        .any(|(a, b)| (a - b).abs() > 1e-6)
            })
            .collect();
        Transitions {
            obs_dim,
            act_dim,
            observations: obs,
            actions,
            rewards: rewards.iter().map(|&r| r as f32).collect(),
            next_observations: next_obs,
            terminals: term,
            episode_ends: ends,
        }
    } else {
        // qlearning_dataset: next = the following row; skip timeout rows and the last row.
        let mut d = Transitions {
            obs_dim,
            act_dim,
            observations: vec![],
            actions: vec![],
            rewards: vec![],
            next_observations: vec![],
            terminals: vec![],
            episode_ends: vec![],
        };
        for i in 0..n.saturating_sub(1) {
            if timeouts[i] != 0.0 {
                if let Some(e) = d.episode_ends.last_mut() {
                    *e = true;
                }
                continue;
            }
            d.observations.extend_from_slice(&obs[i * obs_dim..(i + 1) * obs_dim]);
            d.actions.extend_from_slice(&actions[i * act_dim..(i + 1) * act_dim]);
            d.rewards.push(rewards[i] as f32);
            d.next_observations.extend_from_slice(&obs[(i + 1) * obs_dim..(i + 2) * obs_dim]);
            d.terminals.push(term[i]);
            d.episode_ends.push(term[i]);
        }
        if let Some(e) = d.episode_ends.last_mut() {
            *e = true;
        }
        d
    };
    if data.is_empty() {
        return Err(invalid(path, "no transitions"));
    }
    Ok(data)
}

/// Checks that D4RL-named arrays hold what [`qlearning`] needs (the four required arrays, one
/// row count, 1-D flags and rewards, `next_observations` shaped like `observations`, finite
/// observations, actions and rewards) by their shapes and in place: no converted copy is made, so
/// checking a large (pixel) file costs no memory. Returns the row count.
pub fn check_layout(path: &Path, f: &BTreeMap<String, Array>) -> Result<usize> {
    let need = |k: &str| {
        f.get(k)
            .ok_or_else(|| invalid(path, format!("missing array '{k}' (file has: {})", f.keys().cloned().collect::<Vec<_>>().join(", "))))
    };
    let rows = |key: &str, a: &Array, flat: bool| -> Result<usize> {
        match a.shape() {
            [n] | [n, 1] if flat => Ok(*n),
            [n, ..] if !flat => Ok(*n),
            s => Err(invalid(path, format!("'{key}' has shape {s:?}, expected {}", if flat { "(N,)" } else { "(N, dim)" }))),
        }
    };
    let obs = need("observations")?;
    let n = rows("observations", obs, false)?;
    let na = rows("actions", need("actions")?, false)?;
    let nr = rows("rewards", need("rewards")?, true)?;
    let nt = rows("terminals", need("terminals")?, true)?;
    if na != n || nr != n || nt != n {
        return Err(invalid(path, format!("lengths differ: observations {n}, actions {na}, rewards {nr}, terminals {nt}")));
    }
    if let Some(t) = f.get("timeouts") {
        let m = rows("timeouts", t, true)?;
        if m != n {
            return Err(invalid(path, format!("timeouts has {m} rows, expected {n}")));
        }
    }
    if let Some(next) = f.get("next_observations")
        && next.shape() != obs.shape()
    {
        return Err(invalid(path, format!("next_observations is {:?}, expected {:?} (as observations)", next.shape(), obs.shape())));
    }
    if n == 0 {
        return Err(invalid(path, "no rows"));
    }
    for key in ["observations", "actions", "rewards", "next_observations"] {
        if let Some(i) = f.get(key).and_then(Array::first_non_finite) {
            return Err(invalid(path, format!("non-finite value in '{key}' at flat index {i}")));
        }
    }
    Ok(n)
}

/// One input of [`mix`]: a D4RL-layout file's arrays and how many times its rows are repeated.
#[derive(Debug, Clone, Copy)]
pub struct MixPart<'a> {
    /// The file (for messages).
    pub path: &'a Path,
    /// Its arrays, as [`crate::read_arrays`] gives them.
    pub arrays: &'a BTreeMap<String, Array>,
    /// How many copies of the whole file go into the mix (at least 1).
    pub repeat: usize,
}

/// Concatenates whole D4RL-layout files row-wise, each `repeat` times, in the order given: the
/// recipe of D4RL's `*-cloned` data (demonstrations and a cloned policy's rollouts, 50/50). Every
/// input must hold the same arrays with the same dtypes and row shapes, and end on an episode
/// boundary (its last row a terminal or a timeout), so no episode runs from one part into the next.
pub fn mix(parts: &[MixPart<'_>]) -> Result<BTreeMap<String, Array>> {
    let Some(first) = parts.first() else {
        return Err(invalid(Path::new("-"), "mix needs at least one input file"));
    };
    for p in parts {
        if p.repeat == 0 {
            return Err(invalid(p.path, "repeat 0: every input goes in at least once"));
        }
        let keys: Vec<&String> = p.arrays.keys().collect();
        let want: Vec<&String> = first.arrays.keys().collect();
        if keys != want {
            return Err(invalid(
                p.path,
                format!(
                    "holds the arrays {} but {} holds {}: mixed files must hold the same arrays",
                    keys.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", "),
                    first.path.display(),
                    want.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        for (k, a) in p.arrays {
            let b = &first.arrays[k];
            if a.dtype_name() != b.dtype_name() || a.shape().get(1..) != b.shape().get(1..) {
                return Err(invalid(
                    p.path,
                    format!(
                        "array '{k}' is {} {:?} but in {} it is {} {:?}: rows must have one dtype and shape",
                        a.dtype_name(),
                        a.shape(),
                        first.path.display(),
                        b.dtype_name(),
                        b.shape()
                    ),
                ));
            }
        }
        // Equal lengths, the D4RL keys and finite values, checked in place (no converted copy).
        check_layout(p.path, p.arrays)?;
        let flag = |key: &str| -> bool {
            p.arrays.get(key).is_some_and(|a| a.to_f64().as_slice_memory_order().and_then(|s| s.last().copied()).unwrap_or(0.0) != 0.0)
        };
        if !flag("terminals") && !flag("timeouts") {
            return Err(invalid(
                p.path,
                "its last row ends no episode (neither terminal nor timeout): mixing it would join its last episode to the next file's first",
            ));
        }
    }
    let mut out = BTreeMap::new();
    for k in first.arrays.keys() {
        let rows: Vec<&Array> = parts.iter().flat_map(|p| std::iter::repeat_n(&p.arrays[k], p.repeat)).collect();
        out.insert(k.clone(), concat_rows(k, &rows).map_err(|m| invalid(first.path, m))?);
    }
    Ok(out)
}

/// Stacks arrays of one dtype along their first axis.
fn concat_rows(key: &str, rows: &[&Array]) -> std::result::Result<Array, String> {
    macro_rules! cat {
        ($variant:ident) => {{
            let views: Vec<_> = rows
                .iter()
                .map(|a| match a {
                    Array::$variant(x) => Ok(x.view()),
                    other => Err(format!("array '{key}': {} among {}", other.dtype_name(), rows[0].dtype_name())),
                })
                .collect::<std::result::Result<_, _>>()?;
            Array::$variant(ndarray::concatenate(ndarray::Axis(0), &views).map_err(|e| format!("array '{key}': {e}"))?)
        }};
    }
    Ok(match rows[0] {
        Array::F64(_) => cat!(F64),
        Array::F32(_) => cat!(F32),
        Array::Bool(_) => cat!(Bool),
        Array::I64(_) => cat!(I64),
        Array::U8(_) => cat!(U8),
    })
}
