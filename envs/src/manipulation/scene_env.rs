//! OGBench's `scene` (ogbench 1.2.2 `SceneEnv`): one cube, two lock buttons, a drawer and a
//! sliding window; state observations, task and data-collection modes, goal-conditioned and
//! singletask ids.
//!
//! Button 0 locks the drawer and button 1 the window: a button toggles when its joint crosses
//! −0.02 downward within one control step, and a locked fixture's joint damping is 1e6 (2 when
//! unlocked), its handle red (white when unlocked). The lock states live in the task, not in
//! qpos, and they change the compiled model (damping, colours), so an exact replay needs them
//! (`button_states` in the full state, with the targets: `target_button_states`,
//! `target_drawer_pos`, `target_window_pos`, `target_task`, `target_block`, `target_button`).
//! After each step the scene calls `mj_forward` (ogbench's `_apply_button_states`), so its
//! positions are current, as the puzzles'.

use crate::env::{Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::manipulation::arm::{self, Arm, XYZ_CENTER, XYZ_SCALER, colors, id};
use crate::manipulation::cube::{CommonKwargs, Mode, SUCCESS_RADIUS, SuccessTiming};
use crate::manipulation::episode::{self, Episode};
use crate::manipulation::ik::DiffIk;
use crate::manipulation::lie::{self, Quat};
use crate::manipulation::puzzle::PRESS;
use crate::manipulation::scene::Objects;
use crate::mujoco_env::{GoalScene, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};
use mujoco_rs::prelude::*;

/// The lock buttons.
pub const NUM_BUTTONS: usize = 2;
/// The drawer joint's range (closed at 0, open at −0.16).
pub const DRAWER_RANGE: [f64; 2] = [-0.16, 0.0];
/// The window joint's range (closed at 0, open at 0.2).
pub const WINDOW_RANGE: [f64; 2] = [0.0, 0.2];
/// A fixture is at its target within this distance.
pub const FIXTURE_RADIUS: f64 = 0.04;
/// A locked fixture's joint damping (ogbench: high enough to hold, low enough to stay stable).
pub const LOCKED_DAMPING: f64 = 1e6;
/// An unlocked fixture's joint damping.
pub const UNLOCKED_DAMPING: f64 = 2.0;
/// Where a cube put in the drawer goes (`_drawer_center`).
pub const DRAWER_CENTER: [f64; 3] = [0.33, -0.24, 0.066];
/// `SceneEnv`'s narrower cube and target sampling bounds (x, y).
pub const OBJECT_BOUNDS: [[f64; 2]; 2] = [[0.3, -0.07], [0.45, 0.18]];
/// `SceneEnv`'s arm sampling bounds.
pub const ARM_BOUNDS: [[f64; 3]; 2] = [[0.25, -0.2, 0.20], [0.6, 0.2, 0.35]];
/// `ManipSpaceEnv._workspace_bounds`: a cube 0.2 beyond them is reset (task mode).
const WORKSPACE: [[f64; 3]; 2] = [[0.25, -0.35, 0.02], [0.6, 0.35, 0.35]];
const BUTTON_SCALER: f64 = 120.0;
const DRAWER_SCALER: f64 = 18.0;
const WINDOW_SCALER: f64 = 15.0;
/// ogbench's `white` (an unlocked button and handle).
const WHITE: colors::Rgba = [0.9, 0.9, 0.9, 1.0];
const STATE_KEYS: [&str; 2] = ["privileged/button_0_state", "privileged/button_1_state"];
const POS_KEYS: [&str; 2] = ["privileged/button_0_pos", "privileged/button_1_pos"];
const VEL_KEYS: [&str; 2] = ["privileged/button_0_vel", "privileged/button_1_vel"];

/// What a data-collection target asks for (`_target_task`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SubTask {
    /// Move the cube to a pose (on the table or into the open drawer).
    Cube,
    /// Toggle one button.
    Button,
    /// Open or close the drawer.
    Drawer,
    /// Open or close the window.
    Window,
}

impl SubTask {
    /// In ogbench's order (`['cube', 'button', 'drawer', 'window']`).
    pub const ALL: [SubTask; 4] = [SubTask::Cube, SubTask::Button, SubTask::Drawer, SubTask::Window];

    /// ogbench's name (`privileged/target_task`).
    pub fn name(self) -> &'static str {
        match self {
            SubTask::Cube => "cube",
            SubTask::Button => "button",
            SubTask::Drawer => "drawer",
            SubTask::Window => "window",
        }
    }
}

/// One evaluation task: the start and the goal of every object.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneTaskInfo {
    /// ogbench's task name.
    pub name: &'static str,
    /// The start.
    pub init: SceneLayout,
    /// The goal.
    pub goal: SceneLayout,
}

/// Where the objects are: the cube, the lock states, the drawer and window joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneLayout {
    /// The cube's position.
    pub block: [f64; 3],
    /// The two buttons' states (1 = unlocked).
    pub buttons: [u8; 2],
    /// The drawer joint.
    pub drawer: f64,
    /// The window joint.
    pub window: f64,
}

/// A scene's state and targets as [`SceneTask::board`] reads them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneBoard {
    /// The cube's position.
    pub cube: [f64; 3],
    /// The cube's target position.
    pub cube_target: [f64; 3],
    /// The lock states (1 = unlocked): button 0 the drawer's, button 1 the window's.
    pub states: [u8; 2],
    /// Their targets.
    pub target_states: [u8; 2],
    /// Where each button's top is.
    pub button_tops: [[f64; 3]; 2],
    /// The drawer joint and its target.
    pub drawer: f64,
    /// The drawer joint's target.
    pub target_drawer: f64,
    /// Where the drawer's handle is when the drawer is at its target.
    pub drawer_target_handle: [f64; 3],
    /// The window joint.
    pub window: f64,
    /// The window joint's target.
    pub target_window: f64,
    /// Where the window's handle is when the window is at its target.
    pub window_target_handle: [f64; 3],
}

/// `scene`'s 5 evaluation tasks (ogbench 1.2.2's `SceneEnv.set_tasks`).
pub fn tasks() -> Vec<SceneTaskInfo> {
    let l = |block: [f64; 3], buttons: [u8; 2], drawer: f64, window: f64| SceneLayout { block, buttons, drawer, window };
    let in_drawer = [0.33, -0.356, 0.065986];
    vec![
        SceneTaskInfo {
            name: "task1_open",
            init: l([0.35, 0.05, 0.02], [1, 1], 0.0, 0.0),
            goal: l([0.35, 0.05, 0.02], [1, 1], -0.16, 0.2),
        },
        SceneTaskInfo {
            name: "task2_unlock_and_lock",
            init: l([0.35, -0.05, 0.02], [0, 0], -0.16, 0.2),
            goal: l([0.35, -0.05, 0.02], [0, 0], 0.0, 0.0),
        },
        SceneTaskInfo {
            name: "task3_rearrange_medium",
            init: l([0.4, -0.05, 0.02], [1, 0], 0.0, 0.2),
            goal: l([0.4, 0.15, 0.02], [1, 1], -0.16, 0.0),
        },
        SceneTaskInfo { name: "task4_put_in_drawer", init: l([0.35, 0.05, 0.02], [0, 0], 0.0, 0.0), goal: l(in_drawer, [1, 0], 0.0, 0.0) },
        SceneTaskInfo { name: "task5_rearrange_hard", init: l([0.35, 0.15, 0.02], [0, 0], 0.0, 0.0), goal: l(in_drawer, [0, 0], 0.0, 0.2) },
    ]
}

/// `scene`'s keyword arguments, with ogbench's names and defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneConfig {
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing`.
    pub success_timing: SuccessTiming,
    /// `mode`.
    pub mode: Mode,
    /// `reward_task_id`: singletask mode with this task (0 = the default task 2).
    pub reward_task_id: Option<usize>,
    /// `permute_blocks` (one cube: nothing to permute; kept for ogbench's signature).
    pub permute_blocks: bool,
    /// `visualize_info` (colours only; no effect on state observations).
    pub visualize_info: bool,
    /// Pixel observations.
    pub pixels: bool,
    /// `use_oracle_rep`.
    pub use_oracle_rep: bool,
}

impl SceneConfig {
    /// Reads the keyword arguments over the defaults of a registered id.
    pub fn from_kwargs(kw: &mut Kwargs, singletask: Option<usize>, visual: bool) -> Result<(Self, CommonKwargs)> {
        let c = CommonKwargs::read(kw, "scene", singletask, Objects::Scene.default_task(), visual)?;
        Ok((
            Self {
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

/// The compiled scene's element ids the task reads and recolours.
#[derive(Debug)]
struct Ids {
    cube_qpos: usize,
    cube_dof: usize,
    cube_mocap: usize,
    cube_geom: usize,
    target_geom: usize,
    button_qpos: [usize; 2],
    button_dof: [usize; 2],
    button_geom: [usize; 2],
    button_top: [usize; 2],
    drawer_qpos: usize,
    drawer_dof: usize,
    window_qpos: usize,
    window_dof: usize,
    drawer_material: usize,
    window_material: usize,
    drawer_site: usize,
    drawer_target_site: usize,
    window_site: usize,
    window_target_site: usize,
}

impl Ids {
    fn new(m: &MjModel) -> Result<Self> {
        let joint = |name: &str| id(m, MjtObjBase::mjOBJ_JOINT, "joint", name);
        let site = |name: &str| id(m, MjtObjBase::mjOBJ_SITE, "site", name);
        let material = |name: &str| id(m, MjtObjBase::mjOBJ_MATERIAL, "material", name);
        let geom = |name: &str| id(m, MjtObjBase::mjOBJ_GEOM, "geom", name);
        let (cube, drawer, window) = (joint("object_joint_0")?, joint("drawer_slide")?, joint("window_slide")?);
        let buttons = [joint("buttonbox_joint_0")?, joint("buttonbox_joint_1")?];
        let target_body = id(m, MjtObjBase::mjOBJ_BODY, "body", "object_target_0")?;
        let qpos = |j: usize| m.jnt_qposadr()[j] as usize;
        let dof = |j: usize| m.jnt_dofadr()[j] as usize;
        Ok(Self {
            cube_qpos: qpos(cube),
            cube_dof: dof(cube),
            cube_mocap: m.body_mocapid()[target_body] as usize,
            cube_geom: geom("object_0")?,
            target_geom: geom("target_object_0")?,
            button_qpos: buttons.map(qpos),
            button_dof: buttons.map(dof),
            button_geom: [geom("btngeom_0")?, geom("btngeom_1")?],
            button_top: [site("btntop_0")?, site("btntop_1")?],
            drawer_qpos: qpos(drawer),
            drawer_dof: dof(drawer),
            window_qpos: qpos(window),
            window_dof: dof(window),
            drawer_material: material("drawer_handle")?,
            window_material: material("window_handle")?,
            drawer_site: site("drawer_handle_center")?,
            drawer_target_site: site("drawer_handle_center_target")?,
            window_site: site("window_handle_center")?,
            window_target_site: site("window_handle_center_target")?,
        })
    }
}

/// The scene task over the composed scene.
#[derive(Debug)]
pub struct SceneTask {
    cfg: SceneConfig,
    arm: Arm,
    ids: Ids,
    tasks: Vec<SceneTaskInfo>,
    states: [u8; 2],
    prev_states: [u8; 2],
    target_states: [u8; 2],
    target_task: SubTask,
    target_button: usize,
    target_drawer: f64,
    target_window: f64,
    prev_qpos: Vec<f64>,
    prev_qvel: Vec<f64>,
    /// Button joint positions before the step (`_prev_ob_info[...pos]`).
    prev_joint: [f64; 2],
    /// Draws the pose of a cube reset after leaving the workspace (seeded at each reset from
    /// the env's generator, so seeded episodes repeat).
    step_rng: Rng,
    ep: Episode,
}

impl SceneTask {
    /// The task for the compiled scene in `physics`.
    pub fn new(cfg: SceneConfig, physics: &mut Physics, ik: DiffIk) -> Result<Self> {
        physics.reset();
        physics.forward();
        let arm = Arm::new(physics, ik, ARM_BOUNDS)?;
        let ids = Ids::new(physics.model())?;
        let d = physics.data();
        Ok(Self {
            tasks: tasks(),
            arm,
            prev_joint: ids.button_qpos.map(|a| d.qpos()[a]),
            ids,
            states: [0; 2],
            prev_states: [0; 2],
            target_states: [0; 2],
            target_task: SubTask::Cube,
            target_button: 0,
            target_drawer: 0.0,
            target_window: 0.0,
            prev_qpos: d.qpos().to_vec(),
            prev_qvel: d.qvel().to_vec(),
            step_rng: Rng::seed_from_u64(0),
            ep: Episode::default(),
            cfg,
        })
    }

    /// The current evaluation task (1-based), if any.
    pub fn task_id(&self) -> Option<usize> {
        self.ep.cur_task.map(|t| t + 1)
    }

    /// The lock states (button 0 unlocks the drawer, button 1 the window; 1 = unlocked).
    pub fn button_states(&self) -> [u8; 2] {
        self.states
    }

    /// The data-collection target.
    pub fn target_task(&self) -> SubTask {
        self.target_task
    }

    fn cube_pos(&self, p: &Physics) -> [f64; 3] {
        let (a, q) = (self.ids.cube_qpos, p.data().qpos());
        [q[a], q[a + 1], q[a + 2]]
    }

    fn cube_quat(&self, p: &Physics) -> Quat {
        let (a, q) = (self.ids.cube_qpos + 3, p.data().qpos());
        [q[a], q[a + 1], q[a + 2], q[a + 3]]
    }

    fn set_cube(&self, p: &mut Physics, pos: [f64; 3], quat: Quat) {
        let a = self.ids.cube_qpos;
        let q = p.data_mut().qpos_mut();
        q[a..a + 3].copy_from_slice(&pos);
        q[a + 3..a + 7].copy_from_slice(&quat);
    }

    fn set_target(&self, p: &mut Physics, pos: [f64; 3], quat: Quat) {
        let m = self.ids.cube_mocap;
        p.data_mut().mocap_pos_mut()[m] = pos;
        p.data_mut().mocap_quat_mut()[m] = quat;
    }

    fn drawer(&self, p: &Physics) -> f64 {
        p.data().qpos()[self.ids.drawer_qpos]
    }

    fn window(&self, p: &Physics) -> f64 {
        p.data().qpos()[self.ids.window_qpos]
    }

    fn set_drawer_target(&mut self, p: &mut Physics, pos: f64) {
        self.target_drawer = pos;
        p.set_site_pos_axis(self.ids.drawer_target_site, 1, pos);
    }

    fn set_window_target(&mut self, p: &mut Physics, pos: f64) {
        self.target_window = pos;
        p.set_site_pos_axis(self.ids.window_target_site, 0, pos);
    }

    fn set_target_alpha(&self, p: &mut Physics, alpha: f32) {
        if let Some(mut rgba) = p.geom_rgba(self.ids.target_geom) {
            rgba[3] = alpha;
            p.set_geom_rgba(self.ids.target_geom, rgba);
        }
    }

    /// `_apply_button_states`: button and handle colours, the locks' damping, then `mj_forward`.
    fn apply_button_states(&self, p: &mut Physics) {
        for (i, &g) in self.ids.button_geom.iter().enumerate() {
            p.set_geom_rgba(g, if self.states[i] == 0 { colors::BUTTON_OFF } else { WHITE });
        }
        for (state, dof, material) in [
            (self.states[0], self.ids.drawer_dof, self.ids.drawer_material),
            (self.states[1], self.ids.window_dof, self.ids.window_material),
        ] {
            let locked = state == 0;
            p.set_dof_damping(dof, if locked { LOCKED_DAMPING } else { UNLOCKED_DAMPING });
            p.set_material_rgba(material, if locked { colors::BUTTON_OFF } else { WHITE });
        }
        p.forward();
    }

    /// `_is_in_drawer`: inside the drawer's box, which moves with the drawer.
    fn in_drawer(&self, p: &Physics, pos: [f64; 3]) -> bool {
        let y = p.data().site_xpos()[self.ids.drawer_site][1];
        let lo = [0.21, y - 0.27, 0.0];
        let hi = [0.45, y - 0.07, 0.15];
        (0..3).all(|k| lo[k] <= pos[k] && pos[k] <= hi[k])
    }

    /// `_compute_successes`: the cube, each button, the drawer, the window.
    fn successes(&self, p: &Physics) -> (bool, [bool; 2], bool, bool) {
        let c = self.cube_pos(p);
        let t = p.data().mocap_pos()[self.ids.cube_mocap];
        let cube = ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2)).sqrt() <= SUCCESS_RADIUS;
        let buttons = [self.states[0] == self.target_states[0], self.states[1] == self.target_states[1]];
        let drawer = (self.drawer(p) - self.target_drawer).abs() <= FIXTURE_RADIUS;
        let window = (self.window(p) - self.target_window).abs() <= FIXTURE_RADIUS;
        (cube, buttons, drawer, window)
    }

    fn reward(&self, p: &Physics) -> f64 {
        match self.cfg.reward_task_id {
            None => f64::from(u8::from(self.ep.success)),
            Some(_) => {
                let (c, b, d, w) = self.successes(p);
                let all = [c, b[0], b[1], d, w];
                all.iter().filter(|&&x| x).count() as f64 - all.len() as f64
            }
        }
    }

    fn terminated(&self) -> bool {
        self.cfg.terminate_at_goal && self.ep.success
    }

    fn pre_step(&mut self, p: &Physics) {
        self.prev_states = self.states;
        self.prev_qpos.copy_from_slice(p.data().qpos());
        self.prev_qvel.copy_from_slice(p.data().qvel());
        self.prev_joint = self.ids.button_qpos.map(|a| p.data().qpos()[a]);
    }

    /// A cube position and yaw drawn in the object sampling bounds (z = 0.02).
    fn random_cube(rng: &mut Rng) -> ([f64; 3], Quat) {
        let [lo, hi] = OBJECT_BOUNDS;
        let xy = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])];
        let yaw = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
        ([xy[0], xy[1], 0.02], lie::from_z(yaw))
    }

    /// `post_step`: the task mode's out-of-bounds cube reset, button toggles,
    /// `_apply_button_states` (its `mj_forward`), success and its colours.
    fn post_step(&mut self, p: &mut Physics, rng: &mut Rng) {
        if self.cfg.mode == Mode::Task {
            let c = self.cube_pos(p);
            let out = (0..3).any(|k| c[k] <= WORKSPACE[0][k] - 0.2 || c[k] >= WORKSPACE[1][k] + 0.2);
            if out {
                // ogbench prints "Numerical instability detected. Resetting cube positions." here.
                let (pos, quat) = Self::random_cube(rng);
                self.set_cube(p, pos, quat);
                let v = self.ids.cube_dof;
                p.data_mut().qvel_mut()[v..v + 6].fill(0.0);
                p.forward();
            }
        }
        for i in 0..NUM_BUTTONS {
            let cur = p.data().qpos()[self.ids.button_qpos[i]];
            if self.prev_joint[i] > PRESS && cur <= PRESS {
                self.states[i] = (self.states[i] + 1) % 2;
            }
        }
        self.apply_button_states(p);
        let (cube, buttons, drawer, window) = self.successes(p);
        self.ep.success = match self.cfg.mode {
            Mode::DataCollection => match self.target_task {
                SubTask::Cube => cube,
                SubTask::Button => buttons[self.target_button],
                SubTask::Drawer => drawer,
                SubTask::Window => window,
            },
            Mode::Task => cube && buttons[0] && buttons[1] && drawer && window,
        };
        let show = self.cfg.visualize_info;
        self.set_target_alpha(p, if show { 0.2 } else { 0.0 });
        let c = if show && cube { colors::CUBES_SUCCESS[0] } else { colors::CUBES[0] };
        if let Some(mut rgba) = p.geom_rgba(self.ids.cube_geom) {
            rgba[..3].copy_from_slice(&c[..3]);
            p.set_geom_rgba(self.ids.cube_geom, rgba);
        }
    }

    fn inner_step(&mut self, p: &mut Physics, action: &[f64], rng: &mut Rng) {
        let mut ctrl = p.data().ctrl().to_vec();
        self.arm.control(p, action, &mut ctrl);
        self.pre_step(p);
        let _ = p.step(&ctrl, 25, true);
        self.post_step(p, rng);
    }

    /// Where everything is and should be (the task's goal in task mode), for an oracle that
    /// plans a whole task.
    pub fn board(&self, p: &Physics) -> SceneBoard {
        let d = p.data();
        SceneBoard {
            cube: self.cube_pos(p),
            cube_target: d.mocap_pos()[self.ids.cube_mocap],
            states: self.states,
            target_states: self.target_states,
            button_tops: self.ids.button_top.map(|s| d.site_xpos()[s]),
            drawer: self.drawer(p),
            target_drawer: self.target_drawer,
            drawer_target_handle: d.site_xpos()[self.ids.drawer_target_site],
            window: self.window(p),
            target_window: self.target_window,
            window_target_handle: d.site_xpos()[self.ids.window_target_site],
        }
    }

    /// `set_new_target` (data-collection mode): a sub-task drawn with ogbench's weights (the
    /// cube unless it is in the drawer, a button, the drawer and the window, each fixture a
    /// quarter as likely while locked) and its target; the cube goes into the open drawer with
    /// probability 0.3. One cube: `p_stack` never applies (kept for the cube envs' signature).
    pub fn set_new_target(&mut self, p: &mut Physics, rng: &mut Rng, p_stack: f64) {
        let cube_free = !self.in_drawer(p, self.cube_pos(p));
        let weights = [
            if cube_free { 1.0 } else { 0.0 },
            1.0,
            if self.states[0] == 0 { 0.25 } else { 1.0 },
            if self.states[1] == 0 { 0.25 } else { 1.0 },
        ];
        let total: f64 = weights.iter().sum();
        let u = rng.next_f64();
        let mut acc = 0.0;
        self.target_task = SubTask::Window;
        for (k, w) in weights.iter().enumerate() {
            acc += w / total;
            if u < acc {
                self.target_task = SubTask::ALL[k];
                break;
            }
        }
        match self.target_task {
            SubTask::Cube => {
                let into_drawer = self.drawer(p) < -0.12 && rng.next_f64() < 0.3;
                // One cube: never two top cubes to stack (`len(top_blocks) >= 2`).
                let _ = p_stack;
                let pos = if into_drawer {
                    [DRAWER_CENTER[0] + rng.uniform(-0.005, 0.005), DRAWER_CENTER[1] + rng.uniform(-0.005, 0.005), DRAWER_CENTER[2]]
                } else {
                    let [lo, hi] = OBJECT_BOUNDS;
                    [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), 0.02]
                };
                let yaw = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
                self.set_target(p, pos, lie::from_z(yaw));
                self.set_target_alpha(p, if self.cfg.visualize_info { 0.2 } else { 0.0 });
            }
            SubTask::Button => {
                self.target_button = (rng.next_f64() * NUM_BUTTONS as f64) as usize % NUM_BUTTONS;
                self.target_states[self.target_button] = (self.states[self.target_button] + 1) % 2;
            }
            SubTask::Drawer => {
                let t = if self.drawer(p) >= -0.08 { DRAWER_RANGE[0] } else { DRAWER_RANGE[1] };
                self.set_drawer_target(p, t);
            }
            SubTask::Window => {
                let t = if self.window(p) <= 0.1 { WINDOW_RANGE[1] } else { WINDOW_RANGE[0] };
                self.set_window_target(p, t);
            }
        }
        p.data_mut().kinematics();
    }

    /// ogbench's `compute_oracle_observation`: the cube's position (centred, scaled), the lock
    /// states, the drawer and window joints (scaled).
    pub fn oracle_observation(&self, p: &Physics) -> Vec<f64> {
        let c = self.cube_pos(p);
        let mut ob: Vec<f64> = (0..3).map(|k| (c[k] - XYZ_CENTER[k]) * XYZ_SCALER).collect();
        ob.extend(self.states.iter().map(|&s| f64::from(s)));
        ob.push(self.drawer(p) * DRAWER_SCALER);
        ob.push(self.window(p) * WINDOW_SCALER);
        ob
    }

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
        let mut info = Info::with_capacity(48);
        let v = InfoValue::Vector;
        let site_yaw = |s: usize| lie::yaw(&lie::from_matrix(&d.site_xmat()[s]));
        self.arm.info(p, &mut info);
        let q = self.cube_quat(p);
        info.insert("privileged/block_0_pos", v(self.cube_pos(p).to_vec()));
        info.insert("privileged/block_0_quat", v(q.to_vec()));
        info.insert("privileged/block_0_yaw", v(vec![lie::yaw(&q)]));
        for i in 0..NUM_BUTTONS {
            info.insert(STATE_KEYS[i], InfoValue::Int(i64::from(self.states[i])));
            info.insert(POS_KEYS[i], v(vec![d.qpos()[self.ids.button_qpos[i]]]));
            info.insert(VEL_KEYS[i], v(vec![d.qvel()[self.ids.button_dof[i]]]));
        }
        info.insert("privileged/drawer_pos", v(vec![self.drawer(p)]));
        info.insert("privileged/drawer_vel", v(vec![d.qvel()[self.ids.drawer_dof]]));
        info.insert("privileged/drawer_handle_pos", v(d.site_xpos()[self.ids.drawer_site].to_vec()));
        info.insert("privileged/drawer_handle_yaw", v(vec![site_yaw(self.ids.drawer_site)]));
        info.insert("privileged/window_pos", v(vec![self.window(p)]));
        info.insert("privileged/window_vel", v(vec![d.qvel()[self.ids.window_dof]]));
        info.insert("privileged/window_handle_pos", v(d.site_xpos()[self.ids.window_site].to_vec()));
        info.insert("privileged/window_handle_yaw", v(vec![site_yaw(self.ids.window_site)]));
        if self.cfg.mode == Mode::DataCollection {
            let m = self.ids.cube_mocap;
            info.insert("privileged/target_task", InfoValue::Text(self.target_task.name().into()));
            info.insert("privileged/target_block", InfoValue::Int(0));
            info.insert("privileged/target_block_pos", v(d.mocap_pos()[m].to_vec()));
            info.insert("privileged/target_block_yaw", v(vec![lie::yaw(&d.mocap_quat()[m])]));
            info.insert("privileged/target_button", InfoValue::Int(self.target_button as i64));
            info.insert("privileged/target_button_state", InfoValue::Int(i64::from(self.target_states[self.target_button])));
            info.insert("privileged/target_button_top_pos", v(d.site_xpos()[self.ids.button_top[self.target_button]].to_vec()));
            info.insert("privileged/target_drawer_pos", v(vec![self.target_drawer]));
            info.insert("privileged/target_drawer_handle_pos", v(d.site_xpos()[self.ids.drawer_target_site].to_vec()));
            info.insert("privileged/target_window_pos", v(vec![self.target_window]));
            info.insert("privileged/target_window_handle_pos", v(d.site_xpos()[self.ids.window_target_site].to_vec()));
        }
        info.insert("prev_button_states", v(self.prev_states.iter().map(|&s| f64::from(s)).collect()));
        info.insert("button_states", v(self.states.iter().map(|&s| f64::from(s)).collect()));
        arm::state_info(p, &self.prev_qpos, &self.prev_qvel, &mut info);
        info
    }
}

impl Task for SceneTask {
    fn task_infos(&self) -> Vec<serde_json::Value> {
        let layout = |l: &SceneLayout| serde_json::json!({"block_xyzs": [l.block], "button_states": l.buttons, "drawer_pos": l.drawer, "window_pos": l.window});
        let infos = self.tasks.iter().map(|t| serde_json::json!({"task_name": t.name, "init": layout(&t.init), "goal": layout(&t.goal)}));
        infos.collect()
    }

    fn obs_dim(&self) -> usize {
        19 + 9 + 4 * NUM_BUTTONS + 4
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        self.arm.observe(p, out);
        let d = p.data();
        let c = self.cube_pos(p);
        out.extend((0..3).map(|k| (c[k] - XYZ_CENTER[k]) * XYZ_SCALER));
        let q = self.cube_quat(p);
        out.extend_from_slice(&q);
        let y = lie::yaw(&q);
        out.push(y.cos());
        out.push(y.sin());
        for i in 0..NUM_BUTTONS {
            out.push(f64::from(u8::from(self.states[i] == 0)));
            out.push(f64::from(u8::from(self.states[i] == 1)));
            out.push(d.qpos()[self.ids.button_qpos[i]] * BUTTON_SCALER);
            out.push(d.qvel()[self.ids.button_dof[i]]);
        }
        out.push(self.drawer(p) * DRAWER_SCALER);
        out.push(d.qvel()[self.ids.drawer_dof]);
        out.push(self.window(p) * WINDOW_SCALER);
        out.push(d.qvel()[self.ids.window_dof]);
    }

    manip_task_constants!();

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()> {
        self.step_rng = Rng::seed_from_u64(rng.next_u64());
        p.forward();
        p.set_geom_rgba(self.ids.cube_geom, colors::CUBES[0]);
        if let Some(mut rgba) = p.geom_rgba(self.ids.target_geom) {
            rgba[..3].copy_from_slice(&colors::CUBES[0][..3]);
            p.set_geom_rgba(self.ids.target_geom, rgba);
        }
        self.arm.go_home(p);
        match self.cfg.mode {
            Mode::DataCollection => {
                self.ep.no_task();
                self.arm.initialize(p, rng);
                let (pos, quat) = Self::random_cube(rng);
                self.set_cube(p, pos, quat);
                for s in &mut self.states {
                    *s = u8::from(rng.next_f64() < 0.5);
                }
                self.apply_button_states(p);
                p.data_mut().qpos_mut()[self.ids.drawer_qpos] = rng.uniform(DRAWER_RANGE[0], DRAWER_RANGE[1]);
                p.data_mut().qpos_mut()[self.ids.window_qpos] = rng.uniform(WINDOW_RANGE[0], WINDOW_RANGE[1]);
                self.set_new_target(p, rng, 0.5);
            }
            Mode::Task => {
                let t = self.ep.choose_task(self.cfg.reward_task_id, options, rng, self.tasks.len());
                let SceneTaskInfo { init, goal, .. } = self.tasks[t].clone();
                let saved_qpos = p.data().qpos().to_vec();
                let saved_qvel = p.data().qvel().to_vec();
                self.arm.initialize(p, rng);
                self.set_cube(p, goal.block, [1.0, 0.0, 0.0, 0.0]);
                self.set_target(p, goal.block, [1.0, 0.0, 0.0, 0.0]);
                self.states = goal.buttons;
                self.apply_button_states(p);
                p.data_mut().qpos_mut()[self.ids.drawer_qpos] = goal.drawer;
                p.data_mut().qpos_mut()[self.ids.window_qpos] = goal.window;
                p.forward();
                for _ in 0..2 {
                    let a: Vec<f64> = (0..5).map(|_| f64::from(rng.uniform(-1.0, 1.0) as f32)).collect();
                    self.inner_step(p, &a, rng);
                }
                let ob = self.goal_observation(p);
                self.ep.keep_goal(p, ob, self.cfg.pixels && !self.cfg.use_oracle_rep, options.render_goal);
                p.data_mut().qpos_mut().copy_from_slice(&saved_qpos);
                p.data_mut().qvel_mut().copy_from_slice(&saved_qvel);
                self.arm.initialize(p, rng);
                let mut pos = init.block;
                pos[0] += rng.uniform(-0.01, 0.01);
                pos[1] += rng.uniform(-0.01, 0.01);
                let yaw = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
                self.set_cube(p, pos, lie::from_z(yaw));
                self.set_target(p, goal.block, [1.0, 0.0, 0.0, 0.0]);
                self.states = init.buttons;
                self.target_states = goal.buttons;
                self.apply_button_states(p);
                let drawer = (init.drawer + rng.uniform(-0.01, 0.01)).clamp(DRAWER_RANGE[0], DRAWER_RANGE[1]);
                p.data_mut().qpos_mut()[self.ids.drawer_qpos] = drawer;
                self.set_drawer_target(p, goal.drawer);
                let window = (init.window + rng.uniform(-0.01, 0.01)).clamp(WINDOW_RANGE[0], WINDOW_RANGE[1]);
                p.data_mut().qpos_mut()[self.ids.window_qpos] = window;
                self.set_window_target(p, goal.window);
            }
        }
        self.pre_step(p);
        p.forward();
        self.post_step(p, rng);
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
        let mut rng = std::mem::replace(&mut self.step_rng, Rng::seed_from_u64(0));
        self.post_step(p, &mut rng);
        self.step_rng = rng;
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
        let f = |v: &[u8; 2]| v.iter().map(|&s| f64::from(s)).collect();
        let mut state = self.ep.state();
        let sub = SubTask::ALL.iter().position(|&t| t == self.target_task).unwrap_or(0);
        state.extend([
            ("button_states".into(), f(&self.states)),
            ("target_button_states".into(), f(&self.target_states)),
            ("target_button".into(), vec![self.target_button as f64]),
            ("target_task".into(), vec![sub as f64]),
            ("target_block".into(), vec![0.0]),
            ("target_drawer_pos".into(), vec![self.target_drawer]),
            ("target_window_pos".into(), vec![self.target_window]),
        ]);
        state
    }

    fn check_task_state(&self, key: &str, value: &[f64]) -> Result<()> {
        parse_state(key, value, self.tasks.len()).map(|_| ())
    }

    fn set_task_state(&mut self, p: &mut Physics, key: &str, value: &[f64]) -> Result<bool> {
        match parse_state(key, value, self.tasks.len())? {
            StateKey::Buttons(s) => {
                self.states = s;
                self.apply_button_states(p);
            }
            StateKey::TargetButtons(s) => self.target_states = s,
            StateKey::TargetButton(b) => self.target_button = b,
            StateKey::TargetTask(t) => self.target_task = t,
            StateKey::TargetBlock => {}
            StateKey::TargetDrawer(x) => self.set_drawer_target(p, x),
            StateKey::TargetWindow(x) => self.set_window_target(p, x),
            StateKey::Episode => return self.ep.set_state(key, value, self.tasks.len()),
        }
        Ok(true)
    }
}

/// A checked value of one of the scene's own full-state keys.
enum StateKey {
    Buttons([u8; 2]),
    TargetButtons([u8; 2]),
    TargetButton(usize),
    TargetTask(SubTask),
    TargetBlock,
    TargetDrawer(f64),
    TargetWindow(f64),
    /// `task_id`, `success` or a key of no task (for [`Episode::set_state`] to judge).
    Episode,
}

/// Checks one task key of the full state: lock states are two 0/1 entries, indices in range,
/// fixture targets inside their joint's range; an error names the key and what it should be.
fn parse_state(key: &str, value: &[f64], num_tasks: usize) -> Result<StateKey> {
    let states = |v: &[f64]| -> Result<[u8; 2]> {
        let [a, b] = v else {
            return Err(EnvError::BadState(format!("'{key}' has {} entries, expected {NUM_BUTTONS} (one per lock button)", v.len())));
        };
        let one = |x: f64| {
            if x == 0.0 || x == 1.0 { Ok(x as u8) } else { Err(EnvError::BadState(format!("'{key}' holds {x}; button states are 0 or 1"))) }
        };
        Ok([one(*a)?, one(*b)?])
    };
    let within = |v: &[f64], range: [f64; 2]| -> Result<f64> {
        let x = episode::one(key, v)?;
        if !(range[0]..=range[1]).contains(&x) {
            return Err(EnvError::BadState(format!("'{key}' is {x}, outside the joint's range [{}, {}]", range[0], range[1])));
        }
        Ok(x)
    };
    Ok(match key {
        "button_states" => StateKey::Buttons(states(value)?),
        "target_button_states" => StateKey::TargetButtons(states(value)?),
        "target_button" => StateKey::TargetButton(episode::index(key, value, NUM_BUTTONS, "a button index (0 or 1)")?),
        "target_task" => {
            StateKey::TargetTask(SubTask::ALL[episode::index(key, value, 4, "a sub-task index (0 cube, 1 button, 2 drawer, 3 window)")?])
        }
        "target_block" => {
            episode::index(key, value, 1, "a cube index (scene has one cube)")?;
            StateKey::TargetBlock
        }
        "target_drawer_pos" => StateKey::TargetDrawer(within(value, DRAWER_RANGE)?),
        "target_window_pos" => StateKey::TargetWindow(within(value, WINDOW_RANGE)?),
        "task_id" => {
            // Checked here too, so that a bad task id moves nothing.
            Episode::default().set_state(key, value, num_tasks)?;
            StateKey::Episode
        }
        _ => StateKey::Episode,
    })
}
