//! OGBench manipulation (ogbench 1.2.2 `manipspace`): the scenes ([`scene`]), ogbench's
//! rotation arithmetic ([`lie`]) and differential-IK controller ([`ik`]), and the cube envs
//! ([`cube`]) and Lights-Out puzzles ([`puzzle`]). The family's ids are [`registrations`]; the
//! `visual-` ids come next.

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
use crate::mujoco_env::{render_kwargs_sized, MujocoEnv};
use crate::physics::Physics;
use crate::registry::Registration;

/// The render keywords (ogbench's 200×200 `front` camera by default), the compiled scene and
/// the arm-only IK controller.
fn scene_parts(kw: &mut Kwargs, objects: scene::Objects) -> Result<(crate::mujoco_env::RenderKwargs, Physics, ik::DiffIk)> {
    let mut render = render_kwargs_sized(kw, (200, 200))?;
    if render.camera_id.is_none() && render.camera_name.is_none() {
        render.camera_name = Some("front".into());
    }
    let opts = scene::SceneOptions { size: (render.width, render.height), pixels: false, transparent_arm: true };
    let physics = Physics::new(scene::compile(objects, opts)?)?;
    let assets = scene::assets_dir()?;
    let ik_model = Physics::from_xml_path(&assets.join("universal_robots_ur5e/ur5e.xml"))?;
    Ok((render, physics, ik::DiffIk::new(ik_model, "attachment_site")?))
}

/// Builds a cube env: the composed scene, the arm-only IK model, the task.
fn build_cube(kw: &mut Kwargs, spec: EnvSpec, num_cubes: usize, singletask: Option<usize>) -> Result<Box<dyn Env>> {
    let cfg = cube::CubeConfig::from_kwargs(kw, num_cubes, singletask)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Cubes(num_cubes))?;
    let task = cube::CubeTask::new(cfg, &mut physics, ik)?;
    Ok(Box::new(MujocoEnv::new(physics, task, spec)?.with_render(&render)?))
}

/// Builds a puzzle env.
fn build_puzzle(kw: &mut Kwargs, spec: EnvSpec, rows: usize, cols: usize, singletask: Option<usize>) -> Result<Box<dyn Env>> {
    let cfg = puzzle::PuzzleConfig::from_kwargs(kw, rows, cols, singletask)?;
    let (render, mut physics, ik) = scene_parts(kw, scene::Objects::Buttons(rows, cols))?;
    let task = puzzle::PuzzleTask::new(cfg, &mut physics, ik)?;
    Ok(Box::new(MujocoEnv::new(physics, task, spec)?.with_render(&render)?))
}

/// The cube and puzzle ids: goal-conditioned `cube-{single,double}-v0`, singletask `-singletask-v0` (the
/// default task 2) and `-singletask-task{1..5}-v0`.
pub fn registrations() -> Vec<Registration> {
    let mut out = Vec::new();
    for (name, n, steps) in [("single", 1usize, 200usize), ("double", 2, 500)] {
        let reg = |id: String, description: String, singletask: Option<usize>| Registration {
            id,
            max_episode_steps: steps,
            reward_threshold: None,
            ref_scores: None,
            description,
            build: Arc::new(move |kw: &mut Kwargs, spec: EnvSpec| build_cube(kw, spec, n, singletask)),
        };
        out.push(reg(format!("cube-{name}-v0"), format!("OGBench cube-{name} (goal-conditioned, 5 evaluation tasks)"), None));
        out.push(reg(format!("cube-{name}-singletask-v0"), format!("OGBench cube-{name}, singletask (default task 2)"), Some(2)));
        for t in 1..=5 {
            out.push(reg(format!("cube-{name}-singletask-task{t}-v0"), format!("OGBench cube-{name}, singletask task {t}"), Some(t)));
        }
    }
    for (rows, cols) in [(3usize, 3usize), (4, 4)] {
        let name = format!("puzzle-{rows}x{cols}");
        let reg = |id: String, description: String, singletask: Option<usize>| Registration {
            id,
            max_episode_steps: 500,
            reward_threshold: None,
            ref_scores: None,
            description,
            build: Arc::new(move |kw: &mut Kwargs, spec: EnvSpec| build_puzzle(kw, spec, rows, cols, singletask)),
        };
        out.push(reg(format!("{name}-v0"), format!("OGBench {name} (Lights-Out, goal-conditioned, 5 evaluation tasks)"), None));
        out.push(reg(format!("{name}-singletask-v0"), format!("OGBench {name}, singletask (default task 4)"), Some(4)));
        for t in 1..=5 {
            out.push(reg(format!("{name}-singletask-task{t}-v0"), format!("OGBench {name}, singletask task {t}"), Some(t)));
        }
    }
    out
}
