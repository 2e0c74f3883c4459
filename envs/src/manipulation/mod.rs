//! OGBench manipulation (ogbench 1.2.2 `manipspace`): the scenes ([`scene`]), ogbench's
//! rotation arithmetic ([`lie`]) and differential-IK controller ([`ik`]), and the cube envs
//! ([`cube`]), Lights-Out puzzles ([`puzzle`]) and `scene` ([`scene_env`]), with state or 64×64
//! pixel observations. The family's ids are [`registrations`].

/// `[concat!(pre, 0, post), concat!(pre, 1, post), ...]`: the info keys of numbered objects
/// (`privileged/block_3_pos`), as the `&'static str` an [`crate::env::Info`] holds.
macro_rules! indexed_keys {
    ($pre:literal, $post:literal) => {
        [
            concat!($pre, 0, $post),
            concat!($pre, 1, $post),
            concat!($pre, 2, $post),
            concat!($pre, 3, $post),
            concat!($pre, 4, $post),
            concat!($pre, 5, $post),
            concat!($pre, 6, $post),
            concat!($pre, 7, $post),
            concat!($pre, 8, $post),
            concat!($pre, 9, $post),
            concat!($pre, 10, $post),
            concat!($pre, 11, $post),
            concat!($pre, 12, $post),
            concat!($pre, 13, $post),
            concat!($pre, 14, $post),
            concat!($pre, 15, $post),
            concat!($pre, 16, $post),
            concat!($pre, 17, $post),
            concat!($pre, 18, $post),
            concat!($pre, 19, $post),
            concat!($pre, 20, $post),
            concat!($pre, 21, $post),
            concat!($pre, 22, $post),
            concat!($pre, 23, $post),
        ]
    };
}

/// The [`crate::mujoco_env::Task`] methods every OGBench manipulation task (cube, puzzle, scene)
/// has alike: actions in a 5-D box of [−1, 1], 25 substeps per step with `mj_rnePostConstraint`,
/// and `options["task_id"]` checked against `self.tasks` in `self.cfg.mode`.
macro_rules! manip_task_constants {
    () => {
        fn action_space(&self, _p: &Physics) -> BoxSpace {
            BoxSpace::bounded(vec![-1.0; 5], vec![1.0; 5], DType::Float32)
        }

        fn n_substeps(&self) -> usize {
            25
        }

        fn rne_post_constraint(&self) -> bool {
            true
        }

        fn check_options(&self, options: &ResetOptions) -> Result<()> {
            crate::manipulation::cube::check_task_option(options, self.cfg.mode, self.tasks.len())
        }
    };
}

pub mod arm;
pub mod cube;
pub mod episode;
pub mod ik;
pub mod lie;
pub mod puzzle;
pub mod scene;
pub mod scene_env;

use std::sync::Arc;

use crate::env::{Env, EnvSpec};
use crate::error::Result;
use crate::kwargs::Kwargs;
use crate::mujoco_env::{MujocoEnv, render_kwargs_sized};
use crate::physics::Physics;
use crate::registry::Registration;

/// The render keywords (ogbench's 200×200 `front` camera by default), the compiled scene and
/// the arm-only IK controller.
fn scene_parts(
    kw: &mut Kwargs,
    objects: scene::Objects,
    common: &cube::CommonKwargs,
    visual: bool,
) -> Result<(crate::mujoco_env::RenderKwargs, Physics, ik::DiffIk)> {
    let size = if visual { (64, 64) } else { (200, 200) };
    let mut render = render_kwargs_sized(kw, size)?;
    if render.camera_id.is_none() && render.camera_name.is_none() {
        render.camera_name = Some(if common.pixels { "front_pixels" } else { "front" }.into());
    }
    render.obs_type = if common.pixels { crate::mujoco_env::ObsType::Pixels } else { crate::mujoco_env::ObsType::State };
    let opts = scene::SceneOptions { size: (render.width, render.height), pixels: common.pixels, transparent_arm: common.transparent_arm };
    let physics = Physics::new(scene::compile(objects, opts)?)?;
    let assets = scene::assets_dir()?;
    let ik_path = assets.join("universal_robots_ur5e/ur5e.xml");
    let ik_model = scene::cached_model(ik_path.display().to_string(), || Physics::from_xml_path(&ik_path))?;
    Ok((render, physics, ik::DiffIk::new(ik_model, "attachment_site")?))
}

/// Builds a cube env: the composed scene, the arm-only IK model, the task.
fn cube_env(
    kw: &mut Kwargs,
    spec: EnvSpec,
    num_cubes: usize,
    singletask: Option<usize>,
    visual: bool,
) -> Result<MujocoEnv<cube::CubeTask>> {
    let (cfg, common) = cube::CubeConfig::from_kwargs(kw, num_cubes, singletask, visual)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Cubes(num_cubes), &common, visual)?;
    let task = cube::CubeTask::new(cfg, &mut physics, ik)?;
    MujocoEnv::new(physics, task, spec)?.with_render(&render)
}

fn build_cube(kw: &mut Kwargs, spec: EnvSpec, num_cubes: usize, singletask: Option<usize>, visual: bool) -> Result<Box<dyn Env>> {
    Ok(Box::new(cube_env(kw, spec, num_cubes, singletask, visual)?))
}

/// Builds a puzzle env.
fn puzzle_env(
    kw: &mut Kwargs,
    spec: EnvSpec,
    rows: usize,
    cols: usize,
    singletask: Option<usize>,
    visual: bool,
) -> Result<MujocoEnv<puzzle::PuzzleTask>> {
    let (cfg, common) = puzzle::PuzzleConfig::from_kwargs(kw, rows, cols, singletask, visual)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Buttons(rows, cols), &common, visual)?;
    let task = puzzle::PuzzleTask::new(cfg, &mut physics, ik)?;
    MujocoEnv::new(physics, task, spec)?.with_render(&render)
}

fn build_puzzle(kw: &mut Kwargs, spec: EnvSpec, rows: usize, cols: usize, singletask: Option<usize>, visual: bool) -> Result<Box<dyn Env>> {
    Ok(Box::new(puzzle_env(kw, spec, rows, cols, singletask, visual)?))
}

/// Builds a `scene` env.
fn scene_env(kw: &mut Kwargs, spec: EnvSpec, singletask: Option<usize>, visual: bool) -> Result<MujocoEnv<scene_env::SceneTask>> {
    let (cfg, common) = scene_env::SceneConfig::from_kwargs(kw, singletask, visual)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Scene, &common, visual)?;
    let task = scene_env::SceneTask::new(cfg, &mut physics, ik)?;
    MujocoEnv::new(physics, task, spec)?.with_render(&render)
}

fn build_scene(kw: &mut Kwargs, spec: EnvSpec, singletask: Option<usize>, visual: bool) -> Result<Box<dyn Env>> {
    Ok(Box::new(scene_env(kw, spec, singletask, visual)?))
}

/// A manipulation env with its task type known (what the oracles and data collection need:
/// `set_new_target` and the info dict of the current state).
#[derive(Debug)]
pub enum ManipEnv {
    /// A cube env.
    Cube(MujocoEnv<cube::CubeTask>),
    /// A puzzle env.
    Puzzle(MujocoEnv<puzzle::PuzzleTask>),
    /// A `scene` env.
    Scene(MujocoEnv<scene_env::SceneTask>),
}

/// What an OGBench manipulation id names: the scene, the singletask task, pixels or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ManipId {
    /// The objects.
    pub objects: scene::Objects,
    /// The singletask task (the family default for `-singletask-v0`), if a singletask id.
    pub singletask: Option<usize>,
    /// A `visual-` id.
    pub visual: bool,
}

impl ManipId {
    /// Parses a registered cube or puzzle id (`visual-cube-double-singletask-task3-v0`, ...).
    pub fn parse(id: &str) -> Result<Self> {
        let unknown = || crate::registry::unknown_env(id);
        let objects = scene::Objects::from_env_id(id).ok_or_else(unknown)?;
        let visual = id.starts_with("visual-");
        if visual && objects.family_info().is_some_and(|f| !f.visual) {
            return Err(unknown());
        }
        let rest = id.strip_prefix("visual-").unwrap_or(id).strip_prefix(&objects.family()).ok_or_else(unknown)?;
        let default_task = objects.default_task();
        let singletask = match rest {
            "-v0" => None,
            "-singletask-v0" => Some(default_task),
            r => {
                let t = r.strip_prefix("-singletask-task").and_then(|t| t.strip_suffix("-v0")).and_then(|t| t.parse::<usize>().ok());
                match t {
                    Some(t @ 1..=5) => Some(t),
                    _ => return Err(unknown()),
                }
            }
        };
        Ok(ManipId { objects, singletask, visual })
    }
}

/// Builds a cube or puzzle id with its task type known (keyword arguments as [`crate::make`];
/// the registered time limit applies unless `max_episode_steps` is given).
pub fn make_manip(id: &str, kwargs: &serde_json::Value) -> Result<ManipEnv> {
    let parsed = ManipId::parse(id)?;
    let reg = crate::registry::registration(id)?;
    let mut kw = Kwargs::new(id, kwargs)?;
    let max_episode_steps = kw.positive_usize("max_episode_steps", reg.max_episode_steps)?;
    let spec = EnvSpec { id: reg.id.clone(), max_episode_steps: Some(max_episode_steps), reward_threshold: None, ref_scores: None };
    let env = match parsed.objects {
        scene::Objects::Cubes(n) => ManipEnv::Cube(cube_env(&mut kw, spec, n, parsed.singletask, parsed.visual)?),
        scene::Objects::Buttons(r, c) => ManipEnv::Puzzle(puzzle_env(&mut kw, spec, r, c, parsed.singletask, parsed.visual)?),
        scene::Objects::Scene => ManipEnv::Scene(scene_env(&mut kw, spec, parsed.singletask, parsed.visual)?),
    };
    kw.finish()?;
    Ok(env)
}

impl ManipEnv {
    /// The env through Gymnasium's interface.
    pub fn env(&mut self) -> &mut dyn Env {
        match self {
            ManipEnv::Cube(e) => e,
            ManipEnv::Puzzle(e) => e,
            ManipEnv::Scene(e) => e,
        }
    }

    /// A puzzle env's board: its shape, the current and target button states, and where each
    /// button's top is (None for the other envs).
    pub fn puzzle_board(&self) -> Option<PuzzleBoard> {
        let ManipEnv::Puzzle(e) = self else { return None };
        let (task, p) = (e.task(), e.physics());
        let (states, targets) = task.states();
        Some(PuzzleBoard { shape: task.shape(), states: states.to_vec(), targets: targets.to_vec(), tops: task.button_tops(p) })
    }

    /// Each cube's target position in a cube env (None for the other envs).
    pub fn cube_targets(&self) -> Option<Vec<[f64; 3]>> {
        let ManipEnv::Cube(e) = self else { return None };
        Some(e.task().targets(e.physics()))
    }

    /// The scene's state and targets (None for the other envs).
    pub fn scene_board(&self) -> Option<scene_env::SceneBoard> {
        let ManipEnv::Scene(e) = self else { return None };
        Some(e.task().board(e.physics()))
    }

    /// `set_new_target` (data-collection mode; cubes stack with probability `p_stack`) and the
    /// info dict of the state with the new target (`compute_ob_info`).
    pub fn set_new_target(&mut self, rng: &mut crate::rng::Rng, p_stack: f64) -> crate::env::Info {
        match self {
            ManipEnv::Cube(e) => {
                let (task, physics) = e.task_and_physics_mut();
                task.set_new_target(physics, rng, p_stack);
                task.ob_info(physics)
            }
            ManipEnv::Puzzle(e) => {
                let (task, physics) = e.task_and_physics_mut();
                task.set_new_target(physics, rng);
                task.ob_info(physics)
            }
            ManipEnv::Scene(e) => {
                let (task, physics) = e.task_and_physics_mut();
                task.set_new_target(physics, rng, p_stack);
                task.ob_info(physics)
            }
        }
    }
}

/// A puzzle board as [`ManipEnv::puzzle_board`] reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct PuzzleBoard {
    /// Rows and columns.
    pub shape: (usize, usize),
    /// The button states now (row-major, 0 or 1).
    pub states: Vec<u8>,
    /// The target states (the task's goal in task mode).
    pub targets: Vec<u8>,
    /// Each button's top site position.
    pub tops: Vec<[f64; 3]>,
}

/// The fixed goal a singletask id's relabelling uses (`relabel_dataset` reads the env's mocap
/// targets or target button states after `reset`): the task's goal per cube, or per button.
pub fn singletask_goal(id: &str) -> Result<nspg_datasets::ogbench::TaskGoal> {
    let parsed = ManipId::parse(id)?;
    let Some(t) = parsed.singletask else {
        return Err(crate::error::EnvError::BadKwarg {
            env: id.to_string(),
            key: "task".into(),
            reason: "relabelling needs a singletask id such as cube-single-singletask-task1-v0".into(),
        });
    };
    Ok(match parsed.objects {
        scene::Objects::Cubes(n) => nspg_datasets::ogbench::TaskGoal::Cubes(cube::tasks(n)[t - 1].goal.clone()),
        scene::Objects::Buttons(r, c) => {
            nspg_datasets::ogbench::TaskGoal::Buttons(puzzle::tasks(r, c)[t - 1].1.iter().map(|&b| i64::from(b)).collect())
        }
        scene::Objects::Scene => {
            let g = scene_env::tasks()[t - 1].goal;
            nspg_datasets::ogbench::TaskGoal::Scene {
                block: g.block,
                buttons: g.buttons.map(i64::from),
                drawer: g.drawer,
                window: g.window,
            }
        }
    })
}

/// The cube, puzzle and scene ids of every family in [`scene::FAMILIES`]: goal-conditioned
/// `{family}-v0`, singletask `-singletask-v0` (the family's default task) and
/// `-singletask-task{1..5}-v0`, and their `visual-` ids (64×64 pixels) where ogbench has them.
pub fn registrations() -> Vec<Registration> {
    let mut out = Vec::new();
    for visual in [false, true] {
        let (pre, what) = if visual { ("visual-", ", 64×64 pixels") } else { ("", "") };
        for fam in scene::FAMILIES.into_iter().filter(|f| f.visual || !visual) {
            let (name, objects, default) = (fam.name, fam.objects, fam.default_task);
            let reg = |id: String, description: String, singletask: Option<usize>| Registration {
                id,
                max_episode_steps: fam.max_episode_steps,
                reward_threshold: None,
                ref_scores: None,
                description,
                build: Arc::new(move |kw: &mut Kwargs, spec: EnvSpec| match objects {
                    scene::Objects::Cubes(n) => build_cube(kw, spec, n, singletask, visual),
                    scene::Objects::Buttons(r, c) => build_puzzle(kw, spec, r, c, singletask, visual),
                    scene::Objects::Scene => build_scene(kw, spec, singletask, visual),
                }),
            };
            let kind = match objects {
                scene::Objects::Cubes(_) => "",
                scene::Objects::Buttons(..) => "Lights-Out, ",
                scene::Objects::Scene => "cube, drawer, window and lock buttons, ",
            };
            out.push(reg(format!("{pre}{name}-v0"), format!("OGBench {name} ({kind}goal-conditioned, 5 evaluation tasks{what})"), None));
            out.push(reg(
                format!("{pre}{name}-singletask-v0"),
                format!("OGBench {name}, singletask (default task {default}{what})"),
                Some(default),
            ));
            for t in 1..=5 {
                out.push(reg(format!("{pre}{name}-singletask-task{t}-v0"), format!("OGBench {name}, singletask task {t}{what}"), Some(t)));
            }
        }
    }
    out
}
