//! OGBench's locomotion mazes with the ant, the point mass and the humanoid: `antmaze-{medium,
//! large,giant,teleport}-v0`, `pointmaze-…-v0`, `humanoidmaze-…-v0` and their
//! `-singletask[-taskN]-v0` ids, from `shared/specs/envs.md` 4.2 and ogbench 1.2.2's
//! `locomaze/maze.py`, `ant.py`, `point.py` and `humanoid.py`, checked step by step against
//! ogbench by state injection (`tests/parity/test_antmaze_parity.py`).
//!
//! - The humanoid (`envs/assets/ogbench_humanoidmaze_humanoid.xml`): DeepMind Control's, 0.005 s
//!   Euler substeps, 5 per env step, then `mj_step1` (DeepMind Control's stepping); its 69-float
//!   observation, its random contact-free reset and 40 random steps before the goal observation
//!   are [`Loco::observe_humanoid`] and [`Loco::reset_humanoid`]; time limit 2000 (4000 giant).
//!
//! - Models: OGBench's ant (`envs/assets/ogbench_antmaze_ant.xml`: timestep 0.02, RK4, 5
//!   substeps, so 10 Hz; gear-30 motors with ctrlrange [−1, 1]) or point mass
//!   (`ogbench_pointmaze_point.xml`: a 0.7 m sphere on x/y slides), the floor sized to the maze,
//!   one 4×4×2 m box per wall cell at `(4j − 4, 4i − 4, 1)`, the teleport maze's portals and the
//!   target marker (no contacts).
//! - Observation: the ant's `qpos ++ qvel` (29) or the point's `qpos` (2), x and y included; the
//!   goal is `info["goal"]`, the observation of the agent placed at the goal.
//! - Step: the ant's action is its control; the point's moves `qpos` by `0.2·action` and zeroes
//!   `qvel` before the substeps (its motors stay at 0). Success = ‖xy − goal‖ ≤ 0.5 (ant) or 1.0
//!   (point), after the step (goal-conditioned ids) or before it (singletask); reward 1 on
//!   success, else 0, minus 1 for singletask; the episode terminates at the goal. Time limit 1000.
//! - Teleport maze: after a step whose end lies within 1.5 m of an inbound portal, the agent is
//!   moved to one of the three outbound portals, drawn at random; the step's observation, reward
//!   and success are those before the jump (ogbench computes them first), the next step starts
//!   after it.
//! - Reset: the task (`reward_task_id`, else `options["task_id"]`, else a random one of 5);
//!   `init_xy` = the task's start cell + U(−1, 1)², `goal_xy` = its goal cell (+ U(−1, 1)² unless
//!   singletask); the reset noise, 5 uniform random actions, the agent moved to the goal for the
//!   goal observation, then a second reset noise and the agent moved to `init_xy`.
//!
//! Randomness comes from the env's own generator (ogbench draws the task, the noise and the
//! portal exits from NumPy's global generator and the random actions from the action space's),
//! so seeded resets differ from ogbench's; replays start from an injected state. The portal exit
//! is a function of the episode's `teleport_key` (drawn at reset) and the jump count
//! (`teleports`), both in the full state, so an injected state replays exactly.

use super::antmaze::{CELL, Maze};
use crate::env::{EnvSpec, Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::locomotion::{ResetNoise, reset_with_noise};
use crate::manipulation::cube::SuccessTiming;
use crate::mujoco_env::{MujocoEnv, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// nspg's OGBench ant, with the MAZE marker where the walls and the target go.
pub const XML: &str = include_str!("../../assets/ogbench_antmaze_ant.xml");

/// nspg's OGBench point mass, with the same marker.
pub const POINT_XML: &str = include_str!("../../assets/ogbench_pointmaze_point.xml");

/// nspg's OGBench humanoid, with the same marker and one for the portal materials.
pub const HUMANOID_XML: &str = include_str!("../../assets/ogbench_humanoidmaze_humanoid.xml");

/// The portal textures and materials the teleport maze's humanoid needs (the ant's, which
/// ogbench's humanoid file lacks).
const PORTAL_ASSETS: &str = concat!(
    "    <texture name=\"teleport_in\" type=\"2d\" builtin=\"gradient\" rgb1=\".1 .1 .1\" rgb2=\"0.35 0.55 0.91\" width=\"300\" height=\"300\"/>\n",
    "    <texture name=\"teleport_out\" type=\"2d\" builtin=\"gradient\" rgb1=\".9 .9 .9\" rgb2=\"0.35 0.55 0.91\" width=\"300\" height=\"300\"/>\n",
    "    <material name=\"teleport_in\" texture=\"teleport_in\"/>\n",
    "    <material name=\"teleport_out\" texture=\"teleport_out\"/>\n",
);

/// The humanoid's bodies the observation reads (ogbench's fixed indices): torso, head, and the
/// left hand, left foot, right hand and right foot, in the observation's order.
const HUMANOID_TORSO: usize = 1;
const HUMANOID_HEAD: usize = 2;
const HUMANOID_LIMBS: [usize; 4] = [16, 10, 13, 7];

/// Tries of the humanoid's reset before it gives up on a pose without contacts (ogbench's loop
/// has no bound; a free pose comes within a few tries).
const HUMANOID_RESET_TRIES: usize = 1000;

/// Distance to the goal that counts as success for the ant (`_goal_tol`).
pub const GOAL_TOL: f64 = 0.5;

/// The teleport maze's inbound portals, as (row, column) cells.
pub const TELEPORT_IN: [(usize, usize); 2] = [(4, 6), (5, 1)];
/// The teleport maze's outbound portals.
pub const TELEPORT_OUT: [(usize, usize); 3] = [(1, 7), (6, 1), (6, 10)];
/// The portals' radius; an agent within 1.5 radii of an inbound portal's centre jumps.
pub const TELEPORT_RADIUS: f64 = 1.0;

/// The agent that walks the maze (ogbench's `loco_env_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Loco {
    /// OGBench's ant (8 actuators, 29-float observation).
    Ant,
    /// OGBench's point mass (2-D position control, 2-float observation).
    Point,
    /// OGBench's humanoid (DeepMind Control's: 21 actuators, 69-float observation).
    Humanoid,
}

impl Loco {
    /// The id prefix: `antmaze` or `pointmaze`.
    pub fn prefix(self) -> &'static str {
        match self {
            Loco::Ant => "antmaze",
            Loco::Point => "pointmaze",
            Loco::Humanoid => "humanoidmaze",
        }
    }

    /// The agent of an id prefix (`antmaze`, `pointmaze`, `humanoidmaze`).
    pub fn from_prefix(prefix: &str) -> Option<Self> {
        [Loco::Ant, Loco::Point, Loco::Humanoid].into_iter().find(|l| l.prefix() == prefix)
    }

    /// Whether OGBench has `visual-` ids of this agent's mazes (the ant and the humanoid).
    pub fn has_visual(self) -> bool {
        self != Loco::Point
    }

    /// The episode length of this agent's ids in `maze` (`max_episode_steps`: 1000 for the ant
    /// and the point; 2000 for the humanoid, 4000 in the giant maze).
    pub fn max_episode_steps(self, maze: Maze) -> usize {
        match (self, maze) {
            (Loco::Humanoid, Maze::Giant) => 4000,
            (Loco::Humanoid, _) => 2000,
            _ => 1000,
        }
    }

    /// Random actions before the goal observation is taken (`num_random_actions`: 40 for the
    /// humanoid, else 5).
    pub fn random_steps(self) -> usize {
        match self {
            Loco::Humanoid => 40,
            _ => 5,
        }
    }

    /// Distance to the goal that counts as success (`_goal_tol`: 1 for the point, else 0.5).
    pub fn goal_tol(self) -> f64 {
        match self {
            Loco::Ant | Loco::Humanoid => GOAL_TOL,
            Loco::Point => 1.0,
        }
    }

    /// The state observation's length.
    pub fn obs_dim(self) -> usize {
        match self {
            Loco::Ant => 29,
            Loco::Point => 2,
            Loco::Humanoid => 69,
        }
    }

    /// The action's length.
    pub fn act_dim(self) -> usize {
        match self {
            Loco::Ant => 8,
            Loco::Point => 2,
            Loco::Humanoid => 21,
        }
    }

    /// The model file's name (for MuJoCo's messages and `nspg model`).
    pub fn model_name(self) -> &'static str {
        match self {
            Loco::Ant => "ogbench_antmaze_ant.xml",
            Loco::Point => "ogbench_pointmaze_point.xml",
            Loco::Humanoid => "ogbench_humanoidmaze_humanoid.xml",
        }
    }

    /// One env step of the agent's own dynamics, as its `step` runs it: the ant's controls and
    /// five substeps with `mj_rnePostConstraint`; the point's position move, zero velocity and five
    /// substeps with its motors at 0; the humanoid's controls, five substeps and `mj_step1`
    /// (DeepMind Control's stepping). Returns MuJoCo's warning, if any.
    fn drive(self, p: &mut Physics, action: &[f64]) -> Option<String> {
        match self {
            Loco::Ant => p.step(action, 5, true),
            Loco::Point => {
                Self::move_point(p, action);
                p.step(&[0.0; 2], 5, false)
            }
            Loco::Humanoid => {
                let warning = p.step(action, 5, false);
                p.step1();
                warning
            }
        }
    }

    /// The humanoid's observation (ogbench's `HumanoidEnv.get_ob`, DeepMind Control's): x, y,
    /// the 21 joint angles, the head's height, the hands' and feet's positions relative to the
    /// torso in the torso's frame, the torso's z axis, the centre-of-mass velocity of the torso's
    /// subtree (`sensordata[0:3]`) and `qvel`.
    pub fn observe_humanoid(p: &Physics, out: &mut Vec<f64>) {
        let d = p.data();
        let q = d.qpos();
        out.extend_from_slice(&q[..2]);
        out.extend_from_slice(&q[7..]);
        let (xpos, xmat) = (d.xpos(), d.xmat());
        out.push(xpos[HUMANOID_HEAD][2]);
        let (torso, frame) = (xpos[HUMANOID_TORSO], xmat[HUMANOID_TORSO]);
        for limb in HUMANOID_LIMBS {
            let v = [xpos[limb][0] - torso[0], xpos[limb][1] - torso[1], xpos[limb][2] - torso[2]];
            // The row vector v times the frame (`torso_to_limb.dot(torso_frame)`).
            out.extend((0..3).map(|j| v[0] * frame[j] + v[1] * frame[3 + j] + v[2] * frame[6 + j]));
        }
        out.extend_from_slice(&frame[6..9]);
        out.extend_from_slice(&d.sensordata()[..3]);
        out.extend_from_slice(d.qvel());
    }

    /// ogbench's `HumanoidEnv.reset_model`: a random orientation (a normalised U(0, 1)⁴
    /// quaternion), `qvel` = 0.1·N(0, 1) (the maze's humanoid; with `moving` false it stays at
    /// rest, as the online humanoid's), every hinge uniform in its range, drawn again until the
    /// pose touches nothing (ogbench's `mj_forward` runs with actuation off; after
    /// `mj_resetData` the controls are 0, so the contacts are the same).
    pub fn reset_humanoid(p: &mut Physics, rng: &mut Rng, moving: bool) -> Result<()> {
        let ranges = p.model().jnt_range().to_vec();
        let nv = p.nv();
        let mut qpos = p.data().qpos().to_vec();
        let mut qvel = vec![0.0; nv];
        for _ in 0..HUMANOID_RESET_TRIES {
            let mut quat = [0.0; 4];
            quat.iter_mut().for_each(|c| *c = rng.next_f64());
            let norm = quat.iter().map(|c| c * c).sum::<f64>().sqrt();
            qpos[3..7].iter_mut().zip(quat).for_each(|(q, c)| *q = c / norm);
            if moving {
                qvel.iter_mut().for_each(|v| *v = 0.1 * rng.standard_normal());
            }
            for (j, r) in ranges.iter().enumerate().skip(1) {
                qpos[6 + j] = rng.uniform(r[0], r[1]);
            }
            p.set_qpos_qvel(&qpos, &qvel)?;
            p.check_fatal()?;
            if p.data().ncon() == 0 {
                return Ok(());
            }
        }
        Err(EnvError::Mujoco(format!("the humanoid's reset found no pose free of contacts in {HUMANOID_RESET_TRIES} draws")))
    }

    /// The point's `step` before `mj_step`: `qpos += 0.2·action`, `qvel = 0`.
    pub fn move_point(p: &mut Physics, action: &[f64]) {
        let d = p.data_mut();
        d.qpos_mut().iter_mut().zip(action).for_each(|(q, a)| *q += 0.2 * a);
        d.qvel_mut().iter_mut().for_each(|v| *v = 0.0);
    }
}

/// Keeps the state before a step in `prev` (its buffers reused).
pub(crate) fn keep_prev(prev: &mut (Vec<f64>, Vec<f64>), p: &Physics) {
    prev.0.clear();
    prev.0.extend_from_slice(p.data().qpos());
    prev.1.clear();
    prev.1.extend_from_slice(p.data().qvel());
}

/// ogbench's locomotion step info: `prev_qpos`, `prev_qvel` (the state before the step) and
/// `qpos`, `qvel` (after its substeps, before a teleport).
pub(crate) fn step_states(info: &mut Info, prev: &(Vec<f64>, Vec<f64>), p: &Physics) {
    info.insert("prev_qpos", InfoValue::Vector(prev.0.clone()));
    info.insert("prev_qvel", InfoValue::Vector(prev.1.clone()));
    info.insert("qpos", InfoValue::Vector(p.data().qpos().to_vec()));
    info.insert("qvel", InfoValue::Vector(p.data().qvel().to_vec()));
}

/// An evaluation task: (start cell, goal cell), each as (row, column).
pub type MazeTask = ((usize, usize), (usize, usize));

/// The five evaluation tasks of a maze.
pub fn tasks(maze: Maze) -> Result<[MazeTask; 5]> {
    match maze {
        Maze::Medium => Ok([((1, 1), (6, 6)), ((6, 1), (1, 6)), ((5, 3), (4, 2)), ((6, 5), (6, 1)), ((2, 6), (1, 1))]),
        Maze::Large => Ok([((1, 1), (7, 10)), ((5, 4), (7, 1)), ((7, 4), (1, 10)), ((3, 8), (5, 4)), ((1, 1), (5, 4))]),
        Maze::Giant => Ok([((1, 1), (10, 14)), ((1, 14), (10, 1)), ((8, 14), (1, 1)), ((8, 3), (5, 12)), ((5, 9), (3, 8))]),
        Maze::Teleport => Ok([((1, 10), (7, 1)), ((1, 1), (7, 10)), ((5, 6), (7, 10)), ((7, 1), (7, 10)), ((5, 6), (7, 1))]),
        Maze::Umaze => Err(EnvError::BadKwarg { env: "antmaze".into(), key: "maze_type".into(), reason: "OGBench has no umaze".into() }),
        Maze::Arena => Err(EnvError::BadKwarg {
            env: "antmaze".into(),
            key: "maze_type".into(),
            reason: "the arena is AntSoccer's (antsoccer-arena-v0); OGBench's mazes have no arena tasks".into(),
        }),
    }
}

/// The parts of an OGBench maze id or dataset name: whether it is `visual-` (the ant and the
/// humanoid only), the
/// agent, the maze, and the rest after the maze's name (`-v0`, `-singletask-task3-v0`,
/// `-navigate-v0`); None for other ids.
pub fn split_id(id: &str) -> Option<(bool, Loco, Maze, &str)> {
    let visual = id.starts_with("visual-");
    let (prefix, rest) = id.strip_prefix("visual-").unwrap_or(id).split_once('-')?;
    let loco = Loco::from_prefix(prefix).filter(|l| !visual || l.has_visual())?;
    let end = rest.find('-')?;
    let maze = Maze::from_name(&rest[..end]).filter(|m| !matches!(m, Maze::Umaze | Maze::Arena))?;
    Some((visual, loco, maze, &rest[end..]))
}

/// The singletask goal of an OGBench maze id (`antmaze-large-singletask-task3-v0`,
/// `pointmaze-giant-singletask-v0`; no suffix: task 1) for relabelling a dataset
/// (`relabel_dataset`: the goal cell's centre, which singletask resets do not perturb); None
/// for other ids.
pub fn singletask_goal(id: &str) -> Option<nspg_datasets::ogbench::TaskGoal> {
    let (_, loco, maze, tail) = split_id(id)?;
    let tail = tail.strip_prefix("-singletask")?;
    let t: usize = match tail {
        "-v0" => 1,
        _ => tail.strip_prefix("-task")?.strip_suffix("-v0")?.parse().ok().filter(|t| (1..=5).contains(t))?,
    };
    let (_, goal) = tasks(maze).ok()?[t - 1];
    Some(nspg_datasets::ogbench::TaskGoal::MazeXy { goal: Maze::cell_xy(goal.0, goal.1), tol: loco.goal_tol() })
}

/// The MJCF of OGBench's `loco` in `maze`, with its floor, walls, portals and target marker;
/// with `pixels`, ogbench's `ob_type="pixels"` edits instead of the target: grey walls, no
/// ambient or torso light, the floor texture stretched once over the floor (`texuniform`
/// false; [`colour_floor`] then paints it), and the ant's front-left leg white. The humanoid's
/// teleport maze gets the ant's portal materials, which ogbench's humanoid file lacks (so
/// ogbench 1.2.2 fails to build `humanoidmaze-teleport-v0`; nspg builds it).
pub fn xml(loco: Loco, maze: Maze, pixels: bool) -> String {
    let rows = maze.rows();
    let (h, w) = (rows.len() as f64, rows[0].len() as f64);
    let mut extra = String::new();
    for (i, r) in rows.iter().enumerate() {
        for (j, c) in r.chars().enumerate() {
            if c == '1' {
                let [x, y] = Maze::cell_xy(i, j);
                extra.push_str(&format!(
                    "    <geom name=\"block_{i}_{j}\" pos=\"{x} {y} 1\" size=\"2 2 1\" type=\"box\" contype=\"1\" conaffinity=\"1\" material=\"wall\"/>\n"
                ));
            }
        }
    }
    if maze == Maze::Teleport {
        for (kind, cells) in [("in", &TELEPORT_IN[..]), ("out", &TELEPORT_OUT[..])] {
            for (k, &(i, j)) in cells.iter().enumerate() {
                let [x, y] = Maze::cell_xy(i, j);
                extra.push_str(&format!(
                    "    <geom name=\"teleport_{kind}_{k}\" type=\"cylinder\" size=\"{TELEPORT_RADIUS} .05\" pos=\"{x} {y} .05\" material=\"teleport_{kind}\" contype=\"0\" conaffinity=\"0\"/>\n"
                ));
            }
        }
    }
    if !pixels {
        extra.push_str("    <geom name=\"target\" type=\"cylinder\" size=\".5 .05\" pos=\"0 0 .05\" material=\"target\" contype=\"0\" conaffinity=\"0\"/>\n");
    }
    let base = match loco {
        Loco::Ant => XML,
        Loco::Point => POINT_XML,
        Loco::Humanoid => HUMANOID_XML,
    };
    let mut out = base
        .replace("FLOOR_POS", &format!("{} {} 0", 2.0 * (w - 3.0), 2.0 * (h - 3.0)))
        .replace("FLOOR_SIZE", &format!("{} {} 0.2", 2.0 * w, 2.0 * h))
        .replace("    <!--TELEPORT_ASSETS-->\n", if maze == Maze::Teleport { PORTAL_ASSETS } else { "" })
        .replace("    <!--MAZE-->\n", &extra);
    if pixels {
        out = out
            .replace(r#"<material name="wall" rgba="1 1 1 1"/>"#, r#"<material name="wall" rgba=".6 .6 .6 1"/>"#)
            .replace(r#" ambient=".2 .2 .2""#, "")
            .replace(r#"<light name="torso_light" pos="0 0 8" mode="trackcom"/>"#, "")
            .replace(
                r#"<material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>"#,
                r#"<material name="grid" texture="grid" texrepeat="1 1" texuniform="false"/>"#,
            );
        if loco == Loco::Ant {
            for geom in ["aux_1_geom", "left_leg_geom", "left_ankle_geom"] {
                out = out.replace(&format!(r#"<geom name="{geom}" "#), &format!(r#"<geom name="{geom}" material="self_white" "#));
            }
        }
    }
    out
}

/// ogbench's floor colouring for pixel observations: texel (x, y) of the 2-D `grid` texture
/// becomes `[int(x / height · 192), int(y / width · 192), 128]`, so a frame shows where the
/// agent is.
pub fn colour_floor(model: &mut mujoco_rs::prelude::MjModel) -> Result<()> {
    let tex = model
        .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_TEXTURE, "grid")
        .ok_or_else(|| EnvError::MissingElement { kind: "texture", name: "grid".into() })?;
    // SAFETY: `tex < ntex`, and the texel writes stay inside texture `tex`'s
    // `height · width · nchannel` bytes of `tex_data`; the model is not shared yet (it is
    // painted before `Physics::new` wraps it).
    unsafe {
        let m = model.ffi_mut();
        let (h, w) = (*m.tex_height.add(tex) as usize, *m.tex_width.add(tex) as usize);
        let (adr, nc) = (*m.tex_adr.add(tex) as usize, *m.tex_nchannel.add(tex) as usize);
        if nc < 3 {
            return Err(EnvError::BadKwarg {
                env: "maze".into(),
                key: "ob_type".into(),
                reason: format!("the floor texture has {nc} channels"),
            });
        }
        for x in 0..h {
            for y in 0..w {
                let texel = m.tex_data.add(adr + (x * w + y) * nc);
                texel.write((x as f64 / h as f64 * 192.0) as u8);
                texel.add(1).write((y as f64 / w as f64 * 192.0) as u8);
                texel.add(2).write(128);
            }
        }
    }
    Ok(())
}

/// The maze cell of a position (ogbench's `xy_to_ij`: the nearest cell centre), if inside the grid.
fn cell_of(maze: Maze, xy: [f64; 2]) -> Option<(usize, usize)> {
    let (fi, fj) = ((xy[1] + CELL + 0.5 * CELL) / CELL, (xy[0] + CELL + 0.5 * CELL) / CELL);
    let rows = maze.rows();
    (fi >= 0.0 && fj >= 0.0 && (fi as usize) < rows.len() && (fj as usize) < rows[0].len()).then_some((fi as usize, fj as usize))
}

/// OGBench maze keyword arguments (ogbench's names and defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OgMazeConfig {
    /// The agent (`loco_env_type`: ant, point or humanoid).
    pub loco: Loco,
    /// The maze (`maze_type`: medium, large, giant or teleport).
    pub maze: Maze,
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing`: pre for singletask ids, else post.
    pub success_timing: SuccessTiming,
    /// `add_noise_to_goal` (false for singletask ids).
    pub add_noise_to_goal: bool,
    /// `reward_task_id` (1..=5; 0 means task 1): singletask mode.
    pub reward_task_id: Option<usize>,
    /// `reset_noise_scale` of the ant (the point's is a fixed 0.1 and not a keyword; the
    /// humanoid's reset draws a random pose instead).
    pub reset_noise_scale: f64,
    /// `use_oracle_rep`: `info["goal"]` is the goal's x, y instead of its observation.
    pub use_oracle_rep: bool,
    /// `ob_type="pixels"` (the `visual-` ids): 64×64 frames of the `back` camera, the model with
    /// ogbench's pixel edits ([`xml`]).
    pub pixels: bool,
}

impl OgMazeConfig {
    /// The defaults of a registered id (`singletask`: its task, 1..=5; `visual`: a `visual-` id).
    pub fn new(loco: Loco, maze: Maze, singletask: Option<usize>) -> Self {
        Self::new_visual(loco, maze, singletask, false)
    }

    /// [`OgMazeConfig::new`], for a `visual-` id when `visual`.
    pub fn new_visual(loco: Loco, maze: Maze, singletask: Option<usize>, visual: bool) -> Self {
        Self {
            loco,
            maze,
            terminate_at_goal: true,
            success_timing: if singletask.is_some() { SuccessTiming::Pre } else { SuccessTiming::Post },
            add_noise_to_goal: singletask.is_none(),
            reward_task_id: singletask,
            reset_noise_scale: 0.1,
            use_oracle_rep: false,
            pixels: visual,
        }
    }

    /// Reads the keyword arguments over the defaults of a registered id.
    pub fn from_kwargs(kw: &mut Kwargs, loco: Loco, maze: Maze, singletask: Option<usize>, visual: bool) -> Result<Self> {
        let d = Self::new_visual(loco, maze, singletask, visual);
        let env = loco.prefix();
        let bad = |key: &str, reason: String| EnvError::BadKwarg { env: env.into(), key: key.into(), reason };
        let pixels = kw.pixel_obs(d.pixels)?;
        let (success_timing, reward_task_id) = read_task_kwargs(kw, env, d.success_timing, d.reward_task_id, 1)?;
        // The point and the humanoid have no `reset_noise_scale` (ogbench's PointEnv and
        // HumanoidEnv pass it on to MujocoEnv, which rejects it); left unread, the keyword is
        // reported as unknown.
        let reset_noise_scale = match loco {
            Loco::Ant => kw.finite_f64("reset_noise_scale", d.reset_noise_scale)?,
            Loco::Point | Loco::Humanoid => d.reset_noise_scale,
        };
        if reset_noise_scale < 0.0 {
            return Err(bad("reset_noise_scale", format!("must be >= 0, got {reset_noise_scale}")));
        }
        Ok(Self {
            loco,
            maze,
            terminate_at_goal: kw.bool("terminate_at_goal", d.terminate_at_goal)?,
            success_timing,
            add_noise_to_goal: kw.bool("add_noise_to_goal", d.add_noise_to_goal)?,
            reward_task_id,
            reset_noise_scale,
            use_oracle_rep: kw.bool("use_oracle_rep", d.use_oracle_rep)?,
            pixels,
        })
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<OgMazeTask>> {
        let physics = Physics::new(self.model()?)?;
        let target = if self.pixels { None } else { Some(physics.geom_id("target")?) };
        let task = OgMazeTask {
            cfg: self.clone(),
            tasks: tasks(self.maze)?,
            cur_task: None,
            goal_xy: [0.0; 2],
            goal_ob: None,
            pre: None,
            target,
            teleport_key: 0,
            teleports: 0,
            prev: (Vec::new(), Vec::new()),
            goal_scene: None,
        };
        MujocoEnv::new(physics, task, spec)
    }

    /// The compiled model (with the pixel edits and the painted floor for pixel observations).
    pub fn model(&self) -> Result<mujoco_rs::prelude::MjModel> {
        let mut model = Physics::from_xml_str(&xml(self.loco, self.maze, self.pixels), self.loco.model_name())?;
        if self.pixels {
            colour_floor(&mut model)?;
        }
        Ok(model)
    }
}

/// An OGBench maze's tasks, goal, sparse reward, success and portals.
#[derive(Debug)]
pub struct OgMazeTask {
    cfg: OgMazeConfig,
    tasks: [MazeTask; 5],
    /// The current task (0-based; None for a goal given by state injection without one).
    cur_task: Option<usize>,
    goal_xy: [f64; 2],
    goal_ob: Option<Vec<f64>>,
    /// `success_timing = pre`: the success of the state before the action.
    pre: Option<bool>,
    /// The target marker (state observations only; pixel scenes have none).
    target: Option<usize>,
    /// The goal state kept by the last reset for a goal frame (pixels) or `render_goal`.
    goal_scene: Option<crate::mujoco_env::GoalScene>,
    /// The episode's portal key (teleport maze; drawn at reset, 32 bits so a float holds it).
    teleport_key: u32,
    /// Jumps so far this episode (teleport maze).
    teleports: u32,
    /// `qpos` and `qvel` before the step under way (ogbench's `prev_qpos` / `prev_qvel` info).
    prev: (Vec<f64>, Vec<f64>),
}

impl OgMazeTask {
    /// The current goal (x, y).
    pub fn goal_xy(&self) -> [f64; 2] {
        self.goal_xy
    }

    /// The config the env was built with.
    pub fn config(&self) -> &OgMazeConfig {
        &self.cfg
    }

    fn success(&self, p: &Physics) -> bool {
        let q = p.data().qpos();
        ((q[0] - self.goal_xy[0]).powi(2) + (q[1] - self.goal_xy[1]).powi(2)).sqrt() <= self.cfg.loco.goal_tol()
    }

    /// ogbench's `add_noise`: U(−1, 1)·maze_unit/4 on each axis.
    pub(crate) fn noisy(xy: [f64; 2], rng: &mut Rng) -> [f64; 2] {
        [xy[0] + rng.uniform(-1.0, 1.0) * CELL / 4.0, xy[1] + rng.uniform(-1.0, 1.0) * CELL / 4.0]
    }

    /// The target marker follows the goal (ogbench's `set_goal` in state mode).
    fn place_target(&self, p: &mut Physics) {
        if let Some(t) = self.target {
            p.set_geom_xy(t, self.goal_xy);
        }
    }

    fn set_xy(p: &mut Physics, xy: [f64; 2]) -> Result<()> {
        let mut qpos = p.data().qpos().to_vec();
        let qvel = p.data().qvel().to_vec();
        qpos[0] = xy[0];
        qpos[1] = xy[1];
        p.set_qpos_qvel(&qpos, &qvel)
    }

    fn observe_vec(&self, p: &Physics) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.cfg.loco.obs_dim());
        self.observe(p, &mut out);
        out
    }

    /// The outbound portal of the `n`-th jump of an episode with portal key `key`.
    fn exit(key: u32, n: u32) -> usize {
        (Rng::seed_from_u64((u64::from(key) << 32) | u64::from(n)).next_u64() % TELEPORT_OUT.len() as u64) as usize
    }

    /// Checks a goal position: finite, inside the grid and not in a wall cell.
    fn check_goal(&self, xy: &[f64]) -> Result<[f64; 2]> {
        check_goal(self.cfg.maze, xy)
    }
}

/// Reads `success_timing` and `reward_task_id` over their defaults (`reward_task_id` 0 means
/// `default_task`: 1 for the mazes, 4 for AntSoccer).
pub(crate) fn read_task_kwargs(
    kw: &mut Kwargs,
    env: &str,
    timing: SuccessTiming,
    task: Option<usize>,
    default_task: usize,
) -> Result<(SuccessTiming, Option<usize>)> {
    let bad = |key: &str, reason: String| EnvError::BadKwarg { env: env.into(), key: key.into(), reason };
    let timing = match kw.opt_string("success_timing")?.as_deref() {
        None => timing,
        Some("pre") => SuccessTiming::Pre,
        Some("post") => SuccessTiming::Post,
        Some(o) => return Err(bad("success_timing", format!("'{o}' is not pre or post"))),
    };
    let task = match kw.ignored("reward_task_id") {
        None => task,
        Some(serde_json::Value::Null) => None,
        Some(v) => match v.as_u64() {
            Some(0) => Some(default_task),
            Some(i @ 1..=5) => Some(i as usize),
            _ => return Err(bad("reward_task_id", format!("{v} is not a task id (0 for the default task {default_task}, or 1..=5)"))),
        },
    };
    Ok((timing, task))
}

/// Refuses a `task_id` reset option outside 1..=5.
pub(crate) fn check_task_option(options: &ResetOptions) -> Result<()> {
    match options.task_id {
        Some(t) if !(1..=5).contains(&t) => {
            Err(EnvError::BadResetOption { key: "task_id".into(), reason: format!("{t} is not a task id (1..=5)") })
        }
        _ => Ok(()),
    }
}

/// The episode's task (0-based): the singletask id's, else `options["task_id"]`, else a random
/// one of 5.
pub(crate) fn pick_task(reward_task_id: Option<usize>, options: &ResetOptions, rng: &mut Rng) -> usize {
    match (reward_task_id, options.task_id) {
        (Some(t), _) | (None, Some(t)) => t - 1,
        (None, None) => (rng.next_f64() * 5.0) as usize % 5,
    }
}

/// ogbench's custom view of a maze: above its centre, looking down.
pub(crate) fn top_down_camera(maze: Maze) -> crate::render::CameraConfig {
    let rows = maze.rows();
    let (h, w) = (rows.len() as f64, rows[0].len() as f64);
    crate::render::CameraConfig {
        lookat: Some([2.0 * (w - 3.0), 2.0 * (h - 3.0), 0.0]),
        distance: Some(5.0 * (w - 2.0)),
        elevation: Some(-90.0),
        ..crate::render::CameraConfig::default()
    }
}

/// Checks a goal position in `maze`: finite, inside the grid and not in a wall cell.
pub(crate) fn check_goal(maze: Maze, xy: &[f64]) -> Result<[f64; 2]> {
    let xy: [f64; 2] = xy.try_into().map_err(|_| EnvError::BadState(format!("goal_xy has {} entries, expected 2", xy.len())))?;
    if !xy.iter().all(|v| v.is_finite()) {
        return Err(EnvError::BadState(format!("goal_xy {xy:?} is not finite")));
    }
    match cell_of(maze, xy) {
        None => Err(EnvError::BadState(format!("goal_xy {xy:?} is outside the {} maze", maze.name()))),
        Some((i, j)) if maze.rows()[i].as_bytes()[j] == b'1' => Err(EnvError::BadState(format!(
            "goal_xy {xy:?} lies in cell (row {i}, column {j}) of the {} maze, which is a wall",
            maze.name()
        ))),
        Some(_) => Ok(xy),
    }
}

/// Checks an injected `task_id`: −1 (no task) or a whole 1..=5.
pub(crate) fn check_task_id(value: &[f64]) -> Result<()> {
    let t = crate::manipulation::episode::one("task_id", value)?;
    match t as i64 {
        -1 => Ok(()),
        i if (1..=5).contains(&i) && t.fract() == 0.0 => Ok(()),
        _ => Err(EnvError::BadState(format!("task_id {t} is not -1 or 1..=5"))),
    }
}

impl Task for OgMazeTask {
    fn task_infos(&self) -> Vec<serde_json::Value> {
        let cell = |(i, j): (usize, usize)| ([i, j], Maze::cell_xy(i, j));
        let info = |(n, &(init, goal)): (usize, &MazeTask)| {
            let ((init_ij, init_xy), (goal_ij, goal_xy)) = (cell(init), cell(goal));
            serde_json::json!({"task_name": format!("task{}", n + 1), "init_ij": init_ij, "init_xy": init_xy, "goal_ij": goal_ij, "goal_xy": goal_xy})
        };
        self.tasks.iter().enumerate().map(info).collect()
    }

    fn default_camera_config(&self) -> crate::render::CameraConfig {
        top_down_camera(self.cfg.maze)
    }

    fn obs_dim(&self) -> usize {
        self.cfg.loco.obs_dim()
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        match self.cfg.loco {
            Loco::Humanoid => Loco::observe_humanoid(p, out),
            Loco::Ant => {
                out.extend_from_slice(p.data().qpos());
                out.extend_from_slice(p.data().qvel());
            }
            Loco::Point => out.extend_from_slice(p.data().qpos()),
        }
    }

    fn action_space(&self, _p: &Physics) -> BoxSpace {
        let n = self.cfg.loco.act_dim();
        BoxSpace::bounded(vec![-1.0; n], vec![1.0; n], DType::Float32)
    }

    /// The ant and the humanoid: the action is the control (MuJoCo clamps it to ±1). The point:
    /// its motors stay at 0 ([`Task::before_substeps`] moves it).
    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        if self.cfg.success_timing == SuccessTiming::Pre {
            self.pre = Some(self.success(p));
        }
        keep_prev(&mut self.prev, p);
        match self.cfg.loco {
            Loco::Ant | Loco::Humanoid => ctrl.copy_from_slice(action),
            Loco::Point => ctrl.iter_mut().for_each(|c| *c = 0.0),
        }
        Ok(())
    }

    /// The point's position step (`qpos += 0.2·action`, `qvel = 0`; the action is not clipped).
    fn before_substeps(&mut self, p: &mut Physics, action: &[f64]) -> Result<()> {
        if self.cfg.loco == Loco::Point {
            Loco::move_point(p, action);
        }
        Ok(())
    }

    fn n_substeps(&self) -> usize {
        5
    }

    /// The ant's `do_simulation` runs `mj_rnePostConstraint` (Gymnasium v1 `MujocoEnv`); the
    /// point calls `mj_step` itself, and the humanoid steps as DeepMind Control does (its
    /// `mj_step1` is in [`Task::after_step`]).
    fn rne_post_constraint(&self) -> bool {
        self.cfg.loco == Loco::Ant
    }

    fn check_options(&self, options: &ResetOptions) -> Result<()> {
        check_task_option(options)
    }

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()> {
        let t = pick_task(self.cfg.reward_task_id, options, rng);
        self.cur_task = Some(t);
        let (init, goal) = self.tasks[t];
        let init_xy = Self::noisy(Maze::cell_xy(init.0, init.1), rng);
        let goal_c = Maze::cell_xy(goal.0, goal.1);
        let goal_xy = if self.cfg.add_noise_to_goal { Self::noisy(goal_c, rng) } else { goal_c };
        let noise = ResetNoise::UniformNormal(self.cfg.reset_noise_scale);
        let loco = self.cfg.loco;
        let reset_model = |p: &mut Physics, rng: &mut Rng| match loco {
            Loco::Humanoid => Loco::reset_humanoid(p, rng, true),
            Loco::Ant | Loco::Point => reset_with_noise(p, rng, noise, |_| {}),
        };
        // The goal observation: a reset, a few random steps, the agent moved to the goal.
        reset_model(p, rng)?;
        let mut action = vec![0.0; loco.act_dim()];
        for _ in 0..loco.random_steps() {
            action.iter_mut().for_each(|c| *c = rng.uniform(-1.0, 1.0));
            // A warning here is ogbench's too (it does not look); errors end the reset.
            let _ = loco.drive(p, &action);
            p.check_fatal()?;
        }
        self.goal_xy = goal_xy;
        self.place_target(p);
        Self::set_xy(p, goal_xy)?;
        self.goal_ob = Some(if self.cfg.use_oracle_rep { goal_xy.to_vec() } else { self.observe_vec(p) });
        self.goal_scene = crate::mujoco_env::GoalScene::capture(p, self.cfg.pixels && !self.cfg.use_oracle_rep, options.render_goal);
        // The episode's start.
        p.reset();
        reset_model(p, rng)?;
        Self::set_xy(p, init_xy)?;
        self.pre = None;
        self.teleports = 0;
        self.teleport_key = if self.cfg.maze == Maze::Teleport { (rng.next_u64() >> 32) as u32 } else { 0 };
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        if self.cfg.loco == Loco::Humanoid {
            // DeepMind Control's stepping ends with `mj_step1`: poses and velocity sensors of
            // the state the step reached.
            p.step1();
            p.check_fatal()?;
        }
        let success = match (self.cfg.success_timing, self.pre.take()) {
            (SuccessTiming::Pre, Some(s)) => s,
            _ => self.success(p),
        };
        let mut reward = if success { 1.0 } else { 0.0 };
        if self.cfg.reward_task_id.is_some() {
            reward -= 1.0;
        }
        let mut info = Info::with_capacity(7);
        info.insert("success", InfoValue::Float(f64::from(u8::from(success))));
        info.insert("xy", InfoValue::Vector(p.data().qpos()[..2].to_vec()));
        info.insert("goal_xy", InfoValue::Vector(self.goal_xy.to_vec()));
        step_states(&mut info, &self.prev, p);
        Ok(Outcome { reward, terminated: success && self.cfg.terminate_at_goal, info })
    }

    /// The teleport maze's jump, after the step's observation was taken (ogbench returns the
    /// observation from before it).
    fn after_observation(&mut self, p: &mut Physics) -> Result<()> {
        if self.cfg.maze != Maze::Teleport {
            return Ok(());
        }
        let q = p.data().qpos();
        let xy = [q[0], q[1]];
        let near = TELEPORT_IN.iter().any(|&(i, j)| {
            let c = Maze::cell_xy(i, j);
            ((xy[0] - c[0]).powi(2) + (xy[1] - c[1]).powi(2)).sqrt() <= TELEPORT_RADIUS * 1.5
        });
        if near {
            let (i, j) = TELEPORT_OUT[Self::exit(self.teleport_key, self.teleports)];
            self.teleports += 1;
            Self::set_xy(p, Maze::cell_xy(i, j))?;
        }
        Ok(())
    }

    fn take_goal_scene(&mut self) -> Option<crate::mujoco_env::GoalScene> {
        self.goal_scene.take()
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(3);
        // With pixels (and no oracle representation) the goal is a frame, which the env adds.
        if let Some(g) = self.goal_ob.as_ref().filter(|_| !self.cfg.pixels || self.cfg.use_oracle_rep) {
            info.insert("goal", InfoValue::Vector(g.clone()));
        }
        info.insert("goal_xy", InfoValue::Vector(self.goal_xy.to_vec()));
        info.insert("xy", InfoValue::Vector(p.data().qpos()[..2].to_vec()));
        if let Some(t) = self.cur_task {
            info.insert("task_id", InfoValue::Int(t as i64 + 1));
        }
        info
    }

    fn task_state(&self) -> Vec<(String, Vec<f64>)> {
        let mut out =
            vec![("goal_xy".into(), self.goal_xy.to_vec()), ("task_id".into(), vec![self.cur_task.map_or(-1.0, |t| (t + 1) as f64)])];
        if self.cfg.maze == Maze::Teleport {
            out.push(("teleport_key".into(), vec![f64::from(self.teleport_key)]));
            out.push(("teleports".into(), vec![f64::from(self.teleports)]));
        }
        out
    }

    fn check_task_state(&self, key: &str, value: &[f64]) -> Result<()> {
        match key {
            "goal_xy" => self.check_goal(value).map(|_| ()),
            "task_id" => check_task_id(value),
            "teleport_key" | "teleports" => {
                let v = crate::manipulation::episode::one(key, value)?;
                if v < 0.0 || v > f64::from(u32::MAX) || v.fract() != 0.0 {
                    return Err(EnvError::BadState(format!("{key} {v} is not a whole number in [0, 2^32)")));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The env has run [`Task::check_task_state`] on every key before this.
    fn set_task_state(&mut self, p: &mut Physics, key: &str, value: &[f64]) -> Result<bool> {
        let one = || crate::manipulation::episode::one(key, value);
        match key {
            "goal_xy" => {
                self.goal_xy = self.check_goal(value)?;
                self.place_target(p);
                p.forward();
            }
            "task_id" => {
                let t = one()? as i64;
                self.cur_task = (t >= 1).then(|| t as usize - 1);
            }
            "teleport_key" if self.cfg.maze == Maze::Teleport => self.teleport_key = one()? as u32,
            "teleports" if self.cfg.maze == Maze::Teleport => self.teleports = one()? as u32,
            _ => return Ok(false),
        }
        self.pre = None;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use crate::env::{Env, InfoValue, ResetOptions};

    fn make(id: &str, kwargs: serde_json::Value) -> crate::error::Result<Box<dyn Env>> {
        crate::make(id, &kwargs)
    }

    #[test]
    fn reset_gives_the_goal_observation_and_the_state_keys_an_exact_replay_needs() {
        let mut env = make("antmaze-large-v0", serde_json::json!({})).expect("make");
        let (obs, info) = env.reset(Some(3), &ResetOptions { task_id: Some(4), ..Default::default() }).expect("reset");
        assert_eq!(obs.to_f64().len(), 29);
        let Some(InfoValue::Vector(goal)) = info.get("goal") else { panic!("no goal in {info:?}") };
        let Some(InfoValue::Vector(goal_xy)) = info.get("goal_xy") else { panic!("no goal_xy") };
        assert_eq!(goal.len(), 29);
        assert_eq!(&goal[..2], &goal_xy[..], "the goal observation is the ant at the goal");
        // Task 4 of the large maze: start (3, 8), goal (5, 4); the goal gets U(-1, 1)² noise.
        assert!((goal_xy[0] - 12.0).abs() <= 1.0 && (goal_xy[1] - 16.0).abs() <= 1.0, "{goal_xy:?}");
        let keys: Vec<String> = env.full_state().into_iter().map(|(k, _)| k).collect();
        for k in ["qpos", "qvel", "qacc_warmstart", "elapsed_steps", "goal_xy", "task_id"] {
            assert!(keys.iter().any(|x| x == k), "{k} missing from {keys:?}");
        }
        let s = env.step(&[0.0; 8]).expect("step");
        assert_eq!((s.reward, s.terminated), (0.0, false));
        let mut single = make("antmaze-medium-singletask-v0", serde_json::json!({})).expect("make");
        single.reset(Some(0), &ResetOptions::default()).expect("reset");
        assert_eq!(single.step(&[0.0; 8]).expect("step").reward, -1.0, "singletask reward is -1 until success");
    }

    #[test]
    fn singletask_goals_are_the_goal_cells() {
        use nspg_datasets::ogbench::TaskGoal;
        assert_eq!(super::singletask_goal("antmaze-large-singletask-task3-v0"), Some(TaskGoal::MazeXy { goal: [36.0, 0.0], tol: 0.5 }));
        assert_eq!(super::singletask_goal("antmaze-medium-singletask-v0"), Some(TaskGoal::MazeXy { goal: [20.0, 20.0], tol: 0.5 }));
        assert_eq!(super::singletask_goal("antmaze-medium-singletask-task6-v0"), None);
        // Giant task 5's goal cell is (3, 8); the point's tolerance is 1 m.
        assert_eq!(super::singletask_goal("pointmaze-giant-singletask-task5-v0"), Some(TaskGoal::MazeXy { goal: [28.0, 8.0], tol: 1.0 }));
        assert_eq!(super::singletask_goal("antmaze-umaze-singletask-v0"), None);
        assert_eq!(
            super::singletask_goal("visual-antmaze-large-singletask-task3-v0"),
            super::singletask_goal("antmaze-large-singletask-task3-v0")
        );
        assert_eq!(super::singletask_goal("visual-pointmaze-large-singletask-task3-v0"), None);
        let (visual, loco, maze, tail) = super::split_id("visual-antmaze-giant-navigate-v0").expect("a maze id");
        assert_eq!((visual, loco, maze, tail), (true, super::Loco::Ant, super::Maze::Giant, "-navigate-v0"));
        assert!(super::split_id("antmaze-umaze-v0").is_none() && super::split_id("cube-single-v0").is_none());
        assert_eq!(super::singletask_goal("antmaze-medium-v0"), None);
    }

    #[test]
    fn bad_options_and_kwargs_are_errors_naming_them() {
        let mut env = make("antmaze-medium-v0", serde_json::json!({})).expect("make");
        let e = env.reset(Some(0), &ResetOptions { task_id: Some(6), ..Default::default() }).expect_err("task 6");
        assert!(e.to_string().contains("6 is not a task id (1..=5)"), "{e}");
        for (kw, want) in [
            (serde_json::json!({"reward_task_id": 9}), "reward_task_id"),
            (serde_json::json!({"ob_type": "rgb"}), "unknown observation type 'rgb'"),
            (serde_json::json!({"ob_type": "pixels", "obs_type": "state"}), "obs_type and ob_type disagree"),
            (serde_json::json!({"success_timing": "during"}), "not pre or post"),
            (serde_json::json!({"maze_unit": 3}), "maze_unit"),
        ] {
            let e = make("antmaze-large-v0", kw.clone()).err().unwrap_or_else(|| panic!("{kw} was accepted"));
            assert!(e.to_string().contains(want), "{kw}: {e}");
        }
        let e = env.set_full_state(&[("qpos".into(), vec![0.0; 15]), ("qvel".into(), vec![0.0; 14]), ("goal_xy".into(), vec![1.0])]);
        assert!(e.expect_err("short goal").to_string().contains("goal_xy has 1 entries"));
    }

    #[test]
    fn visual_ids_observe_frames_and_give_the_goal_as_a_frame() {
        let mut env = make("visual-antmaze-giant-singletask-task3-v0", serde_json::json!({"render_quality": "fast"})).expect("make");
        assert_eq!(env.observation_space().shape, vec![64, 64, 3]);
        let (obs, info) = env.reset(Some(0), &ResetOptions::default()).expect("reset");
        assert!(matches!(obs.as_pixels(), Some(f) if (f.width, f.height) == (64, 64)), "a 64×64 frame");
        assert!(matches!(info.get("goal"), Some(InfoValue::Image(_))), "the goal is a frame: {:?}", info.keys().collect::<Vec<_>>());
        let s = env.step(&[0.0; 8]).expect("step");
        assert_eq!((s.reward, s.obs.len()), (-1.0, 64 * 64 * 3));
        // use_oracle_rep gives the goal's x, y instead; a state maze renders the goal on request.
        let mut oracle =
            make("visual-antmaze-medium-v0", serde_json::json!({"render_quality": "fast", "use_oracle_rep": true})).expect("make");
        let (_, info) = oracle.reset(Some(0), &ResetOptions::default()).expect("reset");
        assert!(matches!(info.get("goal"), Some(InfoValue::Vector(g)) if g.len() == 2), "{info:?}");
        let mut state =
            make("pointmaze-medium-v0", serde_json::json!({"render_quality": "fast", "width": 32, "height": 32})).expect("make");
        let (_, info) = state.reset(Some(0), &ResetOptions { render_goal: true, ..Default::default() }).expect("reset");
        assert!(matches!(info.get("goal_rendered"), Some(InfoValue::Image(_))), "{:?}", info.keys().collect::<Vec<_>>());
    }

    #[test]
    fn point_mazes_observe_the_position_and_move_by_a_fifth_of_the_action() {
        let mut env = make("pointmaze-giant-v0", serde_json::json!({})).expect("make");
        let (obs, info) = env.reset(Some(1), &ResetOptions { task_id: Some(2), ..Default::default() }).expect("reset");
        assert_eq!((obs.to_f64().len(), env.action_space().size()), (2, 2));
        let Some(InfoValue::Vector(goal)) = info.get("goal") else { panic!("no goal in {info:?}") };
        assert_eq!(goal.len(), 2, "the point's goal observation is its position");
        // Task 2 of the giant maze starts in cell (1, 14): x = 52, y = 0, within U(-1, 1)².
        let xy = obs.to_f64();
        assert!((xy[0] - 52.0).abs() <= 1.0 && xy[1].abs() <= 1.0, "{xy:?}");
        let s = env.step(&[0.5, -0.5]).expect("step");
        let after = s.obs.to_f64();
        assert!((after[0] - xy[0] - 0.1).abs() < 1e-9 && (after[1] - xy[1] + 0.1).abs() < 1e-9, "{xy:?} -> {after:?}");
        assert_eq!(env.state().qvel, vec![0.0, 0.0], "the point's step zeroes its velocity");
        let e = make("pointmaze-medium-v0", serde_json::json!({"reset_noise_scale": 0.2}))
            .err()
            .unwrap_or_else(|| panic!("the point has no reset noise kwarg"));
        assert!(e.to_string().contains("reset_noise_scale"), "{e}");
    }

    #[test]
    fn teleport_state_replays_exactly_and_bad_states_are_refused_before_anything_moves() {
        let mut env = make("pointmaze-teleport-v0", serde_json::json!({})).expect("make");
        env.reset(Some(3), &ResetOptions::default()).expect("reset");
        let keys: Vec<String> = env.full_state().into_iter().map(|(k, _)| k).collect();
        assert!(keys.iter().any(|k| k == "teleport_key") && keys.iter().any(|k| k == "teleports"), "{keys:?}");
        // Beside the inbound portal (4, 6) at (20, 12): the first step jumps.
        let mut state = env.full_state();
        state.iter_mut().find(|(k, _)| k == "qpos").expect("qpos").1 = vec![21.6, 12.0];
        env.set_full_state(&state).expect("inject");
        let start = env.full_state();
        let run = |env: &mut Box<dyn Env>| -> Vec<Vec<f64>> {
            let mut out = Vec::new();
            for t in 0..40 {
                let a = if t == 0 { [-1.0, 0.0] } else { [((t * 7) % 5) as f64 / 2.0 - 1.0, ((t * 3) % 5) as f64 / 2.0 - 1.0] };
                out.push(env.step(&a).expect("step").obs.to_f64());
                out.push(env.state().qpos);
            }
            out
        };
        let a = run(&mut env);
        assert!((a[0][0] - 20.0).hypot(a[0][1] - 12.0) <= 1.5, "the step's observation is before the jump: {:?}", a[0]);
        let exits: Vec<[f64; 2]> = super::TELEPORT_OUT.iter().map(|&(i, j)| super::Maze::cell_xy(i, j)).collect();
        assert!(exits.iter().any(|e| e[..] == a[1][..]), "no jump to an exit: {:?}", a[1]);
        env.set_full_state(&start).expect("reinject");
        assert_eq!(run(&mut env), a, "a replay from the injected state jumps to the same exits");
        // A goal in a wall, and a portal key in a maze without portals, change nothing.
        let before = env.full_state();
        let mut bad = before.clone();
        bad.iter_mut().find(|(k, _)| k == "goal_xy").expect("goal").1 = vec![0.0, 4.0];
        let e = env.set_full_state(&bad).expect_err("goal in a wall");
        assert!(e.to_string().contains("cell (row 2, column 1) of the teleport maze, which is a wall"), "{e}");
        assert_eq!(env.full_state(), before, "a refused state moved the env");
        let mut plain = make("pointmaze-medium-v0", serde_json::json!({})).expect("make");
        plain.reset(Some(0), &ResetOptions::default()).expect("reset");
        let mut s = plain.full_state();
        s.push(("teleport_key".into(), vec![7.0]));
        let e = plain.set_full_state(&s).expect_err("teleport key in a plain maze");
        assert!(e.to_string().contains("no key 'teleport_key'"), "{e}");
    }

    #[test]
    fn humanoid_mazes_observe_ogbenchs_69_floats_and_start_from_a_pose_free_of_contacts() {
        let cfg = super::OgMazeConfig::new(super::Loco::Humanoid, super::Maze::Medium, None);
        let physics = crate::physics::Physics::new(cfg.model().expect("model")).expect("physics");
        let ids: Vec<usize> = ["torso", "head", "left_hand", "left_foot", "right_hand", "right_foot"]
            .iter()
            .map(|b| physics.body_id(b).expect("body"))
            .collect();
        assert_eq!(ids[..2], [super::HUMANOID_TORSO, super::HUMANOID_HEAD]);
        assert_eq!(ids[2..], super::HUMANOID_LIMBS, "the observation's fixed body indices name ogbench's bodies");
        for (id, limit) in [("humanoidmaze-medium-v0", 2000), ("humanoidmaze-giant-singletask-task3-v0", 4000)] {
            let reg = crate::registry::registration(id).expect("registered");
            assert_eq!(reg.max_episode_steps, limit, "{id}");
            let mut env = make(id, serde_json::json!({})).expect("make");
            let (obs, info) = env.reset(Some(7), &ResetOptions::default()).expect("reset");
            let obs = obs.to_f64();
            assert_eq!(obs.len(), 69);
            let s = env.state();
            assert_eq!((s.qpos.len(), s.qvel.len(), env.action_space().size()), (28, 27, 21));
            assert_eq!(&obs[..2], &s.qpos[..2]);
            assert_eq!(&obs[2..23], &s.qpos[7..], "the joint angles follow x, y");
            assert_eq!(&obs[42..], &s.qvel[..], "qvel ends the observation");
            let quat = &s.qpos[3..7];
            assert!((quat.iter().map(|q| q * q).sum::<f64>() - 1.0).abs() < 1e-9);
            match info.get("goal") {
                Some(InfoValue::Vector(g)) => assert_eq!(g.len(), 69),
                other => panic!("{id}: goal {other:?}"),
            }
            let step = env.step(&[0.5; 21]).expect("step");
            assert_eq!(step.obs.to_f64().len(), 69);
        }
        let Err(e) = make("humanoidmaze-large-v0", serde_json::json!({"reset_noise_scale": 0.2})) else {
            panic!("the ant's keyword was accepted")
        };
        assert!(e.to_string().contains("reset_noise_scale"), "{e}");
        let mut env = make("humanoidmaze-medium-v0", serde_json::json!({})).expect("make");
        env.reset(Some(0), &ResetOptions::default()).expect("reset");
        assert!(env.step(&[0.0; 8]).is_err(), "an ant's action for the humanoid");
    }
}
