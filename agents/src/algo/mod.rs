//! The algorithms: the diffusion agent shared by NSAC, DAC and BC (`agent`), NSAC's noisy-space
//! policy gradient (`nsac`), DAC's critic gradient at the noisy latent (`dac`), and SAC, the
//! online learner of the behaviour policies (`sac`; its loop is [`crate::online`]).

pub mod agent;
pub mod dac;
pub mod nsac;
pub mod sac;

pub use agent::{AgentConfig, Algo, Batch, DiffusionAgent, Metrics};
