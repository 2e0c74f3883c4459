//! The dataset functions of `nspg.datasets`, `nspg.d4rl` and `nspg.ogbench`: files to dicts of
//! NumPy arrays, through `nspg_datasets` (`Dataset::open` and the format loaders).

use std::collections::BTreeMap;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::env_err;

/// Maps a dataset error to FileNotFoundError / OSError / ValueError.
pub(crate) fn dataset_err(e: nspg_datasets::DatasetError) -> PyErr {
    use nspg_datasets::DatasetError;
    match e {
        DatasetError::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(e.to_string()),
        DatasetError::Io { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Reads every array of a dataset file (`.npz`, HDF5 in D4RL's layout with keys such as
/// `infos/qpos`, or a Minari folder) into a dict of NumPy arrays (keys sorted); a file without
/// the arrays of a dataset is an error naming what it lacks.
#[pyfunction]
pub(crate) fn read_arrays<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let arrays = py.detach(|| nspg_datasets::Dataset::open_all(&path)).map_err(dataset_err)?.arrays;
    arrays_to_dict(py, arrays)
}

/// `d4rl.qlearning_dataset` of a dataset file (`.npz` or D4RL HDF5): observations, actions,
/// next_observations, rewards (float32) and terminals, plus nspg's `episode_ends` (bool).
#[pyfunction]
pub(crate) fn qlearning_dataset<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let t = py.detach(|| nspg_datasets::Dataset::open(&path).and_then(|d| d.qlearning())).map_err(dataset_err)?;
    transitions_dict(py, t)
}

/// The Python dict of a qlearning dataset.
pub(crate) fn transitions_dict<'py>(py: Python<'py>, t: nspg_datasets::d4rl::Transitions) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (n, o, a) = (t.len(), t.obs_dim, t.act_dim);
    d.set_item("observations", PyArray1::from_vec(py, t.observations).reshape([n, o])?)?;
    d.set_item("actions", PyArray1::from_vec(py, t.actions).reshape([n, a])?)?;
    d.set_item("next_observations", PyArray1::from_vec(py, t.next_observations).reshape([n, o])?)?;
    d.set_item("rewards", PyArray1::from_vec(py, t.rewards))?;
    d.set_item("terminals", PyArray1::from_vec(py, t.terminals))?;
    d.set_item("episode_ends", PyArray1::from_vec(py, t.episode_ends))?;
    Ok(d)
}

/// `d4rl.qlearning_dataset` of a dataset given as a dict of arrays (float64/32, bool, int64,
/// uint8; the Python side converts other dtypes), as `env.get_dataset()` returns it.
#[pyfunction]
pub(crate) fn qlearning_arrays<'py>(py: Python<'py>, arrays: Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    use nspg_datasets::Array;
    let mut f = BTreeMap::new();
    for (k, v) in arrays.iter() {
        let key: String = k.extract()?;
        let a = if let Ok(x) = v.cast::<PyArrayDyn<f64>>() {
            Array::F64(x.readonly().as_array().to_owned())
        } else if let Ok(x) = v.cast::<PyArrayDyn<f32>>() {
            Array::F32(x.readonly().as_array().to_owned())
        } else if let Ok(x) = v.cast::<PyArrayDyn<bool>>() {
            Array::Bool(x.readonly().as_array().to_owned())
        } else if let Ok(x) = v.cast::<PyArrayDyn<i64>>() {
            Array::I64(x.readonly().as_array().to_owned())
        } else if let Ok(x) = v.cast::<PyArrayDyn<u8>>() {
            Array::U8(x.readonly().as_array().to_owned())
        } else {
            continue; // strings and other objects (D4RL's metadata), as the file readers skip them
        };
        f.insert(key, a);
    }
    let t = py.detach(|| nspg_datasets::d4rl::qlearning(std::path::Path::new("the dataset dict"), &f)).map_err(dataset_err)?;
    transitions_dict(py, t)
}

/// D4RL's `env.get_dataset()` for `env_id`: the file at `path`, else `<env_id>.hdf5` (or `.npz`)
/// in `$NSPG_DATA_DIR` (default `~/.nspg/datasets`), checked as D4RL checks it. No download.
#[pyfunction]
#[pyo3(signature = (env_id, path=None))]
pub(crate) fn get_dataset<'py>(py: Python<'py>, env_id: &str, path: Option<std::path::PathBuf>) -> PyResult<Bound<'py, PyDict>> {
    let (path, ds) = py
        .detach(|| -> Result<_, nspg_datasets::DatasetError> {
            let path = nspg_datasets::d4rl::dataset_path(env_id, path.as_deref())?;
            let ds = nspg_datasets::Dataset::open_all(&path)?;
            nspg_datasets::d4rl::qlearning(&path, &ds.arrays)?;
            Ok((path, ds))
        })
        .map_err(dataset_err)?;
    check_recorded_env(&path, &ds.attrs, env_id)?;
    arrays_to_dict(py, ds.arrays)
}

/// A `ValueError` where the file's `env_id` attribute names another maze, scene or locomotion
/// body than `env_id` ([`nspg_envs::registry::recorded_env_conflict`]): same shapes, other env.
pub(crate) fn check_recorded_env(path: &std::path::Path, attrs: &BTreeMap<String, String>, env_id: &str) -> PyResult<()> {
    match attrs.get("env_id").and_then(|recorded| nspg_envs::registry::recorded_env_conflict(recorded, env_id)) {
        Some(why) => {
            Err(PyValueError::new_err(format!("{}: {why} (its env_id attribute); load data recorded in that env", path.display())))
        }
        None => Ok(()),
    }
}

/// The attributes an nspg-written `.npz` records (empty for other files).
pub(crate) fn npz_attributes(path: &std::path::Path) -> BTreeMap<String, String> {
    nspg_datasets::info::npz_attributes(path).unwrap_or_default()
}

/// A dict of NumPy arrays from the suite's arrays.
pub(crate) fn arrays_to_dict<'py>(py: Python<'py>, arrays: BTreeMap<String, nspg_datasets::Array>) -> PyResult<Bound<'py, PyDict>> {
    use nspg_datasets::Array;
    use numpy::IntoPyArray;
    let d = PyDict::new(py);
    for (k, a) in arrays {
        let obj = match a {
            Array::F64(x) => x.into_pyarray(py).into_any(),
            Array::F32(x) => x.into_pyarray(py).into_any(),
            Array::Bool(x) => x.into_pyarray(py).into_any(),
            Array::I64(x) => x.into_pyarray(py).into_any(),
            Array::U8(x) => x.into_pyarray(py).into_any(),
        };
        d.set_item(k, obj)?;
    }
    Ok(d)
}

/// `nspg dataset info --json` of a file as a JSON string (`format`: "d4rl", "ogbench" or None to guess).
#[pyfunction]
#[pyo3(signature = (path, format=None))]
pub(crate) fn dataset_info(py: Python<'_>, path: std::path::PathBuf, format: Option<&str>) -> PyResult<String> {
    let format = match format {
        None => None,
        Some(f) => Some(
            nspg_datasets::DatasetFormat::parse(f)
                .ok_or_else(|| PyValueError::new_err(format!("format '{f}': expected 'd4rl' or 'ogbench'")))?,
        ),
    };
    let info = py.detach(|| nspg_datasets::dataset_info(&path, format)).map_err(dataset_err)?;
    serde_json::to_string(&info).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `ogbench.utils.load_dataset` of an OGBench `.npz` (`ob_kind` "pixels" or "states"), with the
/// singletask relabelling of `task` (a singletask env id) adding `rewards` and `masks`; with
/// `env_id`, a file recorded in another maze or scene is a `ValueError`.
#[pyfunction]
#[pyo3(signature = (path, ob_kind, compact_dataset=false, add_info=false, task=None, env_id=None))]
pub(crate) fn ogbench_load<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    ob_kind: &str,
    compact_dataset: bool,
    add_info: bool,
    task: Option<String>,
    env_id: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    use nspg_datasets::ogbench::{LoadOptions, ObsKind, load, relabel};
    let expect = match ob_kind {
        "pixels" => ObsKind::Pixels,
        "states" => ObsKind::State,
        other => return Err(PyValueError::new_err(format!("ob_kind '{other}': expected 'pixels' or 'states'"))),
    };
    let goal = task.as_deref().map(nspg_envs::singletask_goal).transpose().map_err(env_err)?;
    if let Some(env_id) = env_id.as_deref() {
        check_recorded_env(&path, &npz_attributes(&path), env_id)?;
    }
    let arrays = py
        .detach(|| -> Result<_, nspg_datasets::DatasetError> {
            let ds = load(&path, &LoadOptions { compact: compact_dataset, add_info: add_info || goal.is_some(), expect })?;
            let labels = goal.as_ref().map(|g| relabel(&ds, g)).transpose()?;
            let mut arrays = ds.to_arrays()?;
            if let Some(l) = labels {
                arrays.insert("rewards".into(), nspg_datasets::Array::F32(ndarray::Array1::from(l.rewards).into_dyn()));
                arrays.insert("masks".into(), nspg_datasets::Array::F32(ndarray::Array1::from(l.masks).into_dyn()));
            }
            if !add_info {
                for k in ["qpos", "qvel", "button_states"] {
                    arrays.remove(k);
                }
            }
            Ok(arrays)
        })
        .map_err(dataset_err)?;
    arrays_to_dict(py, arrays)
}
