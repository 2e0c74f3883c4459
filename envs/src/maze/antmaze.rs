//! D4RL AntMaze (`antmaze-{umaze,umaze-diverse,medium-play,medium-diverse,large-play,
//! large-diverse}-{v0,v2}`), the evaluation envs of NSAC's AntMaze results, from
//! `shared/specs/envs.md` 4.1 (D4RL runs on mujoco-py, so there is no Python reference to step
//! beside; the tests check the spec's facts instead).
//!
//! - Model: D4RL's ant (timestep 0.02, frame_skip 5, so 10 Hz; gear-1 motors with ctrlrange
//!   [-30, 30]) plus one 4×4×2 m box per wall cell, centred at `(4j − 4, 4i − 4, 1)` for cell
//!   (row i, column j): the robot cell R = (1, 1) is the origin.
//! - Actions in [-1, 1] are mapped by D4RL's `NormalizedBoxEnv` to `30·clip(a)`.
//! - Observation (29): `qpos[:15] ++ qvel[:14]`, x and y included; the goal is not observed.
//! - Reward 1 when ‖xy − goal‖ ≤ 0.5 after the step, else 0; the episode terminates there. The
//!   ant's own health check is discarded (no z termination). Time limit 700 (umaze) or 1000.
//! - Reset: qpos0 + U(−0.1, 0.1) on qpos, 0.1·N(0, 1) on qvel.
//! - Goal: the map's G cell centre + U(0, 1) + U(0, 0.5) on each axis, floored at 0. v2 draws a
//!   new goal at every reset; v0 draws it once, at the first reset (D4RL drew it in `__init__`
//!   from NumPy's global generator, so a v0 goal was fixed for the env's life).

use crate::env::{EnvSpec, Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::locomotion::{ResetNoise, normalized_box, reset_with_noise};
use crate::mujoco_env::{MujocoEnv, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// The ant of D4RL's locomotion suite, with a marker where the walls go.
pub const XML: &str = include_str!("../../assets/antmaze_ant.xml");

/// Side of one maze cell in metres (`maze_size_scaling`).
pub const CELL: f64 = 4.0;

/// A maze layout: D4RL's (`maze_env.py`'s `*_TEST` maps) and OGBench's (`locomaze/maze.py`;
/// its medium and large grids are D4RL's, giant and teleport are OGBench's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Maze {
    /// `U_MAZE_TEST` (5×5).
    Umaze,
    /// `BIG_MAZE_TEST` (8×8).
    Medium,
    /// `HARDEST_MAZE_TEST` (9×12).
    Large,
    /// OGBench's giant maze (12×16).
    Giant,
    /// OGBench's teleport maze (9×12), with two inbound and three outbound portals.
    Teleport,
    /// OGBench's arena (8×8, walls on the border only): AntSoccer's open field.
    Arena,
}

impl Maze {
    /// The maze's name (`umaze`, `medium`, `large`).
    pub fn name(self) -> &'static str {
        match self {
            Maze::Umaze => "umaze",
            Maze::Medium => "medium",
            Maze::Large => "large",
            Maze::Giant => "giant",
            Maze::Teleport => "teleport",
            Maze::Arena => "arena",
        }
    }

    /// The maze of a name (`umaze`, `medium`, `large`, `giant`, `teleport`, `arena`).
    pub fn from_name(name: &str) -> Option<Self> {
        [Maze::Umaze, Maze::Medium, Maze::Large, Maze::Giant, Maze::Teleport, Maze::Arena].into_iter().find(|m| m.name() == name)
    }

    /// The map rows: `1` wall, `0` free, `R` the robot's cell, `G` the goal cell.
    pub fn rows(self) -> &'static [&'static str] {
        match self {
            Maze::Umaze => &["11111", "1R001", "11101", "1G001", "11111"],
            Maze::Medium => &["11111111", "1R011001", "10010001", "11000111", "10010001", "10100101", "100010G1", "11111111"],
            Maze::Large => &[
                "111111111111",
                "1R0001000001",
                "101101010101",
                "100000010001",
                "101111011101",
                "100101000001",
                "110101010111",
                "100100010G01",
                "111111111111",
            ],
            Maze::Giant => &[
                "1111111111111111",
                "1010000001100001",
                "1010110101001101",
                "1000100100010001",
                "1011101111110101",
                "1000100010000101",
                "1110101001010111",
                "1000100100010001",
                "1010101111110101",
                "1011100010001101",
                "1000001000100001",
                "1111111111111111",
            ],
            Maze::Teleport => &[
                "111111111111",
                "100000101001",
                "110100010011",
                "110111000001",
                "100001010101",
                "101101010101",
                "101101010101",
                "100001000101",
                "111111111111",
            ],
            Maze::Arena => &["11111111", "10000001", "10000001", "10000001", "10000001", "10000001", "10000001", "11111111"],
        }
    }

    /// The centre of cell (row, column) in world coordinates.
    pub fn cell_xy(row: usize, col: usize) -> [f64; 2] {
        [CELL * col as f64 - CELL, CELL * row as f64 - CELL]
    }

    /// The goal cell (the map's one `G`).
    pub fn goal_cell(self) -> (usize, usize) {
        for (i, r) in self.rows().iter().enumerate() {
            if let Some(j) = r.find('G') {
                return (i, j);
            }
        }
        (1, 1)
    }

    /// The time limit D4RL registers for the maze.
    pub fn max_episode_steps(self) -> usize {
        match self {
            Maze::Umaze => 700,
            Maze::Medium | Maze::Large | Maze::Giant | Maze::Teleport | Maze::Arena => 1000,
        }
    }

    /// The MJCF of the ant in this maze.
    pub fn xml(self) -> String {
        let mut walls = String::new();
        for (i, r) in self.rows().iter().enumerate() {
            for (j, c) in r.chars().enumerate() {
                if c == '1' {
                    let [x, y] = Self::cell_xy(i, j);
                    walls.push_str(&format!(
                        "    <geom name=\"block_{i}_{j}\" type=\"box\" pos=\"{x} {y} 1\" size=\"2 2 1\" contype=\"1\" conaffinity=\"1\" rgba=\"0.7 0.5 0.3 1\"/>\n"
                    ));
                }
            }
        }
        XML.replace("    <!--MAZE_WALLS-->\n", &walls)
    }
}

/// AntMaze's keyword arguments.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AntMazeConfig {
    /// The maze.
    pub maze: Maze,
    /// v2: a new goal at every reset; v0: one goal for the env's life.
    pub goal_per_reset: bool,
    /// Distance to the goal that counts as reaching it.
    pub goal_radius: f64,
    /// A fixed goal (x, y) instead of the sampled one.
    pub fixed_goal: Option<(f64, f64)>,
    /// Half-width of the uniform qpos noise and std of the normal qvel noise at reset.
    pub reset_noise_scale: f64,
}

impl AntMazeConfig {
    /// The defaults of a registered id.
    pub fn new(maze: Maze, goal_per_reset: bool) -> Self {
        Self { maze, goal_per_reset, goal_radius: 0.5, fixed_goal: None, reset_noise_scale: 0.1 }
    }

    /// Reads the keyword arguments (`goal_radius`, `fixed_goal`, `reset_noise_scale`) over the defaults.
    pub fn from_kwargs(kw: &mut Kwargs, maze: Maze, goal_per_reset: bool) -> Result<Self> {
        let d = Self::new(maze, goal_per_reset);
        let fixed_goal = match kw.ignored("fixed_goal") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => {
                let xy: Option<Vec<f64>> = v.as_array().map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect());
                match xy {
                    Some(xy) if xy.len() == 2 && xy.iter().all(|x| x.is_finite()) => Some((xy[0], xy[1])),
                    _ => {
                        return Err(EnvError::BadKwarg {
                            env: "antmaze".into(),
                            key: "fixed_goal".into(),
                            reason: format!("expected [x, y] with finite numbers, got {v}"),
                        });
                    }
                }
            }
        };
        let goal_radius = kw.finite_f64("goal_radius", d.goal_radius)?;
        if goal_radius <= 0.0 {
            return Err(EnvError::BadKwarg {
                env: "antmaze".into(),
                key: "goal_radius".into(),
                reason: format!("must be > 0, got {goal_radius}"),
            });
        }
        Ok(Self { goal_radius, fixed_goal, reset_noise_scale: kw.noise_scale("reset_noise_scale", d.reset_noise_scale)?, ..d })
    }

    /// Builds the environment.
    pub fn build(&self, spec: EnvSpec) -> Result<MujocoEnv<AntMazeTask>> {
        let physics = Physics::new(Physics::from_xml_str(&self.maze.xml(), "antmaze_ant.xml")?)?;
        let task = AntMazeTask { cfg: self.clone(), goal: None };
        MujocoEnv::new(physics, task, spec)
    }
}

/// AntMaze's observation, sparse reward and goal.
#[derive(Debug, Clone)]
pub struct AntMazeTask {
    cfg: AntMazeConfig,
    goal: Option<[f64; 2]>,
}

impl AntMazeTask {
    /// The current goal (None before the first reset).
    pub fn goal(&self) -> Option<[f64; 2]> {
        self.goal
    }

    /// D4RL's eval goal: the G cell centre + U(0, 1) + U(0, 0.5) per axis, floored at 0.
    fn sample_goal(&self, rng: &mut Rng) -> [f64; 2] {
        if let Some((x, y)) = self.cfg.fixed_goal {
            return [x, y];
        }
        let (i, j) = self.cfg.maze.goal_cell();
        let c = Maze::cell_xy(i, j);
        // `add_random_noise` (U(0, 0.25·scaling) per axis), then `set_target`'s U(0, 0.5)·0.25·scaling.
        let first = [rng.uniform(0.0, 0.25 * CELL), rng.uniform(0.0, 0.25 * CELL)];
        let second = [rng.uniform(0.0, 0.5) * 0.25 * CELL, rng.uniform(0.0, 0.5) * 0.25 * CELL];
        [(c[0] + first[0] + second[0]).max(0.0), (c[1] + first[1] + second[1]).max(0.0)]
    }

    fn distance(&self, p: &Physics) -> f64 {
        let q = p.data().qpos();
        let g = self.goal.unwrap_or([f64::INFINITY; 2]);
        ((q[0] - g[0]).powi(2) + (q[1] - g[1]).powi(2)).sqrt()
    }
}

impl Task for AntMazeTask {
    fn default_camera_config(&self) -> crate::render::CameraConfig {
        use crate::render::CameraConfig;
        // Above the maze's centre, looking down.
        let rows = self.cfg.maze.rows();
        let (h, w) = (rows.len() as f64, rows[0].len() as f64);
        CameraConfig {
            lookat: Some([CELL * (w - 1.0) / 2.0 - CELL, CELL * (h - 1.0) / 2.0 - CELL, 0.0]),
            distance: Some(CELL * w.max(h) * 1.1),
            elevation: Some(-90.0),
            azimuth: Some(90.0),
            ..CameraConfig::default()
        }
    }

    fn obs_dim(&self) -> usize {
        29
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        out.extend_from_slice(&p.data().qpos()[..15]);
        out.extend_from_slice(&p.data().qvel()[..14]);
    }

    fn action_space(&self, p: &Physics) -> BoxSpace {
        BoxSpace::bounded(vec![-1.0; p.nu()], vec![1.0; p.nu()], DType::Float32)
    }

    /// D4RL's `NormalizedBoxEnv` over the gear-1 motors: ctrl = 30·clip(a, −1, 1).
    fn before_step(&mut self, _p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        normalized_box(30.0, action, ctrl);
        Ok(())
    }

    fn n_substeps(&self) -> usize {
        5
    }

    /// The ant's reset noise, then the goal (v2: every reset; v0: the first only), from `rng`.
    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, _options: &ResetOptions) -> Result<()> {
        let noise = ResetNoise::UniformNormal(self.cfg.reset_noise_scale);
        let draw_goal = self.cfg.goal_per_reset || self.goal.is_none();
        let mut goal = self.goal;
        reset_with_noise(p, rng, noise, |rng| {
            if draw_goal {
                goal = Some(self.sample_goal(rng));
            }
        })?;
        self.goal = goal;
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        let p = &*p;
        let d = self.distance(p);
        let success = d <= self.cfg.goal_radius;
        let mut info = Info::with_capacity(4);
        info.insert("success", InfoValue::Bool(success));
        info.set("goal_distance", d);
        if let Some(g) = self.goal {
            info.set("goal_x", g[0]);
            info.set("goal_y", g[1]);
        }
        Ok(Outcome { reward: if success { 1.0 } else { 0.0 }, terminated: success, info })
    }

    fn reset_info(&self, p: &Physics) -> Info {
        let mut info = Info::with_capacity(3);
        info.set("goal_distance", self.distance(p));
        if let Some(g) = self.goal {
            info.set("goal_x", g[0]);
            info.set("goal_y", g[1]);
        }
        info
    }
}
