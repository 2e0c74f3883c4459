//! `online-ant-xy-v0`: the directional ant that OGBench's AntMaze expert was trained on
//! (`shared/specs/envs.md` 4.2; ogbench's `online_locomotion` ant under its `GymXYWrapper`), the
//! low-level policy that a maze navigator drives through AntMaze to make datasets.
//!
//! - Model: OGBench's ant (the AntMaze ant without walls; the same dynamics as ogbench's online
//!   ant, whose file differs in colours and floor only).
//! - Observation (29): `qpos[2:] ++ qvel` (x, y left out) ++ the commanded unit direction `z`.
//! - Reward: the step's displacement along `z`, `(xy' − xy)·z`.
//! - `z` is drawn from a normalised 2-D standard normal at reset and every `resample_interval`
//!   steps (100) after the step, so the returned observation carries the new direction.
//! - Terminates when the torso height leaves `healthy_z_range` ([0.2, 1.0]) or the state is not
//!   finite; time limit 1000.

use crate::env::{EnvSpec, Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::locomotion::{ResetNoise, reset_with_noise};
use crate::mujoco_env::{MujocoEnv, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// The directional ant's keyword arguments (ogbench's names and defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AntXyConfig {
    /// Steps between two direction draws (`resample_interval`).
    pub resample_interval: usize,
    /// Torso heights outside this range end the episode (`healthy_z_range`).
    pub healthy_z_range: (f64, f64),
    /// `reset_noise_scale` of the ant.
    pub reset_noise_scale: f64,
}

impl Default for AntXyConfig {
    fn default() -> Self {
        Self { resample_interval: 100, healthy_z_range: (0.2, 1.0), reset_noise_scale: 0.1 }
    }
}

impl AntXyConfig {
    /// Reads the keyword arguments over the defaults.
    pub fn from_kwargs(kw: &mut Kwargs) -> Result<Self> {
        let d = Self::default();
        let bad = |key: &str, reason: String| EnvError::BadKwarg { env: "online-ant-xy".into(), key: key.into(), reason };
        let interval = kw.finite_f64("resample_interval", d.resample_interval as f64)?;
        if interval < 1.0 || interval.fract() != 0.0 || interval > 1e9 {
            return Err(bad("resample_interval", format!("must be a whole number >= 1, got {interval}")));
        }
        let (lo, hi) = kw.range("healthy_z_range", d.healthy_z_range)?;
        let reset_noise_scale = kw.finite_f64("reset_noise_scale", d.reset_noise_scale)?;
        if reset_noise_scale < 0.0 {
            return Err(bad("reset_noise_scale", format!("must be >= 0, got {reset_noise_scale}")));
        }
        Ok(Self { resample_interval: interval as usize, healthy_z_range: (lo, hi), reset_noise_scale })
    }

    /// Builds the environment: OGBench's ant on an open floor.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<AntXyTask>> {
        let xml = super::ogbench::XML.replace("FLOOR_POS", "0 0 0").replace("FLOOR_SIZE", "100 100 0.2").replace("    <!--MAZE-->\n", "");
        let physics = Physics::new(Physics::from_xml_str(&xml, "ogbench_antmaze_ant.xml")?)?;
        let task = AntXyTask { cfg: self.clone(), heading: Heading::new(), xy_before: [0.0; 2] };
        MujocoEnv::new(physics, task, spec)
    }
}

/// The command of the directional online envs (`online-ant-xy-v0`, `online-humanoid-xy-v0`): a
/// unit direction drawn at reset and redrawn every `resample_interval` steps, after the step,
/// from a stream of its own seeded from the env's generator at each reset.
#[derive(Debug, Clone)]
pub(crate) struct Heading {
    z: [f64; 2],
    steps: usize,
    rng: Rng,
}

impl Heading {
    /// East, before the first reset.
    pub(crate) fn new() -> Self {
        Self { z: [1.0, 0.0], steps: 0, rng: Rng::seed_from_u64(0) }
    }

    /// The commanded unit direction.
    pub(crate) fn z(&self) -> [f64; 2] {
        self.z
    }

    /// A unit direction from a normalised 2-D standard normal (ogbench's `z`).
    fn draw(rng: &mut Rng) -> [f64; 2] {
        loop {
            let z = [rng.standard_normal(), rng.standard_normal()];
            let n = (z[0] * z[0] + z[1] * z[1]).sqrt();
            if n > 1e-12 {
                return [z[0] / n, z[1] / n];
            }
        }
    }

    /// A new stream from the env's reset generator, and the episode's first direction.
    pub(crate) fn reset(&mut self, rng: &mut Rng) {
        self.rng = Rng::seed_from_u64(rng.next_u64());
        self.z = Self::draw(&mut self.rng);
        self.steps = 0;
    }

    /// The displacement from `before` to `xy` along the direction.
    pub(crate) fn along(&self, before: [f64; 2], xy: [f64; 2]) -> f64 {
        (xy[0] - before[0]) * self.z[0] + (xy[1] - before[1]) * self.z[1]
    }

    /// `info["xy"]` and `info["direction"]` (the direction the step was paid for).
    pub(crate) fn info(&self, xy: &[f64]) -> Info {
        let mut info = Info::with_capacity(2);
        info.insert("xy", InfoValue::Vector(xy.to_vec()));
        info.insert("direction", InfoValue::Vector(self.z.to_vec()));
        info
    }

    /// Counts a step, drawing a new direction every `interval` steps.
    pub(crate) fn advance(&mut self, interval: usize) {
        self.steps += 1;
        if self.steps.is_multiple_of(interval) {
            self.z = Self::draw(&mut self.rng);
        }
    }
}

/// The directional ant's command, reward and termination.
#[derive(Debug, Clone)]
pub struct AntXyTask {
    cfg: AntXyConfig,
    heading: Heading,
    xy_before: [f64; 2],
}

impl AntXyTask {
    /// The commanded unit direction.
    pub fn direction(&self) -> [f64; 2] {
        self.heading.z()
    }
}

impl Task for AntXyTask {
    fn obs_dim(&self) -> usize {
        29
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        out.extend_from_slice(&p.data().qpos()[2..]);
        out.extend_from_slice(p.data().qvel());
        out.extend_from_slice(&self.heading.z());
    }

    fn action_space(&self, _p: &Physics) -> BoxSpace {
        BoxSpace::bounded(vec![-1.0; 8], vec![1.0; 8], DType::Float32)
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

    fn rne_post_constraint(&self) -> bool {
        true
    }

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, _options: &ResetOptions) -> Result<()> {
        reset_with_noise(p, rng, ResetNoise::UniformNormal(self.cfg.reset_noise_scale), |_| {})?;
        self.heading.reset(rng);
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        let q = p.data().qpos();
        let xy = [q[0], q[1]];
        let reward = self.heading.along(self.xy_before, xy);
        let (lo, hi) = self.cfg.healthy_z_range;
        let healthy = p.data().qpos().iter().chain(p.data().qvel()).all(|v| v.is_finite()) && (lo..=hi).contains(&q[2]);
        let info = self.heading.info(&xy);
        self.heading.advance(self.cfg.resample_interval);
        Ok(Outcome { reward, terminated: !healthy, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        self.heading.info(&p.data().qpos()[..2])
    }
}

#[cfg(test)]
mod tests {
    use crate::env::ResetOptions;

    #[test]
    fn the_reward_is_the_displacement_along_the_direction_and_directions_are_redrawn() {
        let mut env = crate::make("online-ant-xy-v0", &serde_json::json!({"resample_interval": 3})).expect("make");
        let (obs, _) = env.reset(Some(2), &ResetOptions::default()).expect("reset");
        let obs = obs.to_f64();
        assert_eq!(obs.len(), 29);
        let z0 = [obs[27], obs[28]];
        assert!(((z0[0] * z0[0] + z0[1] * z0[1]).sqrt() - 1.0).abs() < 1e-12);
        let mut zs = vec![z0];
        for i in 0..6 {
            let before = env.state().qpos;
            let s = env.step(&[0.5, -0.5, 0.3, 0.1, -0.2, 0.4, 0.0, 1.0]).expect("step");
            let after = env.state().qpos;
            let z = zs[zs.len() - 1];
            let want = (after[0] - before[0]) * z[0] + (after[1] - before[1]) * z[1];
            assert!((s.reward - want).abs() < 1e-12, "step {i}: {} vs {want}", s.reward);
            let o = s.obs.to_f64();
            assert_eq!(&o[..13], &after[2..], "x, y are left out");
            zs.push([o[27], o[28]]);
        }
        assert_eq!(zs[1], zs[0]);
        assert_eq!(zs[2], zs[0]);
        assert_ne!(zs[3], zs[0], "a new direction after resample_interval steps");
        assert_eq!(zs[4], zs[3]);
        let Err(e) = crate::make("online-ant-xy-v0", &serde_json::json!({"resample_interval": 0})) else {
            panic!("interval 0 was accepted")
        };
        assert!(e.to_string().contains("resample_interval"), "{e}");
    }
}
