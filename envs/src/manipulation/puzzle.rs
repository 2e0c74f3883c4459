//! OGBench's Lights-Out puzzles (`puzzle-3x3`, `-4x4`, `-4x5`, `-4x6`; ogbench 1.2.2 `PuzzleEnv`), state
//! observations, task and data-collection modes, goal-conditioned and singletask ids.
//!
//! A button toggles when its joint crosses −0.02 downward within one control step (from the
//! position before the step to the position after it); the toggle flips it and its four
//! neighbours. The button states live in the task, not in qpos, so an exact replay needs them
//! (`button_states`, `target_button_states` in the full state). After each step the puzzle
//! calls `mj_forward` (ogbench's `_apply_button_states`), so its positions are current, unlike
//! the cube envs'; the gripper-contact entry still reads the last substep's `cfrc_ext`.

use crate::env::{Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::manipulation::arm::{self, Arm, colors, id};
use crate::manipulation::cube::{Mode, SuccessTiming};
use crate::manipulation::episode::{self, Episode};
use crate::manipulation::ik::DiffIk;
use crate::mujoco_env::{GoalScene, Outcome, Task};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};
use mujoco_rs::prelude::*;

/// A button is pressed when its joint goes from above to at or below this.
pub const PRESS: f64 = -0.02;
/// The button joint's scale in the observation.
const BUTTON_SCALER: f64 = 120.0;
const STATE_KEYS: [&str; 24] = indexed_keys!("privileged/button_", "_state");
const POS_KEYS: [&str; 24] = indexed_keys!("privileged/button_", "_pos");
const VEL_KEYS: [&str; 24] = indexed_keys!("privileged/button_", "_vel");

/// The 5 evaluation tasks of a rows × cols grid (row-major, envs.md §5.6; ogbench 1.2.2's
/// `PuzzleEnv.set_tasks` for 4x5 and 4x6): (init, goal); none for a grid ogbench does not define.
pub fn tasks(rows: usize, cols: usize) -> Vec<(Vec<u8>, Vec<u8>)> {
    let g = |s: &str| -> Vec<u8> { s.bytes().filter(|b| b.is_ascii_digit()).map(|b| b - b'0').collect() };
    let t = |a: &str, b: &str| (g(a), g(b));
    match (rows, cols) {
        (3, 3) => vec![
            t("000/000/000", "110/101/011"),
            t("111/111/111", "011/111/111"),
            t("010/111/010", "101/010/101"),
            t("010/101/010", "111/111/111"),
            t("111/111/111", "101/101/101"),
        ],
        (4, 4) => vec![
            t("0000/0000/0000/0000", "1111/1111/1111/1111"),
            t("1111/1111/1111/1111", "1111/1001/1001/1111"),
            t("1000/0000/0000/0001", "0101/1010/0101/1010"),
            t("1001/1001/1001/1001", "0000/0000/0000/0000"),
            t("0101/0010/0001/1000", "0000/0000/0000/0000"),
        ],
        (4, 5) => vec![
            t("11011/01010/01010/11011", "00000/00000/00000/00000"),
            t("00000/00000/00000/00000", "11111/11111/11111/11111"),
            t("00000/00100/00100/00000", "11111/10001/10001/11111"),
            t("00000/00000/00000/00000", "00000/00100/00100/00000"),
            t("00000/00000/00000/00000", "10001/01110/01110/10001"),
        ],
        (4, 6) => vec![
            t("110111/001010/010100/111011", "000000/000000/000000/000000"),
            t("111111/111111/111111/111111", "000000/000000/000000/000000"),
            t("000000/000000/000000/000000", "111110/110101/101011/011111"),
            t("010101/101010/010101/101010", "100001/000000/000000/100001"),
            t("000000/000000/000000/000000", "100001/011110/011110/100001"),
        ],
        _ => Vec::new(),
    }
}

/// The buttons to press once each (fewest presses) to turn the `rows × cols` board `from` into
/// `to` under the Lights-Out rule (a press flips a button and its four neighbours): a solve of the
/// linear system over GF(2), trying every assignment of its free variables. None if no set of
/// presses does it, or if the states do not fit the board.
pub fn lights_out_presses(rows: usize, cols: usize, from: &[u8], to: &[u8]) -> Option<Vec<usize>> {
    let n = rows * cols;
    if n == 0 || n > 63 || from.len() != n || to.len() != n {
        return None;
    }
    // Row k: which presses flip button k (bits 0..n), and whether k must flip (bit n).
    let mut m: Vec<u64> = (0..n)
        .map(|k| {
            let (r, c) = (k / cols, k % cols);
            let mut row = 1u64 << k;
            if r > 0 {
                row |= 1 << (k - cols);
            }
            if r + 1 < rows {
                row |= 1 << (k + cols);
            }
            if c > 0 {
                row |= 1 << (k - 1);
            }
            if c + 1 < cols {
                row |= 1 << (k + 1);
            }
            row | (u64::from((from[k] ^ to[k]) & 1) << n)
        })
        .collect();
    // Gauss-Jordan elimination; `pivots[j]` is the row whose leading variable is j.
    let mut pivots = vec![None; n];
    let mut rank = 0;
    for (j, pivot) in pivots.iter_mut().enumerate() {
        let Some(p) = (rank..n).find(|&r| m[r] >> j & 1 == 1) else { continue };
        m.swap(rank, p);
        let row = m[rank];
        for (r, other) in m.iter_mut().enumerate() {
            if r != rank && *other >> j & 1 == 1 {
                *other ^= row;
            }
        }
        *pivot = Some(rank);
        rank += 1;
    }
    if m[rank..].iter().any(|&row| row >> n & 1 == 1) {
        return None;
    }
    let free: Vec<usize> = (0..n).filter(|&j| pivots[j].is_none()).collect();
    let mut best: Option<u64> = None;
    for assign in 0..1u64 << free.len().min(20) {
        let mut x = 0u64;
        for (b, &j) in free.iter().enumerate() {
            x |= (assign >> b & 1) << j;
        }
        for (j, p) in pivots.iter().enumerate() {
            if let Some(r) = *p {
                // x_j = rhs_r + the free variables in row r.
                let bit = (m[r] >> n & 1) ^ u64::from((m[r] & x & !(1u64 << j) & ((1u64 << n) - 1)).count_ones() & 1);
                x |= bit << j;
            }
        }
        if best.is_none_or(|b| x.count_ones() < b.count_ones()) {
            best = Some(x);
        }
    }
    best.map(|x| (0..n).filter(|&j| x >> j & 1 == 1).collect())
}

/// The puzzle envs' keyword arguments, with ogbench's names and defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PuzzleConfig {
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// `terminate_at_goal`.
    pub terminate_at_goal: bool,
    /// `success_timing`.
    pub success_timing: SuccessTiming,
    /// `mode`.
    pub mode: Mode,
    /// `reward_task_id`: singletask mode with this task (0 = the family's default: task 4 for
    /// 3x3 and 4x4, task 2 for 4x5 and 4x6).
    pub reward_task_id: Option<usize>,
    /// Pixel observations.
    pub pixels: bool,
    /// `use_oracle_rep`.
    pub use_oracle_rep: bool,
}

impl PuzzleConfig {
    /// Reads the keyword arguments over the defaults of a registered id.
    pub fn from_kwargs(
        kw: &mut Kwargs,
        rows: usize,
        cols: usize,
        singletask: Option<usize>,
        visual: bool,
    ) -> Result<(Self, crate::manipulation::cube::CommonKwargs)> {
        let objects = crate::manipulation::scene::Objects::Buttons(rows, cols);
        let c = crate::manipulation::cube::CommonKwargs::read(kw, &objects.family(), singletask, objects.default_task(), visual)?;
        Ok((
            Self {
                rows,
                cols,
                terminate_at_goal: c.terminate_at_goal,
                success_timing: c.success_timing,
                mode: c.mode,
                reward_task_id: c.reward_task_id,
                pixels: c.pixels,
                use_oracle_rep: c.use_oracle_rep,
            },
            c,
        ))
    }
}

/// The puzzle task over the composed scene.
#[derive(Debug)]
pub struct PuzzleTask {
    cfg: PuzzleConfig,
    arm: Arm,
    joint_qpos: Vec<usize>,
    joint_dof: Vec<usize>,
    top_site: Vec<usize>,
    btn_geom: Vec<usize>,
    tasks: Vec<(Vec<u8>, Vec<u8>)>,
    states: Vec<u8>,
    target_states: Vec<u8>,
    prev_states: Vec<u8>,
    target_button: usize,
    prev_qpos: Vec<f64>,
    prev_qvel: Vec<f64>,
    /// Button joint positions before the step (`_prev_ob_info[...pos]`).
    prev_joint: Vec<f64>,
    ep: Episode,
}

impl PuzzleTask {
    /// The task for the compiled scene in `physics`.
    pub fn new(cfg: PuzzleConfig, physics: &mut Physics, ik: DiffIk) -> Result<Self> {
        if tasks(cfg.rows, cfg.cols).is_empty() {
            return Err(EnvError::BadKwarg {
                env: format!("puzzle-{}x{}", cfg.rows, cfg.cols),
                key: "env_type".into(),
                reason: "ogbench defines 3x3, 4x4, 4x5 and 4x6 puzzles".into(),
            });
        }
        physics.reset();
        physics.forward();
        let arm = Arm::new(physics, ik, [[0.25, -0.2, 0.20], [0.6, 0.2, 0.25]])?;
        let m = physics.model();
        let n = cfg.rows * cfg.cols;
        let (mut joint_qpos, mut joint_dof, mut top_site, mut btn_geom) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            btn_geom.push(id(m, MjtObjBase::mjOBJ_GEOM, "geom", &format!("btngeom_{i}"))?);
            let j = id(m, MjtObjBase::mjOBJ_JOINT, "joint", &format!("buttonbox_joint_{i}"))?;
            joint_qpos.push(m.jnt_qposadr()[j] as usize);
            joint_dof.push(m.jnt_dofadr()[j] as usize);
            top_site.push(id(m, MjtObjBase::mjOBJ_SITE, "site", &format!("btntop_{i}"))?);
        }
        let d = physics.data();
        Ok(Self {
            tasks: tasks(cfg.rows, cfg.cols),
            arm,
            prev_joint: joint_qpos.iter().map(|&a| d.qpos()[a]).collect(),
            joint_qpos,
            joint_dof,
            top_site,
            btn_geom,
            states: vec![0; n],
            target_states: vec![0; n],
            prev_states: vec![0; n],
            target_button: 0,
            prev_qpos: d.qpos().to_vec(),
            prev_qvel: d.qvel().to_vec(),
            ep: Episode::default(),
            cfg,
        })
    }

    fn n(&self) -> usize {
        self.cfg.rows * self.cfg.cols
    }

    /// `_apply_button_states`: red buttons off, blue on, then `mj_forward`.
    fn apply_button_states(&self, p: &mut Physics) {
        for (i, &g) in self.btn_geom.iter().enumerate() {
            p.set_geom_rgba(g, if self.states[i] == 0 { colors::BUTTON_OFF } else { colors::BUTTON_ON });
        }
        p.forward();
    }

    fn successes(&self) -> Vec<bool> {
        self.states.iter().zip(&self.target_states).map(|(a, b)| a == b).collect()
    }

    fn reward(&self) -> f64 {
        match self.cfg.reward_task_id {
            None => f64::from(u8::from(self.ep.success)),
            Some(_) => {
                let s = self.successes();
                (s.iter().filter(|&&x| x).count() as f64) - s.len() as f64
            }
        }
    }

    fn terminated(&self) -> bool {
        self.cfg.terminate_at_goal && self.ep.success
    }

    fn pre_step(&mut self, p: &Physics) {
        self.prev_states.clone_from(&self.states);
        self.prev_qpos.copy_from_slice(p.data().qpos());
        self.prev_qvel.copy_from_slice(p.data().qvel());
        for (k, &a) in self.joint_qpos.iter().enumerate() {
            self.prev_joint[k] = p.data().qpos()[a];
        }
    }

    /// `post_step`: button toggles, `_apply_button_states` (its `mj_forward`), success.
    fn post_step(&mut self, p: &mut Physics) {
        let (rows, cols) = (self.cfg.rows as i64, self.cfg.cols as i64);
        for i in 0..self.n() {
            let cur = p.data().qpos()[self.joint_qpos[i]];
            if self.prev_joint[i] > PRESS && cur <= PRESS {
                let (x, y) = ((i as i64) / cols, (i as i64) % cols);
                for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                    let (nx, ny) = (x + dx, y + dy);
                    if (0..rows).contains(&nx) && (0..cols).contains(&ny) {
                        let k = (nx * cols + ny) as usize;
                        self.states[k] = (self.states[k] + 1) % 2;
                    }
                }
            }
        }
        self.apply_button_states(p);
        let s = self.successes();
        self.ep.success = match self.cfg.mode {
            Mode::DataCollection => s[self.target_button],
            Mode::Task => s.iter().all(|&x| x),
        };
    }

    fn inner_step(&mut self, p: &mut Physics, action: &[f64]) {
        let mut ctrl = p.data().ctrl().to_vec();
        self.arm.control(p, action, &mut ctrl);
        self.pre_step(p);
        let _ = p.step(&ctrl, 25, true);
        self.post_step(p);
    }

    /// The board's rows and columns.
    pub fn shape(&self) -> (usize, usize) {
        (self.cfg.rows, self.cfg.cols)
    }

    /// The current button states and the target states (the task's goal in task mode).
    pub fn states(&self) -> (&[u8], &[u8]) {
        (&self.states, &self.target_states)
    }

    /// The position of each button's top site (where the gripper presses it).
    pub fn button_tops(&self, p: &Physics) -> Vec<[f64; 3]> {
        self.top_site.iter().map(|&s| p.data().site_xpos()[s]).collect()
    }

    /// `set_new_target` (data-collection mode): a random button and its flipped state.
    pub fn set_new_target(&mut self, p: &mut Physics, rng: &mut Rng) {
        let n = self.n();
        self.target_button = (rng.next_f64() * n as f64) as usize % n;
        self.target_states[self.target_button] = (self.states[self.target_button] + 1) % 2;
        p.data_mut().kinematics();
    }

    /// `compute_ob_info`, in ogbench's key order.
    pub fn ob_info(&self, p: &Physics) -> Info {
        let d = p.data();
        let mut info = Info::with_capacity(16 + 3 * self.n());
        let v = InfoValue::Vector;
        self.arm.info(p, &mut info);
        for i in 0..self.n() {
            info.insert(STATE_KEYS[i], InfoValue::Int(i64::from(self.states[i])));
            info.insert(POS_KEYS[i], v(vec![d.qpos()[self.joint_qpos[i]]]));
            info.insert(VEL_KEYS[i], v(vec![d.qvel()[self.joint_dof[i]]]));
        }
        if self.cfg.mode == Mode::DataCollection {
            info.insert("privileged/target_task", InfoValue::Text("button".into()));
            info.insert("privileged/target_button", InfoValue::Int(self.target_button as i64));
            info.insert("privileged/target_button_state", InfoValue::Int(i64::from(self.target_states[self.target_button])));
            info.insert("privileged/target_button_top_pos", v(d.site_xpos()[self.top_site[self.target_button]].to_vec()));
        }
        info.insert("prev_button_states", v(self.prev_states.iter().map(|&s| f64::from(s)).collect()));
        info.insert("button_states", v(self.states.iter().map(|&s| f64::from(s)).collect()));
        arm::state_info(p, &self.prev_qpos, &self.prev_qvel, &mut info);
        info
    }
}

impl Task for PuzzleTask {
    fn task_infos(&self) -> Vec<serde_json::Value> {
        let info = |(i, (init, goal)): (usize, &(Vec<u8>, Vec<u8>))| serde_json::json!({"task_name": format!("task{}", i + 1), "init_button_states": init, "goal_button_states": goal});
        self.tasks.iter().enumerate().map(info).collect()
    }

    fn obs_dim(&self) -> usize {
        19 + 4 * self.n()
    }

    fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        self.arm.observe(p, out);
        let d = p.data();
        for i in 0..self.n() {
            out.push(f64::from(u8::from(self.states[i] == 0)));
            out.push(f64::from(u8::from(self.states[i] == 1)));
            out.push(d.qpos()[self.joint_qpos[i]] * BUTTON_SCALER);
            out.push(d.qvel()[self.joint_dof[i]]);
        }
    }

    manip_task_constants!();

    fn initialize_episode(&mut self, p: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()> {
        p.forward();
        self.arm.go_home(p);
        let n = self.n();
        match self.cfg.mode {
            Mode::DataCollection => {
                self.ep.no_task();
                self.arm.initialize(p, rng);
                for i in 0..n {
                    self.states[i] = u8::from(rng.next_f64() < 0.5);
                }
                self.apply_button_states(p);
                self.set_new_target(p, rng);
            }
            Mode::Task => {
                let t = self.ep.choose_task(self.cfg.reward_task_id, options, rng, self.tasks.len());
                let (init, goal) = self.tasks[t].clone();
                let saved_qpos = p.data().qpos().to_vec();
                let saved_qvel = p.data().qvel().to_vec();
                self.arm.initialize(p, rng);
                self.states.clone_from(&goal);
                self.apply_button_states(p);
                p.forward();
                for _ in 0..5 {
                    let mut a: Vec<f64> = (0..5).map(|_| f64::from(rng.uniform(-1.0, 1.0) as f32)).collect();
                    a[4] = 1.0;
                    self.inner_step(p, &a);
                }
                let ob = if self.cfg.use_oracle_rep {
                    // ogbench's `compute_oracle_observation`: the button states.
                    self.states.iter().map(|&b| f64::from(b)).collect()
                } else {
                    let mut ob = Vec::with_capacity(self.obs_dim());
                    self.observe(p, &mut ob);
                    ob
                };
                self.ep.keep_goal(p, ob, self.cfg.pixels && !self.cfg.use_oracle_rep, options.render_goal);
                p.data_mut().qpos_mut().copy_from_slice(&saved_qpos);
                p.data_mut().qvel_mut().copy_from_slice(&saved_qvel);
                self.arm.initialize(p, rng);
                self.states = init;
                self.target_states = goal;
                self.apply_button_states(p);
            }
        }
        self.pre_step(p);
        p.forward();
        self.post_step(p);
        self.ep.success = false;
        p.forward();
        Ok(())
    }

    fn before_step(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()> {
        self.ep.pre = (self.cfg.success_timing == SuccessTiming::Pre).then(|| (self.ep.success, self.reward(), self.terminated()));
        self.arm.control(p, action, ctrl);
        self.pre_step(p);
        Ok(())
    }

    fn after_step(&mut self, p: &mut Physics, _ctrl: &[f64], _dt: f64) -> Result<Outcome> {
        self.post_step(p);
        let pre = self.ep.pre.take();
        Ok(Episode::outcome(pre, self.ep.success, || (self.reward(), self.terminated()), self.ob_info(p)))
    }

    fn reset_info(&self, p: &Physics) -> Info {
        self.ep.reset_info(self.ob_info(p), !self.cfg.pixels || self.cfg.use_oracle_rep)
    }

    fn take_goal_scene(&mut self) -> Option<GoalScene> {
        self.ep.goal_scene.take()
    }

    fn task_state(&self) -> Vec<(String, Vec<f64>)> {
        let f = |v: &[u8]| v.iter().map(|&s| f64::from(s)).collect();
        let mut state = self.ep.state();
        state.extend([
            ("button_states".into(), f(&self.states)),
            ("target_button_states".into(), f(&self.target_states)),
            ("target_button".into(), vec![self.target_button as f64]),
        ]);
        state
    }

    fn set_task_state(&mut self, p: &mut Physics, key: &str, value: &[f64]) -> Result<bool> {
        let n = self.n();
        let states = |v: &[f64]| -> Result<Vec<u8>> {
            if v.len() != n {
                return Err(EnvError::BadState(format!("'{key}' has {} entries, expected {n}", v.len())));
            }
            v.iter()
                .map(|&x| {
                    if x == 0.0 || x == 1.0 {
                        Ok(x as u8)
                    } else {
                        Err(EnvError::BadState(format!("'{key}' holds {x}; button states are 0 or 1")))
                    }
                })
                .collect()
        };
        match key {
            "button_states" => {
                self.states = states(value)?;
                self.apply_button_states(p);
            }
            "target_button_states" => self.target_states = states(value)?,
            "target_button" => self.target_button = episode::index(key, value, n, "a button index")?,
            _ => return self.ep.set_state(key, value, self.tasks.len()),
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `from` after pressing each of `presses` once.
    fn press_all(rows: usize, cols: usize, from: &[u8], presses: &[usize]) -> Vec<u8> {
        let mut s = from.to_vec();
        for &i in presses {
            let (r, c) = ((i / cols) as i64, (i % cols) as i64);
            for (dr, dc) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (nr, nc) = (r + dr, c + dc);
                if (0..rows as i64).contains(&nr) && (0..cols as i64).contains(&nc) {
                    s[(nr * cols as i64 + nc) as usize] ^= 1;
                }
            }
        }
        s
    }

    #[test]
    fn lights_out_presses_reach_every_tasks_goal_with_the_fewest_presses() {
        for (rows, cols) in [(3, 3), (4, 4), (4, 5), (4, 6)] {
            for (k, (from, to)) in tasks(rows, cols).iter().enumerate() {
                let presses = lights_out_presses(rows, cols, from, to).expect("solvable");
                assert_eq!(press_all(rows, cols, from, &presses), *to, "{rows}x{cols} task {}", k + 1);
                if rows * cols <= 16 {
                    // Brute force over every set of presses: none is smaller.
                    let n = rows * cols;
                    let fewest = (0..1u32 << n)
                        .filter(|&x| press_all(rows, cols, from, &(0..n).filter(|&j| x >> j & 1 == 1).collect::<Vec<_>>()) == *to)
                        .map(u32::count_ones)
                        .min();
                    assert_eq!(fewest, Some(presses.len() as u32), "{rows}x{cols} task {}", k + 1);
                }
            }
        }
        // 4x4's system is singular: a single lit corner cannot be reached from dark.
        let mut corner = vec![0; 16];
        corner[0] = 1;
        assert_eq!(lights_out_presses(4, 4, &[0; 16], &corner), None);
        assert_eq!(lights_out_presses(3, 3, &[0; 8], &[0; 9]), None, "states that do not fit the board");
    }
}
