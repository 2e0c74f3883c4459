//! OGBench's AntSoccer: `antsoccer-{arena,medium}-v0` and their `-singletask[-taskN]-v0` ids
//! (ogbench 1.2.2's `locomaze/maze.py` `BallEnv`), the ant dribbling a ball to a goal, checked
//! step by step against ogbench by state injection (`tests/parity/test_antmaze_parity.py`).
//!
//! - Model: OGBench's ant maze ([`super::ogbench::xml`]: floor, walls, the target marker) with a
//!   ball after them: a free body at (0, 0, 0.5) with a 0.25 m sphere (`priority` 1, `condim` 6)
//!   and a tracking light. The arena is an 8 × 8 grid with walls on its border only.
//! - Observation: `qpos ++ qvel` (42: the ant's 15 + 14, the ball's 7 + 6).
//! - A task is (the ant's start cell, the ball's start cell, the goal cell); success = the
//!   *ball* within 0.5 of the goal; reward, termination and success timing as the ant maze's.
//! - Reset: the task, then the ant's and the ball's starts (each cell + U(−1, 1)²) and the goal
//!   (+ U(−1, 1)² unless singletask), in that order; the ant's reset noise over all 22 `qpos`, 10
//!   random actions, ant and ball both moved to the goal for the goal observation, a second reset
//!   noise, ant and ball moved to their starts. The singletask default is task 4 (ogbench's
//!   `reward_task_id` 0); time limit 1000.
//!
//! Randomness is the env's own generator, as in the ant maze; replays start from injected states.

use super::antmaze::Maze;
use super::ogbench::{self, GOAL_TOL, Loco};
use crate::env::{EnvSpec, Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::locomotion::{ResetNoise, reset_with_noise};
use crate::manipulation::cube::SuccessTiming;
use crate::mujoco_env::{MujocoEnv, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// The ball, added after the maze's walls and target (`BallEnv.update_tree`).
const BALL: &str = concat!(
    "    <body name=\"ball\" pos=\"0 0 0.5\">\n",
    "      <freejoint name=\"ball_root\"/>\n",
    "      <geom name=\"ball\" size=\".25\" material=\"ball\" priority=\"1\" conaffinity=\"1\" condim=\"6\"/>\n",
    "      <light name=\"ball_light\" pos=\"0 0 4\" mode=\"trackcom\"/>\n",
    "    </body>\n",
);

/// Random actions before the goal observation (`BallEnv.reset`).
const RANDOM_STEPS: usize = 10;

/// An AntSoccer task: (the ant's start cell, the ball's start cell, the goal cell).
pub type SoccerTask = ((usize, usize), (usize, usize), (usize, usize));

/// The five evaluation tasks of an AntSoccer maze (arena or medium).
pub fn tasks(maze: Maze) -> Result<[SoccerTask; 5]> {
    match maze {
        Maze::Arena => Ok([
            ((1, 6), (2, 3), (5, 2)),
            ((2, 2), (5, 5), (2, 2)),
            ((6, 1), (2, 3), (6, 6)),
            ((6, 6), (1, 1), (6, 1)),
            ((4, 6), (6, 2), (1, 6)),
        ]),
        Maze::Medium => Ok([
            ((1, 1), (3, 4), (6, 6)),
            ((6, 1), (6, 5), (1, 1)),
            ((5, 3), (4, 2), (6, 5)),
            ((6, 5), (1, 1), (5, 3)),
            ((1, 6), (6, 1), (1, 6)),
        ]),
        other => Err(EnvError::BadKwarg {
            env: "antsoccer".into(),
            key: "maze_type".into(),
            reason: format!("OGBench's AntSoccer has the arena and medium mazes, not {}", other.name()),
        }),
    }
}

/// The singletask goal of an AntSoccer id (`antsoccer-arena-singletask-task2-v0`; no suffix:
/// task 4, ogbench's default) for relabelling a dataset: the ball within 0.5 of the goal cell's
/// centre; None for other ids.
pub fn singletask_goal(id: &str) -> Option<nspg_datasets::ogbench::TaskGoal> {
    let rest = id.strip_prefix("antsoccer-")?;
    let (maze, tail) = rest.split_once('-')?;
    let maze = Maze::from_name(maze).filter(|m| matches!(m, Maze::Arena | Maze::Medium))?;
    let tail = tail.strip_prefix("singletask")?;
    let t: usize = match tail {
        "-v0" => 4,
        _ => tail.strip_prefix("-task")?.strip_suffix("-v0")?.parse().ok().filter(|t| (1..=5).contains(t))?,
    };
    let (_, _, goal) = tasks(maze).ok()?[t - 1];
    Some(nspg_datasets::ogbench::TaskGoal::BallXy { goal: Maze::cell_xy(goal.0, goal.1), tol: GOAL_TOL })
}

/// The MJCF of AntSoccer in `maze`.
pub fn xml(maze: Maze) -> String {
    ogbench::xml(Loco::Ant, maze, false).replace("  </worldbody>", &format!("{BALL}  </worldbody>"))
}

/// AntSoccer's keyword arguments (ogbench's names and defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AntSoccerConfig {
    /// The maze (`maze_type`: arena or medium).
    pub maze: Maze,
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing`: pre for singletask ids, else post.
    pub success_timing: SuccessTiming,
    /// `add_noise_to_goal` (false for singletask ids).
    pub add_noise_to_goal: bool,
    /// `reward_task_id` (1..=5; 0 means task 4): singletask mode.
    pub reward_task_id: Option<usize>,
    /// The ant's `reset_noise_scale` (applied to the ball's coordinates too, as ogbench does).
    pub reset_noise_scale: f64,
    /// `use_oracle_rep`: `info["goal"]` is the goal's x, y instead of its observation.
    pub use_oracle_rep: bool,
}

impl AntSoccerConfig {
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
        let bad = |key: &str, reason: String| EnvError::BadKwarg { env: "antsoccer".into(), key: key.into(), reason };
        if kw.pixel_obs(false)? {
            return Err(bad("ob_type", "OGBench has no visual AntSoccer; nspg's AntSoccer observes states only".into()));
        }
        let (success_timing, reward_task_id) = ogbench::read_task_kwargs(kw, "antsoccer", d.success_timing, d.reward_task_id, 4)?;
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

    /// The compiled model.
    pub fn model(&self) -> Result<mujoco_rs::prelude::MjModel> {
        Physics::from_xml_str(&xml(self.maze), "ogbench_antmaze_ant.xml")
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<AntSoccerTask>> {
        let physics = Physics::new(self.model()?)?;
        let target = physics.geom_id("target")?;
        let task = AntSoccerTask {
            cfg: self.clone(),
            tasks: tasks(self.maze)?,
            cur_task: None,
            goal_xy: [0.0; 2],
            goal_ob: None,
            pre: None,
            target,
            prev: (Vec::new(), Vec::new()),
        };
        MujocoEnv::new(physics, task, spec)
    }
}

/// AntSoccer's tasks, goal, sparse reward and success (the ball at the goal).
#[derive(Debug)]
pub struct AntSoccerTask {
    cfg: AntSoccerConfig,
    tasks: [SoccerTask; 5],
    cur_task: Option<usize>,
    goal_xy: [f64; 2],
    goal_ob: Option<Vec<f64>>,
    pre: Option<bool>,
    target: usize,
    /// `qpos` and `qvel` before the step under way (ogbench's `prev_qpos` / `prev_qvel` info).
    prev: (Vec<f64>, Vec<f64>),
}

impl AntSoccerTask {
    /// The current goal (x, y).
    pub fn goal_xy(&self) -> [f64; 2] {
        self.goal_xy
    }

    /// The ball's x, y (`qpos[-7:-5]`).
    pub fn ball_xy(p: &Physics) -> [f64; 2] {
        let q = p.data().qpos();
        [q[q.len() - 7], q[q.len() - 6]]
    }

    fn success(&self, p: &Physics) -> bool {
        let b = Self::ball_xy(p);
        ((b[0] - self.goal_xy[0]).powi(2) + (b[1] - self.goal_xy[1]).powi(2)).sqrt() <= GOAL_TOL
    }

    /// ogbench's `set_agent_ball_xy`: both positions, then `set_state`.
    fn set_agent_ball_xy(p: &mut Physics, agent: [f64; 2], ball: [f64; 2]) -> Result<()> {
        let mut qpos = p.data().qpos().to_vec();
        let qvel = p.data().qvel().to_vec();
        let n = qpos.len();
        qpos[..2].copy_from_slice(&agent);
        qpos[n - 7..n - 5].copy_from_slice(&ball);
        p.set_qpos_qvel(&qpos, &qvel)
    }
}

impl Task for AntSoccerTask {
    fn task_infos(&self) -> Vec<serde_json::Value> {
        let cell = |(i, j): (usize, usize)| ([i, j], Maze::cell_xy(i, j));
        let info = |(n, &(agent, ball, goal)): (usize, &SoccerTask)| {
            let ((a_ij, a_xy), (b_ij, b_xy), (g_ij, g_xy)) = (cell(agent), cell(ball), cell(goal));
            serde_json::json!({
                "task_name": format!("task{}", n + 1),
                "agent_init_ij": a_ij, "agent_init_xy": a_xy, "ball_init_ij": b_ij, "ball_init_xy": b_xy, "goal_ij": g_ij, "goal_xy": g_xy,
            })
        };
        self.tasks.iter().enumerate().map(info).collect()
    }

    fn default_camera_config(&self) -> crate::render::CameraConfig {
        ogbench::top_down_camera(self.cfg.maze)
    }

    fn obs_dim(&self) -> usize {
        42
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        out.extend_from_slice(p.data().qpos());
        out.extend_from_slice(p.data().qvel());
    }

    fn action_space(&self, _p: &Physics) -> BoxSpace {
        BoxSpace::bounded(vec![-1.0; 8], vec![1.0; 8], DType::Float32)
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        if self.cfg.success_timing == SuccessTiming::Pre {
            self.pre = Some(self.success(p));
        }
        ogbench::keep_prev(&mut self.prev, p);
        ctrl.copy_from_slice(action);
        Ok(())
    }

    fn n_substeps(&self) -> usize {
        5
    }

    fn rne_post_constraint(&self) -> bool {
        true
    }

    fn check_options(&self, options: &ResetOptions) -> Result<()> {
        ogbench::check_task_option(options)
    }

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()> {
        let t = ogbench::pick_task(self.cfg.reward_task_id, options, rng);
        self.cur_task = Some(t);
        let (agent, ball, goal) = self.tasks[t];
        let agent_xy = ogbench::OgMazeTask::noisy(Maze::cell_xy(agent.0, agent.1), rng);
        let ball_xy = ogbench::OgMazeTask::noisy(Maze::cell_xy(ball.0, ball.1), rng);
        let goal_c = Maze::cell_xy(goal.0, goal.1);
        let goal_xy = if self.cfg.add_noise_to_goal { ogbench::OgMazeTask::noisy(goal_c, rng) } else { goal_c };
        let noise = ResetNoise::UniformNormal(self.cfg.reset_noise_scale);
        reset_with_noise(p, rng, noise, |_| {})?;
        let mut action = [0.0; 8];
        for _ in 0..RANDOM_STEPS {
            action.iter_mut().for_each(|c| *c = rng.uniform(-1.0, 1.0));
            let _ = p.step(&action, 5, true);
            p.check_fatal()?;
        }
        self.goal_xy = goal_xy;
        p.set_geom_xy(self.target, goal_xy);
        Self::set_agent_ball_xy(p, goal_xy, goal_xy)?;
        let mut goal_ob = Vec::with_capacity(42);
        self.observe(p, &mut goal_ob);
        self.goal_ob = Some(if self.cfg.use_oracle_rep { goal_xy.to_vec() } else { goal_ob });
        p.reset();
        reset_with_noise(p, rng, noise, |_| {})?;
        Self::set_agent_ball_xy(p, agent_xy, ball_xy)?;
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
        let mut info = Info::with_capacity(8);
        info.insert("success", InfoValue::Float(f64::from(u8::from(success))));
        info.insert("xy", InfoValue::Vector(p.data().qpos()[..2].to_vec()));
        info.insert("ball_xy", InfoValue::Vector(Self::ball_xy(p).to_vec()));
        info.insert("goal_xy", InfoValue::Vector(self.goal_xy.to_vec()));
        ogbench::step_states(&mut info, &self.prev, p);
        Ok(Outcome { reward, terminated: success && self.cfg.terminate_at_goal, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(5);
        if let Some(g) = &self.goal_ob {
            info.insert("goal", InfoValue::Vector(g.clone()));
        }
        info.insert("goal_xy", InfoValue::Vector(self.goal_xy.to_vec()));
        info.insert("xy", InfoValue::Vector(p.data().qpos()[..2].to_vec()));
        info.insert("ball_xy", InfoValue::Vector(Self::ball_xy(p).to_vec()));
        if let Some(t) = self.cur_task {
            info.insert("task_id", InfoValue::Int(t as i64 + 1));
        }
        info
    }

    fn task_state(&self) -> Vec<(String, Vec<f64>)> {
        vec![("goal_xy".into(), self.goal_xy.to_vec()), ("task_id".into(), vec![self.cur_task.map_or(-1.0, |t| (t + 1) as f64)])]
    }

    fn check_task_state(&self, key: &str, value: &[f64]) -> Result<()> {
        match key {
            "goal_xy" => ogbench::check_goal(self.cfg.maze, value).map(|_| ()),
            "task_id" => ogbench::check_task_id(value),
            _ => Ok(()),
        }
    }

    fn set_task_state(&mut self, p: &mut Physics, key: &str, value: &[f64]) -> Result<bool> {
        match key {
            "goal_xy" => {
                self.goal_xy = ogbench::check_goal(self.cfg.maze, value)?;
                p.set_geom_xy(self.target, self.goal_xy);
                p.forward();
            }
            "task_id" => {
                let t = crate::manipulation::episode::one(key, value)? as i64;
                self.cur_task = (t >= 1).then(|| t as usize - 1);
            }
            _ => return Ok(false),
        }
        self.pre = None;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use crate::env::{InfoValue, ResetOptions};

    #[test]
    fn the_ball_at_the_goal_is_success_and_the_singletask_default_is_task_4() {
        let mut env = crate::make("antsoccer-arena-singletask-v0", &serde_json::json!({})).expect("make");
        let (obs, info) = env.reset(Some(3), &ResetOptions::default()).expect("reset");
        assert_eq!(obs.to_f64().len(), 42);
        assert_eq!(info.get("task_id"), Some(&InfoValue::Int(4)));
        // Task 4: the ant from (6, 6), the ball from (1, 1), the goal at (6, 1)'s centre.
        let q = env.state().qpos;
        assert_eq!(q.len(), 22);
        assert!((q[0] - 20.0).abs() <= 1.0 && (q[1] - 20.0).abs() <= 1.0, "{:?}", &q[..2]);
        assert!((q[15] - 0.0).abs() <= 1.0 && (q[16] - 0.0).abs() <= 1.0, "{:?}", &q[15..17]);
        assert_eq!(info.get("goal_xy"), Some(&InfoValue::Vector(vec![0.0, 20.0])));
        // The ball injected at the goal (the ant far from it): success before the step, reward 0.
        let mut s = env.full_state();
        for (k, v) in s.iter_mut() {
            if k == "qpos" {
                v[15] = 0.2;
                v[16] = 20.1;
            }
        }
        env.set_full_state(&s).expect("inject");
        let step = env.step(&[0.0; 8]).expect("step");
        assert!(step.terminated && step.reward == 0.0);
        let mut plain = crate::make("antsoccer-medium-v0", &serde_json::json!({})).expect("make");
        plain.reset(Some(0), &ResetOptions { task_id: Some(2), ..Default::default() }).expect("reset");
        let step = plain.step(&[0.0; 8]).expect("step");
        assert!(!step.terminated && step.reward == 0.0, "the ball is not at the goal");
        match plain.reset(Some(0), &ResetOptions::default()).expect("reset").1.get("goal") {
            Some(InfoValue::Vector(g)) => assert_eq!(g.len(), 42),
            other => panic!("goal {other:?}"),
        }
    }

    #[test]
    fn singletask_ids_relabel_with_the_balls_goal() {
        use nspg_datasets::ogbench::TaskGoal;
        assert_eq!(super::singletask_goal("antsoccer-arena-singletask-v0"), Some(TaskGoal::BallXy { goal: [0.0, 20.0], tol: 0.5 }));
        assert_eq!(super::singletask_goal("antsoccer-medium-singletask-task1-v0"), Some(TaskGoal::BallXy { goal: [20.0, 20.0], tol: 0.5 }));
        assert_eq!(super::singletask_goal("antsoccer-medium-v0"), None);
        assert_eq!(super::singletask_goal("antsoccer-giant-singletask-v0"), None);
    }

    #[test]
    fn bad_kwargs_and_states_are_errors_naming_them() {
        for (kw, want) in [
            (serde_json::json!({"reward_task_id": 7}), "reward_task_id"),
            (serde_json::json!({"ob_type": "pixels"}), "no visual AntSoccer"),
            (serde_json::json!({"reset_noise_scale": -1}), "reset_noise_scale"),
        ] {
            let Err(e) = crate::make("antsoccer-medium-v0", &kw) else { panic!("{kw} was accepted") };
            assert!(e.to_string().contains(want), "{kw}: {e}");
        }
        let mut env = crate::make("antsoccer-medium-v0", &serde_json::json!({})).expect("make");
        env.reset(Some(0), &ResetOptions::default()).expect("reset");
        let mut s = env.full_state();
        s.push(("teleport_key".into(), vec![1.0]));
        assert!(env.set_full_state(&s).expect_err("a portal key").to_string().contains("teleport_key"));
        let mut s = env.full_state();
        for (k, v) in s.iter_mut() {
            if k == "goal_xy" {
                *v = vec![8.0, 0.0];
            }
        }
        assert!(env.set_full_state(&s).expect_err("a goal in a wall").to_string().contains("wall"));
    }
}
