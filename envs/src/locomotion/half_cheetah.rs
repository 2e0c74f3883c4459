//! HalfCheetah-v5 (Gymnasium 1.4.0) and halfcheetah-*-v2 (D4RL on gym 0.18.3).

use super::{Version, sum_sq};
use crate::env::{EnvSpec, Info};
use crate::error::Result;
use crate::kwargs::Kwargs;
use crate::mujoco_env::{MujocoEnv, Outcome, Task, load_model};
use crate::physics::Physics;

/// The model, embedded in the binary.
pub const XML: &str = include_str!("../../assets/half_cheetah.xml");

/// HalfCheetah's keyword arguments, with Gymnasium's names and defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HalfCheetahConfig {
    /// A path to another MJCF file (default: the embedded model).
    pub xml_file: Option<String>,
    /// MuJoCo steps per env step.
    pub frame_skip: usize,
    /// Weight of the forward-velocity reward.
    pub forward_reward_weight: f64,
    /// Weight of the control cost Σa².
    pub ctrl_cost_weight: f64,
    /// Half-width of the uniform qpos noise and std of the normal qvel noise at reset.
    pub reset_noise_scale: f64,
    /// Drop rootx from the observation.
    pub exclude_current_positions_from_observation: bool,
    /// Which reference generation to reproduce.
    pub version: Version,
}

impl HalfCheetahConfig {
    /// The defaults of the given version.
    pub fn new(version: Version) -> Self {
        Self {
            xml_file: None,
            frame_skip: 5,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.1,
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            version,
        }
    }

    /// Reads the keyword arguments over the defaults of `version`.
    pub fn from_kwargs(kw: &mut Kwargs, version: Version) -> Result<Self> {
        let d = Self::new(version);
        Ok(Self {
            xml_file: crate::mujoco_env::xml_file_kwarg(kw, "half_cheetah.xml")?,
            frame_skip: kw.positive_usize("frame_skip", d.frame_skip)?,
            forward_reward_weight: kw.finite_f64("forward_reward_weight", d.forward_reward_weight)?,
            ctrl_cost_weight: kw.finite_f64("ctrl_cost_weight", d.ctrl_cost_weight)?,
            reset_noise_scale: kw.noise_scale("reset_noise_scale", d.reset_noise_scale)?,
            exclude_current_positions_from_observation: kw
                .bool("exclude_current_positions_from_observation", d.exclude_current_positions_from_observation)?,
            version,
        })
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<HalfCheetahTask>> {
        let physics = Physics::new(load_model(&self.xml_file, XML, "half_cheetah.xml")?)?;
        crate::mujoco_env::check_model(&physics, self.xml_file.as_deref().unwrap_or("half_cheetah.xml"), "HalfCheetah", 1, "rootx")?;
        let obs_dim = physics.nq() + physics.nv() - usize::from(self.exclude_current_positions_from_observation);
        MujocoEnv::new(physics, HalfCheetahTask { cfg: self.clone(), obs_dim, before: [0.0; 2] }, spec)
    }
}

/// HalfCheetah's observation, reward and termination.
#[derive(Debug, Clone)]
pub struct HalfCheetahTask {
    /// What the reward needs from the state before the step (x, or x and y of the torso).
    before: [f64; 2],
    cfg: HalfCheetahConfig,
    obs_dim: usize,
}

impl Task for HalfCheetahTask {
    /// Gymnasium's `DEFAULT_CAMERA_CONFIG` for this env (v5; the v2 ids use the same camera).
    fn default_camera_config(&self) -> crate::render::CameraConfig {
        use crate::render::CameraConfig;
        CameraConfig { distance: Some(4.0), ..CameraConfig::default() }
    }

    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        let skip = usize::from(self.cfg.exclude_current_positions_from_observation);
        out.extend_from_slice(&p.data().qpos()[skip..]);
        out.extend_from_slice(p.data().qvel());
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        self.before = [p.data().qpos()[0], 0.0];
        self.cfg.version.control(action, ctrl);
        Ok(())
    }

    super::versioned_task_methods!(UniformNormal);

    fn after_step(&mut self, p: &mut Physics, action: &[f64], dt: f64) -> Result<Outcome> {
        let p = &*p;
        let before = self.before;
        let x_after = p.data().qpos()[0];
        let x_velocity = (x_after - before[0]) / dt;
        let forward_reward = self.cfg.forward_reward_weight * x_velocity;
        let ctrl_cost = self.cfg.ctrl_cost_weight * sum_sq(action);
        let mut info = Info::with_capacity(4);
        let reward = match self.cfg.version {
            Version::V5 => {
                info.set("x_position", x_after);
                info.set("x_velocity", x_velocity);
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                forward_reward - ctrl_cost
            }
            Version::D4rlV2 => {
                info.set("reward_run", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                -ctrl_cost + forward_reward
            }
        };
        Ok(Outcome { reward, terminated: false, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(1);
        if self.cfg.version == Version::V5 {
            info.set("x_position", p.data().qpos()[0]);
        }
        info
    }
}
