//! The offline algorithms: the diffusion agent shared by NSAC, DAC and BC (`agent`), NSAC's
//! noisy-space policy gradient (`nsac`) and DAC's critic gradient at the noisy latent (`dac`).

pub mod agent;
pub mod dac;
pub mod nsac;

pub use agent::{AgentConfig, Algo, Batch, DiffusionAgent, Metrics};
