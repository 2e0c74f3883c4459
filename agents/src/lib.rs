//! nspg-agents: the NSAC diffusion-policy agent with DAC and BC baselines (tch), its training and
//! evaluation, SAC behaviour policies and dataset generation, and the `nspg` commands.
//!
//! Layout: `algo` (the agent, NSAC, DAC), `nn` (networks, diffusion, optimiser), `data` (offline
//! transitions and batches), `eval` (the protocol and the [`eval::policy::Policy`] trait), `config`
//! and `train` (a run), `checkpoint` (save/load, policies for acting), `behaviour` (SAC, dataset
//! generation), `toy` (the paper's toy), `cmd` (one file per command; the binary only parses).

pub mod algo;
pub mod behaviour;
pub mod checkpoint;
pub mod cmd;
pub mod config;
pub mod data;
pub mod eval;
pub mod nn;
pub mod plot;
pub mod python;
pub mod report;
pub mod sweep;
pub mod toy;
pub mod train;
