//! `RustAsyncBatch`: N Rust environments of one id stepped asynchronously, EnvPool's
//! `send`/`recv` (behind `nspg.vector.NspgVectorEnv` made with `batch_size`).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use nspg_envs::vector::{AsyncStep, AsyncVectorEnv};
use nspg_envs::{BoxSpace, DType, ResetOptions};

use crate::batch::{make_envs, read_actions, thread_count};
use crate::convert::*;

/// N Rust environments stepped by background workers; `send` actions for some env ids, `recv`
/// the first `batch_size` that finished.
#[pyclass(module = "nspg._core")]
pub(crate) struct RustAsyncBatch {
    batch: AsyncVectorEnv,
    obs_space: BoxSpace,
    /// Rust-owned buffers that the call fills while the GIL is released.
    actions: Vec<f64>,
    obs_f64: Vec<f64>,
    obs_u8: Vec<u8>,
}

/// Env ids from Python ints: each in `0..n` (a negative one is out of range as well).
fn env_ids(ids: &[i64], n: usize) -> PyResult<Vec<usize>> {
    ids.iter()
        .map(|&i| {
            usize::try_from(i)
                .ok()
                .filter(|&u| u < n)
                .ok_or_else(|| PyValueError::new_err(format!("env_ids: {i} is out of range (num_envs = {n})")))
        })
        .collect()
}

#[pymethods]
impl RustAsyncBatch {
    /// Builds `num_envs` copies of `env_id` returning `batch_size` envs per `recv`, stepped by
    /// `num_threads` background workers (None: min(num_envs, cores)).
    #[new]
    #[pyo3(signature = (env_id, num_envs, batch_size, kwargs_json, max_episode_steps=None, num_threads=None))]
    fn new(
        py: Python<'_>,
        env_id: &str,
        num_envs: usize,
        batch_size: usize,
        kwargs_json: &str,
        max_episode_steps: Option<usize>,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        if batch_size == 0 || batch_size > num_envs.max(1) {
            return Err(PyValueError::new_err(format!("batch_size must be in 1..=num_envs = {num_envs}, got {batch_size}")));
        }
        let batch = py
            .detach(|| make_envs(env_id, num_envs, kwargs_json, max_episode_steps))?
            .and_then(|envs| AsyncVectorEnv::new(envs, batch_size, thread_count(num_envs, num_threads)))
            .map_err(batch_err)?;
        let obs_space = batch.with_first(|e| e.observation_space().clone());
        Ok(Self { batch, obs_space, actions: Vec::new(), obs_f64: Vec::new(), obs_u8: Vec::new() })
    }

    /// The number of sub-envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.num_envs()
    }

    /// How many envs each `recv` returns.
    #[getter]
    fn batch_size(&self) -> usize {
        self.batch.batch_size()
    }

    /// The number of background worker threads.
    #[getter]
    fn num_threads(&self) -> usize {
        self.batch.num_threads()
    }

    /// How many envs were sent work that `recv` has not returned yet.
    #[getter]
    fn in_flight(&self) -> usize {
        self.batch.in_flight()
    }

    /// Seconds of simulated time per step.
    #[getter]
    fn dt(&self) -> f64 {
        self.batch.with_first(|e| e.dt())
    }

    /// The single-env spaces as dicts of low/high/shape/dtype.
    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.batch.with_first(|e| spaces_dict(py, e))
    }

    /// Resets the sub-envs `env_ids` (None: all) with `seeds` (one int-or-None per env reset);
    /// their observations come back through `recv`.
    #[pyo3(signature = (seeds, env_ids=None, task_id=None, render_goal=false))]
    fn async_reset(
        &mut self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        env_ids: Option<Vec<i64>>,
        task_id: Option<usize>,
        render_goal: bool,
    ) -> PyResult<()> {
        let n = self.batch.num_envs();
        let ids = match env_ids {
            Some(ids) => self::env_ids(&ids, n)?,
            None => (0..n).collect(),
        };
        let options = ResetOptions { task_id, render_goal };
        let batch = &mut self.batch;
        py.detach(|| batch.reset_envs(&ids, &seeds, &options)).map_err(batch_err)
    }

    /// Sends `actions` (float32 or float64, (len(env_ids), action_dim)) to the envs `env_ids`.
    fn send(&mut self, py: Python<'_>, actions: Bound<'_, PyAny>, env_ids: Vec<i64>) -> PyResult<()> {
        let ids = self::env_ids(&env_ids, self.batch.num_envs())?;
        read_actions(&actions, ids.len(), self.batch.act_dim(), &mut self.actions)?;
        let Self { batch, actions, .. } = self;
        py.detach(|| batch.send(actions, &ids)).map_err(batch_err)
    }

    /// Waits for the first `batch_size` envs to finish; returns `(obs, reward, terminated,
    /// truncated, info)` with `info["env_id"]` (int32) naming the env of each row.
    fn recv<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let m = self.batch.batch_size();
        let n = m * self.batch.obs_dim();
        let dims: Vec<usize> = std::iter::once(m).chain(self.obs_space.shape.iter().copied()).collect();
        let Self { batch, obs_f64, obs_u8, obs_space, .. } = self;
        let (obs, s): (Bound<'py, PyAny>, AsyncStep) = if obs_space.dtype == DType::Uint8 {
            obs_u8.resize(n, 0);
            let s = py.detach(|| batch.recv(obs_u8)).map_err(batch_err)?;
            (PyArray1::from_slice(py, obs_u8).reshape(dims)?.into_any(), s)
        } else {
            obs_f64.resize(n, 0.0);
            let s = py.detach(|| batch.recv(obs_f64)).map_err(batch_err)?;
            (PyArray1::from_slice(py, obs_f64).reshape(dims)?.into_any(), s)
        };
        let info = batched_info(py, &s.info)?;
        let ids: Vec<i32> = s.env_ids.iter().map(|&i| i32::try_from(i).unwrap_or(i32::MAX)).collect();
        info.set_item("env_id", PyArray1::from_slice(py, &ids))?;
        let reward = PyArray1::from_slice(py, &s.reward).into_any();
        let terminated = PyArray1::from_slice(py, &s.terminated).into_any();
        let truncated = PyArray1::from_slice(py, &s.truncated).into_any();
        PyTuple::new(py, [obs, reward, terminated, truncated, info.into_any()])
    }
}
