//! `nspg dataset info`: what a dataset file holds, after its format's loader semantics
//! (`d4rl.qlearning_dataset` for D4RL files, `ogbench.load_dataset` for OGBench files).

use std::path::Path;

use crate::npz::{read_npz_comment, read_npz_headers, read_npz_keys_with};
use crate::{Array, DatasetError, ReadLimits, Result, is_hdf5, ogbench};

/// A dataset file's layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DatasetFormat {
    /// D4RL's flat keys with rewards, terminals and timeouts (HDF5, or an npz with `rewards`).
    D4rl,
    /// OGBench's trajectories (`observations`, `actions`, `terminals`; npz).
    Ogbench,
}

impl DatasetFormat {
    /// Parses `d4rl` or `ogbench`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "d4rl" => Some(DatasetFormat::D4rl),
            "ogbench" => Some(DatasetFormat::Ogbench),
            _ => None,
        }
    }

    /// The layout's name (`d4rl`, `ogbench`).
    pub fn name(self) -> &'static str {
        match self {
            DatasetFormat::D4rl => "d4rl",
            DatasetFormat::Ogbench => "ogbench",
        }
    }

    /// Guesses the format from the file: HDF5 is D4RL; an npz with `rewards` is D4RL-laid-out;
    /// any other npz is OGBench.
    pub fn guess(path: &Path) -> Result<Self> {
        if crate::Dataset::container_of(path) != crate::Container::Npz {
            return Ok(DatasetFormat::D4rl);
        }
        let headers = read_npz_headers(path)?;
        Ok(if headers.contains_key("rewards") { DatasetFormat::D4rl } else { DatasetFormat::Ogbench })
    }
}

/// What `nspg dataset info --json` prints (and `nspg.datasets.info(path)` returns).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DatasetInfo {
    /// The file.
    pub path: String,
    /// Its layout.
    pub format: DatasetFormat,
    /// Trajectories (D4RL: ended by a terminal, a timeout or the data's end; OGBench: terminal rows).
    pub episodes: usize,
    /// Transitions after the format's loader semantics.
    pub transitions: usize,
    /// Shape of one observation.
    pub obs_shape: Vec<usize>,
    /// NumPy dtype of the stored observations.
    pub obs_dtype: String,
    /// Action dimension.
    pub action_dim: usize,
    /// Sum of the rewards of those transitions; `None` for files without rewards (play data).
    pub reward_sum: Option<f64>,
    /// Attributes recorded in the file (HDF5 attributes, or the JSON comment of an nspg-written npz).
    pub attributes: std::collections::BTreeMap<String, String>,
}

/// Describes `path`, in `format` or the guessed one, under [`ReadLimits::from_env`].
pub fn dataset_info(path: &Path, format: Option<DatasetFormat>) -> Result<DatasetInfo> {
    crate::minari::check_not_plain_folder(path)?;
    let limits = ReadLimits::from_env(path)?;
    let format = match format {
        Some(f) => f,
        None => DatasetFormat::guess(path)?,
    };
    match format {
        DatasetFormat::D4rl => d4rl_info(path, &limits),
        DatasetFormat::Ogbench => ogbench_info(path, &limits),
    }
}

fn d4rl_info(path: &Path, limits: &ReadLimits) -> Result<DatasetInfo> {
    let ds = crate::Dataset::open_with(path, Some(DatasetFormat::D4rl), limits)?;
    let t = ds.qlearning()?;
    let obs = ds.arrays.get("observations").map(|a| (a.shape()[1..].to_vec(), a.dtype_name()));
    let (obs_shape, obs_dtype) = obs.unwrap_or_default();
    Ok(DatasetInfo {
        path: path.display().to_string(),
        format: DatasetFormat::D4rl,
        episodes: t.episode_ends.iter().filter(|&&e| e).count(),
        transitions: t.len(),
        obs_shape,
        obs_dtype: obs_dtype.to_string(),
        action_dim: t.act_dim,
        reward_sum: Some(t.rewards.iter().map(|&r| f64::from(r)).sum()),
        attributes: ds.attrs,
    })
}

/// The attributes an nspg-written npz records in its JSON zip comment (none for other files).
pub fn npz_attributes(path: &Path) -> Result<std::collections::BTreeMap<String, String>> {
    let comment = read_npz_comment(path)?;
    let mut out = std::collections::BTreeMap::new();
    if let Ok(serde_json::Value::Object(m)) = serde_json::from_str::<serde_json::Value>(&comment) {
        for (k, v) in m {
            out.insert(k, v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string()));
        }
    }
    Ok(out)
}

/// OGBench: the observation shape from its header alone (a 12 GB pixel array is not read); the
/// row checks of `load_dataset` on actions and terminals.
fn ogbench_info(path: &Path, limits: &ReadLimits) -> Result<DatasetInfo> {
    if is_hdf5(path) {
        return Err(DatasetError::Format {
            path: path.to_path_buf(),
            message: "an HDF5 file is not an OGBench npz (try --format d4rl)".into(),
        });
    }
    let headers = read_npz_headers(path)?;
    let available = headers.keys().cloned().collect::<Vec<_>>().join(", ");
    let obs = headers.get("observations").ok_or_else(|| DatasetError::MissingKey {
        path: path.to_path_buf(),
        key: "observations".into(),
        available: available.clone(),
    })?;
    let mut arrays = read_npz_keys_with(path, &["actions", "terminals", "rewards"], limits)?;
    // Stand-in observations of the declared row count, so the loader's checks apply unchanged.
    let rows = obs.shape.first().copied().unwrap_or(0);
    let stand_in = if obs.shape.len() == 1 { vec![rows] } else { vec![rows, 1] };
    arrays.insert("observations".into(), Array::F32(ndarray::ArrayD::zeros(ndarray::IxDyn(&stand_in))));
    let rewards = arrays.remove("rewards");
    let ds = ogbench::from_arrays(path, arrays, &ogbench::LoadOptions::default())?;
    let reward_sum = match rewards {
        Some(r) => {
            let v: Vec<f64> = r.to_f64().iter().copied().collect();
            if v.len() != ds.file_rows {
                return Err(DatasetError::Invalid {
                    path: path.to_path_buf(),
                    message: format!("'rewards' has {} rows, expected {}", v.len(), ds.file_rows),
                });
            }
            Some(ds.rows.iter().map(|&r| v[r]).sum())
        }
        None => None,
    };
    Ok(DatasetInfo {
        path: path.display().to_string(),
        format: DatasetFormat::Ogbench,
        episodes: ds.episodes,
        transitions: ds.len(),
        obs_shape: if obs.shape.len() > 1 { obs.shape[1..].to_vec() } else { Vec::new() },
        obs_dtype: obs.dtype.to_string(),
        action_dim: ds.act_dim,
        reward_sum,
        attributes: npz_attributes(path)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{ArrayD, IxDyn};

    use crate::test_arrays::{boola, f32a};

    #[test]
    fn d4rl_files_report_qlearning_transitions_and_rewards() {
        let dir = tempfile::tempdir().expect("tempdir");
        // 5 rows, a timeout at row 2: qlearning keeps rows 0, 1, 3 (row 2 crosses episodes, row 4 is last).
        let arrays = vec![
            ("observations", f32a(&[5, 3], (0..15).map(|x| x as f32).collect())),
            ("actions", f32a(&[5, 2], vec![0.0; 10])),
            ("rewards", f32a(&[5], vec![1.0, 2.0, 4.0, 8.0, 16.0])),
            ("terminals", boola(vec![false; 5])),
            ("timeouts", boola(vec![false, false, true, false, false])),
        ];
        for name in ["d.hdf5", "d.npz"] {
            let path = dir.path().join(name);
            if name.ends_with("hdf5") {
                crate::write_hdf5(&path, &arrays, &[("env_id", "Hopper-v5")], false).expect("write");
            } else {
                crate::write_npz(&path, &arrays, true).expect("write");
            }
            let info = dataset_info(&path, None).expect("info");
            assert_eq!(info.format, DatasetFormat::D4rl, "{name}");
            assert_eq!(info.transitions, 3);
            assert_eq!(info.episodes, 2);
            assert_eq!(info.obs_shape, vec![3]);
            assert_eq!(info.obs_dtype, "float32");
            assert_eq!(info.action_dim, 2);
            assert_eq!(info.reward_sum, Some(11.0));
            if name.ends_with("hdf5") {
                assert_eq!(info.attributes.get("env_id").map(String::as_str), Some("Hopper-v5"));
                let e = dataset_info(&path, Some(DatasetFormat::Ogbench)).expect_err("hdf5 as ogbench").to_string();
                assert!(e.contains("d.hdf5") && e.contains("--format d4rl"), "{e}");
            }
        }
    }

    #[test]
    fn ogbench_files_report_load_dataset_transitions_without_rewards() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("play.npz");
        let arrays = vec![
            ("observations", Array::U8(ArrayD::zeros(IxDyn(&[6, 4, 4, 3])))),
            ("actions", f32a(&[6, 5], vec![0.0; 30])),
            ("terminals", boola(vec![false, false, true, false, false, true])),
        ];
        crate::write_npz(&path, &arrays, true).expect("write");
        let info = dataset_info(&path, None).expect("info");
        assert_eq!(info.format, DatasetFormat::Ogbench);
        assert_eq!((info.transitions, info.episodes), (4, 2));
        assert_eq!(info.obs_shape, vec![4, 4, 3]);
        assert_eq!(info.obs_dtype, "uint8");
        assert_eq!(info.action_dim, 5);
        assert_eq!(info.reward_sum, None);
        let json = serde_json::to_value(&info).expect("json");
        assert_eq!(json["format"], "ogbench");
        assert!(json["reward_sum"].is_null());
        // Unequal lengths are an error naming the file.
        let bad = dir.path().join("bad.npz");
        let arrays = vec![
            ("observations", f32a(&[6, 2], vec![0.0; 12])),
            ("actions", f32a(&[5, 5], vec![0.0; 25])),
            ("terminals", boola(vec![false, false, true, false, false, true])),
        ];
        crate::write_npz(&bad, &arrays, true).expect("write");
        let e = dataset_info(&bad, None).expect_err("lengths").to_string();
        assert!(e.contains("bad.npz") && e.contains("actions 5"), "{e}");
    }
}
