//! `RustEnv`: one Rust environment behind the Python `nspg.envs.NspgEnv`.

use std::sync::Mutex;

use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use nspg_envs::{BoxSpace, Env, ResetOptions, State};

use crate::convert::*;

/// One Rust environment (`nspg_envs::make_with_limit(id, kwargs, time_limit=False)`).
#[pyclass(module = "nspg._core")]
pub(crate) struct RustEnv {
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

    /// OGBench's `task_infos` as JSON text (a list; empty for envs without evaluation tasks).
    fn task_infos(&mut self) -> PyResult<String> {
        serde_json::to_string(&self.env_mut().task_infos()).map_err(|e| PyValueError::new_err(e.to_string()))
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
