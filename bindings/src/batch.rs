//! `RustBatch`: N Rust environments of one id on worker threads (the native vector env behind
//! `nspg.vector.NspgVectorEnv`), writing observations into Rust-owned buffers.

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use nspg_envs::vector::{VectorEnv, VectorError};
use nspg_envs::{BoxSpace, DType, ResetOptions, State};

use crate::RenderUnavailableError;
use crate::convert::*;

/// N Rust environments of one id stepped on worker threads, NEXT_STEP autoreset, own time limit.
#[pyclass(module = "nspg._core")]
pub(crate) struct RustBatch {
    batch: Mutex<VectorEnv>,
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
    fn batch_mut(&mut self) -> &mut VectorEnv {
        self.batch.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// Runs `op` on `batch` with the GIL released, writing observations into Rust's `stage`, then
/// copies them into the NumPy array `out` with the GIL held. `out`'s size is checked first, so a
/// wrong buffer moves nothing.
fn staged<'py, T, R>(
    py: Python<'py>,
    batch: &mut VectorEnv,
    stage: &mut Vec<T>,
    out: &Bound<'py, PyArrayDyn<T>>,
    op: impl FnOnce(&mut VectorEnv, &mut [T]) -> Result<R, VectorError> + Send,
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
    batch: &mut VectorEnv,
    stage: &mut Vec<T>,
    shape: &[usize],
    op: impl FnOnce(&mut VectorEnv, &mut [T]) -> Result<R, VectorError> + Send,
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
pub(crate) fn read_actions(actions: &Bound<'_, PyAny>, n: usize, m: usize, out: &mut Vec<f64>) -> PyResult<()> {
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

/// `num_envs` copies of `env_id` (keyword arguments as JSON; `max_episode_steps`, None for no
/// limit, truncates inside) for a vector env: a bad argument is a `ValueError` (the outer
/// result), a failed make the vector env's error for sub-env 0 (the inner one).
pub(crate) fn make_envs(
    env_id: &str,
    num_envs: usize,
    kwargs_json: &str,
    max_episode_steps: Option<usize>,
) -> PyResult<Result<Vec<Box<dyn nspg_envs::Env>>, VectorError>> {
    if num_envs == 0 {
        return Err(PyValueError::new_err("num_envs must be at least 1"));
    }
    let mut kwargs = parse_kwargs(kwargs_json)?;
    let limit = max_episode_steps.is_some();
    if let (Some(m), serde_json::Value::Object(map)) = (max_episode_steps, &mut kwargs) {
        map.insert("max_episode_steps".into(), m.into());
    }
    Ok((0..num_envs)
        .map(|_| nspg_envs::make_with_limit(env_id, &kwargs, limit))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|source| VectorError::Env { index: 0, source }))
}

/// The number of worker threads for `n` envs: `min(n, available cores)`, or `threads` if given.
pub(crate) fn thread_count(n: usize, threads: Option<usize>) -> usize {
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
        let batch = py
            .detach(|| make_envs(env_id, num_envs, kwargs_json, max_episode_steps))?
            .and_then(|envs| VectorEnv::new(envs, thread_count(num_envs, num_threads)))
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
            VectorError::Env { index, source } => {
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
