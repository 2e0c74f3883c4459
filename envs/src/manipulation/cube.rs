//! OGBench's cube envs (`cube-single`, `-double`, `-triple`, `-quadruple`, `-octuple`; ogbench 1.2.2 `CubeEnv`), state
//! observations, task and data-collection modes, goal-conditioned and singletask ids.
//!
//! Per step (20 Hz, see [`arm`]): the 5-D action (relative pinch position ±5 cm, yaw ±0.3 rad, gripper
//! opening ±1; not clipped, as ogbench) becomes an effector target, the differential-IK
//! controller on the arm-only model turns it into the arm's position targets, then 25 × `mj_step`
//! and `mj_rnePostConstraint`. As in ogbench, positions read after a step (effector, yaw, the
//! next step's IK start) are MuJoCo's from the last substep's start (one substep stale), and the
//! gripper-contact entry reads `cfrc_ext` of the last substep.
//!
//! One departure on purpose: the reset's two stabilising steps draw their actions from the env's
//! seeded generator, so `reset(seed)` is reproducible (ogbench draws them from a fresh, unseeded
//! action space, so its resets are not).

use crate::env::{Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::manipulation::arm::{self, Arm, XYZ_CENTER, XYZ_SCALER, colors, id};
use crate::manipulation::episode::{self, Episode};
use crate::manipulation::ik::DiffIk;
use crate::manipulation::lie::{self, Quat};
use crate::mujoco_env::{GoalScene, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};
use mujoco_rs::prelude::*;

/// A cube is at its target within this distance (position only).
pub const SUCCESS_RADIUS: f64 = 0.04;

/// When success, reward and termination are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SuccessTiming {
    /// From the state before the action (singletask ids).
    Pre,
    /// From the state after the action (goal-conditioned ids).
    Post,
}

/// ogbench's `mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    /// Evaluation: the 5 tasks.
    Task,
    /// Play-data collection: random scenes and targets for the scripted oracles.
    DataCollection,
}

/// A task: initial and goal cube positions.
#[derive(Debug, Clone, PartialEq)]
pub struct CubeTaskInfo {
    /// ogbench's task name.
    pub name: &'static str,
    /// Initial positions, one per cube.
    pub init: Vec<[f64; 3]>,
    /// Goal positions, one per cube.
    pub goal: Vec<[f64; 3]>,
}

/// The 5 evaluation tasks of `n` cubes (envs.md §5.6; ogbench 1.2.2's `CubeEnv.set_tasks` for 3, 4
/// and 8 cubes); none for a count ogbench does not define.
pub fn tasks(n: usize) -> Vec<CubeTaskInfo> {
    let t = |name, init: &[[f64; 3]], goal: &[[f64; 3]]| CubeTaskInfo { name, init: init.to_vec(), goal: goal.to_vec() };
    match n {
        1 => vec![
            t("task1_horizontal", &[[0.425, 0.1, 0.02]], &[[0.425, -0.1, 0.02]]),
            t("task2_vertical1", &[[0.35, 0.0, 0.02]], &[[0.50, 0.0, 0.02]]),
            t("task3_vertical2", &[[0.50, 0.0, 0.02]], &[[0.35, 0.0, 0.02]]),
            t("task4_diagonal1", &[[0.35, -0.2, 0.02]], &[[0.50, 0.2, 0.02]]),
            t("task5_diagonal2", &[[0.35, 0.2, 0.02]], &[[0.50, -0.2, 0.02]]),
        ],
        2 => vec![
            t("task1_single_pnp", &[[0.425, 0.0, 0.02], [0.425, -0.1, 0.02]], &[[0.425, 0.0, 0.02], [0.425, 0.1, 0.02]]),
            t("task2_double_pnp1", &[[0.35, -0.1, 0.02], [0.50, -0.1, 0.02]], &[[0.35, 0.1, 0.02], [0.50, 0.1, 0.02]]),
            t("task3_double_pnp2", &[[0.35, 0.0, 0.02], [0.50, 0.0, 0.02]], &[[0.425, -0.2, 0.02], [0.425, 0.2, 0.02]]),
            t("task4_swap", &[[0.425, -0.1, 0.02], [0.425, 0.1, 0.02]], &[[0.425, 0.1, 0.02], [0.425, -0.1, 0.02]]),
            t("task5_stack", &[[0.425, -0.2, 0.02], [0.425, 0.2, 0.02]], &[[0.425, 0.0, 0.02], [0.425, 0.0, 0.06]]),
        ],
        3 => vec![
            t(
                "task1_single_pnp",
                &[[0.35, -0.1, 0.02], [0.35, 0.1, 0.02], [0.50, -0.1, 0.02]],
                &[[0.35, -0.1, 0.02], [0.35, 0.1, 0.02], [0.50, 0.1, 0.02]],
            ),
            t(
                "task2_triple_pnp",
                &[[0.35, -0.2, 0.02], [0.35, 0.0, 0.02], [0.35, 0.2, 0.02]],
                &[[0.50, 0.0, 0.02], [0.50, 0.2, 0.02], [0.50, -0.2, 0.02]],
            ),
            t(
                "task3_pnp_from_stack",
                &[[0.425, 0.2, 0.02], [0.425, 0.2, 0.06], [0.425, 0.2, 0.10]],
                &[[0.35, -0.1, 0.02], [0.50, -0.2, 0.02], [0.50, 0.0, 0.02]],
            ),
            t(
                "task4_cycle",
                &[[0.35, 0.0, 0.02], [0.50, -0.1, 0.02], [0.50, 0.1, 0.02]],
                &[[0.50, -0.1, 0.02], [0.50, 0.1, 0.02], [0.35, 0.0, 0.02]],
            ),
            t(
                "task5_stack",
                &[[0.35, -0.1, 0.02], [0.50, -0.2, 0.02], [0.50, 0.0, 0.02]],
                &[[0.425, 0.2, 0.02], [0.425, 0.2, 0.06], [0.425, 0.2, 0.10]],
            ),
        ],
        4 => vec![
            t(
                "task1_double_pnp",
                &[[0.35, -0.1, 0.02], [0.35, 0.1, 0.02], [0.50, -0.1, 0.02], [0.50, 0.1, 0.02]],
                &[[0.35, -0.25, 0.02], [0.35, 0.1, 0.02], [0.50, -0.1, 0.02], [0.50, 0.25, 0.02]],
            ),
            t(
                "task2_quadruple_pnp",
                &[[0.325, -0.2, 0.02], [0.325, 0.2, 0.02], [0.525, -0.2, 0.02], [0.525, 0.2, 0.02]],
                &[[0.375, 0.1, 0.02], [0.475, 0.1, 0.02], [0.375, -0.1, 0.02], [0.475, -0.1, 0.02]],
            ),
            t(
                "task3_pnp_from_square",
                &[[0.425, -0.02, 0.02], [0.425, 0.02, 0.02], [0.425, -0.02, 0.06], [0.425, 0.02, 0.06]],
                &[[0.525, -0.2, 0.02], [0.325, 0.2, 0.02], [0.325, -0.2, 0.02], [0.525, 0.2, 0.02]],
            ),
            t(
                "task4_cycle",
                &[[0.525, -0.1, 0.02], [0.525, 0.1, 0.02], [0.325, 0.1, 0.02], [0.325, -0.1, 0.02]],
                &[[0.525, 0.1, 0.02], [0.325, 0.1, 0.02], [0.325, -0.1, 0.02], [0.525, -0.1, 0.02]],
            ),
            t(
                "task5_stack",
                &[[0.50, -0.05, 0.02], [0.50, -0.2, 0.02], [0.35, -0.2, 0.02], [0.35, -0.05, 0.02]],
                &[[0.425, 0.2, 0.02], [0.425, 0.2, 0.06], [0.425, 0.2, 0.10], [0.425, 0.2, 0.14]],
            ),
        ],
        8 => vec![
            t(
                "task1_quadruple_pnp",
                &[
                    [0.325, -0.15, 0.02],
                    [0.425, -0.15, 0.02],
                    [0.425, -0.05, 0.02],
                    [0.525, -0.05, 0.02],
                    [0.325, 0.05, 0.02],
                    [0.425, 0.05, 0.02],
                    [0.425, 0.15, 0.02],
                    [0.525, 0.15, 0.02],
                ],
                &[
                    [0.525, 0.05, 0.02],
                    [0.425, -0.15, 0.02],
                    [0.425, -0.05, 0.02],
                    [0.325, 0.15, 0.02],
                    [0.525, -0.15, 0.02],
                    [0.425, 0.05, 0.02],
                    [0.425, 0.15, 0.02],
                    [0.325, -0.05, 0.02],
                ],
            ),
            t(
                "task2_octuple_pnp1",
                &[
                    [0.40, -0.15, 0.02],
                    [0.40, -0.05, 0.02],
                    [0.40, 0.05, 0.02],
                    [0.40, 0.15, 0.02],
                    [0.45, -0.15, 0.02],
                    [0.45, -0.05, 0.02],
                    [0.45, 0.05, 0.02],
                    [0.45, 0.15, 0.02],
                ],
                &[
                    [0.525, 0.2, 0.02],
                    [0.525, 0.0, 0.02],
                    [0.525, -0.2, 0.02],
                    [0.425, -0.2, 0.02],
                    [0.325, -0.2, 0.02],
                    [0.325, 0.0, 0.02],
                    [0.325, 0.2, 0.02],
                    [0.425, 0.2, 0.02],
                ],
            ),
            t(
                "task3_octuple_pnp2",
                &[
                    [0.32, -0.15, 0.02],
                    [0.32, 0.05, 0.02],
                    [0.39, -0.05, 0.02],
                    [0.39, 0.15, 0.02],
                    [0.46, -0.15, 0.02],
                    [0.46, 0.05, 0.02],
                    [0.53, -0.05, 0.02],
                    [0.53, 0.15, 0.02],
                ],
                &[
                    [0.32, 0.15, 0.02],
                    [0.46, 0.15, 0.02],
                    [0.39, 0.05, 0.02],
                    [0.53, 0.05, 0.02],
                    [0.32, -0.05, 0.02],
                    [0.46, -0.05, 0.02],
                    [0.39, -0.15, 0.02],
                    [0.53, -0.15, 0.02],
                ],
            ),
            t(
                "task4_stack1",
                &[
                    [0.40, -0.025, 0.02],
                    [0.40, -0.025, 0.06],
                    [0.40, 0.025, 0.02],
                    [0.40, 0.025, 0.06],
                    [0.45, -0.025, 0.02],
                    [0.45, -0.025, 0.06],
                    [0.45, 0.025, 0.02],
                    [0.45, 0.025, 0.06],
                ],
                &[
                    [0.525, 0.05, 0.02],
                    [0.525, -0.05, 0.02],
                    [0.425, -0.15, 0.06],
                    [0.425, -0.15, 0.02],
                    [0.425, 0.15, 0.06],
                    [0.425, 0.15, 0.02],
                    [0.325, -0.05, 0.02],
                    [0.325, 0.05, 0.02],
                ],
            ),
            t(
                "task5_stack2",
                &[
                    [0.50, 0.2, 0.06],
                    [0.50, 0.2, 0.02],
                    [0.50, -0.2, 0.06],
                    [0.50, -0.2, 0.02],
                    [0.35, -0.2, 0.06],
                    [0.35, -0.2, 0.02],
                    [0.35, 0.2, 0.06],
                    [0.35, 0.2, 0.02],
                ],
                &[
                    [0.325, 0.0, 0.02],
                    [0.325, 0.0, 0.06],
                    [0.425, 0.2, 0.02],
                    [0.425, 0.2, 0.06],
                    [0.525, 0.0, 0.02],
                    [0.525, 0.0, 0.06],
                    [0.425, -0.2, 0.02],
                    [0.425, -0.2, 0.06],
                ],
            ),
        ],
        _ => Vec::new(),
    }
}

/// The cube envs' keyword arguments, with ogbench's names and defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CubeConfig {
    /// Number of cubes (`env_type` single = 1, double = 2, triple = 3, quadruple = 4, octuple = 8).
    pub num_cubes: usize,
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing`.
    pub success_timing: SuccessTiming,
    /// `mode`.
    pub mode: Mode,
    /// `reward_task_id`: singletask mode with this task (0 = the default task 2).
    pub reward_task_id: Option<usize>,
    /// `permute_blocks`: shuffle which cube goes where at each task reset.
    pub permute_blocks: bool,
    /// `visualize_info` (colours only; no effect on state observations).
    pub visualize_info: bool,
    /// Pixel observations.
    pub pixels: bool,
    /// `use_oracle_rep`.
    pub use_oracle_rep: bool,
}

/// The keyword arguments every manipulation env takes (ogbench's `ManipSpaceEnv`).
#[derive(Debug, Clone, PartialEq)]
pub struct CommonKwargs {
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing` (default: `pre` for singletask ids, else `post`).
    pub success_timing: SuccessTiming,
    /// `mode`.
    pub mode: Mode,
    /// `reward_task_id` (0 means the family's default task).
    pub reward_task_id: Option<usize>,
    /// `visualize_info`.
    pub visualize_info: bool,
    /// `ob_type="pixels"` (or nspg's `obs_type="pixels"`).
    pub pixels: bool,
    /// `pixel_transparent_arm`.
    pub transparent_arm: bool,
    /// `use_oracle_rep`: `info["goal"]` is the oracle representation (cube positions, button
    /// states) instead of the goal observation.
    pub use_oracle_rep: bool,
}

impl CommonKwargs {
    /// Reads them; `singletask` is the registered id's task, `default_task` the family's,
    /// `visual` whether the id is a `visual-` one (pixels, no info colours by default).
    pub fn read(kw: &mut Kwargs, env: &str, singletask: Option<usize>, default_task: usize, visual: bool) -> Result<Self> {
        let bad = |key: &str, reason: String| EnvError::BadKwarg { env: env.to_string(), key: key.into(), reason };
        let pixels = kw.pixel_obs(visual)?;
        let success_timing = match kw.opt_string("success_timing")?.as_deref() {
            None if singletask.is_some() => SuccessTiming::Pre,
            None => SuccessTiming::Post,
            Some("pre") => SuccessTiming::Pre,
            Some("post") => SuccessTiming::Post,
            Some(o) => return Err(bad("success_timing", format!("'{o}' is not pre or post"))),
        };
        let mode = match kw.opt_string("mode")?.as_deref() {
            None | Some("task") => Mode::Task,
            Some("data_collection") => Mode::DataCollection,
            Some(o) => return Err(bad("mode", format!("unknown mode '{o}' (valid: task, data_collection)"))),
        };
        let reward_task_id = match kw.ignored("reward_task_id") {
            None => singletask,
            Some(serde_json::Value::Null) => None,
            Some(v) => match v.as_u64() {
                Some(0) => Some(default_task),
                Some(i @ 1..=5) => Some(i as usize),
                _ => return Err(bad("reward_task_id", format!("{v} is not a task id (0 = default, or 1..=5)"))),
            },
        };
        for (key, want) in [("physics_timestep", 0.002), ("control_timestep", 0.05)] {
            if let Some(v) = kw.ignored(key)
                && v.as_f64() != Some(want)
            {
                return Err(bad(key, format!("only ogbench's {want} is supported, got {v}")));
            }
        }
        Ok(Self {
            use_oracle_rep: kw.bool("use_oracle_rep", false)?,
            transparent_arm: kw.bool("pixel_transparent_arm", true)?,
            terminate_at_goal: kw.bool("terminate_at_goal", true)?,
            success_timing,
            mode,
            reward_task_id,
            visualize_info: kw.bool("visualize_info", !visual)?,
            pixels,
        })
    }
}

/// Checks `options.task_id` against the mode and the number of tasks.
pub fn check_task_option(options: &ResetOptions, mode: Mode, num_tasks: usize) -> Result<()> {
    match (options.task_id, mode) {
        (None, _) => Ok(()),
        (Some(_), Mode::DataCollection) => {
            Err(EnvError::BadResetOption { key: "task_id".into(), reason: "data-collection mode has no evaluation tasks".into() })
        }
        (Some(t), Mode::Task) if (1..=num_tasks).contains(&t) => Ok(()),
        (Some(t), Mode::Task) => {
            Err(EnvError::BadResetOption { key: "task_id".into(), reason: format!("{t} is not a task id (1..={num_tasks})") })
        }
    }
}

impl CubeConfig {
    /// Reads the keyword arguments over the defaults of a registered id.
    pub fn from_kwargs(kw: &mut Kwargs, num_cubes: usize, singletask: Option<usize>, visual: bool) -> Result<(Self, CommonKwargs)> {
        let objects = crate::manipulation::scene::Objects::Cubes(num_cubes);
        let c = CommonKwargs::read(kw, &objects.family(), singletask, objects.default_task(), visual)?;
        Ok((
            Self {
                num_cubes,
                terminate_at_goal: c.terminate_at_goal,
                success_timing: c.success_timing,
                mode: c.mode,
                reward_task_id: c.reward_task_id,
                permute_blocks: kw.bool("permute_blocks", singletask.is_none())?,
                visualize_info: c.visualize_info,
                pixels: c.pixels,
                use_oracle_rep: c.use_oracle_rep,
            },
            c,
        ))
    }
}

/// Info keys per cube (static names for the info dict).
const BLOCK_POS: [&str; 24] = indexed_keys!("privileged/block_", "_pos");
const BLOCK_QUAT: [&str; 24] = indexed_keys!("privileged/block_", "_quat");
const BLOCK_YAW: [&str; 24] = indexed_keys!("privileged/block_", "_yaw");

/// The cube task over the composed scene.
#[derive(Debug)]
pub struct CubeTask {
    cfg: CubeConfig,
    arm: Arm,
    cube_qpos: Vec<usize>,
    cube_mocap: Vec<usize>,
    cube_geom: Vec<usize>,
    target_geom: Vec<usize>,
    tasks: Vec<CubeTaskInfo>,
    target_block: usize,
    /// The state before the last step (ogbench's `_prev_qpos`/`_prev_qvel`).
    prev_qpos: Vec<f64>,
    prev_qvel: Vec<f64>,
    ep: Episode,
}

impl CubeTask {
    /// The task for the compiled scene in `physics` (at qpos0, after `mj_resetData` + `mj_forward`).
    pub fn new(cfg: CubeConfig, physics: &mut Physics, ik: DiffIk) -> Result<Self> {
        if tasks(cfg.num_cubes).is_empty() {
            return Err(EnvError::BadKwarg {
                env: format!("cube-{}", cfg.num_cubes),
                key: "env_type".into(),
                reason: "ogbench defines cube envs of 1, 2, 3, 4 or 8 cubes".into(),
            });
        }
        physics.reset();
        physics.forward();
        let arm = Arm::new(physics, ik, [[0.25, -0.35, 0.20], [0.6, 0.35, 0.35]])?;
        let m = physics.model();
        let mut cube_qpos = Vec::new();
        let mut cube_mocap = Vec::new();
        let mut cube_geom = Vec::new();
        let mut target_geom = Vec::new();
        for i in 0..cfg.num_cubes {
            cube_geom.push(id(m, MjtObjBase::mjOBJ_GEOM, "geom", &format!("object_{i}"))?);
            target_geom.push(id(m, MjtObjBase::mjOBJ_GEOM, "geom", &format!("target_object_{i}"))?);
            let j = id(m, MjtObjBase::mjOBJ_JOINT, "joint", &format!("object_joint_{i}"))?;
            cube_qpos.push(m.jnt_qposadr()[j] as usize);
            let b = id(m, MjtObjBase::mjOBJ_BODY, "body", &format!("object_target_{i}"))?;
            cube_mocap.push(m.body_mocapid()[b] as usize);
        }
        let d = physics.data();
        Ok(Self {
            tasks: tasks(cfg.num_cubes),
            arm,
            cube_qpos,
            cube_mocap,
            cube_geom,
            target_geom,
            target_block: 0,
            prev_qpos: d.qpos().to_vec(),
            prev_qvel: d.qvel().to_vec(),
            ep: Episode::default(),
            cfg,
        })
    }

    /// The current evaluation task (1-based), if any.
    pub fn task_id(&self) -> Option<usize> {
        self.ep.cur_task.map(|t| t + 1)
    }

    fn cube_pos(&self, p: &Physics, i: usize) -> [f64; 3] {
        let a = self.cube_qpos[i];
        let q = p.data().qpos();
        [q[a], q[a + 1], q[a + 2]]
    }

    fn cube_quat(&self, p: &Physics, i: usize) -> Quat {
        let a = self.cube_qpos[i] + 3;
        let q = p.data().qpos();
        [q[a], q[a + 1], q[a + 2], q[a + 3]]
    }

    fn successes(&self, p: &Physics) -> Vec<bool> {
        (0..self.cfg.num_cubes)
            .map(|i| {
                let c = self.cube_pos(p, i);
                let t = p.data().mocap_pos()[self.cube_mocap[i]];
                let d = ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2)).sqrt();
                d <= SUCCESS_RADIUS
            })
            .collect()
    }

    fn reward(&self, p: &Physics) -> f64 {
        match self.cfg.reward_task_id {
            None => f64::from(u8::from(self.ep.success)),
            Some(_) => {
                let s = self.successes(p);
                (s.iter().filter(|&&x| x).count() as f64) - s.len() as f64
            }
        }
    }

    fn terminated(&self) -> bool {
        self.cfg.terminate_at_goal && self.ep.success
    }

    /// `post_step`: the success flag of the current state, and the colours that show it.
    fn post_step(&mut self, p: &mut Physics) {
        let s = self.successes(p);
        self.ep.success = match self.cfg.mode {
            Mode::DataCollection => s[self.target_block],
            Mode::Task => s.iter().all(|&x| x),
        };
        for (i, &ok) in s.iter().enumerate() {
            let show = self.cfg.visualize_info && (self.cfg.mode == Mode::Task || i == self.target_block);
            self.set_target_alpha(p, i, if show { 0.2 } else { 0.0 });
            let c = if self.cfg.visualize_info && ok { colors::CUBES_SUCCESS[i % 8] } else { colors::CUBES[i % 8] };
            if let Some(mut rgba) = p.geom_rgba(self.cube_geom[i]) {
                rgba[..3].copy_from_slice(&c[..3]);
                p.set_geom_rgba(self.cube_geom[i], rgba);
            }
        }
    }

    fn set_target_alpha(&self, p: &mut Physics, i: usize, alpha: f32) {
        if let Some(mut rgba) = p.geom_rgba(self.target_geom[i]) {
            rgba[3] = alpha;
            p.set_geom_rgba(self.target_geom[i], rgba);
        }
    }

    /// The episode's colours: each cube its colour, each target the cube's colour (its alpha kept).
    fn set_colors(&self, p: &mut Physics) {
        for i in 0..self.cfg.num_cubes {
            p.set_geom_rgba(self.cube_geom[i], colors::CUBES[i % 8]);
            if let Some(mut rgba) = p.geom_rgba(self.target_geom[i]) {
                rgba[..3].copy_from_slice(&colors::CUBES[i % 8][..3]);
                p.set_geom_rgba(self.target_geom[i], rgba);
            }
        }
    }

    /// `pre_step`: remember the state before the physics advances.
    fn pre_step(&mut self, p: &Physics) {
        self.prev_qpos.copy_from_slice(p.data().qpos());
        self.prev_qvel.copy_from_slice(p.data().qvel());
    }

    fn set_cube(&self, p: &mut Physics, i: usize, pos: [f64; 3], quat: Quat) {
        let a = self.cube_qpos[i];
        let q = p.data_mut().qpos_mut();
        q[a..a + 3].copy_from_slice(&pos);
        q[a + 3..a + 7].copy_from_slice(&quat);
    }

    fn set_target(&self, p: &mut Physics, i: usize, pos: [f64; 3], quat: Quat) {
        let m = self.cube_mocap[i];
        p.data_mut().mocap_pos_mut()[m] = pos;
        p.data_mut().mocap_quat_mut()[m] = quat;
    }

    /// One full env step without the time limit (the reset's stabilising steps).
    fn inner_step(&mut self, p: &mut Physics, action: &[f64]) {
        let mut ctrl = p.data().ctrl().to_vec();
        self.arm.control(p, action, &mut ctrl);
        self.pre_step(p);
        let _ = p.step(&ctrl, 25, true);
        self.post_step(p);
    }

    /// Each cube's target position (the task's goal in task mode, after `permute_blocks`).
    pub fn targets(&self, p: &Physics) -> Vec<[f64; 3]> {
        self.cube_mocap.iter().map(|&m| p.data().mocap_pos()[m]).collect()
    }

    /// `set_new_target` (data-collection mode): a new target cube and pose, p_stack = 0.5.
    pub fn set_new_target(&mut self, p: &mut Physics, rng: &mut Rng, p_stack: f64) {
        let n = self.cfg.num_cubes;
        let xyz: Vec<[f64; 3]> = (0..n).map(|i| self.cube_pos(p, i)).collect();
        let top: Vec<usize> = (0..n)
            .filter(|&i| {
                !(0..n).any(|j| {
                    j != i && xyz[j][2] > xyz[i][2] && ((xyz[i][0] - xyz[j][0]).powi(2) + (xyz[i][1] - xyz[j][1]).powi(2)).sqrt() < 0.02
                })
            })
            .collect();
        self.target_block = top[(rng.next_f64() * top.len() as f64) as usize % top.len()];
        let stack = top.len() >= 2 && rng.next_f64() < p_stack;
        let pos = if stack {
            let others: Vec<usize> = top.iter().copied().filter(|&b| b != self.target_block).collect();
            let b = others[(rng.next_f64() * others.len() as f64) as usize % others.len()];
            let bp = xyz[b];
            [bp[0], bp[1], bp[2] + 0.04]
        } else {
            [rng.uniform(0.3, 0.55), rng.uniform(-0.3, 0.3), 0.02]
        };
        let yaw = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
        for i in 0..n {
            if i == self.target_block {
                self.set_target(p, i, pos, lie::from_z(yaw));
            } else {
                self.set_target(p, i, [0.0, 0.0, -0.3], [1.0, 0.0, 0.0, 0.0]);
            }
        }
        for i in 0..n {
            let show = self.cfg.visualize_info && i == self.target_block;
            self.set_target_alpha(p, i, if show { 0.2 } else { 0.0 });
        }
    }

    /// ogbench's `compute_oracle_observation`: each cube's position, centred and scaled.
    pub fn oracle_observation(&self, p: &Physics) -> Vec<f64> {
        (0..self.cfg.num_cubes)
            .flat_map(|i| {
                let c = self.cube_pos(p, i);
                (0..3).map(move |k| (c[k] - XYZ_CENTER[k]) * XYZ_SCALER)
            })
            .collect()
    }

    /// `_cur_goal_ob`: the observation (or with `use_oracle_rep` the oracle representation) of
    /// the goal state.
    fn goal_observation(&self, p: &Physics) -> Vec<f64> {
        if self.cfg.use_oracle_rep {
            return self.oracle_observation(p);
        }
        let mut ob = Vec::with_capacity(self.obs_dim());
        self.observe(p, &mut ob);
        ob
    }

    /// `compute_ob_info`, in ogbench's key order.
    pub fn ob_info(&self, p: &Physics) -> Info {
        let d = p.data();
        let mut info = Info::with_capacity(24);
        let v = InfoValue::Vector;
        self.arm.info(p, &mut info);
        for i in 0..self.cfg.num_cubes {
            let q = self.cube_quat(p, i);
            info.insert(BLOCK_POS[i], v(self.cube_pos(p, i).to_vec()));
            info.insert(BLOCK_QUAT[i], v(q.to_vec()));
            info.insert(BLOCK_YAW[i], v(vec![lie::yaw(&q)]));
        }
        if self.cfg.mode == Mode::DataCollection {
            let m = self.cube_mocap[self.target_block];
            info.insert("privileged/target_task", InfoValue::Text("cube".into()));
            info.insert("privileged/target_block", InfoValue::Int(self.target_block as i64));
            info.insert("privileged/target_block_pos", v(d.mocap_pos()[m].to_vec()));
            info.insert("privileged/target_block_yaw", v(vec![lie::yaw(&d.mocap_quat()[m])]));
        }
        arm::state_info(p, &self.prev_qpos, &self.prev_qvel, &mut info);
        info
    }
}

impl Task for CubeTask {
    fn task_infos(&self) -> Vec<serde_json::Value> {
        let infos = self.tasks.iter().map(|t| serde_json::json!({"task_name": t.name, "init_xyzs": t.init, "goal_xyzs": t.goal}));
        infos.collect()
    }

    fn obs_dim(&self) -> usize {
        19 + 9 * self.cfg.num_cubes
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        self.arm.observe(p, out);
        for i in 0..self.cfg.num_cubes {
            let c = self.cube_pos(p, i);
            out.extend((0..3).map(|k| (c[k] - XYZ_CENTER[k]) * XYZ_SCALER));
            let q = self.cube_quat(p, i);
            out.extend_from_slice(&q);
            let y = lie::yaw(&q);
            out.push(y.cos());
            out.push(y.sin());
        }
    }

    manip_task_constants!();

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()> {
        p.forward();
        self.set_colors(p);
        self.arm.go_home(p);
        let n = self.cfg.num_cubes;
        match self.cfg.mode {
            Mode::DataCollection => {
                self.ep.no_task();
                self.arm.initialize(p, rng);
                for i in 0..n {
                    let xy = [rng.uniform(0.3, 0.55), rng.uniform(-0.3, 0.3)];
                    let yaw = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
                    self.set_cube(p, i, [xy[0], xy[1], 0.02], lie::from_z(yaw));
                }
                self.set_new_target(p, rng, 0.5);
            }
            Mode::Task => {
                let t = self.ep.choose_task(self.cfg.reward_task_id, options, rng, self.tasks.len());
                let mut perm: Vec<usize> = (0..n).collect();
                if self.cfg.permute_blocks {
                    for i in (1..n).rev() {
                        let j = (rng.next_f64() * (i + 1) as f64) as usize % (i + 1);
                        perm.swap(i, j);
                    }
                }
                let info = self.tasks[t].clone();
                let init: Vec<[f64; 3]> = perm.iter().map(|&k| info.init[k]).collect();
                let goal: Vec<[f64; 3]> = perm.iter().map(|&k| info.goal[k]).collect();
                let saved_qpos = p.data().qpos().to_vec();
                let saved_qvel = p.data().qvel().to_vec();
                self.arm.initialize(p, rng);
                for (i, &g) in goal.iter().enumerate() {
                    self.set_cube(p, i, g, [1.0, 0.0, 0.0, 0.0]);
                    self.set_target(p, i, g, [1.0, 0.0, 0.0, 0.0]);
                }
                p.forward();
                for _ in 0..2 {
                    let a: Vec<f64> = (0..5).map(|_| f64::from(rng.uniform(-1.0, 1.0) as f32)).collect();
                    self.inner_step(p, &a);
                }
                let ob = self.goal_observation(p);
                self.ep.keep_goal(p, ob, self.cfg.pixels && !self.cfg.use_oracle_rep, options.render_goal);
                p.data_mut().qpos_mut().copy_from_slice(&saved_qpos);
                p.data_mut().qvel_mut().copy_from_slice(&saved_qvel);
                self.arm.initialize(p, rng);
                for i in 0..n {
                    let mut pos = init[i];
                    pos[0] += rng.uniform(-0.01, 0.01);
                    pos[1] += rng.uniform(-0.01, 0.01);
                    let yaw = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
                    self.set_cube(p, i, pos, lie::from_z(yaw));
                    self.set_target(p, i, goal[i], [1.0, 0.0, 0.0, 0.0]);
                }
            }
        }
        self.pre_step(p);
        p.forward();
        self.post_step(p);
        self.ep.success = false;
        // CustomMuJoCoEnv.reset's own mj_forward after initialize_episode.
        p.forward();
        Ok(())
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        self.ep.pre = (self.cfg.success_timing == SuccessTiming::Pre).then(|| (self.ep.success, self.reward(p), self.terminated()));
        self.arm.control(p, action, ctrl);
        self.pre_step(p);
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        self.post_step(p);
        let pre = self.ep.pre.take();
        Ok(Episode::outcome(pre, self.ep.success, || (self.reward(p), self.terminated()), self.ob_info(p)))
    }

    fn reset_info(&self, p: &Physics) -> Info {
        self.ep.reset_info(self.ob_info(p), !self.cfg.pixels || self.cfg.use_oracle_rep)
    }

    fn take_goal_scene(&mut self) -> Option<GoalScene> {
        self.ep.goal_scene.take()
    }

    fn task_state(&self) -> Vec<(String, Vec<f64>)> {
        let mut state = self.ep.state();
        state.push(("target_block".into(), vec![self.target_block as f64]));
        state
    }

    fn set_task_state(&mut self, _p: &mut Physics, key: &str, value: &[f64]) -> Result<bool> {
        if key == "target_block" {
            self.target_block = episode::index(key, value, self.cfg.num_cubes, "a cube index")?;
            return Ok(true);
        }
        self.ep.set_state(key, value, self.tasks.len())
    }
}
