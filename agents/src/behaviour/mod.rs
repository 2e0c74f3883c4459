//! Behaviour policies and the datasets they make: SAC trained online (`sac`) and `nspg dataset
//! generate` (`generate`: random, SAC or trained-agent actions in D4RL's layout), and
//! [`load_any`], which loads whichever kind of policy a path holds; D4RL's AntMaze datasets through
//! a maze navigator (`antmaze`); the committed snapshots compiled in (`builtin`).

pub mod antmaze;
pub mod builtin;
pub mod generate;
pub mod sac;

use std::path::Path;

use crate::checkpoint::load_policy;
use crate::eval::policy::Policy;
use sac::SacPolicy;

/// Loads a policy from `path`: a SAC snapshot (`sac.json` + `actor.ot`), or a `nspg train` run
/// or checkpoint directory.
pub fn load_any(path: &Path) -> anyhow::Result<Box<dyn Policy>> {
    load_any_with(path, true)
}

/// As [`load_any`]; a SAC snapshot acts with tanh(mean) unless `stochastic` (evaluation's
/// convention; a behaviour policy samples).
pub fn load_any_with(path: &Path, stochastic: bool) -> anyhow::Result<Box<dyn Policy>> {
    if SacPolicy::is_sac_policy(path) || path.join("sac.json").is_file() {
        let mut p = SacPolicy::load(path)?;
        p.stochastic = stochastic;
        Ok(Box::new(p))
    } else if path.join("tensors.ot").is_file() || path.join("checkpoints").is_dir() {
        Ok(Box::new(load_policy(path)?))
    } else {
        anyhow::bail!(
            "{}: {}not a policy: not a SAC snapshot (sac.json + actor.ot), not a checkpoint (tensors.ot) nor a run directory (checkpoints/)",
            path.display(),
            if path.exists() { "" } else { "does not exist, so " }
        )
    }
}
