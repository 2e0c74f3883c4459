//! The Gymnasium MuJoCo locomotion tasks (HalfCheetah, Hopper, Walker2d, Ant) in their v5 form and
//! in the gym-v2 form that D4RL's datasets were recorded with.
//!
//! Each task is a config struct with Gymnasium's keyword names and defaults plus a
//! [`Task`](crate::mujoco_env::Task) over the shared [`MujocoEnv`](crate::mujoco_env::MujocoEnv).
//! Version differences are fields of the configs ([`Version`]), not separate files; the family's
//! ids are the table [`registrations`].

pub mod ant;
pub mod half_cheetah;
pub mod hopper;
pub mod walker2d;

use crate::env::{Env, EnvSpec};
use crate::error::Result;
use crate::kwargs::Kwargs;
use crate::mujoco_env::render_kwargs;
use crate::physics::Physics;
use crate::registry::Registration;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// Which generation of the reference environment to reproduce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Version {
    /// Gymnasium 1.4.0 `*-v5`: no action clipping, `mj_rnePostConstraint` after each step,
    /// healthy reward only while healthy.
    V5,
    /// gym 0.18.3 `*-v2` under D4RL's `NormalizedBoxEnv`: actions clipped to [-1, 1], no
    /// `mj_rnePostConstraint`, alive bonus paid on every step (also the terminal one).
    D4rlV2,
}

impl Version {
    /// Whether `mj_rnePostConstraint` runs after each step.
    pub fn rne_post_constraint(self) -> bool {
        matches!(self, Version::V5)
    }

    /// The action space: Gymnasium's ctrlrange box (v5), or D4RL's normalised [-1, 1] box.
    pub fn action_space(self, physics: &Physics) -> BoxSpace {
        match self {
            Version::V5 => {
                let ranges = physics.model().actuator_ctrlrange();
                // Gymnasium builds the action space from ctrlrange cast to float32.
                let low: Vec<f64> = ranges.iter().map(|r| f64::from(r[0] as f32)).collect();
                let high: Vec<f64> = ranges.iter().map(|r| f64::from(r[1] as f32)).collect();
                BoxSpace::bounded(low, high, DType::Float32)
            }
            Version::D4rlV2 => BoxSpace::bounded(vec![-1.0; physics.nu()], vec![1.0; physics.nu()], DType::Float32),
        }
    }

    /// The controls for `action`: the action itself (v5), or `NormalizedBoxEnv`'s mapping (v2).
    #[inline]
    pub fn control(self, action: &[f64], ctrl: &mut [f64]) {
        match self {
            Version::V5 => ctrl.copy_from_slice(action),
            Version::D4rlV2 => normalized_box(1.0, action, ctrl),
        }
    }
}

/// D4RL's `NormalizedBoxEnv` with bounds ±`scale`, in its exact arithmetic: an action
/// a ∈ [-1, 1] becomes `clip(-s + (a + 1)·0.5·2s, -s, s)`.
#[inline]
pub(crate) fn normalized_box(scale: f64, action: &[f64], ctrl: &mut [f64]) {
    let s = scale;
    for (c, &a) in ctrl.iter_mut().zip(action) {
        *c = (-s + (a + 1.0) * 0.5 * (s + s)).clamp(-s, s);
    }
}

/// The reset-noise distribution of a task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ResetNoise {
    /// qpos += U(-s, s), then qvel += U(-s, s) (Hopper, Walker2d).
    UniformBoth(f64),
    /// qpos += U(-s, s), then qvel += s·N(0, 1) (HalfCheetah, Ant, AntMaze).
    UniformNormal(f64),
}

/// Gymnasium's `reset_model`: the initial state (qpos0 and zero velocities, which `mj_resetData`
/// has just restored) plus reset noise from `rng`, then `set_state`. `then` runs between the noise
/// draws and `set_state` (AntMaze draws its goal there).
pub(crate) fn reset_with_noise(physics: &mut Physics, rng: &mut Rng, noise: ResetNoise, then: impl FnOnce(&mut Rng)) -> Result<()> {
    let mut qpos = physics.data().qpos().to_vec();
    let mut qvel = physics.data().qvel().to_vec();
    match noise {
        ResetNoise::UniformBoth(s) => {
            qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
            qvel.iter_mut().for_each(|v| *v += rng.uniform(-s, s));
        }
        ResetNoise::UniformNormal(s) => {
            qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
            qvel.iter_mut().for_each(|v| *v += s * rng.standard_normal());
        }
    }
    then(rng);
    physics.set_qpos_qvel(&qpos, &qvel)
}

/// The `Task` methods every locomotion task shares: `frame_skip` substeps, the version's action
/// space, and Gymnasium's `reset_model` with the task's reset-noise distribution.
macro_rules! versioned_task_methods {
    ($noise:ident) => {
        fn n_substeps(&self) -> usize {
            self.cfg.frame_skip
        }

        fn action_space(&self, p: &Physics) -> crate::space::BoxSpace {
            self.cfg.version.action_space(p)
        }

        fn initialize_episode(&mut self, p: &mut Physics, rng: &mut crate::rng::Rng, _options: &crate::env::ResetOptions) -> Result<()> {
            super::reset_with_noise(p, rng, super::ResetNoise::$noise(self.cfg.reset_noise_scale), |_| ())
        }
    };
}
pub(crate) use versioned_task_methods;

/// The builder of a locomotion id: a config read from the keyword arguments, then the render keywords.
macro_rules! locomotion_builder {
    ($cfg:ty, $version:expr) => {
        std::sync::Arc::new(move |kw: &mut Kwargs, spec: EnvSpec| -> Result<Box<dyn Env>> {
            let cfg = <$cfg>::from_kwargs(kw, $version)?;
            let render = render_kwargs(kw)?;
            Ok(Box::new(cfg.build(spec)?.with_render(&render)?))
        })
    };
}

/// D4RL's dataset names; every one names the same v2 env of its family.
const D4RL_DATASETS: [&str; 6] = ["random", "medium", "expert", "medium-replay", "full-replay", "medium-expert"];

/// One locomotion family: Gymnasium's id, its reward threshold, D4RL's name and `infos.py`
/// reference scores.
struct Family {
    v5_id: &'static str,
    reward_threshold: Option<f64>,
    d4rl_name: &'static str,
    ref_scores: (f64, f64),
}

/// The four families.
const FAMILIES: [Family; 4] = [
    Family { v5_id: "HalfCheetah-v5", reward_threshold: Some(4800.0), d4rl_name: "halfcheetah", ref_scores: (-280.178953, 12135.0) },
    Family { v5_id: "Hopper-v5", reward_threshold: Some(3800.0), d4rl_name: "hopper", ref_scores: (-20.272305, 3234.3) },
    Family { v5_id: "Walker2d-v5", reward_threshold: None, d4rl_name: "walker2d", ref_scores: (1.629008, 4592.3) },
    Family { v5_id: "Ant-v5", reward_threshold: Some(6000.0), d4rl_name: "ant", ref_scores: (-325.6, 3879.7) },
];

/// The locomotion ids: the four Gymnasium v5 envs, then D4RL's six dataset ids per family.
pub fn registrations() -> Vec<Registration> {
    let build = |family: &str, version: Version| -> crate::registry::Builder {
        match family {
            "halfcheetah" => locomotion_builder!(half_cheetah::HalfCheetahConfig, version),
            "hopper" => locomotion_builder!(hopper::HopperConfig, version),
            "walker2d" => locomotion_builder!(walker2d::Walker2dConfig, version),
            _ => locomotion_builder!(ant::AntConfig, version),
        }
    };
    let mut out: Vec<Registration> = FAMILIES
        .iter()
        .map(|f| Registration {
            id: f.v5_id.to_string(),
            max_episode_steps: 1000,
            reward_threshold: f.reward_threshold,
            ref_scores: None,
            description: format!("Gymnasium 1.4.0 {}", f.v5_id),
            build: build(f.d4rl_name, Version::V5),
        })
        .collect();
    for f in &FAMILIES {
        for dataset in D4RL_DATASETS {
            out.push(Registration {
                id: format!("{}-{dataset}-v2", f.d4rl_name),
                max_episode_steps: 1000,
                reward_threshold: None,
                ref_scores: Some(f.ref_scores),
                description: "D4RL v2 env (gym 0.18.3 v2 dynamics, actions clipped to [-1, 1])".into(),
                build: build(f.d4rl_name, Version::D4rlV2),
            });
        }
    }
    out
}

/// Σ a² (the control cost's core), summed in order.
#[inline]
pub(crate) fn sum_sq(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum()
}

/// Appends `qvel` clipped to [-10, 10] (Hopper/Walker2d observations).
#[inline]
pub(crate) fn push_clipped(out: &mut Vec<f64>, v: &[f64], lim: f64) {
    out.extend(v.iter().map(|x| x.clamp(-lim, lim)));
}
