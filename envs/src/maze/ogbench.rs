//! OGBench's AntMaze (`antmaze-{medium,large}-v0` and `-singletask[-taskN]-v0`), from
//! `shared/specs/envs.md` 4.2 and ogbench 1.2.2's `locomaze/maze.py`, checked step by step
//! against ogbench by state injection (`tests/parity/test_antmaze_parity.py`).
//!
//! - Model: OGBench's ant (`envs/assets/ogbench_antmaze_ant.xml`: timestep 0.02, RK4, 5
//!   substeps, so 10 Hz; gear-30 motors with ctrlrange [−1, 1]), the floor sized to the maze, one
//!   4×4×2 m box per wall cell at `(4j − 4, 4i − 4, 1)`, and the target marker (no contacts).
//! - Observation (29): `qpos ++ qvel`, x and y included; the goal is `info["goal"]`, the full
//!   observation of the ant placed at the goal.
//! - Reset: the task (`reward_task_id`, else `options["task_id"]`, else a random one of 5);
//!   `init_xy` = the task's start cell + U(−1, 1)², `goal_xy` = its goal cell (+ U(−1, 1)² unless
//!   singletask); the ant's reset noise, 5 uniform random actions, the ant moved to the goal for
//!   the goal observation, then a second reset noise and the ant moved to `init_xy`.
//! - Step: success = ‖xy − goal‖ ≤ 0.5, after the step (goal-conditioned ids) or before it
//!   (singletask); reward 1 on success, else 0, minus 1 for singletask; the episode terminates at
//!   the goal. Time limit 1000.
//!
//! Randomness comes from the env's own generator (ogbench draws the task and the noise from
//! NumPy's global generator and the random actions from the action space's), so seeded resets
//! differ from ogbench's; replays start from an injected state.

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

/// Distance to the goal that counts as success for the ant (`_goal_tol`).
pub const GOAL_TOL: f64 = 0.5;

/// Random actions before the goal observation is taken (`num_random_actions` for the ant).
const RANDOM_STEPS: usize = 5;

/// An evaluation task: (start cell, goal cell), each as (row, column).
pub type MazeTask = ((usize, usize), (usize, usize));

/// The five evaluation tasks of a maze.
pub fn tasks(maze: Maze) -> Result<[MazeTask; 5]> {
    match maze {
        Maze::Medium => Ok([((1, 1), (6, 6)), ((6, 1), (1, 6)), ((5, 3), (4, 2)), ((6, 5), (6, 1)), ((2, 6), (1, 1))]),
        Maze::Large => Ok([((1, 1), (7, 10)), ((5, 4), (7, 1)), ((7, 4), (1, 10)), ((3, 8), (5, 4)), ((1, 1), (5, 4))]),
        Maze::Umaze => Err(EnvError::BadKwarg { env: "antmaze".into(), key: "maze_type".into(), reason: "OGBench has no umaze".into() }),
    }
}

/// The singletask goal of an OGBench AntMaze id (`antmaze-large-singletask-task3-v0`; no
/// suffix: task 1) for relabelling a dataset (`relabel_dataset`: the goal cell's centre, which
/// singletask resets do not perturb); None for other ids.
pub fn singletask_goal(id: &str) -> Option<nspg_datasets::ogbench::TaskGoal> {
    let rest = id.strip_prefix("antmaze-")?;
    let (maze, tail) = rest.split_once("-singletask")?;
    let maze = match maze {
        "medium" => Maze::Medium,
        "large" => Maze::Large,
        _ => return None,
    };
    let t: usize = match tail {
        "-v0" => 1,
        _ => tail.strip_prefix("-task")?.strip_suffix("-v0")?.parse().ok().filter(|t| (1..=5).contains(t))?,
    };
    let (_, goal) = tasks(maze).ok()?[t - 1];
    Some(nspg_datasets::ogbench::TaskGoal::MazeXy { goal: Maze::cell_xy(goal.0, goal.1), tol: GOAL_TOL })
}

/// The MJCF of OGBench's ant in `maze`, with its floor, walls and target marker.
pub fn xml(maze: Maze) -> String {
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
    extra.push_str("    <geom name=\"target\" type=\"cylinder\" size=\".5 .05\" pos=\"0 0 .05\" material=\"target\" contype=\"0\" conaffinity=\"0\"/>\n");
    XML.replace("FLOOR_POS", &format!("{} {} 0", 2.0 * (w - 3.0), 2.0 * (h - 3.0)))
        .replace("FLOOR_SIZE", &format!("{} {} 0.2", 2.0 * w, 2.0 * h))
        .replace("    <!--MAZE-->\n", &extra)
}

/// OGBench AntMaze's keyword arguments (ogbench's names and defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OgAntMazeConfig {
    /// The maze (`maze_type`: medium or large).
    pub maze: Maze,
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing`: pre for singletask ids, else post.
    pub success_timing: SuccessTiming,
    /// `add_noise_to_goal` (false for singletask ids).
    pub add_noise_to_goal: bool,
    /// `reward_task_id` (1..=5; 0 means task 1): singletask mode.
    pub reward_task_id: Option<usize>,
    /// `reset_noise_scale` of the ant.
    pub reset_noise_scale: f64,
    /// `use_oracle_rep`: `info["goal"]` is the goal's x, y instead of its observation.
    pub use_oracle_rep: bool,
}

impl OgAntMazeConfig {
    /// The defaults of a registered id (`singletask`: its task, 1..=5).
    pub fn new(maze: Maze, singletask: Option<usize>) -> Self {
        Self {
            maze,
            terminate_at_goal: true,
            success_timing: if singletask.is_some() { SuccessTiming::Pre } else { SuccessTiming::Post },
            add_noise_to_goal: singletask.is_none(),
            reward_task_id: singletask,
            reset_noise_scale: 0.1,
            use_oracle_rep: false,
        }
    }

    /// Reads the keyword arguments over the defaults of a registered id.
    pub fn from_kwargs(kw: &mut Kwargs, maze: Maze, singletask: Option<usize>) -> Result<Self> {
        let d = Self::new(maze, singletask);
        let bad = |key: &str, reason: String| EnvError::BadKwarg { env: "antmaze".into(), key: key.into(), reason };
        if let Some(o) = kw.opt_string("ob_type")?.filter(|o| o != "states") {
            return Err(bad(
                "ob_type",
                format!("'{o}': nspg's OGBench AntMaze has state observations only (visual-antmaze is not built yet)"),
            ));
        }
        let success_timing = match kw.opt_string("success_timing")?.as_deref() {
            None => d.success_timing,
            Some("pre") => SuccessTiming::Pre,
            Some("post") => SuccessTiming::Post,
            Some(o) => return Err(bad("success_timing", format!("'{o}' is not pre or post"))),
        };
        let reward_task_id = match kw.ignored("reward_task_id") {
            None => d.reward_task_id,
            Some(serde_json::Value::Null) => None,
            Some(v) => match v.as_u64() {
                Some(0) => Some(1),
                Some(i @ 1..=5) => Some(i as usize),
                _ => return Err(bad("reward_task_id", format!("{v} is not a task id (0 for the default, or 1..=5)"))),
            },
        };
        let reset_noise_scale = kw.finite_f64("reset_noise_scale", d.reset_noise_scale)?;
        if reset_noise_scale < 0.0 {
            return Err(bad("reset_noise_scale", format!("must be >= 0, got {reset_noise_scale}")));
        }
        Ok(Self {
            maze,
            terminate_at_goal: kw.bool("terminate_at_goal", d.terminate_at_goal)?,
            success_timing,
            add_noise_to_goal: kw.bool("add_noise_to_goal", d.add_noise_to_goal)?,
            reward_task_id,
            reset_noise_scale,
            use_oracle_rep: kw.bool("use_oracle_rep", d.use_oracle_rep)?,
        })
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<OgAntMazeTask>> {
        let physics = Physics::new(Physics::from_xml_str(&xml(self.maze), "ogbench_antmaze_ant.xml")?)?;
        let target = physics.geom_id("target")?;
        let task = OgAntMazeTask {
            cfg: self.clone(),
            tasks: tasks(self.maze)?,
            cur_task: None,
            goal_xy: [0.0; 2],
            goal_ob: None,
            pre: None,
            target,
        };
        MujocoEnv::new(physics, task, spec)
    }
}

/// OGBench AntMaze's tasks, goal, sparse reward and success.
#[derive(Debug, Clone)]
pub struct OgAntMazeTask {
    cfg: OgAntMazeConfig,
    tasks: [MazeTask; 5],
    /// The current task (0-based; None for a goal given by state injection without one).
    cur_task: Option<usize>,
    goal_xy: [f64; 2],
    goal_ob: Option<Vec<f64>>,
    /// `success_timing = pre`: the success of the state before the action.
    pre: Option<bool>,
    target: usize,
}

impl OgAntMazeTask {
    /// The current goal (x, y).
    pub fn goal_xy(&self) -> [f64; 2] {
        self.goal_xy
    }

    fn success(&self, p: &Physics) -> bool {
        let q = p.data().qpos();
        ((q[0] - self.goal_xy[0]).powi(2) + (q[1] - self.goal_xy[1]).powi(2)).sqrt() <= GOAL_TOL
    }

    /// ogbench's `add_noise`: U(−1, 1)·maze_unit/4 on each axis.
    fn noisy(xy: [f64; 2], rng: &mut Rng) -> [f64; 2] {
        [xy[0] + rng.uniform(-1.0, 1.0) * CELL / 4.0, xy[1] + rng.uniform(-1.0, 1.0) * CELL / 4.0]
    }

    /// The target marker follows the goal (ogbench's `set_goal` in state mode).
    fn place_target(&self, p: &mut Physics) {
        p.set_geom_xy(self.target, self.goal_xy);
    }

    fn set_xy(p: &mut Physics, xy: [f64; 2]) -> Result<()> {
        let mut qpos = p.data().qpos().to_vec();
        let qvel = p.data().qvel().to_vec();
        qpos[0] = xy[0];
        qpos[1] = xy[1];
        p.set_qpos_qvel(&qpos, &qvel)
    }

    fn observe_vec(p: &Physics) -> Vec<f64> {
        let mut out = Vec::with_capacity(29);
        out.extend_from_slice(p.data().qpos());
        out.extend_from_slice(p.data().qvel());
        out
    }
}

impl Task for OgAntMazeTask {
    fn default_camera_config(&self) -> crate::render::CameraConfig {
        use crate::render::CameraConfig;
        // ogbench's custom view: above the maze, looking down.
        let rows = self.cfg.maze.rows();
        let (h, w) = (rows.len() as f64, rows[0].len() as f64);
        CameraConfig {
            lookat: Some([2.0 * (w - 3.0), 2.0 * (h - 3.0), 0.0]),
            distance: Some(5.0 * (w - 2.0)),
            elevation: Some(-90.0),
            ..CameraConfig::default()
        }
    }

    fn obs_dim(&self) -> usize {
        29
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        out.extend_from_slice(p.data().qpos());
        out.extend_from_slice(p.data().qvel());
    }

    fn action_space(&self, _p: &Physics) -> BoxSpace {
        BoxSpace::bounded(vec![-1.0; 8], vec![1.0; 8], DType::Float32)
    }

    /// Gymnasium's `do_simulation`: the action is the control (MuJoCo clamps it to ±1).
    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        if self.cfg.success_timing == SuccessTiming::Pre {
            self.pre = Some(self.success(p));
        }
        ctrl.copy_from_slice(action);
        Ok(())
    }

    fn n_substeps(&self) -> usize {
        5
    }

    /// The ant's `do_simulation` runs `mj_rnePostConstraint` (Gymnasium v1 `MujocoEnv`).
    fn rne_post_constraint(&self) -> bool {
        true
    }

    fn check_options(&self, options: &ResetOptions) -> Result<()> {
        match options.task_id {
            Some(t) if !(1..=5).contains(&t) => {
                Err(EnvError::BadResetOption { key: "task_id".into(), reason: format!("{t} is not a task id (1..=5)") })
            }
            _ => Ok(()),
        }
    }

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()> {
        let t = match (self.cfg.reward_task_id, options.task_id) {
            (Some(t), _) | (None, Some(t)) => t - 1,
            (None, None) => (rng.next_f64() * 5.0) as usize % 5,
        };
        self.cur_task = Some(t);
        let (init, goal) = self.tasks[t];
        let init_xy = Self::noisy(Maze::cell_xy(init.0, init.1), rng);
        let goal_c = Maze::cell_xy(goal.0, goal.1);
        let goal_xy = if self.cfg.add_noise_to_goal { Self::noisy(goal_c, rng) } else { goal_c };
        let noise = ResetNoise::UniformNormal(self.cfg.reset_noise_scale);
        // The goal observation: a reset, a few random steps, the ant moved to the goal.
        reset_with_noise(p, rng, noise, |_| {})?;
        let mut ctrl = [0.0; 8];
        for _ in 0..RANDOM_STEPS {
            ctrl.iter_mut().for_each(|c| *c = rng.uniform(-1.0, 1.0));
            // A warning here is ogbench's too (it does not look); errors end the reset.
            let _ = p.step(&ctrl, 5, true);
            p.check_fatal()?;
        }
        self.goal_xy = goal_xy;
        self.place_target(p);
        Self::set_xy(p, goal_xy)?;
        self.goal_ob = Some(if self.cfg.use_oracle_rep { goal_xy.to_vec() } else { Self::observe_vec(p) });
        // The episode's start.
        p.reset();
        reset_with_noise(p, rng, noise, |_| {})?;
        Self::set_xy(p, init_xy)?;
        self.pre = None;
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        let success = match (self.cfg.success_timing, self.pre.take()) {
            (SuccessTiming::Pre, Some(s)) => s,
            _ => self.success(p),
        };
        let mut reward = if success { 1.0 } else { 0.0 };
        if self.cfg.reward_task_id.is_some() {
            reward -= 1.0;
        }
        let mut info = Info::with_capacity(3);
        info.insert("success", InfoValue::Bool(success));
        info.insert("xy", InfoValue::Vector(p.data().qpos()[..2].to_vec()));
        info.insert("goal_xy", InfoValue::Vector(self.goal_xy.to_vec()));
        Ok(Outcome { reward, terminated: success && self.cfg.terminate_at_goal, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(3);
        if let Some(g) = &self.goal_ob {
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
        vec![("goal_xy".into(), self.goal_xy.to_vec()), ("task_id".into(), vec![self.cur_task.map_or(-1.0, |t| (t + 1) as f64)])]
    }

    fn set_task_state(&mut self, p: &mut Physics, key: &str, value: &[f64]) -> Result<bool> {
        match key {
            "goal_xy" => {
                let xy: [f64; 2] =
                    value.try_into().map_err(|_| EnvError::BadState(format!("goal_xy has {} entries, expected 2", value.len())))?;
                if !xy.iter().all(|v| v.is_finite()) {
                    return Err(EnvError::BadState(format!("goal_xy {xy:?} is not finite")));
                }
                self.goal_xy = xy;
                self.place_target(p);
                p.forward();
            }
            "task_id" => {
                let t = crate::manipulation::episode::one(key, value)?;
                self.cur_task = match t as i64 {
                    -1 => None,
                    i if (1..=5).contains(&i) && t.fract() == 0.0 => Some(i as usize - 1),
                    _ => return Err(EnvError::BadState(format!("task_id {t} is not -1 or 1..=5"))),
                };
            }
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
        assert_eq!(super::singletask_goal("antmaze-medium-v0"), None);
    }

    #[test]
    fn bad_options_and_kwargs_are_errors_naming_them() {
        let mut env = make("antmaze-medium-v0", serde_json::json!({})).expect("make");
        let e = env.reset(Some(0), &ResetOptions { task_id: Some(6), ..Default::default() }).expect_err("task 6");
        assert!(e.to_string().contains("6 is not a task id (1..=5)"), "{e}");
        for (kw, want) in [
            (serde_json::json!({"reward_task_id": 9}), "reward_task_id"),
            (serde_json::json!({"ob_type": "pixels"}), "state observations only"),
            (serde_json::json!({"success_timing": "during"}), "not pre or post"),
            (serde_json::json!({"maze_unit": 3}), "maze_unit"),
        ] {
            let e = make("antmaze-large-v0", kw.clone()).err().unwrap_or_else(|| panic!("{kw} was accepted"));
            assert!(e.to_string().contains(want), "{kw}: {e}");
        }
        let e = env.set_full_state(&[("qpos".into(), vec![0.0; 15]), ("qvel".into(), vec![0.0; 14]), ("goal_xy".into(), vec![1.0])]);
        assert!(e.expect_err("short goal").to_string().contains("goal_xy has 1 entries"));
    }
}
