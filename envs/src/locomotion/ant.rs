//! Ant-v5 (Gymnasium 1.4.0) and ant-*-v2 (D4RL on gym 0.18.3).

use super::{Version, sum_sq};
use crate::env::{EnvSpec, Info};
use crate::error::{EnvError, Result};
use crate::kwargs::{Kwargs, NameOrIndex};
use crate::mujoco_env::{MujocoEnv, Outcome, Task, load_model};
use crate::physics::Physics;

/// The model, embedded in the binary.
pub const XML: &str = include_str!("../../assets/ant.xml");

/// Ant's keyword arguments, with Gymnasium's names and defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AntConfig {
    /// A path to another MJCF file (default: the embedded model).
    pub xml_file: Option<String>,
    /// MuJoCo steps per env step.
    pub frame_skip: usize,
    /// Weight of the forward-velocity reward.
    pub forward_reward_weight: f64,
    /// Weight of the control cost Σa².
    pub ctrl_cost_weight: f64,
    /// Weight of the contact cost Σ clip(cfrc_ext)².
    pub contact_cost_weight: f64,
    /// Reward per step while healthy (v2: paid on every step).
    pub healthy_reward: f64,
    /// The body whose (one-substep-stale) `xpos` gives the velocity: a name or an index.
    #[serde(skip)]
    pub main_body: NameOrIndex,
    /// End the episode when unhealthy.
    pub terminate_when_unhealthy: bool,
    /// Closed interval for the torso height `qpos[2]`.
    pub healthy_z_range: (f64, f64),
    /// Clip range of the contact forces (observation and cost).
    pub contact_force_range: (f64, f64),
    /// Half-width of the uniform qpos noise and std of the normal qvel noise at reset.
    pub reset_noise_scale: f64,
    /// Drop x, y from the observation.
    pub exclude_current_positions_from_observation: bool,
    /// Append the clipped contact forces of the 13 non-world bodies (v2: all 14 rows).
    pub include_cfrc_ext_in_observation: bool,
    /// Which reference generation to reproduce.
    pub version: Version,
}

impl AntConfig {
    /// The defaults of the given version.
    pub fn new(version: Version) -> Self {
        Self {
            xml_file: None,
            frame_skip: 5,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.5,
            contact_cost_weight: 5e-4,
            healthy_reward: 1.0,
            main_body: NameOrIndex::Index(1),
            terminate_when_unhealthy: true,
            healthy_z_range: (0.2, 1.0),
            contact_force_range: (-1.0, 1.0),
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            include_cfrc_ext_in_observation: true,
            version,
        }
    }

    /// Reads the keyword arguments over the defaults of `version`.
    pub fn from_kwargs(kw: &mut Kwargs, version: Version) -> Result<Self> {
        let d = Self::new(version);
        Ok(Self {
            xml_file: crate::mujoco_env::xml_file_kwarg(kw, "ant.xml")?,
            frame_skip: kw.positive_usize("frame_skip", d.frame_skip)?,
            forward_reward_weight: kw.finite_f64("forward_reward_weight", d.forward_reward_weight)?,
            ctrl_cost_weight: kw.finite_f64("ctrl_cost_weight", d.ctrl_cost_weight)?,
            contact_cost_weight: kw.finite_f64("contact_cost_weight", d.contact_cost_weight)?,
            healthy_reward: kw.finite_f64("healthy_reward", d.healthy_reward)?,
            main_body: kw.name_or_index("main_body")?.unwrap_or(d.main_body),
            terminate_when_unhealthy: kw.bool("terminate_when_unhealthy", d.terminate_when_unhealthy)?,
            healthy_z_range: kw.range("healthy_z_range", d.healthy_z_range)?,
            contact_force_range: kw.range("contact_force_range", d.contact_force_range)?,
            reset_noise_scale: kw.noise_scale("reset_noise_scale", d.reset_noise_scale)?,
            exclude_current_positions_from_observation: kw
                .bool("exclude_current_positions_from_observation", d.exclude_current_positions_from_observation)?,
            include_cfrc_ext_in_observation: kw.bool("include_cfrc_ext_in_observation", d.include_cfrc_ext_in_observation)?,
            version,
        })
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<AntTask>> {
        let physics = Physics::new(load_model(&self.xml_file, XML, "ant.xml")?)?;
        crate::mujoco_env::check_model(&physics, self.xml_file.as_deref().unwrap_or("ant.xml"), "Ant", 3, "the root free joint")?;
        let nbody = physics.data().xpos().len();
        let main_body = match &self.main_body {
            NameOrIndex::Name(n) => physics.body_id(n)?,
            NameOrIndex::Index(i) if *i < nbody => *i,
            NameOrIndex::Index(i) => {
                return Err(EnvError::MissingElement { kind: "body", name: format!("#{i} (model has {nbody} bodies)") });
            }
        };
        // v5 observes the 13 non-world rows; v2 observed all 14 (the world row is always 0).
        let first_row = match self.version {
            Version::V5 => 1,
            Version::D4rlV2 => 0,
        };
        let skip = 2 * usize::from(self.exclude_current_positions_from_observation);
        let cfrc = if self.include_cfrc_ext_in_observation { 6 * (nbody - first_row) } else { 0 };
        let obs_dim = physics.nq() - skip + physics.nv() + cfrc;
        let task = AntTask { cfg: self.clone(), obs_dim, main_body, first_row, skip, before: [0.0; 2] };
        MujocoEnv::new(physics, task, spec)
    }
}

/// Ant's observation, reward and termination.
#[derive(Debug, Clone)]
pub struct AntTask {
    /// What the reward needs from the state before the step (x, or x and y of the torso).
    before: [f64; 2],
    cfg: AntConfig,
    obs_dim: usize,
    main_body: usize,
    first_row: usize,
    skip: usize,
}

impl AntTask {
    fn clip(&self, x: f64) -> f64 {
        x.clamp(self.cfg.contact_force_range.0, self.cfg.contact_force_range.1)
    }

    /// Σ over all 14 rows (world row included, as both references) of clip(cfrc_ext)².
    fn contact_sq_sum(&self, p: &Physics) -> f64 {
        p.data().cfrc_ext().iter().flatten().map(|&f| self.clip(f) * self.clip(f)).sum()
    }

    /// Both references: finite qpos/qvel and z within the closed interval.
    fn is_healthy(&self, p: &Physics) -> bool {
        let (qpos, qvel) = (p.data().qpos(), p.data().qvel());
        let (zmin, zmax) = self.cfg.healthy_z_range;
        qpos.iter().chain(qvel).all(|s| s.is_finite()) && zmin <= qpos[2] && qpos[2] <= zmax
    }
}

impl Task for AntTask {
    /// Gymnasium's `DEFAULT_CAMERA_CONFIG` for this env (v5; the v2 ids use the same camera).
    fn default_camera_config(&self) -> crate::render::CameraConfig {
        use crate::render::CameraConfig;
        CameraConfig { distance: Some(4.0), ..CameraConfig::default() }
    }

    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        out.extend_from_slice(&p.data().qpos()[self.skip..]);
        out.extend_from_slice(p.data().qvel());
        if self.cfg.include_cfrc_ext_in_observation {
            out.extend(p.data().cfrc_ext()[self.first_row..].iter().flatten().map(|&f| self.clip(f)));
        }
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        let xpos = p.data().xpos()[self.main_body];
        self.before = [xpos[0], xpos[1]];
        self.cfg.version.control(action, ctrl);
        Ok(())
    }

    super::versioned_task_methods!(UniformNormal);

    fn after_step(&mut self, p: &mut Physics, action: &[f64], dt: f64) -> Result<Outcome> {
        let p = &*p;
        let before = self.before;
        // xpos after mj_step is one substep stale; both references read it that way.
        let xpos = p.data().xpos()[self.main_body];
        let x_velocity = (xpos[0] - before[0]) / dt;
        let y_velocity = (xpos[1] - before[1]) / dt;
        let healthy = self.is_healthy(p);
        let ctrl_cost = self.cfg.ctrl_cost_weight * sum_sq(action);
        let contact_cost = self.cfg.contact_cost_weight * self.contact_sq_sum(p);
        let forward_reward = x_velocity * self.cfg.forward_reward_weight;
        let mut info = Info::with_capacity(9);
        let reward = match self.cfg.version {
            Version::V5 => {
                let healthy_reward = if healthy { self.cfg.healthy_reward } else { 0.0 };
                let qpos = p.data().qpos();
                info.set("x_position", qpos[0]);
                info.set("y_position", qpos[1]);
                info.set("distance_from_origin", (qpos[0] * qpos[0] + qpos[1] * qpos[1]).sqrt());
                info.set("x_velocity", x_velocity);
                info.set("y_velocity", y_velocity);
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                info.set("reward_contact", -contact_cost);
                info.set("reward_survive", healthy_reward);
                (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)
            }
            Version::D4rlV2 => {
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                info.set("reward_contact", -contact_cost);
                info.set("reward_survive", self.cfg.healthy_reward);
                forward_reward - ctrl_cost - contact_cost + self.cfg.healthy_reward
            }
        };
        Ok(Outcome { reward, terminated: !healthy && self.cfg.terminate_when_unhealthy, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(3);
        if self.cfg.version == Version::V5 {
            let qpos = p.data().qpos();
            info.set("x_position", qpos[0]);
            info.set("y_position", qpos[1]);
            info.set("distance_from_origin", (qpos[0] * qpos[0] + qpos[1] * qpos[1]).sqrt());
        }
        info
    }

    /// Gymnasium v5 calls `mj_rnePostConstraint` after every step; it only writes `cacc`,
    /// `cfrc_int` and `cfrc_ext`, which only Ant reads, so the other tasks skip it (the same bits).
    fn rne_post_constraint(&self) -> bool {
        self.cfg.version.rne_post_constraint()
    }
}
