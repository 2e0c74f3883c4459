//! Offline transition datasets in memory: loading (D4RL HDF5, or D4RL/OGBench key names in `.npz`), validation
//! against the env, action clipping, reward scaling, and the epoch sampler of the trainer.

pub mod pixels;

use std::path::Path;

use std::collections::BTreeMap;

use nspg_datasets::Array;
use nspg_envs::Rng;
use tch::{Device, Kind, Tensor};

use crate::algo::agent::Batch;

/// A dataset problem (missing keys, inconsistent lengths, dimension mismatches).
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The file could not be read.
    #[error(transparent)]
    File(#[from] nspg_datasets::DatasetError),
    /// The arrays are inconsistent or do not fit the task.
    #[error("{path}: {message}")]
    Invalid {
        /// The dataset file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// How rewards are rescaled before training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardTune {
    /// Unchanged.
    None,
    /// r · 1000 / (max trajectory return − min trajectory return) (IQL/DAC locomotion).
    IqlLocomotion,
    /// r − 1 (IQL AntMaze).
    IqlAntmaze,
}

pub use nspg_datasets::d4rl::Transitions;

fn invalid(path: &Path, message: impl Into<String>) -> DataError {
    DataError::Invalid { path: path.display().to_string(), message: message.into() }
}

/// Loads a dataset file (D4RL HDF5 or `.npz`, told apart by signature) with `observations`,
/// `actions`, `rewards`, `terminals` and either `next_observations` or consecutive rows.
pub fn load(path: &Path) -> Result<Transitions, DataError> {
    from_arrays(path, &nspg_datasets::Dataset::open(path)?.arrays)
}

/// The transitions of D4RL-named arrays (`path` names them in errors). With
/// `next_observations`, every row is a transition; without it, `d4rl.qlearning_dataset`'s
/// rule applies: row i pairs with row i + 1, rows with `timeouts` set are dropped (the
/// transition would cross into the next episode), and so is the last row:
///
/// ```text
/// row:        0    1    2(T)  3    4(t/o) 5    6(last)
/// kept:       0→1  1→2  2→3*  3→4  -      5→6  -        (* terminal: next is masked)
/// ```
///
/// Actions are then clipped to ±(1 − 1e-5), as every reference does before training.
pub fn from_arrays(path: &Path, f: &BTreeMap<String, Array>) -> Result<Transitions, DataError> {
    if let Some(Array::U8(o)) = f.get("observations")
        && o.ndim() >= 3
    {
        return Err(invalid(
            path,
            format!(
                "'observations' holds uint8 frames of shape {:?}, not state vectors: train a pixel agent (agent.encoder = \"impala_small\")",
                o.shape()
            ),
        ));
    }
    let mut data = nspg_datasets::d4rl::qlearning(path, f)?;
    data.clip_actions(1e-5);
    Ok(data)
}

/// Checks the dimensions against a task's spaces.
pub fn check_dims(data: &Transitions, path: &Path, obs_dim: usize, act_dim: usize, task: &str) -> Result<(), DataError> {
    if data.obs_dim != obs_dim || data.act_dim != act_dim {
        return Err(invalid(
            path,
            format!(
                "dataset has obs dim {} and action dim {}, but {task} has obs dim {obs_dim} and action dim {act_dim}",
                data.obs_dim, data.act_dim
            ),
        ));
    }
    Ok(())
}

/// Applies a reward rescaling; returns the factor or offset used, for the run record.
pub fn tune_rewards(data: &mut Transitions, mode: RewardTune) -> f64 {
    let rets = data.trajectory_returns();
    tune_reward_column(&mut data.rewards, &rets, mode)
}

/// [`tune_rewards`] on a reward column with its trajectories' returns `returns`.
pub fn tune_reward_column(rewards: &mut [f32], returns: &[f64], mode: RewardTune) -> f64 {
    match mode {
        RewardTune::None => 1.0,
        RewardTune::IqlLocomotion => {
            let (lo, hi) = returns.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &r| (l.min(r), h.max(r)));
            let span = hi - lo;
            let scale = if span > 1e-8 { 1000.0 / span } else { 1.0 };
            rewards.iter_mut().for_each(|r| *r = (f64::from(*r) * scale) as f32);
            scale
        }
        RewardTune::IqlAntmaze => {
            rewards.iter_mut().for_each(|r| *r -= 1.0);
            -1.0
        }
    }
}

/// The dataset as device tensors.
#[derive(Debug)]
pub struct DeviceData {
    obs: Tensor,
    actions: Tensor,
    rewards: Tensor,
    next_obs: Tensor,
    masks: Tensor,
    next_actions: Option<Tensor>,
}

impl DeviceData {
    /// Moves the arrays of `data` to `device` as tensors.
    pub fn new(data: &Transitions, device: Device) -> Self {
        let n = data.len() as i64;
        let t2 = |v: &[f32], d: usize| Tensor::from_slice(v).view([n, d as i64]).to_device(device);
        let masks: Vec<f32> = data.terminals.iter().map(|&t| if t { 0.0 } else { 1.0 }).collect();
        DeviceData {
            obs: t2(&data.observations, data.obs_dim),
            actions: t2(&data.actions, data.act_dim),
            rewards: Tensor::from_slice(&data.rewards).to_device(device),
            next_obs: t2(&data.next_observations, data.obs_dim),
            masks: Tensor::from_slice(&masks).to_device(device),
            next_actions: None,
        }
    }

    /// The same arrays, and batches that carry the dataset's next actions
    /// (`actions[min(i + 1, N − 1)]`, FQL's `Dataset` next action, trajectory ends included; for
    /// ReBRAC's critic penalty): a shifted copy of the actions, made only when asked.
    pub fn with_next_actions(mut self, data: &Transitions) -> Self {
        let (n, d) = (data.len(), data.act_dim);
        let next: Vec<f32> = (0..n)
            .flat_map(|i| {
                let j = (i + 1).min(n.saturating_sub(1));
                data.actions[j * d..(j + 1) * d].iter().copied()
            })
            .collect();
        self.next_actions = Some(Tensor::from_slice(&next).view([n as i64, d as i64]).to_device(self.actions.device()));
        self
    }

    /// Gathers the rows `idx` into a batch.
    pub fn batch(&self, idx: &[i64]) -> Batch {
        let i = crate::nn::to_device_async(&Tensor::from_slice(idx), self.obs.device());
        Batch {
            obs: self.obs.index_select(0, &i),
            actions: self.actions.index_select(0, &i),
            rewards: self.rewards.index_select(0, &i),
            next_obs: self.next_obs.index_select(0, &i),
            masks: self.masks.index_select(0, &i),
            next_actions: self.next_actions.as_ref().map(|a| a.index_select(0, &i)),
        }
    }
}

/// Passes over shuffled permutations of the dataset (DAC's "scanning"), reshuffled each epoch.
/// Its state is (the generator at the start of the epoch, the position), so it can be checkpointed.
#[derive(Debug, Clone)]
pub struct EpochSampler {
    n: usize,
    epoch_rng: Rng,
    rng: Rng,
    perm: Vec<i64>,
    pos: usize,
}

impl EpochSampler {
    /// A sampler over `n` rows.
    pub fn new(n: usize, seed: u64) -> Self {
        let rng = Rng::seed_from_u64(seed ^ 0xDA7A);
        let mut s = Self { n, epoch_rng: rng.clone(), rng, perm: vec![], pos: 0 };
        s.reshuffle();
        s
    }

    fn reshuffle(&mut self) {
        self.epoch_rng = self.rng.clone();
        self.perm = (0..self.n as i64).collect();
        for i in (1..self.n).rev() {
            let j = (self.rng.next_u64() % (i as u64 + 1)) as usize;
            self.perm.swap(i, j);
        }
        self.pos = 0;
    }

    /// The next `b` row indices.
    pub fn next_batch(&mut self, b: usize) -> Vec<i64> {
        let mut out = Vec::with_capacity(b);
        while out.len() < b {
            if self.pos >= self.n {
                self.reshuffle();
            }
            let take = (b - out.len()).min(self.n - self.pos);
            out.extend_from_slice(&self.perm[self.pos..self.pos + take]);
            self.pos += take;
        }
        out
    }

    /// (epoch generator state, spare normal, position) for checkpoints.
    pub fn state(&self) -> serde_json::Value {
        let (s, spare) = self.epoch_rng.state();
        serde_json::json!({"rng": s.iter().map(|x| x.to_string()).collect::<Vec<_>>(), "spare": spare.map(|x| x.to_string()), "pos": self.pos})
    }

    /// Restores a state written by [`EpochSampler::state`].
    pub fn restore(&mut self, v: &serde_json::Value) -> Option<()> {
        let words: Vec<u64> = v.get("rng")?.as_array()?.iter().filter_map(|x| x.as_str()?.parse().ok()).collect();
        let s: [u64; 4] = words.try_into().ok()?;
        let spare = v.get("spare").and_then(|x| x.as_str()).and_then(|x| x.parse().ok());
        self.rng = Rng::from_state(s, spare);
        self.reshuffle();
        self.pos = usize::try_from(v.get("pos")?.as_u64()?).ok()?.min(self.n);
        Some(())
    }
}

/// Makes a one-step bandit dataset: states of dimension `obs_dim` (zeros), actions `actions`
/// (n × act_dim), rewards `rewards`, every transition terminal.
pub fn bandit(obs_dim: usize, act_dim: usize, actions: Vec<f32>, rewards: Vec<f32>) -> Transitions {
    let n = rewards.len();
    Transitions {
        obs_dim,
        act_dim,
        observations: vec![0.0; n * obs_dim],
        actions,
        rewards,
        next_observations: vec![0.0; n * obs_dim],
        terminals: vec![true; n],
        episode_ends: vec![true; n],
    }
}

/// A float tensor (1, d) from a state slice.
pub fn obs_tensor(rows: &[Vec<f64>], device: Device) -> Tensor {
    let d = rows.first().map_or(0, Vec::len) as i64;
    let flat: Vec<f32> = rows.iter().flatten().map(|&x| x as f32).collect();
    Tensor::from_slice(&flat).view([rows.len() as i64, d]).to_device(device).to_kind(Kind::Float)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampler_covers_each_epoch_and_restores() {
        let mut s = EpochSampler::new(10, 3);
        let mut seen: Vec<i64> = s.next_batch(10);
        seen.sort_unstable();
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        let _ = s.next_batch(3);
        let state = s.state();
        let ahead: Vec<i64> = s.clone().next_batch(12);
        let mut r = EpochSampler::new(10, 999);
        r.restore(&state).expect("restore");
        assert_eq!(r.next_batch(12), ahead);
    }

    #[test]
    fn iql_locomotion_scales_by_return_span() {
        let mut d = bandit(1, 1, vec![0.0; 4], vec![1.0, 2.0, 3.0, 6.0]);
        let scale = tune_rewards(&mut d, RewardTune::IqlLocomotion);
        assert!((scale - 200.0).abs() < 1e-9);
        assert_eq!(d.rewards, vec![200.0, 400.0, 600.0, 1200.0]);
    }
}
