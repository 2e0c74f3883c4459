//! `nspg model`: the compiled MuJoCo model of an OGBench manipulation scene or maze, or of the
//! Adroit pen, as `.mjb`.

use std::path::PathBuf;

use anyhow::Context;
use nspg_envs::manipulation::scene;

/// Arguments of `nspg model`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelArgs {
    /// The OGBench env id whose scene to compile (cube-{single,double,triple,quadruple,octuple}-v0,
    /// puzzle-{3x3,4x4,4x5,4x6}-v0, their visual- ids; {antmaze,pointmaze,humanoidmaze}-{medium,large,giant,teleport}-v0,
    /// visual-antmaze-..., visual-humanoidmaze-..., antsoccer-{arena,medium}-v0; the Adroit
    /// pen: AdroitHandPen[Sparse]-v1, pen-{human,cloned,expert}-v1).
    #[arg(long)]
    pub env: String,
    /// Output .mjb file (load with mujoco.MjModel.from_binary_path).
    #[arg(long)]
    pub out: PathBuf,
}

/// Compiles the scene and writes it.
pub fn run(args: &ModelArgs) -> anyhow::Result<()> {
    let env = &args.env;
    let visual = env.starts_with("visual-");
    let maze = nspg_envs::maze::ogbench::split_id(env).map(|(_, loco, maze, _)| (loco, maze));
    let objects = scene::Objects::from_env_id(env);
    let soccer = [nspg_envs::maze::antmaze::Maze::Arena, nspg_envs::maze::antmaze::Maze::Medium]
        .into_iter()
        .find(|m| env == &format!("antsoccer-{}-v0", m.name()));
    let pen = env.starts_with("pen-") || env.starts_with("AdroitHandPen");
    let (model, what) = match (objects, maze, soccer) {
        _ if pen && nspg_envs::registration(env).is_ok() => (nspg_envs::adroit::pen::model()?, "Adroit pen".to_string()),
        (_, _, Some(m)) => (nspg_envs::maze::antsoccer::AntSoccerConfig::new(m, None).model()?, format!("antsoccer-{}", m.name())),
        (Some(o), _, _) => (scene::compile(o, scene::SceneOptions::for_obs(env.starts_with("visual-")))?, o.family().to_string()),
        (None, Some((loco, m)), None) => {
            let model = nspg_envs::maze::ogbench::OgMazeConfig::new_visual(loco, m, None, visual).model()?;
            (model, format!("{}{}-{}", if visual { "visual-" } else { "" }, loco.prefix(), m.name()))
        }
        (None, None, None) => {
            let families: Vec<String> = scene::FAMILIES.iter().map(|f| format!("{}-v0", f.name)).collect();
            anyhow::bail!(
                "'{env}' is not an OGBench manipulation or maze id ({}, visual-..., \
                 {{antmaze,pointmaze,humanoidmaze}}-{{medium,large,giant,teleport}}-v0, antsoccer-{{arena,medium}}-v0, \
                 AdroitHandPen[Sparse]-v1, pen-{{human,cloned,expert}}-v1)",
                families.join(", ")
            )
        }
    };
    anyhow::ensure!(
        !args.out.is_dir(),
        "--out {} is a directory; name a file such as {}/{env}.mjb",
        args.out.display(),
        args.out.display()
    );
    // MuJoCo only warns when it cannot write: write beside the target, check, then rename.
    let dir = match args.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("--out {}: cannot create the folder {}", args.out.display(), dir.display()))?;
    let tmp = tempfile::Builder::new()
        .prefix(".nspg-model-")
        .suffix(".mjb")
        .tempfile_in(&dir)
        .with_context(|| format!("--out {}: the folder {} cannot be written", args.out.display(), dir.display()))?;
    model.save_to_file(tmp.path()).map_err(|e| anyhow::anyhow!("writing {}: {e}", args.out.display()))?;
    let written = std::fs::metadata(tmp.path()).map(|m| m.len()).unwrap_or(0);
    anyhow::ensure!(written > 0, "writing {}: MuJoCo wrote nothing", args.out.display());
    tmp.persist(&args.out).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!("wrote the {what} model (nq {}, nbody {}) to {}", model.ffi().nq, model.ffi().nbody, args.out.display());
    Ok(())
}
