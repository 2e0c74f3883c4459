//! Maze navigation for dataset generators: the maze as a grid of free cells, the cell of a
//! position (D4RL's and OGBench's conventions), BFS distances to a goal cell, and the next
//! waypoint on a shortest path, as D4RL's `create_navigation_policy` and OGBench's
//! `get_oracle_subgoal` compute them (`shared/specs/envs.md` 4.1, 4.2).
//!
//! Cell (row i, column j) is centred at `(4j − 4, 4i − 4)` in both suites.

use nspg_envs::Rng;
use nspg_envs::maze::antmaze::{CELL, Maze};

/// A navigation error: a maze, cell or position that does not fit the maze.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavError {
    /// No maze of that name.
    #[error("unknown maze '{0}' (valid: umaze, medium, large, giant, teleport)")]
    UnknownMaze(String),
    /// A position outside the maze's grid.
    #[error("({x}, {y}) is outside the {maze} maze (x in [{xmin}, {xmax}), y in [{ymin}, {ymax}))")]
    Outside {
        /// The maze.
        maze: String,
        /// The position.
        x: f64,
        /// The position.
        y: f64,
        /// The grid's bounds.
        xmin: f64,
        /// The grid's bounds.
        xmax: f64,
        /// The grid's bounds.
        ymin: f64,
        /// The grid's bounds.
        ymax: f64,
    },
    /// A cell that is a wall.
    #[error("cell (row {row}, column {col}) of the {maze} maze is a wall{what}")]
    Wall {
        /// The maze.
        maze: String,
        /// The cell.
        row: usize,
        /// The cell.
        col: usize,
        /// What the cell was for (", the goal's cell" ...).
        what: String,
    },
}

/// The maze of a name: `umaze`, `medium`, `large`, `giant` or `teleport` (OGBench's medium and
/// large are D4RL's BIG_MAZE and HARDEST_MAZE grids; giant and teleport are OGBench's own).
pub fn maze_from_name(name: &str) -> Result<Maze, NavError> {
    match name {
        "u-maze" => Ok(Maze::Umaze),
        "big-maze" => Ok(Maze::Medium),
        "hardest-maze" => Ok(Maze::Large),
        other => Maze::from_name(other).ok_or_else(|| NavError::UnknownMaze(other.to_string())),
    }
}

/// How a position is mapped to its cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellRule {
    /// OGBench's `xy_to_ij`: the nearest cell centre, `i = int((y + 4 + 2) / 4)`.
    Nearest,
    /// D4RL's `_xy_to_rowcol`: `i = int(1 + y / 4)` (truncation: half a cell off the centres).
    D4rl,
}

/// A maze as a grid of free cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    maze: Maze,
    free: Vec<Vec<bool>>,
}

impl Grid {
    /// The grid of a maze (`R` and `G` cells are free).
    pub fn new(maze: Maze) -> Self {
        Self { maze, free: maze.rows().iter().map(|r| r.chars().map(|c| c != '1').collect()).collect() }
    }

    /// The maze the grid is of.
    pub fn maze(&self) -> Maze {
        self.maze
    }

    /// Rows and columns.
    pub fn shape(&self) -> (usize, usize) {
        (self.free.len(), self.free[0].len())
    }

    /// Whether cell (i, j) is inside the grid and free.
    pub fn is_free(&self, i: usize, j: usize) -> bool {
        self.free.get(i).and_then(|r| r.get(j)).copied().unwrap_or(false)
    }

    /// Every free cell, row by row.
    pub fn free_cells(&self) -> Vec<(usize, usize)> {
        let (h, w) = self.shape();
        (0..h).flat_map(|i| (0..w).map(move |j| (i, j))).filter(|&(i, j)| self.is_free(i, j)).collect()
    }

    /// The centre of cell (i, j).
    pub fn cell_xy(&self, i: usize, j: usize) -> [f64; 2] {
        Maze::cell_xy(i, j)
    }

    /// The cell a position lies in, by `rule`; an error outside the grid.
    pub fn cell_of(&self, xy: [f64; 2], rule: CellRule) -> Result<(usize, usize), NavError> {
        // Python's int() truncates towards zero.
        let (fi, fj) = match rule {
            CellRule::Nearest => ((xy[1] + CELL + 0.5 * CELL) / CELL, (xy[0] + CELL + 0.5 * CELL) / CELL),
            CellRule::D4rl => (1.0 + xy[1] / CELL, 1.0 + xy[0] / CELL),
        };
        let (h, w) = self.shape();
        let (i, j) = (fi.trunc(), fj.trunc());
        if !(xy[0].is_finite() && xy[1].is_finite()) || i < 0.0 || j < 0.0 || i >= h as f64 || j >= w as f64 {
            let off = if rule == CellRule::Nearest { 0.5 * CELL } else { 0.0 };
            return Err(NavError::Outside {
                maze: self.maze.name().into(),
                x: xy[0],
                y: xy[1],
                xmin: -CELL - off,
                xmax: CELL * (w as f64 - 1.0) - off,
                ymin: -CELL - off,
                ymax: CELL * (h as f64 - 1.0) - off,
            });
        }
        Ok((i as usize, j as usize))
    }

    /// A free cell, or the error naming it as `what`.
    pub fn check_free(&self, cell: (usize, usize), what: &str) -> Result<(), NavError> {
        if self.is_free(cell.0, cell.1) {
            Ok(())
        } else {
            Err(NavError::Wall { maze: self.maze.name().into(), row: cell.0, col: cell.1, what: what.into() })
        }
    }

    /// BFS distances (in cells) of every cell to `goal`, −1 for walls and unreachable cells;
    /// neighbours in OGBench's order (up, left, down, right).
    pub fn distances(&self, goal: (usize, usize)) -> Vec<Vec<i64>> {
        let (h, w) = self.shape();
        let mut d = vec![vec![-1i64; w]; h];
        if !self.is_free(goal.0, goal.1) {
            return d;
        }
        d[goal.0][goal.1] = 0;
        let mut queue = std::collections::VecDeque::from([goal]);
        while let Some((i, j)) = queue.pop_front() {
            for (ni, nj) in neighbours(i, j) {
                if self.is_free(ni, nj) && d[ni][nj] == -1 {
                    d[ni][nj] = d[i][j] + 1;
                    queue.push_back((ni, nj));
                }
            }
        }
        d
    }

    /// The neighbour of `start` one step closer to the goal of `dist` (BFS distances) on a
    /// shortest path (`start` itself in the goal cell), choosing as OGBench's `get_oracle_subgoal` does: the first neighbour, in
    /// up/left/down/right order, with the smallest distance below the current cell's.
    pub fn next_cell(&self, start: (usize, usize), dist: &[Vec<i64>]) -> (usize, usize) {
        let at = |c: (usize, usize)| dist.get(c.0).and_then(|r| r.get(c.1)).copied().unwrap_or(-1);
        let mut best = start;
        for (ni, nj) in neighbours(start.0, start.1) {
            // A free neighbour of a reachable cell is reachable; from an unreachable start (a goal
            // across the teleport maze's portals) every neighbour is −1 too, and the start is
            // kept, as OGBench keeps it.
            if self.is_free(ni, nj) && at((ni, nj)) >= 0 && (at(best) < 0 || at((ni, nj)) < at(best)) {
                best = (ni, nj);
            }
        }
        best
    }

    /// OGBench's oracle subgoal: the centre of the next cell on a shortest path from the cell of
    /// `start_xy` to the cell of `goal_xy` (the goal cell's centre once there), by the nearest-cell
    /// rule. Errors for positions outside the maze or in a wall.
    pub fn oracle_subgoal(&self, start_xy: [f64; 2], goal_xy: [f64; 2]) -> Result<[f64; 2], NavError> {
        let start = self.cell_of(start_xy, CellRule::Nearest)?;
        let goal = self.cell_of(goal_xy, CellRule::Nearest)?;
        self.check_free(start, ", the start's cell")?;
        self.check_free(goal, ", the goal's cell")?;
        let next = self.next_cell(start, &self.distances(goal));
        Ok(self.cell_xy(next.0, next.1))
    }
}

/// The four neighbours of a cell in OGBench's order (up, left, down, right), those with negative
/// indices left out.
fn neighbours(i: usize, j: usize) -> impl Iterator<Item = (usize, usize)> {
    [(-1i64, 0i64), (0, -1), (1, 0), (0, 1)].into_iter().filter_map(move |(di, dj)| {
        let (ni, nj) = (i as i64 + di, j as i64 + dj);
        (ni >= 0 && nj >= 0).then_some((ni as usize, nj as usize))
    })
}

/// D4RL's navigation policy's waypoints (`create_navigation_policy`): towards a goal through
/// the next cell of a shortest path, whose centre gets U(0, noise)² added; in the goal's cell,
/// the goal itself.
#[derive(Debug, Clone)]
pub struct Navigator {
    grid: Grid,
    goal_xy: [f64; 2],
    goal: (usize, usize),
    dist: Vec<Vec<i64>>,
    /// Waypoint noise: U(0, noise) added to each coordinate of a cell centre (D4RL: 1.0).
    pub noise: f64,
}

impl Navigator {
    /// A navigator to `goal_xy` in `maze`; an error for a goal outside the maze or in a wall.
    pub fn new(maze: Maze, goal_xy: [f64; 2], noise: f64) -> Result<Self, NavError> {
        let grid = Grid::new(maze);
        let goal = grid.cell_of(goal_xy, CellRule::D4rl)?;
        grid.check_free(goal, ", the goal's cell")?;
        let dist = grid.distances(goal);
        Ok(Self { grid, goal_xy, goal, dist, noise })
    }

    /// The goal.
    pub fn goal(&self) -> [f64; 2] {
        self.goal_xy
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The waypoint for an agent at `xy`: the goal in its cell, else the next cell's centre plus
    /// U(0, noise) per coordinate (one draw each from `rng`). A position outside the maze or in a
    /// wall cell (an ant pushed against a wall can be) steers to the nearest free neighbour's
    /// path: the waypoint of the closest free cell.
    pub fn waypoint(&self, xy: [f64; 2], rng: &mut Rng) -> Result<[f64; 2], NavError> {
        let mut cell = self.grid.cell_of(xy, CellRule::D4rl)?;
        if !self.grid.is_free(cell.0, cell.1) {
            cell = self.grid.cell_of(xy, CellRule::Nearest).ok().filter(|c| self.grid.is_free(c.0, c.1)).ok_or_else(|| NavError::Wall {
                maze: self.grid.maze.name().into(),
                row: cell.0,
                col: cell.1,
                what: format!(", where the agent is ({}, {})", xy[0], xy[1]),
            })?;
        }
        if cell == self.goal {
            return Ok(self.goal_xy);
        }
        let next = self.grid.next_cell(cell, &self.dist);
        let c = self.grid.cell_xy(next.0, next.1);
        Ok([c[0] + rng.uniform(0.0, self.noise), c[1] + rng.uniform(0.0, self.noise)])
    }

    /// The number of cells from the cell of `xy` to the goal's cell (−1 if unreachable).
    pub fn cells_to_goal(&self, xy: [f64; 2]) -> Result<i64, NavError> {
        let (i, j) = self.grid.cell_of(xy, CellRule::D4rl)?;
        Ok(self.dist[i][j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_bad_input_are_clear() {
        assert_eq!(maze_from_name("large"), Ok(Maze::Large));
        assert_eq!(maze_from_name("giant"), Ok(Maze::Giant));
        assert_eq!(
            maze_from_name("huge").expect_err("huge").to_string(),
            "unknown maze 'huge' (valid: umaze, medium, large, giant, teleport)"
        );
        let e = Navigator::new(Maze::Medium, [0.0, 4.0 * 2.0 + 1.0], 1.0).expect_err("wall");
        assert!(e.to_string().contains("cell (row 3, column 1) of the medium maze is a wall, the goal's cell"), "{e}");
        let e = Navigator::new(Maze::Umaze, [100.0, 0.0], 1.0).expect_err("outside");
        assert!(e.to_string().contains("outside the umaze maze"), "{e}");
        let e = Grid::new(Maze::Large).oracle_subgoal([f64::NAN, 0.0], [0.0, 0.0]).expect_err("nan");
        assert!(matches!(e, NavError::Outside { .. }), "{e}");
    }

    #[test]
    fn following_the_waypoints_reaches_every_goal_along_a_shortest_path() {
        // A point that jumps to each waypoint: from every free cell to every free goal cell it
        // arrives in exactly the BFS distance, for each maze and both rules.
        let mut rng = Rng::seed_from_u64(7);
        for maze in [Maze::Umaze, Maze::Medium, Maze::Large, Maze::Giant, Maze::Teleport] {
            let grid = Grid::new(maze);
            let cells = grid.free_cells();
            for &g in &cells {
                let goal_xy = grid.cell_xy(g.0, g.1);
                let goal_xy = [goal_xy[0] + 0.3, goal_xy[1] + 0.2];
                let nav = Navigator::new(maze, goal_xy, 1.0).expect("nav");
                for &s in &cells {
                    let mut xy = grid.cell_xy(s.0, s.1);
                    xy = [xy[0] + 0.1, xy[1] + 0.1];
                    let want = nav.cells_to_goal(xy).expect("dist");
                    if want < 0 && maze == Maze::Teleport {
                        continue; // its parts are joined by the portals only
                    }
                    assert!(want >= 0, "{maze:?}: {s:?} cannot reach {g:?}");
                    let mut steps = 0;
                    while grid.cell_of(xy, CellRule::D4rl).expect("cell") != g {
                        let w = nav.waypoint(xy, &mut rng).expect("waypoint");
                        // Jump into the waypoint's cell (its noise is within the cell).
                        xy = w;
                        steps += 1;
                        assert!(steps <= want, "{maze:?}: {s:?} -> {g:?} longer than {want}");
                    }
                    assert_eq!(steps, want, "{maze:?}: {s:?} -> {g:?}");
                    assert_eq!(nav.waypoint(xy, &mut rng).expect("at goal"), goal_xy);
                    let sub = grid.oracle_subgoal(grid.cell_xy(s.0, s.1), grid.cell_xy(g.0, g.1)).expect("subgoal");
                    let next = grid.cell_of(sub, CellRule::Nearest).expect("cell");
                    let d = grid.distances(g);
                    assert_eq!(d[next.0][next.1], (d[s.0][s.1] - 1).max(0), "{maze:?}: {s:?} -> {g:?}");
                }
            }
        }
    }

    /// Subgoals of ogbench 1.2.2's `get_oracle_subgoal` (its maze `medium`/`large` maps), computed
    /// with the reference: `MazeEnv.get_oracle_subgoal(env, start_xy, goal_xy)[0]` on
    /// `ogbench.locomaze` envs, for these (start, goal) positions.
    #[test]
    fn subgoals_match_ogbench() {
        /// (maze, start, goal, ogbench's subgoal).
        type Case = (Maze, [f64; 2], [f64; 2], [f64; 2]);
        let cases: &[Case] = &include!("nav_ogbench_cases.in");
        assert!(cases.len() >= 40);
        for (maze, s, g, want) in cases {
            let got = Grid::new(*maze).oracle_subgoal(*s, *g).expect("subgoal");
            assert_eq!(got, *want, "{maze:?}: {s:?} -> {g:?}");
        }
    }
}
