//! D4RL's AntMaze datasets made here (`nspg dataset generate --env antmaze-medium-play-v2
//! --policy SNAPSHOT`): a goal-reaching ant (a SAC snapshot trained on `online-ant-xy-v0`) driven
//! through the maze by the BFS navigator (`nspg_envs::maze::nav`), as D4RL's
//! `generate_ant_maze_datasets.py` drove its pre-trained ant (`shared/specs/envs.md` 4.1).
//!
//! - The env is the id's eval env (D4RL's ant, 30·clip(a) torques); each episode is 1001 rows
//!   (D4RL's `max_episode_steps=1000` counter), then a reset with a new start and goal.
//! - Starts: umaze at the origin (D4RL's `non_zero_reset=False`); play and diverse from a uniformly
//!   drawn free cell + U(0, 0.5)·0.5·4 per axis (`_get_reset_location`).
//! - Goals: umaze the eval goal region (the G cell); **diverse** a uniformly drawn free cell (random
//!   goals, the D4RL paper's meaning); **play** one of the maze's hand-picked goal cells, which
//!   here are its junctions and dead ends (cells with other than two free neighbours, OGBench's
//!   "vertex" cells) and the eval goal's cell (the map's `G`). D4RL's own hand-picked list is not
//!   published with its script, whose sampler draws any free cell of the goal-less training map, the
//!   eval goal's among them; without that cell a play file holds almost no reward (31 rewarded rows
//!   in 1M on the medium maze). The goal is the cell's centre + U(0, 1)² (`add_random_noise`).
//! - Actions: the snapshot's deterministic action for `obs[2:] ++` the unit direction to the
//!   navigator's waypoint, + N(0, noise²) (`--noise`, D4RL's 0.2), clipped to [−1, 1].
//! - Rewards and terminals relabelled as D4RL's `relabel_antmaze_rewards.py`:
//!   `r_t = 1[‖xy_{t+1} − target‖ ≤ 0.5]` and `terminals = r_t`, with `target` the eval env's goal
//!   (its first reset's, from `--seed`); `infos/goal` holds the collection goal of each row.

use crate::nav::{CellRule, Grid, Navigator};
use ndarray::{Array1, ArrayD, IxDyn};
use nspg_datasets::Array;
use nspg_envs::maze::antmaze::Maze;
use nspg_envs::{ResetOptions, Rng, State, make};

use crate::generate::{DatasetSummary, Format, GenerateConfig, check_output};
use nspg_agents::eval::policy::{Policy, act_one};
use nspg_agents::{Result, ensure};

/// Rows per episode (D4RL's step counter reaches `max_episode_steps = 1000` at the 1001st).
pub const EPISODE_ROWS: usize = 1001;

/// The default size of an AntMaze dataset (D4RL's: 1M rows).
pub const DEFAULT_ANTMAZE_STEPS: usize = 1_000_000;

/// How a dataset id picks starts and goals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalKind {
    /// umaze: the origin start and the eval goal region.
    Fixed,
    /// play: random starts, hand-picked goal cells.
    Play,
    /// diverse: random starts and goals.
    Diverse,
}

/// The maze and kind of a D4RL AntMaze dataset id (`antmaze-umaze-v0`, `antmaze-large-play-v2`, ...).
pub fn parse_id(env: &str) -> Option<(Maze, GoalKind)> {
    let rest = env.strip_prefix("antmaze-")?;
    let name = rest.strip_suffix("-v0").or_else(|| rest.strip_suffix("-v2"))?;
    Some(match name {
        "umaze" => (Maze::Umaze, GoalKind::Fixed),
        "umaze-diverse" => (Maze::Umaze, GoalKind::Diverse),
        "medium-play" => (Maze::Medium, GoalKind::Play),
        "medium-diverse" => (Maze::Medium, GoalKind::Diverse),
        "large-play" => (Maze::Large, GoalKind::Play),
        "large-diverse" => (Maze::Large, GoalKind::Diverse),
        _ => return None,
    })
}

/// The play goals of a maze: its free cells with other than two free neighbours (junctions and
/// dead ends) and the eval goal's cell (the map's `G`), row by row.
pub fn play_cells(grid: &Grid) -> Vec<(usize, usize)> {
    let goal = grid.maze().goal_cell();
    grid.free_cells()
        .into_iter()
        .filter(|&(i, j)| {
            let n = [(i.wrapping_sub(1), j), (i + 1, j), (i, j.wrapping_sub(1)), (i, j + 1)]
                .iter()
                .filter(|&&(a, b)| grid.is_free(a, b))
                .count();
            n != 2 || (i, j) == goal
        })
        .collect()
}

/// The goal-reaching ant's action towards `target` from `xy`: its deterministic action for
/// `obs[2:] ++` the unit direction, + N(0, noise²), clipped to [−1, 1] and rounded to float32
/// (the stored action is the one the env stepped with).
fn steer(agent: &dyn Policy, obs: &[f64], xy: [f64; 2], target: [f64; 2], noise: f64, rng: &mut Rng) -> Result<Vec<f64>> {
    let (dx, dy) = (target[0] - xy[0], target[1] - xy[1]);
    let norm = (dx * dx + dy * dy).sqrt().max(1e-9);
    let mut input: Vec<f64> = obs[2..].to_vec();
    input.extend([dx / norm, dy / norm]);
    Ok(act_one(agent, &input)?.iter().map(|&x| f64::from((x + noise * rng.standard_normal()).clamp(-1.0, 1.0) as f32)).collect())
}

/// The goal-reaching ant: the snapshot at `path` (a SAC snapshot trained on `online-ant-xy-v0`),
/// or the committed one (`behaviour/policies/ant-xy`, compiled in) when none is given; with a
/// label for the dataset's `behaviour` attribute. Deterministic; its sizes are checked.
pub fn load_ant(path: Option<&std::path::Path>) -> Result<(Box<dyn Policy>, String)> {
    let (agent, label) = match path {
        Some(p) => (nspg_agents::checkpoint::load_any_with(p, false)?, p.display().to_string()),
        None => {
            let builtin = super::builtin::ANT_XY;
            (builtin.load(false)?, format!("builtin {}", builtin.name))
        }
    };
    ensure!(
        agent.obs_dim() == 29 && agent.act_dim() == 8,
        "{label}: the policy takes {} observations and gives {} actions; a goal-reaching ant takes 29 (qpos[2:] ++ qvel ++ a unit \
         direction, online-ant-xy-v0) and gives 8",
        agent.obs_dim(),
        agent.act_dim()
    );
    Ok((agent, label))
}

/// How the navigator picks the ant's waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Navigation {
    /// D4RL's (the D4RL datasets'): the next cell's centre + U(0, 1)², cells by D4RL's
    /// truncating `_xy_to_rowcol` (half a cell off), the goal itself in the goal's cell.
    D4rl,
    /// OGBench's oracle subgoal (the navigate datasets'): the next cell's centre by the nearest
    /// cell, the goal itself in the goal's cell.
    Ogbench,
}

/// How often the navigated ant reached random goals in one maze (`nspg dataset reach`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReachReport {
    /// The maze.
    pub maze: Maze,
    /// The D4RL env the episodes ran in.
    pub env: String,
    /// Episodes run.
    pub episodes: usize,
    /// Episodes whose goal was reached within the time limit.
    pub reached: usize,
    /// `reached / episodes`.
    pub rate: f64,
    /// The maze's time limit (D4RL's `max_episode_steps`).
    pub time_limit: usize,
    /// Mean steps to the goal over the reached episodes.
    pub mean_steps_to_goal: Option<f64>,
    /// Episodes that missed their goal with the ant on its back at the end (torso z-axis
    /// pointing down); the rest of the misses ran out of time upright.
    pub missed_flipped: usize,
    /// Gaussian action noise σ.
    pub noise: f64,
    /// The waypoint rule.
    pub navigation: Navigation,
    /// Env steps per second of the whole loop (navigator, policy, physics).
    pub steps_per_s: f64,
}

/// The share of episodes in which the navigator drives `agent` from a random start to a random
/// goal of `maze` within D4RL's time limit, in the maze's D4RL env: start a uniformly drawn free
/// cell + U(0, 1)² (diverse's reset), goal another free cell's centre + U(0, 1)²
/// (`add_random_noise`), D4RL's waypoints (the next cell's centre + U(0, 1)²), reached within
/// 0.5 (D4RL's success radius). The episodes (starts and goals) are fixed by `seed`, the same
/// for every navigator and noise level.
pub fn reach_rate(agent: &dyn Policy, maze: Maze, episodes: usize, seed: u64, noise: f64, navigation: Navigation) -> Result<ReachReport> {
    let ogbench_env = if maze == Maze::Arena { "antsoccer-arena-v0".to_string() } else { format!("antmaze-{}-v0", maze.name()) };
    ensure!(
        matches!(maze, Maze::Umaze | Maze::Medium | Maze::Large),
        "maze '{}' has no D4RL env: reach runs D4RL's umaze, medium and large (OGBench's {} maze is {ogbench_env})",
        maze.name(),
        maze.name()
    );
    ensure!(episodes >= 1, "--episodes must be at least 1");
    ensure!(noise.is_finite() && noise >= 0.0, "--noise must be a finite number >= 0, got {noise}");
    let env_id = format!("antmaze-{}-diverse-v2", maze.name());
    let mut env = make(&env_id, &serde_json::Value::Null)?;
    let grid = Grid::new(maze);
    let free = grid.free_cells();
    let limit = maze.max_episode_steps();
    // Starts and goals from their own stream, so every navigator and noise level runs the same episodes.
    let mut rng = Rng::seed_from_u64(seed ^ 0x7265_6163);
    let mut act_rng = Rng::seed_from_u64(seed ^ 0x6e6f_6973);
    let (mut reached, mut steps_to_goal, mut total, mut flipped) = (0usize, Vec::new(), 0usize, 0usize);
    let t0 = std::time::Instant::now();
    for _ in 0..episodes {
        env.reset(Some(rng.next_u64()), &ResetOptions::default())?;
        let pick = |rng: &mut Rng| free[(rng.next_f64() * free.len() as f64) as usize % free.len()];
        let start = pick(&mut rng);
        let goal_cell = loop {
            let c = pick(&mut rng);
            if c != start {
                break c;
            }
        };
        let mut state = env.state();
        let c = grid.cell_xy(start.0, start.1);
        state.qpos[0] = c[0] + rng.uniform(0.0, 1.0);
        state.qpos[1] = c[1] + rng.uniform(0.0, 1.0);
        env.set_state(&state)?;
        let g = grid.cell_xy(goal_cell.0, goal_cell.1);
        let goal = [g[0] + rng.uniform(0.0, 1.0), g[1] + rng.uniform(0.0, 1.0)];
        let nav = Navigator::new(maze, goal, 1.0)?;
        let mut obs = env.observation().to_f64();
        let mut hit = false;
        for t in 0..limit {
            let xy = [obs[0], obs[1]];
            let w = match navigation {
                Navigation::D4rl => nav.waypoint(xy, &mut act_rng).unwrap_or(goal),
                Navigation::Ogbench => {
                    let in_goal_cell = grid.cell_of(xy, CellRule::Nearest).ok() == grid.cell_of(goal, CellRule::Nearest).ok();
                    if in_goal_cell { goal } else { grid.oracle_subgoal(xy, goal).unwrap_or(goal) }
                }
            };
            let a = steer(agent, &obs, xy, w, noise, &mut act_rng)?;
            obs = env.step(&a)?.obs.to_f64();
            total += 1;
            if ((obs[0] - goal[0]).powi(2) + (obs[1] - goal[1]).powi(2)).sqrt() <= 0.5 {
                reached += 1;
                steps_to_goal.push((t + 1) as f64);
                hit = true;
                break;
            }
        }
        // The torso's z-axis in the world: 1 − 2(x² + y²) of its quaternion (w, x, y, z).
        if !hit && 1.0 - 2.0 * (obs[4] * obs[4] + obs[5] * obs[5]) < 0.0 {
            flipped += 1;
        }
    }
    let secs = t0.elapsed().as_secs_f64().max(1e-9);
    Ok(ReachReport {
        maze,
        env: env_id,
        episodes,
        reached,
        rate: reached as f64 / episodes as f64,
        time_limit: limit,
        mean_steps_to_goal: (!steps_to_goal.is_empty()).then(|| steps_to_goal.iter().sum::<f64>() / steps_to_goal.len() as f64),
        missed_flipped: flipped,
        noise,
        navigation,
        steps_per_s: total as f64 / secs,
    })
}

/// Collects an AntMaze dataset (see the module docs) and writes it in D4RL's layout.
pub fn generate_antmaze(args: &GenerateConfig, steps: usize) -> Result<DatasetSummary> {
    let (maze, kind) =
        parse_id(&args.env).ok_or_else(|| nspg_agents::Error::msg(format!("{} is not a D4RL AntMaze dataset id", args.env)))?;
    let (lo, hi) = (super::generate::MIN_STEPS, super::generate::MAX_STEPS);
    ensure!((lo..=hi).contains(&steps), "--steps {steps} is outside {lo}..={hi} (a transition pairs a row with the next)");
    let noise = args.noise.unwrap_or(0.2);
    ensure!(noise.is_finite() && noise >= 0.0, "--noise must be a finite number >= 0, got {noise}");
    check_output(&args.out)?;
    let (agent, policy_label) = load_ant(args.policy.as_deref())?;
    let mut env = make(&args.env, &args.kwargs)?;
    let (_, info) = env.reset(Some(args.seed), &ResetOptions::default())?;
    let num = |k: &str| match info.get(k) {
        Some(nspg_envs::InfoValue::Float(v)) => Some(*v),
        _ => None,
    };
    let target = [num("goal_x").unwrap_or(f64::NAN), num("goal_y").unwrap_or(f64::NAN)];
    ensure!(target.iter().all(|v| v.is_finite()), "{}: the eval env gave no goal", args.env);
    let grid = Grid::new(maze);
    let free = grid.free_cells();
    let play = play_cells(&grid);
    let mut rng = Rng::seed_from_u64(args.seed ^ 0xa47_3a2e);
    let (mut obs_col, mut act_col, mut rew, mut term, mut tout) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut qpos_col, mut qvel_col, mut goal_col) = (Vec::new(), Vec::new(), Vec::new());
    let (mut episodes, mut reached) = (0usize, 0usize);
    let mut returns: Vec<f64> = Vec::new();
    let mut row = 0;
    while row < steps {
        // A new episode: reset, start, goal.
        let (obs0, _) = env.reset(None, &ResetOptions::default())?;
        let mut state = env.state();
        if kind != GoalKind::Fixed {
            let (i, j) = free[(rng.next_f64() * free.len() as f64) as usize % free.len()];
            let c = grid.cell_xy(i, j);
            state.qpos[0] = c[0] + rng.uniform(0.0, 0.5) * 0.5 * 4.0;
            state.qpos[1] = c[1] + rng.uniform(0.0, 0.5) * 0.5 * 4.0;
            env.set_state(&state)?;
        }
        let goal = match kind {
            GoalKind::Fixed => target,
            GoalKind::Play | GoalKind::Diverse => {
                let cells = if kind == GoalKind::Play { &play } else { &free };
                let (i, j) = cells[(rng.next_f64() * cells.len() as f64) as usize % cells.len()];
                let c = grid.cell_xy(i, j);
                [c[0] + rng.uniform(0.0, 1.0), c[1] + rng.uniform(0.0, 1.0)]
            }
        };
        let nav = Navigator::new(maze, goal, 1.0)?;
        let mut obs = if kind == GoalKind::Fixed { obs0.to_f64() } else { env.observation().to_f64() };
        episodes += 1;
        let mut hit = false;
        let mut ret = 0.0;
        for t in 0..EPISODE_ROWS {
            if row == steps {
                break;
            }
            let State { qpos, qvel } = env.state();
            let xy = [qpos[0], qpos[1]];
            let w = nav.waypoint(xy, &mut rng).unwrap_or(goal);
            let a = steer(agent.as_ref(), &obs, xy, w, noise, &mut rng)?;
            let s = env.step(&a)?;
            let next = s.obs.to_f64();
            let d = ((next[0] - target[0]).powi(2) + (next[1] - target[1]).powi(2)).sqrt();
            let r = d <= 0.5;
            hit |= ((next[0] - goal[0]).powi(2) + (next[1] - goal[1]).powi(2)).sqrt() <= 0.5;
            obs_col.extend(obs.iter().map(|&x| x as f32));
            act_col.extend(a.iter().map(|&x| x as f32));
            rew.push(f32::from(u8::from(r)));
            ret += f64::from(u8::from(r));
            term.push(r);
            tout.push(t + 1 == EPISODE_ROWS || row + 1 == steps);
            qpos_col.extend_from_slice(&qpos);
            qvel_col.extend_from_slice(&qvel);
            goal_col.extend_from_slice(&goal);
            row += 1;
            obs = next;
        }
        reached += usize::from(hit);
        returns.push(ret);
    }
    let n = row;
    let arrays: Vec<(&str, Array)> = vec![
        ("observations", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, 29]), obs_col)?)),
        ("actions", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, 8]), act_col)?)),
        ("rewards", Array::F32(Array1::from(rew).into_dyn())),
        ("terminals", Array::Bool(Array1::from(term).into_dyn())),
        ("timeouts", Array::Bool(Array1::from(tout).into_dyn())),
        ("infos/goal", Array::F64(ArrayD::from_shape_vec(IxDyn(&[n, 2]), goal_col)?)),
        ("infos/qpos", Array::F64(ArrayD::from_shape_vec(IxDyn(&[n, 15]), qpos_col)?)),
        ("infos/qvel", Array::F64(ArrayD::from_shape_vec(IxDyn(&[n, 14]), qvel_col)?)),
    ];
    let behaviour = format!("navigator + policy:{policy_label} (noise {noise})");
    let seed = args.seed.to_string();
    let target_s = format!("[{}, {}]", target[0], target[1]);
    let reach = format!("{reached}/{episodes}");
    let attrs = [
        ("env_id", args.env.as_str()),
        ("env_kwargs", "{}"),
        ("behaviour", behaviour.as_str()),
        ("generator", concat!("nspg ", env!("CARGO_PKG_VERSION"), " dataset generate")),
        ("seed", seed.as_str()),
        ("eval_target", target_s.as_str()),
        ("episodes_reaching_their_goal", reach.as_str()),
    ];
    let format = Format::from_path(&args.out);
    super::generate::write_dataset(&args.out, format, &arrays, &attrs)?;
    Ok(DatasetSummary {
        env: args.env.clone(),
        transitions: n,
        episodes,
        mean_return: returns.iter().sum::<f64>() / returns.len().max(1) as f64,
        normalized_score: None,
        goal_reached: Some((reached, episodes)),
        behaviour,
        dataset: args.out.clone(),
        format,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The play goals of the medium and large mazes: their junctions and dead ends, and the eval
    /// goal's cell, which is neither (a play file without it holds almost no reward).
    #[test]
    fn play_goals_hold_the_eval_goals_cell() {
        let medium = play_cells(&Grid::new(Maze::Medium));
        assert_eq!(medium, vec![(2, 2), (2, 5), (3, 2), (3, 4), (4, 4), (6, 5), (6, 6)]);
        let large = play_cells(&Grid::new(Maze::Large));
        assert_eq!(large.len(), 11, "{large:?}");
        for maze in [Maze::Medium, Maze::Large] {
            let grid = Grid::new(maze);
            let cells = play_cells(&grid);
            assert!(cells.contains(&maze.goal_cell()), "{maze:?}: {cells:?}");
            assert!(cells.iter().all(|&(i, j)| grid.is_free(i, j)), "{maze:?}: a goal in a wall");
        }
    }
}
