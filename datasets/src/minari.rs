//! Minari 0.5 datasets, the format D4RL's users moved to: a dataset `NAMESPACE/NAME-vN` is the
//! folder `ROOT/NAMESPACE/NAME-vN/data/` with `main_data.hdf5` (one group per episode:
//! `observations` with T + 1 rows, `actions`, `rewards`, `terminations`, `truncations` with T)
//! and `metadata.json`. [`read_minari`] gives D4RL's flat arrays (`observations`,
//! `next_observations`, `actions`, `rewards`, `terminals`, `timeouts`), so every reader of the
//! suite takes a Minari folder; [`write_minari`] writes one from a D4RL-style file.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ndarray::{ArrayD, Axis, Slice};

use crate::hdf5::{NumAttr, write_hdf5_groups};
use crate::{Array, DatasetError, Result};

/// The Minari version written into `metadata.json` (the layout this module follows).
pub const MINARI_VERSION: &str = "0.5.4";

/// The `data` folder of the Minari dataset at `path`: the dataset folder (holding `data/`), the
/// `data` folder itself, or its `main_data.hdf5`; None for anything else.
pub fn data_dir(path: &Path) -> Option<PathBuf> {
    if path.is_dir() {
        let has = |d: &Path| d.join("main_data.hdf5").exists() || d.join("metadata.json").exists();
        if has(path) {
            return Some(path.to_path_buf());
        }
        let data = path.join("data");
        return has(&data).then_some(data);
    }
    if path.file_name().is_some_and(|n| n == "main_data.hdf5") {
        return path.parent().map(Path::to_path_buf);
    }
    None
}

/// Refuses a folder that is not a Minari dataset before a reader tries to open it as a file
/// (which fails with a bare "i/o error").
pub fn check_not_plain_folder(path: &Path) -> Result<()> {
    if path.is_dir() && data_dir(path).is_none() {
        return Err(invalid(
            path,
            "is a folder but not a Minari dataset (no main_data.hdf5 or metadata.json in it or in its data/ folder): \
             give a .hdf5 or .npz file, or a Minari dataset folder",
        ));
    }
    Ok(())
}

fn invalid(path: &Path, message: impl Into<String>) -> DatasetError {
    DatasetError::Invalid { path: path.to_path_buf(), message: message.into() }
}

/// The dataset's `metadata.json`, parsed.
pub fn read_metadata(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("metadata.json");
    let text = std::fs::read_to_string(&path).map_err(|source| DatasetError::Io {
        path: path.clone(),
        source: std::io::Error::new(source.kind(), format!("a Minari dataset needs its metadata.json ({source})")),
    })?;
    serde_json::from_str(&text).map_err(|e| invalid(&path, format!("not valid JSON: {e}")))
}

/// The metadata a reader reports as attributes: `format` = `minari`, `dataset_id`,
/// `minari_version`, and `env_id` (the env spec's id without the `nspg/` namespace), as strings.
pub fn attributes(path: &Path) -> Result<BTreeMap<String, String>> {
    let dir = data_dir(path).ok_or_else(|| invalid(path, "not a Minari dataset (no data/main_data.hdf5)"))?;
    let meta = read_metadata(&dir)?;
    let mut out = BTreeMap::from([("format".to_string(), "minari".to_string())]);
    for k in ["dataset_id", "minari_version"] {
        if let Some(v) = meta.get(k).and_then(serde_json::Value::as_str) {
            out.insert(k.to_string(), v.to_string());
        }
    }
    let spec: Option<serde_json::Value> =
        meta.get("env_spec").and_then(serde_json::Value::as_str).and_then(|s| serde_json::from_str(s).ok());
    if let Some(id) = spec.as_ref().and_then(|s| s.get("id")).and_then(serde_json::Value::as_str) {
        out.insert("env_id".to_string(), id.strip_prefix("nspg/").unwrap_or(id).to_string());
    }
    Ok(out)
}

/// Rows `r` of an array (first axis).
fn rows(a: &Array, r: Range<usize>) -> Array {
    fn take<T: Clone>(a: &ArrayD<T>, r: Range<usize>) -> ArrayD<T> {
        a.slice_axis(Axis(0), Slice::from(r)).to_owned()
    }
    match a {
        Array::F64(x) => Array::F64(take(x, r)),
        Array::F32(x) => Array::F32(take(x, r)),
        Array::Bool(x) => Array::Bool(take(x, r)),
        Array::I64(x) => Array::I64(take(x, r)),
        Array::U8(x) => Array::U8(take(x, r)),
    }
}

/// `parts` stacked along the first axis (all of one dtype and row shape), or None.
fn concat(parts: &[Array]) -> Option<Array> {
    fn cat<T: Clone>(xs: Vec<&ArrayD<T>>) -> Option<ArrayD<T>> {
        let views: Vec<_> = xs.iter().map(|x| x.view()).collect();
        ndarray::concatenate(Axis(0), &views).ok()
    }
    macro_rules! all {
        ($v:ident) => {{
            let xs: Option<Vec<_>> = parts.iter().map(|p| if let Array::$v(x) = p { Some(x) } else { None }).collect();
            cat(xs?).map(Array::$v)
        }};
    }
    match parts.first()? {
        Array::F64(_) => all!(F64),
        Array::F32(_) => all!(F32),
        Array::Bool(_) => all!(Bool),
        Array::I64(_) => all!(I64),
        Array::U8(_) => all!(U8),
    }
}

/// Reads the Minari dataset at `path` (see [`data_dir`]) as D4RL's flat arrays: episode by
/// episode, `observations` = its first T observations, `next_observations` = its last T,
/// `terminals` = `terminations`, `timeouts` = `truncations`.
pub fn read_minari(path: &Path) -> Result<BTreeMap<String, Array>> {
    let dir = data_dir(path).ok_or_else(|| invalid(path, "not a Minari dataset (no data/main_data.hdf5)"))?;
    let meta = read_metadata(&dir)?;
    let file = dir.join("main_data.hdf5");
    let arrays = crate::read_hdf5(&file)?.arrays;
    let mut episodes: Vec<usize> =
        arrays.keys().filter_map(|k| k.strip_prefix("episode_")?.split_once('/')?.0.parse().ok()).collect::<Vec<usize>>();
    episodes.sort_unstable();
    episodes.dedup();
    if episodes.is_empty() {
        return Err(invalid(&file, "no episodes (no episode_N groups)"));
    }
    if let Some(n) = meta.get("total_episodes").and_then(serde_json::Value::as_u64)
        && n as usize != episodes.len()
    {
        return Err(invalid(&file, format!("metadata.json says {n} episodes, the file has {}", episodes.len())));
    }
    let mut cols: BTreeMap<&str, Vec<Array>> = BTreeMap::new();
    for e in episodes {
        let get = |k: &str| {
            let key = format!("episode_{e}/{k}");
            arrays.get(&key).ok_or_else(|| {
                let nested = arrays.keys().any(|x| x.starts_with(&format!("{key}/")));
                invalid(
                    &file,
                    if nested { format!("'{key}' is a dict/tuple space, which nspg does not read") } else { format!("missing '{key}'") },
                )
            })
        };
        let obs = get("observations")?;
        let t = get("actions")?.shape()[0];
        if obs.shape()[0] != t + 1 {
            return Err(invalid(&file, format!("episode_{e}: {} observations for {t} actions (Minari stores T + 1)", obs.shape()[0])));
        }
        for k in ["rewards", "terminations", "truncations"] {
            if get(k)?.shape()[0] != t {
                return Err(invalid(&file, format!("episode_{e}/{k} has {} rows, expected {t}", get(k)?.shape()[0])));
            }
        }
        cols.entry("observations").or_default().push(rows(obs, 0..t));
        cols.entry("next_observations").or_default().push(rows(obs, 1..t + 1));
        for (src, dst) in [("actions", "actions"), ("rewards", "rewards"), ("terminations", "terminals"), ("truncations", "timeouts")] {
            cols.entry(dst).or_default().push(get(src)?.clone());
        }
    }
    cols.into_iter()
        .map(|(k, parts)| {
            concat(&parts)
                .map(|a| (k.to_string(), a))
                .ok_or_else(|| invalid(&file, format!("the episodes' '{k}' differ in dtype or shape")))
        })
        .collect()
}

/// What [`write_minari`] wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MinariExport {
    /// The dataset's `data` folder.
    pub data_dir: PathBuf,
    /// Episodes written.
    pub episodes: usize,
    /// Steps written.
    pub steps: usize,
    /// Source transitions left out: the last one of each episode whose final observation the
    /// source does not hold (no `next_observations`).
    pub dropped_transitions: usize,
}

/// Checks a Minari dataset id (`NAMESPACE/NAME-vN`, the namespace may nest), naming the rule.
fn check_dataset_id(id: &str) -> std::result::Result<(), String> {
    let (ns, name) = id.rsplit_once('/').ok_or_else(|| format!("dataset id '{id}' must be NAMESPACE/NAME-vN"))?;
    let version_ok = name.rsplit_once("-v").is_some_and(|(n, v)| !n.is_empty() && !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit()));
    let chars_ok = id.chars().all(|c| c.is_ascii_alphanumeric() || "-_/.".contains(c));
    if ns.is_empty() || !version_ok || !chars_ok || id.contains("..") {
        return Err(format!("dataset id '{id}' must be NAMESPACE/NAME-vN (letters, digits, - _ .), e.g. nspg/hopper-medium-v0"));
    }
    Ok(())
}

/// A Box space as Minari serialises it (a JSON text with `Infinity` literals).
fn box_json(dtype: &str, shape: &[usize], low: &[f64], high: &[f64]) -> String {
    let num = |x: &f64| match *x {
        x if x == f64::INFINITY => "Infinity".to_string(),
        x if x == f64::NEG_INFINITY => "-Infinity".to_string(),
        x => serde_json::to_string(&x).unwrap_or_else(|_| "NaN".into()),
    };
    let list = |v: &[f64]| v.iter().map(num).collect::<Vec<_>>().join(", ");
    let shape = shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
    format!(r#"{{"type": "Box", "dtype": "{dtype}", "shape": [{shape}], "low": [{}], "high": [{}]}}"#, list(low), list(high))
}

/// The env a dataset belongs to, for `metadata.json`: its Gymnasium id (`nspg/<id>`), the
/// registry's entry points, time limit and threshold, and its action bounds.
#[derive(Debug, Clone)]
pub struct EnvFacts {
    /// The nspg registry id.
    pub id: String,
    /// Time limit.
    pub max_episode_steps: Option<usize>,
    /// Reward threshold.
    pub reward_threshold: Option<f64>,
    /// D4RL reference (random, expert) returns, written as `ref_min_score`/`ref_max_score`.
    pub ref_scores: Option<(f64, f64)>,
    /// Action bounds (low, high).
    pub action_bounds: (Vec<f64>, Vec<f64>),
}

/// Writes `arrays` (a D4RL-style file's: `observations`, `actions`, `rewards`, `terminals`,
/// optional `timeouts` and `next_observations`) as the Minari dataset `dataset_id` under `root`.
/// Episodes end at `terminals` or `timeouts` (and at the file's end, as a truncation). Minari
/// stores every episode's final observation: it is `next_observations` of the last step where
/// the file has them. Otherwise an episode that ends in a terminal keeps its last transition,
/// with the file's next row as the final observation (the row D4RL's `qlearning_dataset` pairs it
/// with; no target reads it, as the episode ended), and an episode that ends in a timeout (or at
/// the file's end) loses its last transition (its successor is unknown) and ends as a truncation. The folder is written whole or not at all, and an
/// existing dataset is never overwritten.
pub fn write_minari(arrays: &BTreeMap<String, Array>, root: &Path, dataset_id: &str, env: Option<&EnvFacts>) -> Result<MinariExport> {
    let bad = |m: String| invalid(root, m);
    check_dataset_id(dataset_id).map_err(bad)?;
    let src = Path::new("the source arrays");
    let t = crate::d4rl::qlearning(src, arrays)?; // D4RL's checks: keys, lengths, finite values
    drop(t);
    let need = |k: &str| arrays.get(k).ok_or_else(|| invalid(src, format!("missing '{k}'")));
    let (obs, actions, rewards) = (need("observations")?, need("actions")?, need("rewards")?);
    let flag = |k: &str| -> Vec<bool> {
        match arrays.get(k) {
            Some(Array::Bool(a)) => a.iter().copied().collect(),
            Some(Array::F32(a)) => a.iter().map(|x| *x != 0.0).collect(),
            Some(Array::F64(a)) => a.iter().map(|x| *x != 0.0).collect(),
            Some(Array::I64(a)) => a.iter().map(|x| *x != 0).collect(),
            Some(Array::U8(a)) => a.iter().map(|x| *x != 0).collect(),
            None => vec![false; obs.shape()[0]],
        }
    };
    let (terminals, timeouts) = (flag("terminals"), flag("timeouts"));
    let next = arrays.get("next_observations");
    let n = obs.shape()[0];
    let reward_f64: Vec<f64> = match rewards {
        Array::F32(a) => a.iter().map(|x| f64::from(*x)).collect(),
        Array::F64(a) => a.iter().copied().collect(),
        _ => return Err(invalid(src, "rewards must be float32 or float64")),
    };
    let target = root.join(dataset_id).join("data");
    if target.exists() {
        return Err(bad(format!(
            "{} exists; a Minari dataset is never overwritten (pick another --dataset-id or remove it)",
            target.display()
        )));
    }
    let mut written: Vec<(String, Array)> = Vec::new();
    let mut groups = Vec::new();
    let mut attrs: Vec<(String, &'static str, NumAttr)> = Vec::new();
    let (mut episodes, mut steps, mut dropped, mut start) = (0usize, 0usize, 0usize, 0usize);
    for i in 0..n {
        if !(terminals[i] || timeouts[i] || i + 1 == n) {
            continue;
        }
        let (s, e) = (start, i);
        start = i + 1;
        let (t, obs_rows, last_trunc) = match next {
            Some(nx) => {
                let o = concat(&[rows(obs, s..e + 1), rows(nx, e..e + 1)])
                    .ok_or_else(|| invalid(src, "observations and next_observations differ in dtype or shape"))?;
                (e + 1 - s, o, !(terminals[e] || timeouts[e]))
            }
            // A terminal step keeps its transition: its successor never enters a target (the
            // episode ended), and D4RL's qlearning_dataset pairs it with the file's next row, so
            // that row is the final observation, and the export's transitions are the file's.
            None if terminals[e] && e + 1 < n => (e + 1 - s, rows(obs, s..e + 2), false),
            None => {
                dropped += 1;
                if e == s {
                    continue; // a one-step episode has no transition left
                }
                (e - s, rows(obs, s..e + 1), true)
            }
        };
        let g = format!("episode_{episodes}");
        let trunc: Vec<bool> = (s..s + t).map(|j| timeouts[j] || (last_trunc && j + 1 == s + t)).collect();
        let term: Vec<bool> = (s..s + t).map(|j| terminals[j]).collect();
        let r = &reward_f64[s..s + t];
        let mean = r.iter().sum::<f64>() / t as f64;
        let std = (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / t as f64).sqrt();
        written.push((format!("{g}/observations"), obs_rows));
        written.push((format!("{g}/actions"), rows(actions, s..s + t)));
        written.push((format!("{g}/rewards"), Array::F64(ArrayD::from_shape_vec(vec![t], r.to_vec()).map_err(|e| bad(e.to_string()))?)));
        written.push((format!("{g}/terminations"), Array::Bool(ArrayD::from_shape_vec(vec![t], term).map_err(|e| bad(e.to_string()))?)));
        written.push((format!("{g}/truncations"), Array::Bool(ArrayD::from_shape_vec(vec![t], trunc).map_err(|e| bad(e.to_string()))?)));
        groups.push(format!("{g}/infos"));
        attrs.push((g.clone(), "id", NumAttr::I64(episodes as i64)));
        attrs.push((g.clone(), "total_steps", NumAttr::I64(t as i64)));
        for (name, v) in [
            ("rewards_sum", r.iter().sum::<f64>()),
            ("rewards_mean", mean),
            ("rewards_std", std),
            ("rewards_min", r.iter().copied().fold(f64::INFINITY, f64::min)),
            ("rewards_max", r.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        ] {
            attrs.push((g.clone(), name, NumAttr::F64(v)));
        }
        episodes += 1;
        steps += t;
    }
    if episodes == 0 {
        return Err(invalid(src, "no episode with at least one transition to write"));
    }
    let staging = root.join(dataset_id).join("data.part");
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|source| DatasetError::Io { path: staging.clone(), source })?;
    }
    std::fs::create_dir_all(&staging).map_err(|source| DatasetError::Io { path: staging.clone(), source })?;
    let result = (|| -> Result<()> {
        let arrays_ref: Vec<(&str, Array)> = written.iter().map(|(k, a)| (k.as_str(), a.clone())).collect();
        let group_refs: Vec<&str> = groups.iter().map(String::as_str).collect();
        let attr_refs: Vec<(&str, &str, NumAttr)> = attrs.iter().map(|(g, k, v)| (g.as_str(), *k, *v)).collect();
        let h5 = staging.join("main_data.hdf5");
        write_hdf5_groups(&h5, &arrays_ref, &group_refs, &attr_refs)?;
        let size_mb = std::fs::metadata(&h5).map(|m| m.len() as f64 / 1e6).unwrap_or(0.0);
        let obs_shape = &obs.shape()[1..];
        let act_shape = &actions.shape()[1..];
        let act_len: usize = act_shape.iter().product();
        let obs_len: usize = obs_shape.iter().product();
        let (alo, ahi) = env.map_or_else(|| (vec![-1.0; act_len], vec![1.0; act_len]), |e| e.action_bounds.clone());
        let mut meta = serde_json::json!({
            "total_episodes": episodes,
            "total_steps": steps,
            "data_format": "hdf5",
            "observation_space": box_json(obs.dtype_name(), obs_shape, &vec![f64::NEG_INFINITY; obs_len], &vec![f64::INFINITY; obs_len]),
            "action_space": box_json(actions.dtype_name(), act_shape, &alo, &ahi),
            "dataset_size": (size_mb * 10.0).round() / 10.0,
            "dataset_id": dataset_id,
            "algorithm_name": "exported by nspg dataset export",
            "minari_version": MINARI_VERSION,
        });
        if let Some(e) = env {
            let spec = serde_json::json!({
                "id": format!("nspg/{}", e.id), "entry_point": "nspg.envs:NspgEnv", "reward_threshold": e.reward_threshold,
                "nondeterministic": false, "max_episode_steps": e.max_episode_steps, "order_enforce": true,
                "disable_env_checker": false, "kwargs": {"env_id": e.id}, "additional_wrappers": [],
                "vector_entry_point": "nspg.vector:NspgVectorEnv",
            });
            meta["env_spec"] = spec.to_string().into();
            if let Some((lo, hi)) = e.ref_scores {
                meta["ref_min_score"] = lo.into();
                meta["ref_max_score"] = hi.into();
            }
        }
        let meta_path = staging.join("metadata.json");
        std::fs::write(&meta_path, serde_json::to_string_pretty(&meta).map_err(|e| bad(e.to_string()))?)
            .map_err(|source| DatasetError::Io { path: meta_path, source })?;
        let ns_meta = root.join(dataset_id).parent().map(|p| p.join("namespace_metadata.json"));
        if let Some(p) = ns_meta.filter(|p| !p.exists()) {
            std::fs::write(&p, "{}").map_err(|source| DatasetError::Io { path: p.clone(), source })?;
        }
        std::fs::rename(&staging, &target).map_err(|source| DatasetError::Io { path: target.clone(), source })
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result?;
    Ok(MinariExport { data_dir: target, episodes, steps, dropped_transitions: if next.is_some() { 0 } else { dropped } })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dataset_ids_follow_minaris_rule() {
        assert!(check_dataset_id("nspg/hopper-medium-v0").is_ok());
        assert!(check_dataset_id("mujoco/hopper/medium-v0").is_ok());
        for bad in ["hopper-medium-v0", "nspg/hopper", "nspg/hopper-vx", "/hopper-v0", "nspg/../x-v0", "ns/a b-v0"] {
            assert!(check_dataset_id(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn spaces_are_written_as_minari_reads_them() {
        let s = box_json("float32", &[2], &[f64::NEG_INFINITY, -1.0], &[f64::INFINITY, 1.5]);
        assert_eq!(s, r#"{"type": "Box", "dtype": "float32", "shape": [2], "low": [-Infinity, -1.0], "high": [Infinity, 1.5]}"#);
    }
}
