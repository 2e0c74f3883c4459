//! The evaluation protocol of the paper: E episodes of the task env, actions from
//! `DiffusionAgent::act` (N_a candidates, argmax of the ensemble-mean target Q, clipped to
//! [-1, 1]), D4RL-normalised score where the task has reference scores, else the mean return.

pub mod policy;

use nspg_envs::{Env, VectorEnv, make, normalized_score};
use tch::Device;

use crate::algo::agent::DiffusionAgent;
use crate::data::obs_tensor;
use policy::Policy;

/// The outcome of one evaluation.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EvalResult {
    /// Mean undiscounted return.
    pub mean_return: f64,
    /// D4RL normalised score (×100) if the task has reference scores.
    pub normalized_score: Option<f64>,
    /// Mean episode length.
    pub mean_length: f64,
}

impl EvalResult {
    /// The number reported as "score": the normalised score if any, else the mean return.
    pub fn score(&self) -> f64 {
        self.normalized_score.unwrap_or(self.mean_return)
    }
}

/// Runs `episodes` episodes of `task` in lockstep (one batched action selection per step), with
/// reset seeds `seed, seed + 1, …`.
pub fn evaluate(agent: &DiffusionAgent, task: &str, episodes: usize, seed: u64, device: Device) -> anyhow::Result<EvalResult> {
    let envs: Vec<Box<dyn Env>> = (0..episodes).map(|_| make(task, &serde_json::Value::Null)).collect::<Result<_, _>>()?;
    let mut r = evaluate_envs(agent, envs, seed, device)?;
    r.normalized_score = normalized_score(task, r.mean_return)?;
    Ok(r)
}

/// One episode in each of `envs` (reset seeds `seed, seed + 1, …`) in lockstep with any
/// [`Policy`], stepped by the native vector env (finished episodes stay finished); observations
/// go to `device`. The score is the mean return (no task known here).
pub fn evaluate_envs(agent: &dyn Policy, envs: Vec<Box<dyn Env>>, seed: u64, device: Device) -> anyhow::Result<EvalResult> {
    let episodes = envs.len();
    anyhow::ensure!(episodes > 0, "no evaluation episodes");
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let mut venv = VectorEnv::new(envs, threads)?;
    let (d, a_dim) = (venv.obs_dim(), venv.act_dim());
    let mut obs = vec![0.0f64; episodes * d];
    let seeds: Vec<Option<u64>> = (0..episodes as u64).map(|i| Some(seed + i)).collect();
    venv.reset(&seeds, &mut obs)?;
    let mut alive: Vec<bool> = vec![true; episodes];
    let mut returns = vec![0.0; episodes];
    let mut lengths = vec![0usize; episodes];
    let mut actions = vec![0.0f64; episodes * a_dim];
    while alive.iter().any(|&a| a) {
        let idx: Vec<usize> = (0..episodes).filter(|&i| alive[i]).collect();
        let rows: Vec<Vec<f64>> = idx.iter().map(|&i| obs[i * d..(i + 1) * d].to_vec()).collect();
        let chosen = agent.act(&obs_tensor(&rows, device)).to_device(Device::Cpu);
        let chosen: Vec<f32> = Vec::try_from(chosen.view([-1]))?;
        for (j, &i) in idx.iter().enumerate() {
            for (dst, &x) in actions[i * a_dim..(i + 1) * a_dim].iter_mut().zip(&chosen[j * a_dim..(j + 1) * a_dim]) {
                *dst = f64::from(x);
            }
        }
        let s = venv.step_active(&actions, &alive, &mut obs)?;
        for &i in &idx {
            returns[i] += s.reward[i];
            lengths[i] += 1;
            if s.terminated[i] || s.truncated[i] {
                alive[i] = false;
            }
        }
    }
    let mean_return = returns.iter().sum::<f64>() / episodes as f64;
    Ok(EvalResult { mean_return, normalized_score: None, mean_length: lengths.iter().sum::<usize>() as f64 / episodes as f64 })
}
