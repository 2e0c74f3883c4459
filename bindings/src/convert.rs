//! Conversions between the Rust envs and Python: errors to the exceptions a caller expects, info
//! dicts (single and batched, Gymnasium's vector layout), actions, observations and spaces.

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use nspg_envs::vector::VectorError;
use nspg_envs::{BoxSpace, DType, Env, EnvError, Info, InfoValue, Observation};

use crate::RenderUnavailableError;

/// Maps an env error to the Python exception a caller expects (ValueError for bad input).
pub(crate) fn env_err(e: EnvError) -> PyErr {
    let msg = e.to_string();
    match e {
        EnvError::UnknownEnv { .. }
        | EnvError::UnknownKwarg { .. }
        | EnvError::BadKwarg { .. }
        | EnvError::KwargsNotObject(_)
        | EnvError::ActionShape { .. }
        | EnvError::NonFiniteAction { .. }
        | EnvError::BadState(_)
        | EnvError::BadResetOption { .. }
        | EnvError::ModelLoad { .. }
        | EnvError::MissingElement { .. }
        | EnvError::ModelMismatch { .. } => PyValueError::new_err(msg),
        EnvError::ModelNotFound(_) => PyFileNotFoundError::new_err(msg),
        // A bad setting is the caller's mistake; only a missing or broken GL is "unavailable".
        EnvError::Render(nspg_envs::RenderError::BadSetting { .. }) => PyValueError::new_err(msg),
        EnvError::RenderUnavailable(_) | EnvError::Render(_) => RenderUnavailableError::new_err(msg),
        EnvError::StepBeforeReset | EnvError::Diverged(_) | EnvError::Mujoco(_) => PyRuntimeError::new_err(msg),
        // A replayed episode's step: the class of the step's own error.
        EnvError::AtStep { source, .. } => {
            let inner = env_err(*source);
            Python::attach(
                |py| if inner.is_instance_of::<PyValueError>(py) { PyValueError::new_err(msg) } else { PyRuntimeError::new_err(msg) },
            )
        }
        EnvError::LateInfoKey { .. } => PyRuntimeError::new_err(msg),
    }
}

/// What a failed step did to the other sub-envs.
pub(crate) fn step_failed_note(failed: &[usize]) -> String {
    format!(" (sub-envs {failed:?} did not step; any others advanced one step)")
}

/// Maps a batch error like [`env_err`], keeping the sub-env index in the message.
pub(crate) fn batch_err(e: VectorError) -> PyErr {
    match e {
        VectorError::Env { index, source } => {
            let err = env_err(source);
            Python::attach(|py| {
                let msg = format!("sub-env {index}: {}", err.value(py));
                if err.is_instance_of::<PyValueError>(py) { PyValueError::new_err(msg) } else { PyRuntimeError::new_err(msg) }
            })
        }
        VectorError::StepFailed { index, source, ref failed } => {
            let err = env_err(source);
            let note = step_failed_note(failed);
            Python::attach(|py| PyRuntimeError::new_err(format!("sub-env {index}: {}{note}", err.value(py))))
        }
        VectorError::Shape(m) | VectorError::Usage(m) => PyValueError::new_err(m),
        VectorError::WorkerLost | VectorError::Panicked { .. } => PyRuntimeError::new_err(e.to_string()),
    }
}

/// Parses the JSON text of the keyword arguments (written by the Python side).
pub(crate) fn parse_kwargs(kwargs_json: &str) -> PyResult<serde_json::Value> {
    serde_json::from_str(kwargs_json).map_err(|e| PyValueError::new_err(format!("keyword arguments are not valid JSON: {e}")))
}

/// Converts one info value to a Python object.
pub(crate) fn info_value<'py>(py: Python<'py>, v: &InfoValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        InfoValue::Float(x) => x.into_pyobject(py)?.into_any(),
        InfoValue::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        InfoValue::Int(i) => i.into_pyobject(py)?.into_any(),
        InfoValue::Vector(v) => PyArray1::from_slice(py, v).into_any(),
        InfoValue::Text(s) => s.into_pyobject(py)?.into_any(),
        InfoValue::Image(img) => PyArray1::from_slice(py, &img.rgb).reshape([img.height, img.width, 3])?.into_any(),
    })
}

/// An info dict as a Python dict (keys in the env's order).
pub(crate) fn info_dict<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in info.iter() {
        d.set_item(k, info_value(py, v)?)?;
    }
    Ok(d)
}

/// The Python strings `key` and `_key` of an info key, made once per process (a batch step
/// sets both for every key).
pub(crate) fn info_key_names<'py>(py: Python<'py>, key: &'static str) -> (Bound<'py, PyString>, Bound<'py, PyString>) {
    type Names = std::collections::HashMap<&'static str, (Py<PyString>, Py<PyString>)>;
    static NAMES: Mutex<Option<Names>> = Mutex::new(None);
    let mut names = NAMES.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let (k, m) = names
        .get_or_insert_with(Default::default)
        .entry(key)
        .or_insert_with(|| (PyString::new(py, key).unbind(), PyString::new(py, &format!("_{key}")).unbind()));
    (k.bind(py).clone(), m.bind(py).clone())
}

/// Gymnasium's vector info: for each key, an array over sub-envs plus a `_key` bool mask
/// (`VectorEnv._add_info`'s layout and dtypes).
pub(crate) fn batched_info<'py>(py: Python<'py>, infos: &[Info]) -> PyResult<Bound<'py, PyDict>> {
    let n = infos.len();
    let mut keys: Vec<&'static str> = infos.first().map(|i| i.keys().collect()).unwrap_or_default();
    // Usually every sub-env has the same keys; otherwise collect them in first-seen order.
    if !infos.iter().all(|i| i.len() == keys.len() && i.keys().zip(&keys).all(|(a, b)| a == *b)) {
        for info in infos {
            for k in info.keys() {
                if !keys.contains(&k) {
                    keys.push(k);
                }
            }
        }
    }
    let d = PyDict::new(py);
    for key in keys {
        let mask: Vec<bool> = infos.iter().map(|i| i.get(key).is_some()).collect();
        let first = infos.iter().find_map(|i| i.get(key));
        let array: Bound<'py, PyAny> = match first {
            Some(InfoValue::Float(_)) => {
                let col: Vec<f64> = infos.iter().map(|i| i.get_f64(key).unwrap_or(0.0)).collect();
                PyArray1::from_slice(py, &col).into_any()
            }
            Some(InfoValue::Bool(_)) => {
                let col: Vec<bool> = infos.iter().map(|i| matches!(i.get(key), Some(InfoValue::Bool(true)))).collect();
                PyArray1::from_slice(py, &col).into_any()
            }
            Some(InfoValue::Int(_)) => {
                let col: Vec<i64> = infos
                    .iter()
                    .map(|i| match i.get(key) {
                        Some(InfoValue::Int(x)) => *x,
                        _ => 0,
                    })
                    .collect();
                PyArray1::from_slice(py, &col).into_any()
            }
            Some(InfoValue::Vector(v0)) => {
                let m = v0.len();
                let mut flat = vec![0.0; n * m];
                for (row, i) in flat.chunks_exact_mut(m.max(1)).zip(infos) {
                    if let Some(InfoValue::Vector(v)) = i.get(key)
                        && v.len() == m
                    {
                        row.copy_from_slice(v);
                    }
                }
                PyArray1::from_vec(py, flat).reshape([n, m])?.into_any()
            }
            // Frames of one size: stacked (num_envs, H, W, 3) uint8, black where absent.
            Some(InfoValue::Image(f0)) => {
                let (h, w) = (f0.height, f0.width);
                let mut flat = vec![0u8; n * h * w * 3];
                for (row, i) in flat.chunks_exact_mut((h * w * 3).max(1)).zip(infos) {
                    if let Some(InfoValue::Image(f)) = i.get(key)
                        && f.rgb.len() == row.len()
                    {
                        row.copy_from_slice(&f.rgb);
                    }
                }
                PyArray1::from_vec(py, flat).reshape([n, h, w, 3])?.into_any()
            }
            // Text and anything else: an object array with None where absent.
            _ => {
                let items: Vec<Bound<'py, PyAny>> = infos
                    .iter()
                    .map(|i| match i.get(key) {
                        Some(v) => info_value(py, v),
                        None => Ok(py.None().into_bound(py)),
                    })
                    .collect::<PyResult<_>>()?;
                let kw = PyDict::new(py);
                kw.set_item("dtype", "object")?;
                let arr = py.import("numpy")?.call_method("empty", (n,), Some(&kw))?;
                for (idx, item) in items.into_iter().enumerate() {
                    arr.set_item(idx, item)?;
                }
                arr
            }
        };
        let (name, mask_name) = info_key_names(py, key);
        d.set_item(name, array)?;
        d.set_item(mask_name, PyArray1::from_slice(py, &mask))?;
    }
    Ok(d)
}

/// Reads a float64 action array, checking its shape against `(n,)` with a message naming both.
pub(crate) fn action_slice<'a>(action: &'a PyReadonlyArrayDyn<'_, f64>, n: usize) -> PyResult<&'a [f64]> {
    let shape = action.shape();
    if shape != [n] {
        return Err(PyValueError::new_err(format!("action has shape {}, expected shape ({n},)", fmt_shape(shape))));
    }
    action.as_slice().map_err(|e| PyValueError::new_err(format!("action must be a contiguous float64 array: {e}")))
}

/// A shape as Python prints it: `(3,)`, `(2, 3)`, `()`.
pub(crate) fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// A read-only 1-D float64 array from Python, as a Vec.
pub(crate) fn vec_f64(a: &PyReadonlyArrayDyn<'_, f64>, what: &str) -> PyResult<Vec<f64>> {
    if a.ndim() != 1 {
        return Err(PyValueError::new_err(format!("{what} must be 1-D, got shape {}", fmt_shape(a.shape()))));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// An observation as the NumPy array its space declares: float64 of the space's shape, or the
/// uint8 `(H, W, 3)` frame of a pixel observation (its bytes moved, never converted).
pub(crate) fn obs_array<'py>(py: Python<'py>, obs: Observation, space: &BoxSpace) -> PyResult<Bound<'py, PyAny>> {
    if obs.len() != space.size() {
        return Err(PyRuntimeError::new_err(format!(
            "observation has {} entries, its space has shape {}",
            obs.len(),
            fmt_shape(&space.shape)
        )));
    }
    Ok(match (obs, space.dtype, space.shape.len()) {
        (Observation::Pixels(img), _, _) => PyArray1::from_vec(py, img.rgb).reshape(space.shape.clone())?.into_any(),
        (Observation::State(v), DType::Uint8, _) => {
            return Err(PyRuntimeError::new_err(format!(
                "a state observation of {} entries for a uint8 space {}",
                v.len(),
                fmt_shape(&space.shape)
            )));
        }
        (Observation::State(v), _, 1) => PyArray1::from_vec(py, v).into_any(),
        (Observation::State(v), _, _) => PyArray1::from_vec(py, v).reshape(space.shape.clone())?.into_any(),
    })
}

/// Space facts of an env as a dict (low, high, shape, dtype for both spaces).
pub(crate) fn spaces_dict<'py>(py: Python<'py>, env: &dyn Env) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, space) in [("observation", env.observation_space()), ("action", env.action_space())] {
        let s = PyDict::new(py);
        s.set_item("low", PyArray1::from_slice(py, &space.low).reshape(space.shape.clone())?)?;
        s.set_item("high", PyArray1::from_slice(py, &space.high).reshape(space.shape.clone())?)?;
        s.set_item("shape", pyo3::types::PyTuple::new(py, &space.shape)?)?;
        s.set_item("dtype", space.dtype.numpy_name())?;
        d.set_item(name, s)?;
    }
    Ok(d)
}
