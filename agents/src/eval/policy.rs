//! What acts in an env: a trained diffusion agent (NSAC/DAC/BC) or a SAC actor, behind one trait
//! used by evaluation, `nspg render --policy` and `nspg dataset generate --policy`.

use nspg_envs::Observation;
use std::path::Path;

use tch::Tensor;

use crate::algo::agent::DiffusionAgent;

/// A policy: a batch of observations (B, obs_dim) in, actions (B, act_dim) in [-1, 1] out.
pub trait Policy: std::fmt::Debug {
    /// The observation size it was trained on.
    fn obs_dim(&self) -> i64;
    /// The action size it produces.
    fn act_dim(&self) -> i64;
    /// Actions for a batch of observations (CPU tensors in, CPU tensors out).
    fn act(&self, obs: &Tensor) -> Tensor;
}

impl Policy for DiffusionAgent {
    fn obs_dim(&self) -> i64 {
        self.obs_dim
    }

    fn act_dim(&self) -> i64 {
        self.act_dim
    }

    /// The evaluation protocol's selection (candidates, argmax of the target Q).
    fn act(&self, obs: &Tensor) -> Tensor {
        DiffusionAgent::act(self, obs)
    }
}

/// Checks that `policy` fits an env with `obs_dim`/`act_dim`, naming both in the error.
pub fn check_dims(policy: &dyn Policy, path: &Path, env: &str, obs_dim: usize, act_dim: usize) -> anyhow::Result<()> {
    anyhow::ensure!(
        policy.obs_dim() as usize == obs_dim && policy.act_dim() as usize == act_dim,
        "--policy {} was trained with obs dim {} / action dim {}, but {env} has {obs_dim} / {act_dim}",
        path.display(),
        policy.obs_dim(),
        policy.act_dim()
    );
    Ok(())
}

/// The state vector of an observation: these policies act on state observations.
pub fn state_obs(obs: Observation) -> anyhow::Result<Vec<f64>> {
    obs.into_state().ok_or_else(|| {
        anyhow::anyhow!("this policy acts on state observations, but the env gives pixel observations (obs_type=\"pixels\")")
    })
}

/// The action of one observation as float64.
pub fn act_one(policy: &dyn Policy, obs: &[f64]) -> anyhow::Result<Vec<f64>> {
    let t = policy.act(&crate::data::obs_tensor(&[obs.to_vec()], tch::Device::Cpu));
    Ok(Vec::<f32>::try_from(t.to_device(tch::Device::Cpu).view([-1]))?.into_iter().map(f64::from).collect())
}
