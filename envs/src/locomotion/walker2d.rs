//! Walker2d-v5 (Gymnasium 1.4.0) and walker2d-*-v2 (D4RL on gym 0.18.3).

use super::{Version, push_clipped, sum_sq};
use crate::env::{EnvSpec, Info};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::mujoco_env::{MujocoEnv, Outcome, Task, load_model};
use crate::physics::Physics;
use mujoco_rs::prelude::MjtObjBase;

/// The model (v5: both feet friction 1.9), embedded in the binary.
pub const XML: &str = include_str!("../../assets/walker2d.xml");

/// Walker2d's keyword arguments, with Gymnasium's names and defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Walker2dConfig {
    /// A path to another MJCF file (default: the embedded model).
    pub xml_file: Option<String>,
    /// MuJoCo steps per env step.
    pub frame_skip: usize,
    /// Weight of the forward-velocity reward.
    pub forward_reward_weight: f64,
    /// Weight of the control cost Σa².
    pub ctrl_cost_weight: f64,
    /// Reward per step while healthy (v2: paid on every step).
    pub healthy_reward: f64,
    /// End the episode when unhealthy.
    pub terminate_when_unhealthy: bool,
    /// Open interval for the torso height `qpos[1]`.
    pub healthy_z_range: (f64, f64),
    /// Open interval for the torso angle `qpos[2]`.
    pub healthy_angle_range: (f64, f64),
    /// Half-width of the uniform reset noise on qpos and qvel.
    pub reset_noise_scale: f64,
    /// Drop rootx from the observation.
    pub exclude_current_positions_from_observation: bool,
    /// First friction coefficient of the right foot, when it differs from the model's (gym's
    /// walker2d.xml, used by v2, has 0.9 where walker2d_v5.xml has 1.9).
    pub right_foot_friction: Option<f64>,
    /// Which reference generation to reproduce.
    pub version: Version,
}

impl Walker2dConfig {
    /// The defaults of the given version.
    pub fn new(version: Version) -> Self {
        Self {
            xml_file: None,
            frame_skip: 4,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
            right_foot_friction: match version {
                Version::V5 => None,
                Version::D4rlV2 => Some(0.9),
            },
            version,
        }
    }

    /// Reads the keyword arguments over the defaults of `version`.
    pub fn from_kwargs(kw: &mut Kwargs, version: Version) -> Result<Self> {
        let d = Self::new(version);
        Ok(Self {
            xml_file: crate::mujoco_env::xml_file_kwarg(kw, "walker2d_v5.xml")?,
            frame_skip: kw.positive_usize("frame_skip", d.frame_skip)?,
            forward_reward_weight: kw.finite_f64("forward_reward_weight", d.forward_reward_weight)?,
            ctrl_cost_weight: kw.finite_f64("ctrl_cost_weight", d.ctrl_cost_weight)?,
            healthy_reward: kw.finite_f64("healthy_reward", d.healthy_reward)?,
            terminate_when_unhealthy: kw.bool("terminate_when_unhealthy", d.terminate_when_unhealthy)?,
            healthy_z_range: kw.range("healthy_z_range", d.healthy_z_range)?,
            healthy_angle_range: kw.range("healthy_angle_range", d.healthy_angle_range)?,
            reset_noise_scale: kw.noise_scale("reset_noise_scale", d.reset_noise_scale)?,
            exclude_current_positions_from_observation: kw
                .bool("exclude_current_positions_from_observation", d.exclude_current_positions_from_observation)?,
            right_foot_friction: d.right_foot_friction,
            version,
        })
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<Walker2dTask>> {
        let mut model = load_model(&self.xml_file, XML, "walker2d.xml")?;
        if let Some(mu) = self.right_foot_friction {
            let foot = model
                .name_to_id(MjtObjBase::mjOBJ_GEOM, "foot_geom")
                .ok_or_else(|| EnvError::MissingElement { kind: "geom", name: "foot_geom".into() })?;
            model.geom_friction_mut()[foot][0] = mu;
        }
        let physics = Physics::new(model)?;
        crate::mujoco_env::check_model(
            &physics,
            self.xml_file.as_deref().unwrap_or("walker2d_v5.xml"),
            "Walker2d",
            3,
            "rootx, rootz, rooty",
        )?;
        let obs_dim = physics.nq() + physics.nv() - usize::from(self.exclude_current_positions_from_observation);
        let init_z = physics.data().qpos()[1];
        MujocoEnv::new(physics, Walker2dTask { cfg: self.clone(), obs_dim, init_z, before: [0.0; 2] }, spec)
    }
}

/// Walker2d's observation, reward and termination.
#[derive(Debug, Clone)]
pub struct Walker2dTask {
    /// What the reward needs from the state before the step (x, or x and y of the torso).
    before: [f64; 2],
    cfg: Walker2dConfig,
    obs_dim: usize,
    init_z: f64,
}

impl Walker2dTask {
    /// Open height and angle intervals (Gymnasium v5 and gym v2 agree; v5 has no finiteness check).
    fn is_healthy(&self, p: &Physics) -> bool {
        let qpos = p.data().qpos();
        let (z, angle) = (qpos[1], qpos[2]);
        let (zmin, zmax) = self.cfg.healthy_z_range;
        let (amin, amax) = self.cfg.healthy_angle_range;
        zmin < z && z < zmax && amin < angle && angle < amax
    }
}

impl Task for Walker2dTask {
    /// Gymnasium's `DEFAULT_CAMERA_CONFIG` for this env (v5; the v2 ids use the same camera).
    fn default_camera_config(&self) -> crate::render::CameraConfig {
        use crate::render::CameraConfig;
        CameraConfig {
            trackbodyid: Some(2),
            distance: Some(4.0),
            lookat: Some([0.0, 0.0, 1.15]),
            elevation: Some(-20.0),
            ..CameraConfig::default()
        }
    }

    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        let skip = usize::from(self.cfg.exclude_current_positions_from_observation);
        out.extend_from_slice(&p.data().qpos()[skip..]);
        push_clipped(out, p.data().qvel(), 10.0);
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        self.before = [p.data().qpos()[0], 0.0];
        self.cfg.version.control(action, ctrl);
        Ok(())
    }

    super::versioned_task_methods!(UniformBoth);

    fn after_step(&mut self, p: &mut Physics, action: &[f64], dt: f64) -> Result<Outcome> {
        let p = &*p;
        let before = self.before;
        let x_after = p.data().qpos()[0];
        let x_velocity = (x_after - before[0]) / dt;
        let ctrl_cost = self.cfg.ctrl_cost_weight * sum_sq(action);
        let healthy = self.is_healthy(p);
        let terminated = !healthy && self.cfg.terminate_when_unhealthy;
        match self.cfg.version {
            Version::V5 => {
                let forward_reward = self.cfg.forward_reward_weight * x_velocity;
                let healthy_reward = if healthy { self.cfg.healthy_reward } else { 0.0 };
                let reward = forward_reward + healthy_reward - ctrl_cost;
                let mut info = Info::with_capacity(6);
                info.set("x_position", x_after);
                info.set("z_distance_from_origin", p.data().qpos()[1] - self.init_z);
                info.set("x_velocity", x_velocity);
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                info.set("reward_survive", healthy_reward);
                Ok(Outcome { reward, terminated, info })
            }
            Version::D4rlV2 => {
                let mut reward = self.cfg.forward_reward_weight * x_velocity;
                reward += self.cfg.healthy_reward;
                reward -= ctrl_cost;
                Ok(Outcome { reward, terminated, info: Info::default() })
            }
        }
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(2);
        if self.cfg.version == Version::V5 {
            info.set("x_position", p.data().qpos()[0]);
            info.set("z_distance_from_origin", p.data().qpos()[1] - self.init_z);
        }
        info
    }
}
