//! `nspg._core`: the compiled half of the `nspg` Python package.
//!
//! Thin pyo3 classes over `nspg_envs` (one env, a threaded batch) and `nspg_datasets`; the
//! Gymnasium classes live in Python (`python/nspg/`), because a pyo3 class cannot subclass
//! `gymnasium.Env`. The GIL is released while Rust steps, resets or renders.

use std::collections::BTreeMap;
use std::sync::Mutex;

use numpy::{PyArray1, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use nspg_envs::vector::{VectorEnv as Batch, VectorError as BatchError};
use nspg_envs::{BoxSpace, DType, Env, EnvError, Info, InfoValue, Observation, ResetOptions, State};

create_exception!(_core, RenderUnavailableError, PyRuntimeError, "Rendering is not available for this env or build.");

/// Maps an env error to the Python exception a caller expects (ValueError for bad input).
fn env_err(e: EnvError) -> PyErr {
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
fn step_failed_note(failed: &[usize]) -> String {
    format!(" (sub-envs {failed:?} did not step; the others advanced one step)")
}

/// Maps a batch error like [`env_err`], keeping the sub-env index in the message.
fn batch_err(e: BatchError) -> PyErr {
    match e {
        BatchError::Env { index, source } => {
            let err = env_err(source);
            Python::attach(|py| {
                let msg = format!("sub-env {index}: {}", err.value(py));
                if err.is_instance_of::<PyValueError>(py) { PyValueError::new_err(msg) } else { PyRuntimeError::new_err(msg) }
            })
        }
        BatchError::StepFailed { index, source, ref failed } => {
            let err = env_err(source);
            let note = step_failed_note(failed);
            Python::attach(|py| PyRuntimeError::new_err(format!("sub-env {index}: {}{note}", err.value(py))))
        }
        BatchError::Shape(m) => PyValueError::new_err(m),
        BatchError::WorkerLost | BatchError::Panicked { .. } => PyRuntimeError::new_err(e.to_string()),
    }
}

/// Parses the JSON text of the keyword arguments (written by the Python side).
fn parse_kwargs(kwargs_json: &str) -> PyResult<serde_json::Value> {
    serde_json::from_str(kwargs_json).map_err(|e| PyValueError::new_err(format!("keyword arguments are not valid JSON: {e}")))
}

/// Converts one info value to a Python object.
fn info_value<'py>(py: Python<'py>, v: &InfoValue) -> PyResult<Bound<'py, PyAny>> {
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
fn info_dict<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in info.iter() {
        d.set_item(k, info_value(py, v)?)?;
    }
    Ok(d)
}

/// The Python strings `key` and `_key` of an info key, made once per process (a batch step
/// sets both for every key).
fn info_key_names<'py>(py: Python<'py>, key: &'static str) -> (Bound<'py, PyString>, Bound<'py, PyString>) {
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
fn batched_info<'py>(py: Python<'py>, infos: &[Info]) -> PyResult<Bound<'py, PyDict>> {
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
fn action_slice<'a>(action: &'a PyReadonlyArrayDyn<'_, f64>, n: usize) -> PyResult<&'a [f64]> {
    let shape = action.shape();
    if shape != [n] {
        return Err(PyValueError::new_err(format!("action has shape {}, expected shape ({n},)", fmt_shape(shape))));
    }
    action.as_slice().map_err(|e| PyValueError::new_err(format!("action must be a contiguous float64 array: {e}")))
}

/// A shape as Python prints it: `(3,)`, `(2, 3)`, `()`.
fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// A read-only 1-D float64 array from Python, as a Vec.
fn vec_f64(a: &PyReadonlyArrayDyn<'_, f64>, what: &str) -> PyResult<Vec<f64>> {
    if a.ndim() != 1 {
        return Err(PyValueError::new_err(format!("{what} must be 1-D, got shape {}", fmt_shape(a.shape()))));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// An observation as the NumPy array its space declares: float64 of the space's shape, or the
/// uint8 `(H, W, 3)` frame of a pixel observation (its bytes moved, never converted).
fn obs_array<'py>(py: Python<'py>, obs: Observation, space: &BoxSpace) -> PyResult<Bound<'py, PyAny>> {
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
fn spaces_dict<'py>(py: Python<'py>, env: &dyn Env) -> PyResult<Bound<'py, PyDict>> {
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

/// One Rust environment (`nspg_envs::make_with_limit(id, kwargs, time_limit=False)`).
#[pyclass(module = "nspg._core")]
struct RustEnv {
    env: Mutex<Box<dyn Env>>,
    act_dim: usize,
    obs_space: BoxSpace,
}

impl RustEnv {
    fn env_mut(&mut self) -> &mut Box<dyn Env> {
        // A poisoned lock only means a panic elsewhere; the env itself is still usable.
        self.env.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

#[pymethods]
impl RustEnv {
    /// Builds `env_id` with keyword arguments given as JSON text; never truncates.
    #[new]
    fn new(py: Python<'_>, env_id: &str, kwargs_json: &str) -> PyResult<Self> {
        let kwargs = parse_kwargs(kwargs_json)?;
        let env = py.detach(|| nspg_envs::make_with_limit(env_id, &kwargs, false)).map_err(env_err)?;
        let act_dim = env.action_space().size();
        let obs_space = env.observation_space().clone();
        Ok(Self { env: Mutex::new(env), act_dim, obs_space })
    }

    /// The observation and action spaces as dicts of low/high/shape/dtype.
    fn spaces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spaces_dict(py, self.env_mut().as_ref())
    }

    /// Seconds of simulated time per step.
    #[getter]
    fn dt(&mut self) -> f64 {
        self.env_mut().dt()
    }

    /// Starts an episode; `seed` reseeds the Rust generator, None continues its stream;
    /// `task_id` selects an OGBench evaluation task (1-based); `render_goal` adds the goal's
    /// frame as `info["goal_rendered"]`.
    #[pyo3(signature = (seed=None, task_id=None, render_goal=false))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        task_id: Option<usize>,
        render_goal: bool,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let env = self.env.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner);
        let options = ResetOptions { task_id, render_goal };
        let (obs, info) = py.detach(|| env.reset(seed, &options)).map_err(env_err)?;
        Ok((obs_array(py, obs, &self.obs_space)?, info_dict(py, &info)?))
    }

    /// One step with a float64 action of shape (action_dim,).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<(Bound<'py, PyAny>, f64, bool, bool, Bound<'py, PyDict>)> {
        let n = self.act_dim;
        let a = action_slice(&action, n)?;
        let env = self.env.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner);
        let s = py.detach(|| env.step(a)).map_err(env_err)?;
        let obs = obs_array(py, s.obs, &self.obs_space)?;
        Ok((obs, s.reward, s.terminated, s.truncated, info_dict(py, &s.info)?))
    }

    /// The current (qpos, qvel).
    fn state<'py>(&mut self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let s = self.env_mut().state();
        (PyArray1::from_vec(py, s.qpos), PyArray1::from_vec(py, s.qvel))
    }

    /// Sets qpos/qvel (with mj_forward), like Gymnasium's `MujocoEnv.set_state`.
    fn set_state(&mut self, qpos: PyReadonlyArrayDyn<'_, f64>, qvel: PyReadonlyArrayDyn<'_, f64>) -> PyResult<()> {
        let state = State { qpos: vec_f64(&qpos, "qpos")?, qvel: vec_f64(&qvel, "qvel")? };
        self.env_mut().set_state(&state).map_err(env_err)
    }

    /// The compiled model as `.mjb` bytes (for `mujoco.MjModel`), or None.
    fn model_mjb<'py>(&mut self, py: Python<'py>) -> Option<Bound<'py, pyo3::types::PyBytes>> {
        self.env_mut().model_mjb().map(|b| pyo3::types::PyBytes::new(py, &b))
    }

    /// Copies the env's `mjData` into the Python `mujoco.MjData` at `data_address` (its
    /// `_address`), made for the `mujoco.MjModel` at `model_address`; False if their sizes differ.
    /// Private to `NspgEnv.data`, which passes the addresses of objects it owns.
    fn _copy_data_into(&mut self, model_address: usize, data_address: usize) -> bool {
        let env = self.env_mut();
        // SAFETY: the Python side passes `_address` of a live MjModel it loaded from this env's
        // `.mjb` and of an MjData made for it, both held by the env object for this call (the GIL
        // is held, so no other Python code touches them); sizes are checked before copying.
        unsafe { env.copy_data_into(model_address as *const _, data_address as *mut _) }
    }

    /// Every array an exact replay needs (`Env::full_state`), as a dict of float64 arrays.
    fn full_state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.env_mut().full_state() {
            d.set_item(k, PyArray1::from_vec(py, v))?;
        }
        Ok(d)
    }

    /// Restores a [`full_state`] dict (a subset of its keys; qpos and qvel required).
    fn set_full_state(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut entries = Vec::with_capacity(state.len());
        for (k, v) in state.iter() {
            let key: String = k.extract().map_err(|_| PyValueError::new_err("full-state keys must be strings"))?;
            // Any shape (scalars, (nmocap, 3), ...), flattened in C order, as `full_state` gives them.
            let arr = numpy::PyArrayLikeDyn::<f64, numpy::AllowTypeChange>::extract(v.as_borrowed())
                .map_err(|_| PyValueError::new_err(format!("full-state '{key}' is not a numeric array")))?;
            entries.push((key, arr.as_array().iter().copied().collect()));
        }
        self.env_mut().set_full_state(&entries).map_err(env_err)
    }

    /// The observation of the current state.
    fn observation<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let obs = self.env_mut().observation();
        obs_array(py, obs, &self.obs_space)
    }

    /// An RGB frame (H, W, 3) uint8; raises RenderUnavailableError where there is no renderer.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let env = self.env_mut();
        let img = py.detach(|| env.render()).map_err(env_err)?;
        let (h, w) = (img.height, img.width);
        PyArray1::from_vec(py, img.rgb).reshape([h, w, 3])
    }
}

/// N Rust environments of one id stepped on worker threads, NEXT_STEP autoreset, own time limit.
#[pyclass(module = "nspg._core")]
struct RustBatch {
    batch: Mutex<Batch>,
    num_envs: usize,
    obs_dim: usize,
    act_dim: usize,
    obs_space: BoxSpace,
    /// Rust-owned copies that the workers read and write while the GIL is released (another
    /// Python thread may resize or free the caller's NumPy arrays meanwhile); NumPy is read and
    /// written only with the GIL held.
    stage: Stage,
}

/// The vector env's Rust-owned buffers.
#[derive(Default)]
struct Stage {
    actions: Vec<f64>,
    obs_f64: Vec<f64>,
    obs_u8: Vec<u8>,
}

impl RustBatch {
    fn batch_mut(&mut self) -> &mut Batch {
        self.batch.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// Runs `op` on `batch` with the GIL released, writing observations into Rust's `stage`, then
/// copies them into the NumPy array `out` with the GIL held. `out`'s size is checked first, so a
/// wrong buffer moves nothing.
fn staged<'py, T, R>(
    py: Python<'py>,
    batch: &mut Batch,
    stage: &mut Vec<T>,
    out: &Bound<'py, PyArrayDyn<T>>,
    op: impl FnOnce(&mut Batch, &mut [T]) -> Result<R, BatchError> + Send,
) -> PyResult<R>
where
    T: numpy::Element + Copy + Default + Send,
    R: Send,
{
    let n = batch.num_envs() * batch.obs_dim();
    if out.len() != n {
        return Err(PyValueError::new_err(format!(
            "observation buffer has {} entries, expected {} × {}",
            out.len(),
            batch.num_envs(),
            batch.obs_dim()
        )));
    }
    stage.resize(n, T::default());
    let r = py.detach(|| op(batch, stage)).map_err(batch_err)?;
    let mut w = out.try_readwrite().map_err(|e| PyValueError::new_err(format!("obs buffer: {e}")))?;
    w.as_slice_mut().map_err(|e| PyValueError::new_err(format!("obs buffer: {e}")))?.copy_from_slice(stage);
    Ok(r)
}

/// As [`staged`], into a new array of shape `(num_envs, *shape)`, returned with the result.
fn fresh<'py, T, R>(
    py: Python<'py>,
    batch: &mut Batch,
    stage: &mut Vec<T>,
    shape: &[usize],
    op: impl FnOnce(&mut Batch, &mut [T]) -> Result<R, BatchError> + Send,
) -> PyResult<(Bound<'py, PyAny>, R)>
where
    T: numpy::Element + Copy + Default + Send,
    R: Send,
{
    stage.resize(batch.num_envs() * batch.obs_dim(), T::default());
    let r = py.detach(|| op(batch, stage)).map_err(batch_err)?;
    let dims: Vec<usize> = std::iter::once(batch.num_envs()).chain(shape.iter().copied()).collect();
    let out = PyArrayDyn::<T>::zeros(py, dims, false);
    {
        let mut w = out.try_readwrite().map_err(|e| PyValueError::new_err(format!("obs buffer: {e}")))?;
        w.as_slice_mut().map_err(|e| PyValueError::new_err(format!("obs buffer: {e}")))?.copy_from_slice(stage);
    }
    Ok((out.into_any(), r))
}

/// Reads a `(n, m)` float32 or float64 action array into `out` as float64, checking its shape.
fn read_actions(actions: &Bound<'_, PyAny>, n: usize, m: usize, out: &mut Vec<f64>) -> PyResult<()> {
    let check = |shape: &[usize]| {
        if shape == [n, m] {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!("actions have shape {}, expected shape ({n}, {m})", fmt_shape(shape))))
        }
    };
    out.clear();
    if let Ok(a) = actions.cast::<PyArrayDyn<f64>>() {
        let a = a.try_readonly().map_err(|e| PyValueError::new_err(format!("actions: {e}")))?;
        check(a.shape())?;
        // `as_slice` also accepts Fortran order (memory order); only C order is row-major.
        match a.as_slice() {
            Ok(sl) if a.is_c_contiguous() => out.extend_from_slice(sl),
            _ => out.extend(a.as_array().iter().copied()),
        }
    } else if let Ok(a) = actions.cast::<PyArrayDyn<f32>>() {
        let a = a.try_readonly().map_err(|e| PyValueError::new_err(format!("actions: {e}")))?;
        check(a.shape())?;
        match a.as_slice() {
            Ok(sl) if a.is_c_contiguous() => out.extend(sl.iter().map(|&x| f64::from(x))),
            _ => out.extend(a.as_array().iter().map(|&x| f64::from(x))),
        }
    } else {
        return Err(PyValueError::new_err("actions must be a float32 or float64 NumPy array"));
    }
    Ok(())
}

/// A batch's observation buffer: float64 for state observations, uint8 for pixels.
enum ObsBuffer<'py> {
    /// `(num_envs, obs_dim)` float64.
    F64(Bound<'py, PyArrayDyn<f64>>),
    /// `(num_envs, H, W, 3)` uint8.
    U8(Bound<'py, PyArrayDyn<u8>>),
}

/// Recognises the dtype of an observation buffer.
fn obs_buffer<'py>(obs: &Bound<'py, PyAny>) -> PyResult<ObsBuffer<'py>> {
    if let Ok(a) = obs.cast::<PyArrayDyn<f64>>() {
        Ok(ObsBuffer::F64(a.clone()))
    } else if let Ok(a) = obs.cast::<PyArrayDyn<u8>>() {
        Ok(ObsBuffer::U8(a.clone()))
    } else {
        Err(PyValueError::new_err("obs buffer must be a float64 or uint8 NumPy array"))
    }
}

/// The number of worker threads for `n` envs: `min(n, available cores)`, or `threads` if given.
fn thread_count(n: usize, threads: Option<usize>) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    threads.unwrap_or(cores).clamp(1, n.max(1))
}

#[pymethods]
impl RustBatch {
    /// Builds `num_envs` copies of `env_id`; `max_episode_steps` (None: no limit) truncates inside.
    #[new]
    #[pyo3(signature = (env_id, num_envs, kwargs_json, max_episode_steps=None, num_threads=None))]
    fn new(
        py: Python<'_>,
        env_id: &str,
        num_envs: usize,
        kwargs_json: &str,
        max_episode_steps: Option<usize>,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let mut kwargs = parse_kwargs(kwargs_json)?;
        let limit = max_episode_steps.is_some();
        if let (Some(m), serde_json::Value::Object(map)) = (max_episode_steps, &mut kwargs) {
            map.insert("max_episode_steps".into(), m.into());
        }
        let batch = py
            .detach(|| {
                let envs = (0..num_envs)
                    .map(|_| nspg_envs::make_with_limit(env_id, &kwargs, limit))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|source| BatchError::Env { index: 0, source })?;
                Batch::new(envs, thread_count(num_envs, num_threads))
            })
            .map_err(batch_err)?;
        let (obs_dim, act_dim) = (batch.obs_dim(), batch.act_dim());
        let obs_space = batch.first().map(|e| e.observation_space().clone()).ok_or_else(|| PyRuntimeError::new_err("empty batch"))?;
        Ok(Self { batch: Mutex::new(batch), num_envs, obs_dim, act_dim, obs_space, stage: Stage::default() })
    }

    /// The number of sub-envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// The observation size of one sub-env.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The action size of one sub-env.
    #[getter]
    fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// The number of threads that step (the caller's included).
    #[getter]
    fn num_threads(&mut self) -> usize {
        self.batch_mut().num_threads()
    }

    /// Seconds of simulated time per step.
    #[getter]
    fn dt(&mut self) -> f64 {
        self.batch_mut().first().map_or(0.0, |e| e.dt())
    }

    /// The single-env spaces as dicts of low/high/shape/dtype.
    fn spaces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match self.batch_mut().first() {
            Some(env) => spaces_dict(py, &*env),
            None => Err(PyRuntimeError::new_err("empty batch")),
        }
    }

    /// Resets every sub-env with `seeds` (a list of int-or-None, one per env), writing the
    /// observations into `obs` (float64, shape (num_envs, obs_dim)); returns the batched info.
    #[pyo3(signature = (seeds, obs, task_id=None, render_goal=false))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        obs: Bound<'py, PyAny>,
        task_id: Option<usize>,
        render_goal: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let Self { batch, stage, .. } = self;
        let batch = batch.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner);
        let options = ResetOptions { task_id, render_goal };
        let infos = match obs_buffer(&obs)? {
            ObsBuffer::F64(a) => staged(py, batch, &mut stage.obs_f64, &a, |b, out| b.reset_with(&seeds, &options, out))?,
            ObsBuffer::U8(a) => staged(py, batch, &mut stage.obs_u8, &a, |b, out| b.reset_with(&seeds, &options, out))?,
        };
        batched_info(py, &infos)
    }

    /// Steps every sub-env with `actions` (float32 or float64, (num_envs, action_dim)); returns
    /// `(obs, reward, terminated, truncated, info)` as new arrays, except that the observations
    /// go into `obs` and `obs` itself is returned when it is given (`copy=False`).
    #[pyo3(signature = (actions, obs=None))]
    fn step<'py>(&mut self, py: Python<'py>, actions: Bound<'py, PyAny>, obs: Option<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyTuple>> {
        let (n, m) = (self.num_envs, self.act_dim);
        let Self { batch, stage, obs_space, .. } = self;
        let batch = batch.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner);
        read_actions(&actions, n, m, &mut stage.actions)?;
        let acts = &stage.actions;
        let pixels = obs_space.dtype == DType::Uint8;
        let (obs, s) = match (obs, pixels) {
            (Some(out), _) => match obs_buffer(&out)? {
                ObsBuffer::F64(b) => (out, staged(py, batch, &mut stage.obs_f64, &b, |bt, o| bt.step(acts, o))?),
                ObsBuffer::U8(b) => (out, staged(py, batch, &mut stage.obs_u8, &b, |bt, o| bt.step(acts, o))?),
            },
            (None, false) => fresh(py, batch, &mut stage.obs_f64, &obs_space.shape, |bt, o| bt.step(acts, o))?,
            (None, true) => fresh(py, batch, &mut stage.obs_u8, &obs_space.shape, |bt, o| bt.step(acts, o))?,
        };
        let info = batched_info(py, &s.info)?;
        let reward = PyArray1::from_slice(py, &s.reward).into_any();
        let terminated = PyArray1::from_slice(py, &s.terminated).into_any();
        let truncated = PyArray1::from_slice(py, &s.truncated).into_any();
        PyTuple::new(py, [obs, reward, terminated, truncated, info.into_any()])
    }

    /// An RGB frame (H, W, 3) uint8 of every sub-env, as a list.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let batch = self.batch_mut();
        let frames = py.detach(|| batch.render()).map_err(|e| match e {
            BatchError::Env { index, source } => {
                let err = env_err(source);
                Python::attach(|py| RenderUnavailableError::new_err(format!("sub-env {index}: {}", err.value(py))))
            }
            other => batch_err(other),
        })?;
        let arrays = frames
            .into_iter()
            .map(|img| {
                let (h, w) = (img.height, img.width);
                PyArray1::from_vec(py, img.rgb).reshape([h, w, 3])
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, arrays)
    }

    /// The (qpos, qvel) of every sub-env, as two lists of arrays.
    fn states<'py>(&mut self, py: Python<'py>) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyList>)> {
        let batch = self.batch_mut();
        let states = py.detach(|| batch.states()).map_err(batch_err)?;
        let qpos = PyList::new(py, states.iter().map(|s| PyArray1::from_slice(py, &s.qpos)))?;
        let qvel = PyList::new(py, states.iter().map(|s| PyArray1::from_slice(py, &s.qvel)))?;
        Ok((qpos, qvel))
    }

    /// Sets the state of sub-env `index`; returns its new observation.
    fn set_state<'py>(
        &mut self,
        py: Python<'py>,
        index: usize,
        qpos: PyReadonlyArrayDyn<'py, f64>,
        qvel: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let state = State { qpos: vec_f64(&qpos, "qpos")?, qvel: vec_f64(&qvel, "qvel")? };
        let batch = self.batch.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner);
        let obs = py.detach(|| batch.set_state(index, state)).map_err(batch_err)?;
        obs_array(py, obs, &self.obs_space)
    }
}

/// The registered ids, in the registry's order.
#[pyfunction]
fn ids() -> Vec<&'static str> {
    nspg_envs::ids()
}

/// Registration facts of `env_id`: dict with max_episode_steps, reward_threshold, ref_scores, description.
#[pyfunction]
fn registration<'py>(py: Python<'py>, env_id: &str) -> PyResult<Bound<'py, PyDict>> {
    let r = nspg_envs::registration(env_id).map_err(env_err)?;
    let d = PyDict::new(py);
    d.set_item("id", &r.id)?;
    d.set_item("max_episode_steps", r.max_episode_steps)?;
    d.set_item("reward_threshold", r.reward_threshold)?;
    d.set_item("ref_scores", r.ref_scores)?;
    d.set_item("description", &r.description)?;
    Ok(d)
}

/// D4RL's normalised score of a return (None for ids without reference scores).
#[pyfunction]
fn normalized_score(env_id: &str, episode_return: f64) -> PyResult<Option<f64>> {
    nspg_envs::normalized_score(env_id, episode_return).map_err(env_err)
}

/// Maps a dataset error to FileNotFoundError / OSError / ValueError.
fn dataset_err(e: nspg_datasets::DatasetError) -> PyErr {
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
fn read_arrays<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    use nspg_datasets::Array;
    use numpy::ToPyArray;
    let arrays = py.detach(|| nspg_datasets::Dataset::open_all(&path)).map_err(dataset_err)?.arrays;
    let d = PyDict::new(py);
    for (k, a) in arrays {
        let obj = match a {
            Array::F64(x) => x.to_pyarray(py).into_any(),
            Array::F32(x) => x.to_pyarray(py).into_any(),
            Array::Bool(x) => x.to_pyarray(py).into_any(),
            Array::I64(x) => x.to_pyarray(py).into_any(),
            Array::U8(x) => x.to_pyarray(py).into_any(),
        };
        d.set_item(k, obj)?;
    }
    Ok(d)
}

/// `d4rl.qlearning_dataset` of a dataset file (`.npz` or D4RL HDF5): observations, actions,
/// next_observations, rewards (float32) and terminals, plus nspg's `episode_ends` (bool).
#[pyfunction]
fn qlearning_dataset<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let t = py.detach(|| nspg_datasets::Dataset::open(&path).and_then(|d| d.qlearning())).map_err(dataset_err)?;
    transitions_dict(py, t)
}

/// The Python dict of a qlearning dataset.
fn transitions_dict<'py>(py: Python<'py>, t: nspg_datasets::d4rl::Transitions) -> PyResult<Bound<'py, PyDict>> {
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
fn qlearning_arrays<'py>(py: Python<'py>, arrays: Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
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
fn get_dataset<'py>(py: Python<'py>, env_id: &str, path: Option<std::path::PathBuf>) -> PyResult<Bound<'py, PyDict>> {
    let arrays = py.detach(|| nspg_datasets::d4rl::get_dataset(env_id, path.as_deref())).map_err(dataset_err)?;
    arrays_to_dict(py, arrays)
}

/// A dict of NumPy arrays from the suite's arrays.
fn arrays_to_dict<'py>(py: Python<'py>, arrays: BTreeMap<String, nspg_datasets::Array>) -> PyResult<Bound<'py, PyDict>> {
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
fn dataset_info(py: Python<'_>, path: std::path::PathBuf, format: Option<&str>) -> PyResult<String> {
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
/// singletask relabelling of `task` (a singletask env id) adding `rewards` and `masks`.
#[pyfunction]
#[pyo3(signature = (path, ob_kind, compact_dataset=false, add_info=false, task=None))]
fn ogbench_load<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    ob_kind: &str,
    compact_dataset: bool,
    add_info: bool,
    task: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    use nspg_datasets::ogbench::{LoadOptions, ObsKind, load, relabel};
    let expect = match ob_kind {
        "pixels" => ObsKind::Pixels,
        "states" => ObsKind::State,
        other => return Err(PyValueError::new_err(format!("ob_kind '{other}': expected 'pixels' or 'states'"))),
    };
    let goal = task.as_deref().map(nspg_envs::manipulation::singletask_goal).transpose().map_err(env_err)?;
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

/// The compiled module `nspg._core`.
/// Panics with `message` (with the GIL released when `released`): the test that a Rust panic
/// anywhere under a call surfaces as Python's `PanicException` and leaves the interpreter running.
#[pyfunction]
#[pyo3(signature = (message, released=false))]
fn _panic_for_tests(py: Python<'_>, message: &str, released: bool) {
    if released {
        py.detach(|| panic!("{message}"));
    }
    panic!("{message}");
}

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("RenderUnavailableError", m.py().get_type::<RenderUnavailableError>())?;
    m.add_class::<RustEnv>()?;
    m.add_class::<RustBatch>()?;
    m.add_function(wrap_pyfunction!(ids, m)?)?;
    m.add_function(wrap_pyfunction!(registration, m)?)?;
    m.add_function(wrap_pyfunction!(normalized_score, m)?)?;
    m.add_function(wrap_pyfunction!(read_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(qlearning_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(qlearning_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(get_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(dataset_info, m)?)?;
    m.add_function(wrap_pyfunction!(ogbench_load, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    Ok(())
}
