//! OGBench manipulation (ogbench 1.2.2 `manipspace`): the scenes ([`scene`]), ogbench's
//! rotation arithmetic ([`lie`]) and differential-IK controller ([`ik`]), and the cube envs
//! ([`cube`]) and Lights-Out puzzles ([`puzzle`]), with state or 64×64 pixel observations. The
//! family's ids are [`registrations`].

pub mod arm;
pub mod cube;
pub mod ik;
pub mod lie;
pub mod puzzle;
pub mod scene;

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
    let ik_model = Physics::from_xml_path(&assets.join("universal_robots_ur5e/ur5e.xml"))?;
    Ok((render, physics, ik::DiffIk::new(ik_model, "attachment_site")?))
}

/// Builds a cube env: the composed scene, the arm-only IK model, the task.
fn build_cube(kw: &mut Kwargs, spec: EnvSpec, num_cubes: usize, singletask: Option<usize>, visual: bool) -> Result<Box<dyn Env>> {
    let (cfg, common) = cube::CubeConfig::from_kwargs(kw, num_cubes, singletask, visual)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Cubes(num_cubes), &common, visual)?;
    let task = cube::CubeTask::new(cfg, &mut physics, ik)?;
    Ok(Box::new(MujocoEnv::new(physics, task, spec)?.with_render(&render)?))
}

/// Builds a puzzle env.
fn build_puzzle(kw: &mut Kwargs, spec: EnvSpec, rows: usize, cols: usize, singletask: Option<usize>, visual: bool) -> Result<Box<dyn Env>> {
    let (cfg, common) = puzzle::PuzzleConfig::from_kwargs(kw, rows, cols, singletask, visual)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Buttons(rows, cols), &common, visual)?;
    let task = puzzle::PuzzleTask::new(cfg, &mut physics, ik)?;
    Ok(Box::new(MujocoEnv::new(physics, task, spec)?.with_render(&render)?))
}

/// The cube and puzzle ids: goal-conditioned `cube-{single,double}-v0`, singletask `-singletask-v0` (the
/// default task 2) and `-singletask-task{1..5}-v0`.
pub fn registrations() -> Vec<Registration> {
    let mut out = Vec::new();
    for visual in [false, true] {
        let (pre, what) = if visual { ("visual-", ", 64×64 pixels") } else { ("", "") };
        for (name, n, steps) in [("single", 1usize, 200usize), ("double", 2, 500)] {
            let reg = |id: String, description: String, singletask: Option<usize>| Registration {
                id,
                max_episode_steps: steps,
                reward_threshold: None,
                ref_scores: None,
                description,
                build: Arc::new(move |kw: &mut Kwargs, spec: EnvSpec| build_cube(kw, spec, n, singletask, visual)),
            };
            out.push(reg(
                format!("{pre}cube-{name}-v0"),
                format!("OGBench cube-{name} (goal-conditioned, 5 evaluation tasks{what})"),
                None,
            ));
            out.push(reg(
                format!("{pre}cube-{name}-singletask-v0"),
                format!("OGBench cube-{name}, singletask (default task 2{what})"),
                Some(2),
            ));
            for t in 1..=5 {
                out.push(reg(
                    format!("{pre}cube-{name}-singletask-task{t}-v0"),
                    format!("OGBench cube-{name}, singletask task {t}{what}"),
                    Some(t),
                ));
            }
        }
    }
    for visual in [false, true] {
        let (pre, what) = if visual { ("visual-", ", 64×64 pixels") } else { ("", "") };
        for (rows, cols) in [(3usize, 3usize), (4, 4)] {
            let name = format!("puzzle-{rows}x{cols}");
            let reg = |id: String, description: String, singletask: Option<usize>| Registration {
                id,
                max_episode_steps: 500,
                reward_threshold: None,
                ref_scores: None,
                description,
                build: Arc::new(move |kw: &mut Kwargs, spec: EnvSpec| build_puzzle(kw, spec, rows, cols, singletask, visual)),
            };
            out.push(reg(
                format!("{pre}{name}-v0"),
                format!("OGBench {name} (Lights-Out, goal-conditioned, 5 evaluation tasks{what})"),
                None,
            ));
            out.push(reg(format!("{pre}{name}-singletask-v0"), format!("OGBench {name}, singletask (default task 4{what})"), Some(4)));
            for t in 1..=5 {
                out.push(reg(format!("{pre}{name}-singletask-task{t}-v0"), format!("OGBench {name}, singletask task {t}{what}"), Some(t)));
            }
        }
    }
    out
}
