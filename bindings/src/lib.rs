//! `nspg._core`: the compiled half of the `nspg` Python package.
//!
//! Thin pyo3 classes over `nspg_envs` (one env, a threaded batch) and `nspg_datasets`; the
//! Gymnasium classes live in Python (`python/nspg/`), because a pyo3 class cannot subclass
//! `gymnasium.Env`. The GIL is released while Rust steps, resets or renders. By concern:
//! `convert` (errors, info dicts, actions, observations, spaces), `env` (`RustEnv`), `batch`
//! (`RustBatch`, the vector env), `datasets` (the dataset functions); the registry functions and
//! the module are here.

mod async_batch;
mod batch;
mod convert;
mod datasets;
mod env;

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use batch::RustBatch;
use convert::env_err;
use datasets::*;
use env::RustEnv;

create_exception!(_core, RenderUnavailableError, PyRuntimeError, "Rendering is not available for this env or build.");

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

/// D4RL's normalised score of a return ×100, as D4RL's papers and `nspg eval` print it (100 =
/// expert; `env.get_normalized_score` and `d4rl.get_normalized_score` give the fraction); None
/// for ids without reference scores.
#[pyfunction]
fn normalized_score(env_id: &str, episode_return: f64) -> PyResult<Option<f64>> {
    nspg_envs::normalized_score(env_id, episode_return).map_err(env_err)
}

/// Tells the envs where the package ships OGBench's robot and button assets (`nspg/__init__.py`
/// calls it at import with `nspg/ogbench_assets` when the wheel carries them);
/// `$NSPG_OGBENCH_ASSETS` still wins.
#[pyfunction]
fn set_ogbench_assets(path: std::path::PathBuf) -> PyResult<()> {
    if !path.is_dir() {
        return Err(PyValueError::new_err(format!("{}: not a folder", path.display())));
    }
    nspg_envs::manipulation::scene::set_packaged_assets(path);
    Ok(())
}

/// Tells the envs where the package ships Gymnasium-Robotics' Adroit hand and pen files
/// (`nspg/__init__.py` calls it at import with `nspg/adroit_assets` when the wheel carries them);
/// `$NSPG_ADROIT_ASSETS` still wins.
#[pyfunction]
fn set_adroit_assets(path: std::path::PathBuf) -> PyResult<()> {
    if !path.is_dir() {
        return Err(PyValueError::new_err(format!("{}: not a folder", path.display())));
    }
    nspg_envs::adroit::set_packaged_assets(path);
    Ok(())
}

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
    m.add_class::<async_batch::RustAsyncBatch>()?;
    m.add_function(wrap_pyfunction!(ids, m)?)?;
    m.add_function(wrap_pyfunction!(registration, m)?)?;
    m.add_function(wrap_pyfunction!(normalized_score, m)?)?;
    m.add_function(wrap_pyfunction!(set_ogbench_assets, m)?)?;
    m.add_function(wrap_pyfunction!(set_adroit_assets, m)?)?;
    m.add_function(wrap_pyfunction!(read_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(qlearning_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(qlearning_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(get_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(dataset_info, m)?)?;
    m.add_function(wrap_pyfunction!(ogbench_load, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    Ok(())
}
