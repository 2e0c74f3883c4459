//! `nspg model`: the compiled MuJoCo model of an OGBench manipulation scene, as `.mjb`.

use std::path::PathBuf;

use anyhow::Context;
use nspg_envs::manipulation::scene;

/// Arguments of `nspg model`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelArgs {
    /// The OGBench env id whose scene to compile (cube-single-v0, cube-double-v0, puzzle-3x3-v0,
    /// puzzle-4x4-v0, their visual- ids).
    #[arg(long)]
    pub env: String,
    /// Output .mjb file (load with mujoco.MjModel.from_binary_path).
    #[arg(long)]
    pub out: PathBuf,
}

/// Compiles the scene and writes it.
pub fn run(args: &ModelArgs) -> anyhow::Result<()> {
    let env = &args.env;
    let objects = scene::Objects::from_env_id(env).with_context(|| {
        format!("'{env}' is not an OGBench manipulation id (cube-single-v0, cube-double-v0, puzzle-3x3-v0, puzzle-4x4-v0, visual-...)")
    })?;
    let model = scene::compile(objects, scene::SceneOptions::for_obs(env.starts_with("visual-")))?;
    model.save_to_file(&args.out).map_err(|e| anyhow::anyhow!("writing {}: {e}", args.out.display()))?;
    eprintln!("wrote the {} scene (nq {}, nbody {}) to {}", objects.family(), model.ffi().nq, model.ffi().nbody, args.out.display());
    Ok(())
}
