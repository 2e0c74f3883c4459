//! nspg-agents: the NSAC diffusion-policy agent with DAC and BC baselines (tch), its training and
//! evaluation, SAC for behaviour policies, dataset generation, and the library side of the `nspg`
//! command line.
//!
//! The binary (`src/bin/nspg.rs`) only parses arguments; every command is a function here.

pub mod agent;
pub mod bench;
pub mod dac;
pub mod data;
pub mod diffusion;
pub mod eval;
pub mod generate;
pub mod nets;
pub mod nsac;
pub mod optim;
pub mod plot;
pub mod policy;
pub mod python;
pub mod quickstart;
pub mod render;
pub mod rollout;
pub mod sac;
pub mod toy;
pub mod train;
