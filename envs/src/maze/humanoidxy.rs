//! `online-humanoid-xy-v0`: the directional humanoid that OGBench's HumanoidMaze expert was
//! trained on (ogbench's `online_locomotion` humanoid under its `DMCHumanoidXYWrapper`, as
//! `make_online_env` builds it), the low-level policy a maze navigator drives through
//! HumanoidMaze to make datasets.
//!
//! - Model: nspg's OGBench humanoid without walls (`envs/assets/ogbench_humanoidmaze_humanoid.xml`;
//!   ogbench's online humanoid file differs in colours, cameras and lights only).
//! - Observation (69): the HumanoidMaze observation without x, y (67) ++ the commanded unit
//!   direction `z`.
//! - Reward: `stand · (1 + 100·(xy' − xy)·z)`, with `stand` = DeepMind Control's standing
//!   (head height ≥ 1.4, Gaussian tolerance over a 0.35 margin) times upright (torso zz ≥ 0.9,
//!   linear over a 1.9 margin).
//! - `z` is drawn from a normalised 2-D standard normal at reset and every `resample_interval`
//!   steps (200) after the step. Reset: the humanoid's random pose free of contacts, at rest (the
//!   online humanoid, unlike the maze's, leaves `qvel` at 0). No termination; time limit 1000.

use super::antxy::Heading;
use super::ogbench::Loco;
use crate::env::{EnvSpec, Info, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::mujoco_env::{MujocoEnv, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// The directional humanoid's keyword arguments.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HumanoidXyConfig {
    /// Steps between two direction draws (`resample_interval`; `make_online_env` gives the
    /// humanoid 200).
    pub resample_interval: usize,
}

impl Default for HumanoidXyConfig {
    fn default() -> Self {
        Self { resample_interval: 200 }
    }
}

impl HumanoidXyConfig {
    /// Reads the keyword arguments over the defaults.
    pub fn from_kwargs(kw: &mut Kwargs) -> Result<Self> {
        let interval = kw.finite_f64("resample_interval", Self::default().resample_interval as f64)?;
        if interval < 1.0 || interval.fract() != 0.0 || interval > 1e9 {
            return Err(EnvError::BadKwarg {
                env: "online-humanoid-xy".into(),
                key: "resample_interval".into(),
                reason: format!("must be a whole number >= 1, got {interval}"),
            });
        }
        Ok(Self { resample_interval: interval as usize })
    }

    /// Builds the environment: OGBench's humanoid on an open floor.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<HumanoidXyTask>> {
        let xml = super::ogbench::HUMANOID_XML
            .replace("FLOOR_POS", "0 0 0")
            .replace("FLOOR_SIZE", "100 100 0.2")
            .replace("    <!--TELEPORT_ASSETS-->\n", "")
            .replace("    <!--MAZE-->\n", "");
        let physics = Physics::new(Physics::from_xml_str(&xml, Loco::Humanoid.model_name())?)?;
        let task = HumanoidXyTask { cfg: self.clone(), heading: Heading::new(), xy_before: [0.0; 2] };
        MujocoEnv::new(physics, task, spec)
    }
}

/// DeepMind Control's `tolerance` with a lower bound only: 1 at or above `lower`, else the
/// Gaussian (`value_at_margin` 0.1) or linear (0) fall-off over `margin`.
fn tolerance_above(x: f64, lower: f64, margin: f64, gaussian: bool) -> f64 {
    if x >= lower {
        return 1.0;
    }
    let d = (lower - x) / margin;
    if gaussian {
        let scale = (-2.0 * 0.1f64.ln()).sqrt();
        (-0.5 * (d * scale).powi(2)).exp()
    } else if d < 1.0 {
        1.0 - d
    } else {
        0.0
    }
}

/// The directional humanoid's command and reward.
#[derive(Debug, Clone)]
pub struct HumanoidXyTask {
    cfg: HumanoidXyConfig,
    heading: Heading,
    xy_before: [f64; 2],
}

impl HumanoidXyTask {
    /// The commanded unit direction.
    pub fn direction(&self) -> [f64; 2] {
        self.heading.z()
    }

    /// `stand` of the reward: standing (head height) times upright (torso zz).
    pub fn stand_reward(p: &Physics) -> f64 {
        let d = p.data();
        let head = d.xpos()[2][2];
        let upright = d.xmat()[1][8];
        tolerance_above(head, 1.4, 1.4 / 4.0, true) * tolerance_above(upright, 0.9, 1.9, false)
    }
}

impl Task for HumanoidXyTask {
    fn obs_dim(&self) -> usize {
        69
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        let start = out.len();
        Loco::observe_humanoid(p, out);
        out.drain(start..start + 2);
        out.extend_from_slice(&self.heading.z());
    }

    fn action_space(&self, _p: &Physics) -> BoxSpace {
        BoxSpace::bounded(vec![-1.0; 21], vec![1.0; 21], DType::Float32)
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        let q = p.data().qpos();
        self.xy_before = [q[0], q[1]];
        ctrl.copy_from_slice(action);
        Ok(())
    }

    fn n_substeps(&self) -> usize {
        5
    }

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, _options: &ResetOptions) -> Result<()> {
        Loco::reset_humanoid(p, rng, false)?;
        self.heading.reset(rng);
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        // DeepMind Control's stepping ends with `mj_step1`.
        p.step1();
        p.check_fatal()?;
        let q = p.data().qpos();
        let xy = [q[0], q[1]];
        let along = self.heading.along(self.xy_before, xy);
        let reward = Self::stand_reward(p) * (1.0 + along * 100.0);
        let info = self.heading.info(&xy);
        self.heading.advance(self.cfg.resample_interval);
        Ok(Outcome { reward, terminated: false, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        self.heading.info(&p.data().qpos()[..2])
    }
}

#[cfg(test)]
mod tests {
    use crate::env::ResetOptions;

    #[test]
    fn the_reward_is_standing_times_progress_along_the_direction() {
        let mut env = crate::make("online-humanoid-xy-v0", &serde_json::json!({"resample_interval": 3})).expect("make");
        let (obs, _) = env.reset(Some(5), &ResetOptions::default()).expect("reset");
        let obs = obs.to_f64();
        assert_eq!(obs.len(), 69);
        assert!(env.state().qvel.iter().all(|v| *v == 0.0), "the online humanoid starts at rest");
        let mut z = [obs[67], obs[68]];
        assert!(((z[0] * z[0] + z[1] * z[1]).sqrt() - 1.0).abs() < 1e-12);
        let mut maze = crate::make("humanoidmaze-medium-v0", &serde_json::json!({})).expect("make");
        maze.reset(Some(0), &ResetOptions::default()).expect("reset");
        for i in 0..6 {
            let before = env.state().qpos;
            let s = env.step(&[0.3; 21]).expect("step");
            let after = env.state();
            let o = s.obs.to_f64();
            // The observation is the maze's at the same state, without x, y.
            maze.set_state(&after).expect("set state");
            assert_eq!(&o[..67], &maze.observation().to_f64()[2..], "step {i}");
            let along = (after.qpos[0] - before[0]) * z[0] + (after.qpos[1] - before[1]) * z[1];
            let head = o[21];
            assert!(s.reward <= 1.0 + along * 100.0 + 1e-12 && (head < 1.4 || s.reward > 0.0), "step {i}: {}", s.reward);
            assert!(!s.terminated);
            let nz = [o[67], o[68]];
            assert_eq!(nz != z, i % 3 == 2, "step {i}: a new direction every resample_interval steps only");
            z = nz;
        }
        assert!(crate::make("online-humanoid-xy-v0", &serde_json::json!({"resample_interval": 0})).is_err());
    }

    #[test]
    fn standing_upright_scores_one_and_falling_over_scores_less() {
        assert_eq!(super::tolerance_above(1.5, 1.4, 0.35, true), 1.0);
        assert!((super::tolerance_above(1.4 - 0.35, 1.4, 0.35, true) - 0.1).abs() < 1e-12, "0.1 at the margin");
        assert!((super::tolerance_above(0.9 - 0.95, 0.9, 1.9, false) - 0.5).abs() < 1e-12);
        assert_eq!(super::tolerance_above(-1.1, 0.9, 1.9, false), 0.0);
    }
}
