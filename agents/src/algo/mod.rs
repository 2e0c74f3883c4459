//! The algorithms, all behind one interface ([`Agent`]): the diffusion agent shared by NSAC, DAC
//! and BC (`agent`), NSAC's noisy-space policy gradient (`nsac`), DAC's critic gradient at the
//! noisy latent (`dac`); the yardsticks of FQL's repository, ReBRAC (`rebrac`), IQL (`iql`) and
//! FQL (`fql`), on their shared networks and rules (`baseline`); and SAC, the online learner of
//! the behaviour policies (`sac`; its loop is [`crate::online`]).
//!
//! Training, evaluation, checkpoints, sweeps and the report use only [`Agent`] and [`build`], so
//! an algorithm is one file with its config section and its update.

pub mod agent;
pub mod baseline;
pub mod dac;
pub mod fql;
pub mod iql;
pub mod nsac;
pub mod rebrac;
pub mod sac;

use std::collections::BTreeMap;

use tch::{Device, Tensor};

pub use agent::{AgentConfig, AgentError, Algo, Batch, DiffusionAgent, Metrics};

use crate::eval::policy::Policy;

/// What every offline algorithm is to the training loop, the evaluation, checkpoints and the
/// report: an update on a batch that returns its metrics, an action choice (the [`Policy`]
/// supertrait: each algorithm's own evaluation rule), and its whole training state as named
/// tensors plus scalars, so that a resumed run continues exactly.
pub trait Agent: Policy {
    /// The run's agent settings (its `[agent]` table, `algo` included).
    fn config(&self) -> &AgentConfig;
    /// Updates done so far.
    fn steps_done(&self) -> i64;
    /// One update on `b`. Metrics (`losses/…`, `stats/…`) are computed and read from the device
    /// only when `report`; the training itself is the same either way.
    fn update_reporting(&mut self, b: &Batch, report: bool) -> Result<Metrics, AgentError>;
    /// Every tensor of the training state by name (networks, targets, optimiser moments).
    fn named_tensors(&self) -> Vec<(String, Tensor)>;
    /// The scalar training state that goes beside the tensors (`step`, `seed`, `obs_shape`,
    /// `act_dim`, `frame_stack`, optimiser counters).
    fn scalars(&self) -> serde_json::Value;
    /// Restores what [`Agent::named_tensors`] and [`Agent::scalars`] wrote.
    fn load(&mut self, tensors: &BTreeMap<String, Tensor>, scalars: &serde_json::Value) -> Result<(), AgentError>;
    /// Sets the number of frames stacked on the channel axis when acting in an env.
    fn set_frame_stack(&mut self, frames: usize);
}

/// Builds the agent `cfg.algo` names for observations of `obs_shape` (`[ds]` or `[H, W, C]`) and
/// actions of `act_dim` on `device`.
pub fn build(cfg: AgentConfig, obs_shape: &[i64], act_dim: i64, device: Device, seed: u64) -> Result<Box<dyn Agent>, AgentError> {
    Ok(match cfg.algo {
        Algo::Nsac | Algo::Dac | Algo::Bc => Box::new(DiffusionAgent::with_obs_shape(cfg, obs_shape, act_dim, device, seed)?),
        Algo::Rebrac => Box::new(rebrac::Rebrac::new(cfg, obs_shape, act_dim, device, seed)?),
        Algo::Iql => Box::new(iql::Iql::new(cfg, obs_shape, act_dim, device, seed)?),
        Algo::Fql => Box::new(fql::Fql::new(cfg, obs_shape, act_dim, device, seed)?),
    })
}

impl Agent for DiffusionAgent {
    fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    fn steps_done(&self) -> i64 {
        self.step
    }

    fn update_reporting(&mut self, b: &Batch, report: bool) -> Result<Metrics, AgentError> {
        DiffusionAgent::update_reporting(self, b, report)
    }

    fn named_tensors(&self) -> Vec<(String, Tensor)> {
        DiffusionAgent::named_tensors(self)
    }

    fn scalars(&self) -> serde_json::Value {
        DiffusionAgent::scalars(self)
    }

    fn load(&mut self, tensors: &BTreeMap<String, Tensor>, scalars: &serde_json::Value) -> Result<(), AgentError> {
        DiffusionAgent::load(self, tensors, scalars)
    }

    fn set_frame_stack(&mut self, frames: usize) {
        self.frame_stack = frames;
    }
}
