//! The committed behaviour policies (`agents/behaviour/*`, each made as its README says),
//! compiled into the binary so that the commands which need one work from any folder.

use std::path::Path;

/// A committed SAC snapshot: the files of its `--policy` folder.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    /// The folder name under `agents/behaviour/`.
    pub name: &'static str,
    /// `actor.ot`.
    actor: &'static [u8],
    /// `sac.json` (config, dimensions, training step and evaluation return).
    meta: &'static str,
}

/// The Hopper SAC snapshot behind the quickstart's medium dataset.
pub const HOPPER_MEDIUM: Builtin = Builtin {
    name: "hopper-sac-medium",
    actor: include_bytes!("../../behaviour/hopper-sac-medium/actor.ot"),
    meta: include_str!("../../behaviour/hopper-sac-medium/sac.json"),
};

/// The goal-reaching ant of the AntMaze datasets (SAC on `online-ant-xy-v0`).
pub const ANT_XY: Builtin = Builtin {
    name: "ant-xy",
    actor: include_bytes!("../../behaviour/ant-xy/actor.ot"),
    meta: include_str!("../../behaviour/ant-xy/sac.json"),
};

impl Builtin {
    /// Writes the snapshot into `dir` (made if missing), a `--policy` folder, and returns its
    /// recorded (training step, evaluation return).
    pub fn write(&self, dir: &Path) -> anyhow::Result<(u64, f64)> {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("actor.ot"), self.actor)?;
        std::fs::write(dir.join("sac.json"), self.meta)?;
        let meta: serde_json::Value = serde_json::from_str(self.meta)?;
        Ok((meta["note"]["env_step"].as_u64().unwrap_or(0), meta["note"]["eval_return"].as_f64().unwrap_or(f64::NAN)))
    }

    /// Loads the snapshot as a policy (deterministic unless `stochastic`).
    pub fn load(&self, stochastic: bool) -> anyhow::Result<Box<dyn crate::eval::policy::Policy>> {
        let tmp = tempfile::tempdir()?;
        self.write(tmp.path())?;
        super::load_any_with(tmp.path(), stochastic)
    }
}
