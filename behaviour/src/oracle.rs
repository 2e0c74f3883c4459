//! OGBench's scripted oracles for play data (ogbench 1.2.2 `manipspace/oracles`): plan oracles
//! (open-loop keyframe plans with temporally correlated noise, the `play` datasets) and Markov
//! oracles (closed-loop, the `noisy` datasets) for cube pick-and-place (stacking included: the
//! target may sit on another cube), button pressing, and `scene`'s drawer and window.
//!
//! An oracle reads only the env's info dict (`proprio/*`, `privileged/*`, `time`), as
//! ogbench's do, so it drives the data-collection envs and, given a goal, the evaluation tasks.
//! Randomness comes from the caller's [`Rng`] (ogbench draws from the global NumPy generator).
//!
//! A plan (envs.md §5.8): keyframe poses, times and grasps, linearly interpolated (position,
//! grasp) and SO(3)-geodesically (orientation) every control step from t = 0 to the last
//! keyframe; noise `N(0, 1)·[0.05, 0.05, 0.05, 0.3, 1]·noise` per step and dimension, smoothed by
//! a Gaussian filter (σ = `noise_smoothing`, SciPy's `gaussian_filter1d` defaults: reflect
//! borders, radius ⌊4σ + 0.5⌋), is added. The action at time t is `(plan[k] − [pinch position,
//! yaw, opening]) / action range`, clipped to ±1, with `k = ⌊(t − t₀ + 1e-7) / 0.05⌋`; the oracle
//! is done at the plan's last entry. The yaw difference is not wrapped (ogbench's quirk).

use std::f64::consts::PI;

use nspg_envs::manipulation::arm::ACTION_RANGE;
use nspg_envs::manipulation::lie::{self, Quat};
use nspg_envs::{EnvError, Info, InfoValue, Result, Rng};

/// The control step of every manipulation env (s).
pub const CONTROL_DT: f64 = 0.05;
/// ogbench's default keyframe segment duration (s).
pub const SEGMENT_DT: f64 = 0.4;
/// The per-dimension scale of plan noise (position m, yaw rad, grasp).
const NOISE_SCALE: [f64; 5] = [0.05, 0.05, 0.05, 0.3, 1.0];

/// How an oracle perturbs its actions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleNoise {
    /// Plan oracles: `noise` (0.1 for OGBench's play data).
    pub noise: f64,
    /// Plan oracles: `noise_smoothing`, the Gaussian filter's σ in steps (0.5).
    pub smoothing: f64,
}

impl Default for OracleNoise {
    fn default() -> Self {
        OracleNoise { noise: 0.1, smoothing: 0.5 }
    }
}

/// What an oracle reads of the env's state, from its info dict.
#[derive(Debug, Clone, PartialEq)]
pub struct OracleView {
    /// `time` (s).
    pub time: f64,
    /// `proprio/effector_pos`.
    pub effector_pos: [f64; 3],
    /// `proprio/effector_yaw`.
    pub effector_yaw: f64,
    /// `proprio/gripper_opening`.
    pub gripper_opening: f64,
}

fn missing(key: &str) -> EnvError {
    EnvError::BadState(format!("the oracle needs info['{key}'], which the env did not give (is it a manipulation env in the right mode?)"))
}

/// A float vector of the info dict.
pub fn info_vec<'a>(info: &'a Info, key: &str) -> Result<&'a [f64]> {
    match info.get(key) {
        Some(InfoValue::Vector(v)) => Ok(v),
        _ => Err(missing(key)),
    }
}

fn info_scalar(info: &Info, key: &str) -> Result<f64> {
    match info.get(key) {
        Some(InfoValue::Vector(v)) if v.len() == 1 => Ok(v[0]),
        Some(InfoValue::Float(x)) => Ok(*x),
        Some(InfoValue::Int(i)) => Ok(*i as f64),
        _ => Err(missing(key)),
    }
}

fn info_xyz(info: &Info, key: &str) -> Result<[f64; 3]> {
    match info_vec(info, key)? {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(missing(key)),
    }
}

fn info_int(info: &Info, key: &str) -> Result<usize> {
    match info.get(key) {
        Some(InfoValue::Int(i)) if *i >= 0 => Ok(*i as usize),
        _ => Err(missing(key)),
    }
}

impl OracleView {
    /// Reads it from an info dict.
    pub fn from_info(info: &Info) -> Result<Self> {
        Ok(OracleView {
            time: info_scalar(info, "time")?,
            effector_pos: info_xyz(info, "proprio/effector_pos")?,
            effector_yaw: info_scalar(info, "proprio/effector_yaw")?,
            gripper_opening: info_scalar(info, "proprio/gripper_opening")?,
        })
    }
}

/// A pick-and-place sub-goal: move a cube from where it is to a target pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubeGoal {
    /// The cube's position.
    pub block_pos: [f64; 3],
    /// The cube's yaw.
    pub block_yaw: f64,
    /// The target position.
    pub target_pos: [f64; 3],
    /// The target yaw.
    pub target_yaw: f64,
}

impl CubeGoal {
    /// The data-collection target of the info dict (`privileged/target_block*`).
    pub fn from_info(info: &Info) -> Result<Self> {
        let b = info_int(info, "privileged/target_block")?;
        Ok(CubeGoal {
            block_pos: info_xyz(info, &format!("privileged/block_{b}_pos"))?,
            block_yaw: info_scalar(info, &format!("privileged/block_{b}_yaw"))?,
            target_pos: info_xyz(info, "privileged/target_block_pos")?,
            target_yaw: info_scalar(info, "privileged/target_block_yaw")?,
        })
    }
}

/// A rigid pose as the plan oracles use it (position + rotation).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pose {
    rot: Quat,
    pos: [f64; 3],
}

impl Pose {
    fn new(pos: [f64; 3], yaw: f64) -> Self {
        Pose { rot: lie::from_z(yaw), pos }
    }

    /// `PlanOracle.above`: translated by z in the world frame.
    fn above(&self, z: f64) -> Self {
        Pose { rot: self.rot, pos: [self.pos[0], self.pos[1], self.pos[2] + z] }
    }

    /// `PlanOracle.get_yaw`: the yaw in [0, 2π).
    fn yaw_positive(&self) -> f64 {
        let y = lie::yaw(&self.rot);
        if y < 0.0 { y + 2.0 * PI } else { y }
    }
}

/// `SO3.log`.
fn so3_log(q: &Quat) -> [f64; 3] {
    let w = q[0];
    let norm_sq = q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    let taylor = norm_sq < 1e-10;
    let norm_safe = if taylor { 1.0 } else { norm_sq.sqrt() };
    let w_safe = if taylor { w } else { 1.0 };
    let atan_n_over_w = (if w < 0.0 { -norm_safe } else { norm_safe }).atan2(w.abs());
    let factor = if taylor {
        2.0 / w_safe - 2.0 / 3.0 * norm_sq / (w_safe * w_safe * w_safe)
    } else if w.abs() < 1e-10 {
        (if w > 0.0 { 1.0 } else { -1.0 }) * PI / norm_safe
    } else {
        2.0 * atan_n_over_w / norm_safe
    };
    [factor * q[1], factor * q[2], factor * q[3]]
}

/// `lie.interpolate` on SO(3): `q0 · exp(α · log(q0⁻¹ q1))`.
fn slerp(q0: &Quat, q1: &Quat, alpha: f64) -> Quat {
    let t = so3_log(&lie::mul(&lie::inverse(q0), q1));
    lie::mul(q0, &lie::exp([alpha * t[0], alpha * t[1], alpha * t[2]]))
}

fn skew_mul(w: &[f64; 3], v: &[f64; 3]) -> [f64; 3] {
    [w[1] * v[2] - w[2] * v[1], w[2] * v[0] - w[0] * v[2], w[0] * v[1] - w[1] * v[0]]
}

/// `lie.interpolate` on SE(3) (the screw motion, as ogbench's SE3 exp/log give it).
fn se3_interpolate(p0: &Pose, p1: &Pose, alpha: f64) -> Pose {
    // delta = p0⁻¹ p1
    let inv_rot = lie::inverse(&p0.rot);
    let t = lie::apply(&inv_rot, &[p1.pos[0] - p0.pos[0], p1.pos[1] - p0.pos[1], p1.pos[2] - p0.pos[2]]);
    let d_rot = lie::mul(&inv_rot, &p1.rot);
    // log
    let omega = so3_log(&d_rot);
    let theta_sq = omega[0] * omega[0] + omega[1] * omega[1] + omega[2] * omega[2];
    let taylor = theta_sq < 1e-10;
    let wt = skew_mul(&omega, &t);
    let wwt = skew_mul(&omega, &wt);
    let c = if taylor {
        1.0 / 12.0
    } else {
        let th = theta_sq.sqrt();
        (1.0 - th * (0.5 * th).cos() / (2.0 * (0.5 * th).sin())) / theta_sq
    };
    let v = [t[0] - 0.5 * wt[0] + c * wwt[0], t[1] - 0.5 * wt[1] + c * wwt[1], t[2] - 0.5 * wt[2] + c * wwt[2]];
    // exp(α·(v, ω))
    let (v, w) = (v.map(|x| alpha * x), omega.map(|x| alpha * x));
    let rot = lie::exp(w);
    let th_sq = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let trans = if th_sq < 1e-10 {
        lie::apply(&rot, &v)
    } else {
        let th = th_sq.sqrt();
        let wv = skew_mul(&w, &v);
        let wwv = skew_mul(&w, &wv);
        let (a, b) = ((1.0 - th.cos()) / th_sq, (th - th.sin()) / (th_sq * th));
        [v[0] + a * wv[0] + b * wwv[0], v[1] + a * wv[1] + b * wwv[1], v[2] + a * wv[2] + b * wwv[2]]
    };
    // p0 · exp(...)
    let r = lie::apply(&p0.rot, &trans);
    Pose { rot: lie::mul(&p0.rot, &rot), pos: [r[0] + p0.pos[0], r[1] + p0.pos[1], r[2] + p0.pos[2]] }
}

/// `shortest_yaw` of the plan and Markov oracles: the one of the object's `n`-fold symmetric
/// yaws (`i·2π/n + obj_yaw`, i in −n..=n) nearest the effector's, as a raw angle.
fn symmetric_yaw(eff_yaw: f64, obj_yaw: f64, n: i32) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for i in -n..=n {
        let s = f64::from(i) * 2.0 * PI / f64::from(n) + obj_yaw;
        let d = (eff_yaw - s).abs();
        if d < best.0 {
            best = (d, s);
        }
    }
    best.1
}

/// `PlanOracle.shortest_yaw`: the object's pose with the one of its 4-fold symmetric yaws
/// nearest the effector's.
fn shortest_yaw(eff_yaw: f64, obj_yaw: f64, pos: [f64; 3]) -> Pose {
    Pose::new(pos, symmetric_yaw(eff_yaw, obj_yaw, 4))
}

/// SciPy's `gaussian_filter1d(x, sigma, axis=0)` (reflect mode, truncate 4) on a T × 5 array.
fn gaussian_filter(x: &[[f64; 5]], sigma: f64) -> Vec<[f64; 5]> {
    let radius = (4.0 * sigma + 0.5) as i64;
    if radius == 0 || x.is_empty() {
        return x.to_vec();
    }
    let mut w: Vec<f64> = (-radius..=radius).map(|i| (-0.5 / (sigma * sigma) * (i * i) as f64).exp()).collect();
    let sum: f64 = w.iter().sum();
    w.iter_mut().for_each(|v| *v /= sum);
    let n = x.len() as i64;
    // 'reflect': d c b a | a b c d | d c b a.
    let at = |mut i: i64| -> usize {
        loop {
            if i < 0 {
                i = -i - 1;
            } else if i >= n {
                i = 2 * n - i - 1;
            } else {
                return i as usize;
            }
        }
    };
    (0..n)
        .map(|t| {
            let mut out = [0.0; 5];
            for (k, wk) in w.iter().enumerate() {
                let row = &x[at(t + k as i64 - radius)];
                for d in 0..5 {
                    out[d] += wk * row[d];
                }
            }
            out
        })
        .collect()
}

/// A keyframe: time, pose, grasp.
#[derive(Debug, Clone, Copy)]
struct Keyframe {
    t: f64,
    pose: Pose,
    grasp: f64,
}

/// Which oracle (plan or Markov) drives a sub-goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanKind {
    /// `CubePlanOracle` / `CubeMarkovOracle`.
    Cube,
    /// The button oracles with `gripper_always_closed=True`, as the puzzle data uses them.
    Button,
    /// The button oracles with the gripper closing to press and opening after (`scene`'s).
    SceneButton,
    /// `DrawerPlanOracle` / `DrawerMarkovOracle`: grasp the handle, slide it to the target.
    Drawer,
    /// `WindowPlanOracle` / `WindowMarkovOracle`.
    Window,
}

impl PlanKind {
    /// The oracle of a `scene` data-collection target (`privileged/target_task`).
    pub fn for_scene_target(target_task: &str) -> Option<Self> {
        match target_task {
            "cube" => Some(PlanKind::Cube),
            "button" => Some(PlanKind::SceneButton),
            "drawer" => Some(PlanKind::Drawer),
            "window" => Some(PlanKind::Window),
            _ => None,
        }
    }
}

/// A drawer or window sub-goal: its handle's pose and the handle's target position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixtureGoal {
    /// The handle (`privileged/{drawer,window}_handle_pos`).
    pub handle_pos: [f64; 3],
    /// Its yaw (`..._handle_yaw`).
    pub handle_yaw: f64,
    /// Where the handle should go (`privileged/target_{drawer,window}_handle_pos`).
    pub target_pos: [f64; 3],
}

impl FixtureGoal {
    /// The drawer's (`kind` Drawer) or the window's sub-goal from the info dict.
    pub fn from_info(info: &Info, kind: PlanKind) -> Result<Self> {
        let what = if kind == PlanKind::Window { "window" } else { "drawer" };
        Ok(FixtureGoal {
            handle_pos: info_xyz(info, &format!("privileged/{what}_handle_pos"))?,
            handle_yaw: info_scalar(info, &format!("privileged/{what}_handle_yaw"))?,
            target_pos: info_xyz(info, &format!("privileged/target_{what}_handle_pos"))?,
        })
    }
}

/// ogbench's `PlanOracle`: a keyframe plan per sub-goal, followed open loop.
#[derive(Debug, Clone)]
pub struct PlanOracle {
    kind: PlanKind,
    noise: OracleNoise,
    /// The effector's final-pose sampling bounds (`_arm_sampling_bounds`).
    arm_bounds: [[f64; 3]; 2],
    t_init: f64,
    plan: Vec<[f64; 5]>,
    done: bool,
}

impl PlanOracle {
    /// A plan oracle of `kind` with `noise`; `arm_bounds` are the env's arm sampling bounds
    /// (cube: [[0.25, −0.35, 0.20], [0.6, 0.35, 0.35]]; puzzle: [[0.25, −0.2, 0.20], [0.6, 0.2, 0.25]]).
    pub fn new(kind: PlanKind, noise: OracleNoise, arm_bounds: [[f64; 3]; 2]) -> Self {
        PlanOracle { kind, noise, arm_bounds, t_init: 0.0, plan: Vec::new(), done: true }
    }

    /// Whether the plan has reached its last entry.
    pub fn done(&self) -> bool {
        self.done
    }

    /// The plan's length in control steps.
    pub fn plan_len(&self) -> usize {
        self.plan.len()
    }

    fn random_final(&self, rng: &mut Rng) -> Pose {
        let [lo, hi] = self.arm_bounds;
        let pos = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), rng.uniform(lo[2], hi[2])];
        Pose::new(pos, rng.uniform(-PI, PI))
    }

    /// `CubePlanOracle.reset`: plans picking the cube and placing it at the goal.
    pub fn reset_cube(&mut self, view: &OracleView, goal: &CubeGoal, rng: &mut Rng) {
        let initial = Pose::new(view.effector_pos, view.effector_yaw);
        let final_pose = self.random_final(rng);
        let block_initial = Pose::new(goal.block_pos, goal.block_yaw);
        let block_goal_pose = Pose::new(goal.target_pos, goal.target_yaw);
        let block_init = shortest_yaw(initial.yaw_positive(), block_initial.yaw_positive(), goal.block_pos);
        let pick = block_init.above(0.1 + rng.uniform(0.0, 0.1));
        let postpick = pick;
        let block_goal = shortest_yaw(postpick.yaw_positive(), block_goal_pose.yaw_positive(), goal.target_pos);
        let place = block_goal.above(0.1 + rng.uniform(0.0, 0.1));
        let midway = se3_interpolate(&postpick, &place, 0.5);
        let clearance = Pose {
            rot: midway.rot,
            pos: [midway.pos[0] + rng.uniform(-0.1, 0.1), midway.pos[1] + rng.uniform(-0.1, 0.1), initial.pos[2] + rng.uniform(0.0, 0.2)],
        };
        let dt = SEGMENT_DT;
        // (name order = time order) initial, pick, pick_start, pick_end, postpick, clearance,
        // place, place_start, place_end, postplace, final.
        let steps = [0.0, 1.0, 1.5, 1.0, 1.0, 1.0, 1.0, 1.5, 1.0, 1.0, 1.0];
        let poses = [initial, pick, block_init, block_init, postpick, clearance, place, block_goal, block_goal, place, final_pose];
        let mut times = [0.0; 11];
        for i in 1..11 {
            times[i] = times[i - 1] + dt * steps[i];
        }
        for t in times.iter_mut().skip(1) {
            *t += rng.uniform(-1.0, 1.0) * dt * 0.2;
        }
        let mut g = 0.0;
        let frames: Vec<Keyframe> = (0..11)
            .map(|i| {
                if i == 3 || i == 8 {
                    g = 1.0 - g;
                }
                Keyframe { t: times[i], pose: poses[i], grasp: g }
            })
            .collect();
        self.start(view.time, &frames, rng);
    }

    /// `DrawerPlanOracle.reset` / `WindowPlanOracle.reset` (by this oracle's kind): approach the
    /// handle from above (0.12 m drawer, 0.06 m window), grasp it, slide it to the target,
    /// release, clear, go to a random final pose; the handle's yaw is 2-fold symmetric.
    pub fn reset_fixture(&mut self, view: &OracleView, goal: &FixtureGoal, rng: &mut Rng) {
        let initial = Pose::new(view.effector_pos, view.effector_yaw);
        let final_pose = self.random_final(rng);
        let handle_yaw = Pose::new(goal.handle_pos, goal.handle_yaw).yaw_positive();
        let eff_yaw = initial.yaw_positive();
        let start = Pose::new(goal.handle_pos, symmetric_yaw(eff_yaw, handle_yaw, 2));
        let end = Pose::new(goal.target_pos, symmetric_yaw(eff_yaw, handle_yaw, 2));
        let up = if self.kind == PlanKind::Window { 0.06 } else { 0.12 };
        let dt = SEGMENT_DT;
        // initial, approach, grasp_start, grasp_end, move, release, clearance, final.
        let steps = [0.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 1.0];
        let poses = [initial, start.above(up), start, start, end, end, end.above(up), final_pose];
        let mut times = [0.0; 8];
        for i in 1..8 {
            times[i] = times[i - 1] + dt * steps[i];
        }
        for t in times.iter_mut().skip(1) {
            *t += rng.uniform(-1.0, 1.0) * dt * 0.1;
        }
        // The grasp closes at grasp_end and opens at release.
        let grasps = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        let frames: Vec<Keyframe> = (0..8).map(|i| Keyframe { t: times[i], pose: poses[i], grasp: grasps[i] }).collect();
        self.start(view.time, &frames, rng);
    }

    /// Makes this oracle drive sub-goals of `kind` from the next reset on (`scene` switches
    /// between its four oracles by target).
    pub fn set_kind(&mut self, kind: PlanKind) {
        self.kind = kind;
    }

    /// `ButtonPlanOracle.reset`: plans pressing the button whose top is at `button_top`, the
    /// gripper closed throughout (puzzles) or closing to press and opening at the end (scene).
    pub fn reset_button(&mut self, view: &OracleView, button_top: [f64; 3], rng: &mut Rng) {
        let initial = Pose::new(view.effector_pos, view.effector_yaw);
        let final_pose = self.random_final(rng);
        // ogbench's quirk: the button pose's yaw is its x coordinate.
        let button = Pose::new(button_top, button_top[0]);
        let press_start = button.above(0.06);
        let press = button.above(-0.025);
        let d = (0..3).map(|k| (initial.pos[k] - press_start.pos[k]).powi(2)).sum::<f64>().sqrt();
        let dt = SEGMENT_DT;
        let mut times = [0.0; 5];
        times[1] = dt * (0.5 + d * 4.0);
        times[2] = times[1] + dt * 0.8;
        times[3] = times[2] + dt * 0.8;
        times[4] = times[3] + dt * 1.25;
        for t in times.iter_mut().skip(1) {
            *t += rng.uniform(-1.0, 1.0) * dt * 0.1;
        }
        let poses = [initial, press_start, press, press_start, final_pose];
        // gripper_always_closed=False: g toggles at press_start and at final.
        let grasps = if self.kind == PlanKind::SceneButton { [0.0, 1.0, 1.0, 1.0, 0.0] } else { [1.0; 5] };
        let frames: Vec<Keyframe> = (0..5).map(|i| Keyframe { t: times[i], pose: poses[i], grasp: grasps[i] }).collect();
        self.start(view.time, &frames, rng);
    }

    /// `compute_plan` and the oracle's reset bookkeeping.
    fn start(&mut self, time: f64, frames: &[Keyframe], rng: &mut Rng) {
        let t_max = frames[frames.len() - 1].t;
        let mut plan = Vec::new();
        let mut t = 0.0;
        while t < t_max {
            // scipy interp1d(kind='linear') and np.searchsorted(side='right') − 1 for the rotation.
            let s = frames.iter().rposition(|f| f.t <= t).unwrap_or(0).min(frames.len() - 2);
            let (a, b) = (&frames[s], &frames[s + 1]);
            let span = b.t - a.t;
            let u = if span != 0.0 { (t - a.t) / span } else { 0.0 };
            let lerp = |x: f64, y: f64| x + (y - x) * u;
            let rot = slerp(&a.pose.rot, &b.pose.rot, u.clamp(0.0, 1.0));
            plan.push([
                lerp(a.pose.pos[0], b.pose.pos[0]),
                lerp(a.pose.pos[1], b.pose.pos[1]),
                lerp(a.pose.pos[2], b.pose.pos[2]),
                lie::yaw(&rot),
                lerp(a.grasp, b.grasp),
            ]);
            t += CONTROL_DT;
        }
        if plan.is_empty() {
            let f = &frames[frames.len() - 1];
            plan.push([f.pose.pos[0], f.pose.pos[1], f.pose.pos[2], lie::yaw(&f.pose.rot), f.grasp]);
        }
        if self.noise.noise > 0.0 {
            let raw: Vec<[f64; 5]> =
                (0..plan.len()).map(|_| std::array::from_fn(|d| rng.standard_normal() * NOISE_SCALE[d] * self.noise.noise)).collect();
            let smooth = gaussian_filter(&raw, self.noise.smoothing);
            for (p, n) in plan.iter_mut().zip(&smooth) {
                for d in 0..5 {
                    p[d] += n[d];
                }
            }
        }
        self.plan = plan;
        self.t_init = time;
        self.done = false;
    }

    /// `select_action`: the normalised, clipped difference to the plan's current entry.
    pub fn select_action(&mut self, view: &OracleView) -> [f64; 5] {
        let mut k = ((view.time - self.t_init + 1e-7) / CONTROL_DT).floor().max(0.0) as usize;
        if k + 1 >= self.plan.len() {
            k = self.plan.len().saturating_sub(1);
            self.done = true;
        }
        let Some(p) = self.plan.get(k) else { return [0.0; 5] };
        let current = [view.effector_pos[0], view.effector_pos[1], view.effector_pos[2], view.effector_yaw, view.gripper_opening];
        std::array::from_fn(|d| normalize(d, p[d] - current[d]))
    }

    /// Which plan oracle this is.
    pub fn kind(&self) -> PlanKind {
        self.kind
    }
}

/// `normalize_action` of one dimension: `2(a − low)/(high − low) − 1`, clipped to ±1.
fn normalize(d: usize, a: f64) -> f64 {
    let (lo, hi) = (-ACTION_RANGE[d], ACTION_RANGE[d]);
    (2.0 * (a - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
}

/// ogbench's Markov (closed-loop) oracles of the `noisy` datasets (`CubeMarkovOracle`,
/// `ButtonMarkovOracle`, `DrawerMarkovOracle`, `WindowMarkovOracle`, `min_norm` 0.4): each step
/// picks its phase from the current state (aligned with the block? grasped? above 0.16 m?) and
/// moves towards that phase's waypoint with gains 5 (position) and 3 (yaw); done once back at a
/// random final pose, or after `max_step` steps (200 cube, 100 button, 75 drawer and window;
/// `scene` gives its cube oracle 100).
#[derive(Debug, Clone)]
pub struct MarkovOracle {
    kind: PlanKind,
    min_norm: f64,
    max_step: usize,
    step: usize,
    done: bool,
    final_pos: [f64; 3],
    final_yaw: f64,
    arm_bounds: [[f64; 3]; 2],
}

fn norm3(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl MarkovOracle {
    /// A Markov oracle of `kind`; `arm_bounds` as for [`PlanOracle::new`].
    pub fn new(kind: PlanKind, arm_bounds: [[f64; 3]; 2]) -> Self {
        let mut o = MarkovOracle { kind, min_norm: 0.4, max_step: 0, step: 0, done: true, final_pos: [0.0; 3], final_yaw: 0.0, arm_bounds };
        o.set_kind(kind, None);
        o
    }

    /// Makes this oracle drive sub-goals of `kind` from the next reset on, with ogbench's step
    /// budget for it unless `max_step` is given (`scene`'s cube oracle: 100).
    pub fn set_kind(&mut self, kind: PlanKind, max_step: Option<usize>) {
        self.kind = kind;
        self.max_step = max_step.unwrap_or(match kind {
            PlanKind::Cube => 200,
            PlanKind::Button | PlanKind::SceneButton => 100,
            PlanKind::Drawer | PlanKind::Window => 75,
        });
    }

    /// Whether the sub-goal is finished (or its step budget spent).
    pub fn done(&self) -> bool {
        self.done
    }

    /// `reset`: a new random final pose.
    pub fn reset(&mut self, rng: &mut Rng) {
        let [mut lo, hi] = self.arm_bounds;
        if self.kind == PlanKind::Window {
            // WindowMarkovOracle ends at least 0.3 m up.
            lo[2] = lo[2].max(0.3);
        }
        self.final_pos = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), rng.uniform(lo[2], hi[2])];
        self.final_yaw = rng.uniform(-PI, PI);
        self.step = 0;
        self.done = false;
    }

    /// `shape_diff`: differences shorter than `min_norm` are stretched to it.
    fn shape(&self, d: [f64; 3]) -> [f64; 3] {
        let n = norm3(&d);
        if n >= self.min_norm { d } else { d.map(|x| x / (n + 1e-6) * self.min_norm) }
    }

    /// `select_action` on the env's current info dict (data-collection mode keys).
    pub fn select_action(&mut self, info: &Info) -> Result<[f64; 5]> {
        let eff = info_xyz(info, "proprio/effector_pos")?;
        let eff_yaw = info_scalar(info, "proprio/effector_yaw")?;
        // `shortest_yaw` as a raw angle (not wrapped into (−π, π]).
        let sym = |obj: f64| symmetric_yaw(eff_yaw, obj, 4);
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let (gain_pos, gain_yaw, above_threshold) = (5.0, 3.0, 0.16);
        let above = eff[2] > above_threshold;
        let final_aligned = norm3(&sub(self.final_pos, eff)) <= 0.04;
        let mut a = [0.0; 5];
        let mut set = |diff: [f64; 3], yaw: f64, grip: f64, me: &Self| {
            let d = me.shape(diff);
            for k in 0..3 {
                a[k] = d[k] * gain_pos;
            }
            a[3] = yaw * gain_yaw;
            a[4] = grip;
        };
        match self.kind {
            PlanKind::Cube => {
                let g = CubeGoal::from_info(info)?;
                let contact = info_scalar(info, "proprio/gripper_contact")?;
                let (bpos, tpos) = (g.block_pos, g.target_pos);
                let block_yaw = sym(g.block_yaw);
                let target_yaw = sym(g.target_yaw);
                let offset = 0.18;
                let (closed, open) = (contact > 0.5, contact < 0.1);
                let xy_aligned = norm3(&sub(bpos, eff)[..2]) <= 0.04;
                let pos_aligned = norm3(&sub(bpos, eff)) <= 0.02;
                let target_xy_aligned = norm3(&sub(tpos, bpos)[..2]) <= 0.04;
                let target_aligned = norm3(&sub(tpos, bpos)) <= 0.02;
                if !target_aligned {
                    if !xy_aligned {
                        set(sub([bpos[0], bpos[1], bpos[2] + offset], eff), block_yaw - eff_yaw, -1.0, self);
                    } else if !pos_aligned {
                        set(sub(bpos, eff), block_yaw - eff_yaw, -1.0, self);
                    } else if !closed {
                        set(sub(bpos, eff), block_yaw - eff_yaw, 1.0, self);
                    } else if !above && !target_xy_aligned {
                        set(sub([bpos[0], bpos[1], offset * 2.0], eff), target_yaw - block_yaw, 1.0, self);
                    } else if above && !target_xy_aligned {
                        set(sub([tpos[0], tpos[1], tpos[2] + offset], eff), target_yaw - block_yaw, 1.0, self);
                    } else {
                        set(sub(tpos, eff), target_yaw - block_yaw, 1.0, self);
                    }
                } else {
                    if !open {
                        set(sub(tpos, eff), target_yaw - block_yaw, -1.0, self);
                    } else if !above {
                        set(sub([bpos[0], bpos[1], above_threshold * 2.0], eff), self.final_yaw - eff_yaw, -1.0, self);
                    } else {
                        set(sub(self.final_pos, eff), self.final_yaw - eff_yaw, -1.0, self);
                    }
                    if final_aligned {
                        self.done = true;
                    }
                }
            }
            PlanKind::Drawer | PlanKind::Window => {
                let g = FixtureGoal::from_info(info, self.kind)?;
                let window = self.kind == PlanKind::Window;
                let (handle, target) = (g.handle_pos, g.target_pos);
                let yaw = symmetric_yaw(eff_yaw, g.handle_yaw, 2);
                let (up, threshold) = if window { (0.06, 0.28) } else { (0.12, 0.18) };
                let above = eff[2] > threshold;
                let xy_aligned = norm3(&sub(handle, eff)[..2]) <= 0.04;
                let pos_aligned = norm3(&sub(handle, eff)) <= 0.03;
                let target_aligned = norm3(&sub(target, handle)) <= 0.01;
                if !target_aligned {
                    if !xy_aligned {
                        set(sub([handle[0], handle[1], handle[2] + up], eff), yaw - eff_yaw, -1.0, self);
                    } else if !pos_aligned {
                        set(sub(handle, eff), yaw - eff_yaw, -1.0, self);
                    } else {
                        // The window is pushed with the gripper closed, the drawer pulled open-handed.
                        set(sub(target, eff), yaw - eff_yaw, if window { 1.0 } else { -1.0 }, self);
                    }
                } else {
                    let to = if above { self.final_pos } else { [handle[0], handle[1], threshold * 2.0] };
                    set(sub(to, eff), self.final_yaw - eff_yaw, -1.0, self);
                    if final_aligned {
                        self.done = true;
                    }
                }
            }
            PlanKind::Button | PlanKind::SceneButton => {
                let b = info_int(info, "privileged/target_button")?;
                let top = info_xyz(info, "privileged/target_button_top_pos")?;
                let state = match info.get(&format!("privileged/button_{b}_state")) {
                    Some(InfoValue::Int(s)) => *s,
                    _ => return Err(missing("privileged/button_{i}_state")),
                };
                let target_state = match info.get("privileged/target_button_state") {
                    Some(InfoValue::Int(s)) => *s,
                    _ => return Err(missing("privileged/target_button_state")),
                };
                let up = [top[0], top[1], top[2] + 0.06];
                let bottom = [top[0], top[1], top[2] - 0.022];
                let xy_aligned = norm3(&sub(up, eff)[..2]) <= 0.04;
                if state != target_state {
                    set(sub(if xy_aligned { bottom } else { up }, eff), 0.0, 1.0, self);
                } else {
                    let to = if above { self.final_pos } else { [up[0], up[1], above_threshold * 2.0] };
                    let grip = if self.kind == PlanKind::SceneButton { -1.0 } else { 1.0 };
                    set(sub(to, eff), self.final_yaw - eff_yaw, grip, self);
                    if final_aligned {
                        self.done = true;
                    }
                }
            }
        }
        self.step += 1;
        if self.step == self.max_step {
            self.done = true;
        }
        Ok(a.map(|x| x.clamp(-1.0, 1.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_filter_matches_scipy() {
        // scipy.ndimage.gaussian_filter1d([0, 0, 1, 0, 0, 0], 0.5): the weights of σ = 0.5.
        let x: Vec<[f64; 5]> = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0].iter().map(|&v| [v; 5]).collect();
        let y = gaussian_filter(&x, 0.5);
        let (w0, w1, w2) = (1.0, (-2.0f64).exp(), (-8.0f64).exp());
        let s = w0 + 2.0 * w1 + 2.0 * w2;
        assert!((y[2][0] - w0 / s).abs() < 1e-15);
        assert!((y[1][0] - w1 / s).abs() < 1e-15 && (y[4][0] - w2 / s).abs() < 1e-15);
        // Reflect border: a spike at index 0 keeps the mass reflected back in.
        let x: Vec<[f64; 5]> = [1.0, 0.0, 0.0, 0.0].iter().map(|&v| [v; 5]).collect();
        let y = gaussian_filter(&x, 0.5);
        assert!((y[0][0] - (w0 + w1) / s).abs() < 1e-15, "{}", y[0][0]);
        let total: f64 = y.iter().map(|r| r[0]).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn interpolation_is_geodesic() {
        let a = lie::from_z(0.2);
        let b = lie::from_z(1.0);
        assert!((lie::yaw(&slerp(&a, &b, 0.5)) - 0.6).abs() < 1e-12);
        // A pure translation interpolates linearly; a rotation bends the path (screw motion).
        let p0 = Pose::new([0.0, 0.0, 0.0], 0.0);
        let p1 = Pose::new([1.0, 0.0, 0.0], 0.0);
        let m = se3_interpolate(&p0, &p1, 0.5);
        assert!((m.pos[0] - 0.5).abs() < 1e-12 && m.pos[1].abs() < 1e-12);
        let p1 = Pose::new([1.0, 0.0, 0.0], PI / 2.0);
        let m = se3_interpolate(&p0, &p1, 1.0);
        assert!((m.pos[0] - 1.0).abs() < 1e-9 && m.pos[1].abs() < 1e-9, "{m:?}");
    }

    #[test]
    fn symmetric_yaw_is_the_nearest() {
        let p = shortest_yaw(0.1, PI / 2.0 + 0.05, [0.0; 3]);
        assert!((lie::yaw(&p.rot) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn plans_end_and_actions_are_bounded() {
        let mut rng = Rng::seed_from_u64(3);
        let mut o = PlanOracle::new(PlanKind::Cube, OracleNoise::default(), [[0.25, -0.35, 0.2], [0.6, 0.35, 0.35]]);
        let view = OracleView { time: 1.0, effector_pos: [0.4, 0.0, 0.25], effector_yaw: 0.3, gripper_opening: 0.0 };
        let goal = CubeGoal { block_pos: [0.35, 0.1, 0.02], block_yaw: 0.4, target_pos: [0.5, -0.1, 0.02], target_yaw: 1.0 };
        o.reset_cube(&view, &goal, &mut rng);
        // 11 keyframes, about 4.4 s: 80-100 control steps.
        assert!((80..=100).contains(&o.plan_len()), "{}", o.plan_len());
        let mut v = view.clone();
        for k in 0..o.plan_len() {
            assert!(!o.done(), "{k}");
            let a = o.select_action(&v);
            assert!(a.iter().all(|x| x.abs() <= 1.0));
            v.time += CONTROL_DT;
        }
        assert!(o.done());
    }
}
