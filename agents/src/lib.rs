//! nspg-agents: offline RL agents for nspg and the library side of the `nspg` command line.
//!
//! The binary (`src/bin/nspg.rs`) only parses arguments; every command is a function here.

pub mod bench;
pub mod python;
pub mod quickstart;
pub mod render;
pub mod rollout;
