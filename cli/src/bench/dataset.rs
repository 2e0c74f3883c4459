//! `nspg bench dataset`: dataset generation steps/s (random actions, collect + HDF5 write) beside
//! Gymnasium + h5py doing the same collection and write, in the same run.

use nspg_behaviour::generate::{GenerateConfig, generate};
use serde::Serialize;

use crate::table::Table;

/// The Python reference of `nspg bench dataset` (Gymnasium + h5py doing the same collection).
const PY_DATASET_SCRIPT: &str = include_str!("dataset_python.py");

/// One row of `nspg bench dataset`.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetBenchRow {
    /// The nspg env id (a D4RL id, or a v5 id).
    pub env: String,
    /// The Gymnasium id the Python side runs (same dynamics).
    pub reference_env: String,
    /// Steps collected.
    pub steps: usize,
    /// nspg: collect + write, steps per second (best of the repeats).
    pub nspg_steps_per_s: f64,
    /// Gymnasium + h5py: the same work, steps per second (best of the repeats), if it ran.
    pub python_steps_per_s: Option<f64>,
}

/// Times `nspg dataset generate` (random actions, HDF5) against Gymnasium + h5py doing the same
/// collection and write, in the same run; `envs` pairs an nspg id with its Gymnasium twin.
pub fn bench_dataset(envs: &[(&str, &str)], steps: usize, repeats: usize, with_python: bool) -> anyhow::Result<Vec<DatasetBenchRow>> {
    let dir = tempfile::tempdir()?;
    let mut rows = Vec::new();
    for &(id, reference) in envs {
        let out = dir.path().join(format!("{id}.hdf5"));
        let mut best = 0.0f64;
        for r in 0..repeats.max(1) {
            let t0 = std::time::Instant::now();
            generate(
                &GenerateConfig {
                    env: id.into(),
                    kwargs: serde_json::Value::Null,
                    steps: Some(steps),
                    seed: r as u64,
                    policy: None,
                    noise: None,
                    play: Default::default(),
                    out: out.clone(),
                },
                &mut |_| {},
            )?;
            best = best.max(steps as f64 / t0.elapsed().as_secs_f64());
        }
        let python = if with_python {
            let py_out = dir.path().join(format!("{id}-py.hdf5")).display().to_string();
            let args = [reference.to_string(), steps.to_string(), py_out];
            let mut best_py: Option<f64> = None;
            for _ in 0..repeats.max(1) {
                match crate::python::run_json_script(PY_DATASET_SCRIPT, &args, &[], "steps_per_s") {
                    Ok(v) => best_py = Some(best_py.map_or(v, |b: f64| b.max(v))),
                    Err(e) => {
                        eprintln!("Gymnasium + h5py reference failed: {e}");
                        break;
                    }
                }
            }
            best_py
        } else {
            None
        };
        rows.push(DatasetBenchRow {
            env: id.into(),
            reference_env: reference.into(),
            steps,
            nspg_steps_per_s: best,
            python_steps_per_s: python,
        });
    }
    Ok(rows)
}

/// The rows of `nspg bench dataset` as a Markdown table.
pub fn dataset_table(rows: &[DatasetBenchRow]) -> String {
    let mut t = Table::new(["env (reference)", "steps", "nspg steps/s", "Gymnasium + h5py steps/s", "nspg / Python"]);
    for r in rows {
        let (py, ratio) = match r.python_steps_per_s {
            Some(p) => (format!("{p:.0}"), format!("{:.2}×", r.nspg_steps_per_s / p)),
            None => ("n/a".into(), "n/a".into()),
        };
        t.row([format!("{} ({})", r.env, r.reference_env), r.steps.to_string(), format!("{:.0}", r.nspg_steps_per_s), py, ratio]);
    }
    t.markdown()
}
