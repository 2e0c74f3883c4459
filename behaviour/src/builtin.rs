//! The committed behaviour policies (`behaviour/policies/*`, each made as its README says),
//! compiled into the binary so that the commands which need one work from any folder.

use std::path::Path;

/// A committed SAC snapshot: the files of its `--policy` folder.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    /// The folder name under `behaviour/policies/`.
    pub name: &'static str,
    /// `actor.ot`.
    actor: &'static [u8],
    /// `sac.json` (config, dimensions, training step and evaluation return).
    meta: &'static str,
}

/// The Hopper SAC snapshot behind the quickstart's medium dataset.
pub const HOPPER_MEDIUM: Builtin = Builtin {
    name: "hopper-sac-medium",
    actor: include_bytes!("../policies/hopper-sac-medium/actor.ot"),
    meta: include_str!("../policies/hopper-sac-medium/sac.json"),
};

/// The goal-reaching ant of the AntMaze datasets (SAC on `online-ant-xy-v0`).
pub const ANT_XY: Builtin =
    Builtin { name: "ant-xy", actor: include_bytes!("../policies/ant-xy/actor.ot"), meta: include_str!("../policies/ant-xy/sac.json") };

impl Builtin {
    /// Writes the snapshot into `dir` (made if missing), a `--policy` folder, and returns its
    /// recorded (training step, evaluation return).
    pub fn write(&self, dir: &Path) -> nspg_agents::Result<(u64, f64)> {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("actor.ot"), self.actor)?;
        std::fs::write(dir.join("sac.json"), self.meta)?;
        let meta: serde_json::Value = serde_json::from_str(self.meta)?;
        Ok((meta["note"]["env_step"].as_u64().unwrap_or(0), meta["note"]["eval_return"].as_f64().unwrap_or(f64::NAN)))
    }

    /// Loads the snapshot as a policy (deterministic unless `stochastic`).
    pub fn load(&self, stochastic: bool) -> nspg_agents::Result<Box<dyn nspg_agents::eval::policy::Policy>> {
        let tmp = tempfile::tempdir()?;
        self.write(tmp.path())?;
        nspg_agents::checkpoint::load_any_with(tmp.path(), stochastic)
    }
}
