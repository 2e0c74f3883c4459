//! `nspg render`: an episode as a GIF or a PNG sequence, and `nspg bench render`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use nspg_envs::{Env, Image, ResetOptions, Rng, make};
use serde::Serialize;

const PY_RENDER_SCRIPT: &str = include_str!("../../benches/render_python.py");

/// Arguments of `nspg render`.
#[derive(Debug, Clone, clap::Args)]
pub struct RenderArgs {
    /// The env id, e.g. Hopper-v5.
    #[arg(long)]
    pub env: String,
    /// Keyword arguments as a JSON object, rendering ones included, e.g. '{"width": 256, "height": 256, "render_quality": "fast"}'.
    #[arg(long, default_value = "{}", value_parser = crate::cmd::parse_json)]
    pub kwargs: serde_json::Value,
    /// Reset seed (also seeds the random actions).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Steps to take after the reset (frames = steps + 1, fewer if the episode ends).
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// A trained agent: a `nspg train` run directory or one of its checkpoint directories; random actions without it.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// An .npz with qpos and qvel to start from instead of the seeded reset noise.
    #[arg(long)]
    pub init_state: Option<PathBuf>,
    /// Output GIF path, or a folder for PNG frames when it has no `.gif` extension.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A folder for PNG frames (`frame_00000.png`, ...), with or without --out.
    #[arg(long)]
    pub png_dir: Option<PathBuf>,
    /// GIF frames per second (default: the env's 1/dt, capped at 50).
    #[arg(long)]
    pub fps: Option<f64>,
}

/// `nspg render`: records the episode and reports what it wrote.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let s = render(args)?;
    let paths: Vec<String> = s.written.iter().map(|p| p.display().to_string()).collect();
    eprintln!("wrote {} frames to {}", s.frames, paths.join(", "));
    Ok(())
}

/// What `nspg render` wrote.
#[derive(Debug, Clone)]
pub struct RenderSummary {
    /// Frames rendered.
    pub frames: usize,
    /// Files or folders written.
    pub written: Vec<PathBuf>,
}

/// Runs one episode (random actions, or the evaluation actions of `--policy`) and records every frame.
pub fn record_episode(args: &RenderArgs) -> anyhow::Result<(Vec<Image>, f64)> {
    record_episode_with(args, &ResetOptions::default(), true)
}

/// As [`record_episode`], with reset options (an OGBench `task_id`); a SAC snapshot acts with
/// tanh(mean) unless `stochastic`.
pub fn record_episode_with(args: &RenderArgs, options: &ResetOptions, stochastic: bool) -> anyhow::Result<(Vec<Image>, f64)> {
    let policy = args.policy.as_deref().map(|p| crate::behaviour::load_any_with(p, stochastic)).transpose()?;
    let mut env = make(&args.env, &args.kwargs)?;
    let (mut obs, _) = env.reset(Some(args.seed), options)?;
    if let Some(path) = &args.init_state {
        env.set_state(&crate::cmd::rollout::read_state(path)?)?;
        obs = env.observation();
    }
    if let (Some(agent), Some(path)) = (&policy, &args.policy) {
        crate::eval::policy::check_dims(agent.as_ref(), path, &args.env, env.observation_space().size(), env.action_space().size())?;
    }
    let mut rng = Rng::seed_from_u64(args.seed ^ 0x0005_eed0_fac7);
    let mut frames = vec![env.render()?];
    let mut input = crate::eval::policy::PolicyInput::default();
    for _ in 0..args.steps {
        let a = match &policy {
            Some(agent) => input.act(agent.as_ref(), &obs)?,
            None => env.action_space().sample(&mut rng),
        };
        let step = env.step(&a)?;
        obs = step.obs;
        frames.push(env.render()?);
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok((frames, env.dt()))
}

/// Writes frames as an animated GIF (NeuQuant palette per frame).
pub fn write_gif(path: &Path, frames: &[Image], fps: f64) -> anyhow::Result<()> {
    let first = frames.first().context("no frames to write")?;
    let (w, h) = (u16::try_from(first.width)?, u16::try_from(first.height)?);
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    }
    let tmp = path.with_extension("gif.part");
    {
        let file = std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut enc = gif::Encoder::new(std::io::BufWriter::new(file), w, h, &[])?;
        enc.set_repeat(gif::Repeat::Infinite)?;
        let delay = (100.0 / fps.max(1.0)).round().clamp(2.0, 65535.0) as u16;
        for f in frames {
            let mut frame = gif::Frame::from_rgb_speed(w, h, &f.rgb, 10);
            frame.delay = delay;
            enc.write_frame(&frame)?;
        }
    }
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes one RGB frame as a PNG.
pub fn write_png(path: &Path, img: &Image) -> anyhow::Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), u32::try_from(img.width)?, u32::try_from(img.height)?);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(&img.rgb)?;
    writer.finish()?;
    Ok(())
}

/// Writes frames as `dir/frame_00000.png`, ...
pub fn write_png_dir(dir: &Path, frames: &[Image]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (i, f) in frames.iter().enumerate() {
        write_png(&dir.join(format!("frame_{i:05}.png")), f)?;
    }
    Ok(())
}

/// The whole `nspg render` command.
pub fn render(args: &RenderArgs) -> anyhow::Result<RenderSummary> {
    if args.out.is_none() && args.png_dir.is_none() {
        anyhow::bail!("give --out episode.gif (or --out DIR / --png-dir DIR for PNG frames)");
    }
    let (frames, dt) = record_episode(args)?;
    let fps = args.fps.unwrap_or((1.0 / dt).min(50.0));
    let mut written = Vec::new();
    if let Some(out) = &args.out {
        if out.extension().is_some_and(|e| e.eq_ignore_ascii_case("gif")) {
            write_gif(out, &frames, fps)?;
        } else {
            write_png_dir(out, &frames)?;
        }
        written.push(out.clone());
    }
    if let Some(dir) = &args.png_dir {
        write_png_dir(dir, &frames)?;
        written.push(dir.clone());
    }
    Ok(RenderSummary { frames: frames.len(), written })
}

/// One row of `nspg bench render`.
#[derive(Debug, Clone, Serialize)]
pub struct RenderBenchRow {
    /// What was measured.
    pub case: String,
    /// The preset.
    pub preset: String,
    /// Frame side in pixels.
    pub size: usize,
    /// nspg frames/s.
    pub nspg_fps: f64,
    /// Python `mujoco.Renderer` frames/s in the same run (same model, preset and camera).
    pub python_fps: Option<f64>,
}

fn time_frames(envs: &mut [Box<dyn Env>], seconds: f64, min_frames: usize) -> anyhow::Result<f64> {
    for e in envs.iter_mut() {
        e.render()?; // contexts made before the clock starts
    }
    let t0 = Instant::now();
    let mut n = 0usize;
    while n < min_frames || t0.elapsed().as_secs_f64() < seconds {
        for e in envs.iter_mut() {
            e.render()?;
            n += 1;
        }
    }
    Ok(n as f64 / t0.elapsed().as_secs_f64())
}

fn python_fps(env: &str, preset: &str, size: usize, seconds: f64) -> Option<f64> {
    let args = [env.to_string(), preset.to_string(), size.to_string(), seconds.to_string()];
    crate::python::run_json_script(PY_RENDER_SCRIPT, &args, &[("MUJOCO_GL", "egl")], "fps")
        .map_err(|e| eprintln!("python mujoco.Renderer reference failed: {e}"))
        .ok()
}

fn make_rendering(id: &str, preset: &str, size: usize, seed: u64) -> anyhow::Result<Box<dyn Env>> {
    let mut e = make(id, &serde_json::json!({"width": size, "height": size, "render_quality": preset}))?;
    e.reset(Some(seed), &ResetOptions::default())?;
    Ok(e)
}

/// Frames/s at 64×64 and 256×256 for both presets beside Python's `mujoco.Renderer`, and 8 envs
/// (4 models × 2) rendering round-robin in one process.
pub fn bench_render(env: &str, seconds: f64, with_python: bool) -> anyhow::Result<Vec<RenderBenchRow>> {
    let mut rows = Vec::new();
    for preset in ["reference", "fast"] {
        for size in [64usize, 256] {
            let mut envs = vec![make_rendering(env, preset, size, 0)?];
            let nspg_fps = time_frames(&mut envs, seconds, 3)?;
            let python_fps = if with_python { python_fps(env, preset, size, seconds) } else { None };
            rows.push(RenderBenchRow { case: env.to_string(), preset: preset.into(), size, nspg_fps, python_fps });
        }
    }
    let ids = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"];
    for preset in ["fast", "reference"] {
        let mut envs = Vec::new();
        for (i, id) in ids.iter().cycle().take(8).enumerate() {
            envs.push(make_rendering(id, preset, 64, i as u64)?);
        }
        let nspg_fps = time_frames(&mut envs, seconds, 8)?;
        rows.push(RenderBenchRow { case: "8 envs (4 models ×2)".into(), preset: preset.into(), size: 64, nspg_fps, python_fps: None });
    }
    Ok(rows)
}

/// Formats the rows as a Markdown table.
pub fn render_table(rows: &[RenderBenchRow]) -> String {
    let mut s = String::from(
        "| case | preset | size | nspg frames/s | Python mujoco.Renderer frames/s | nspg / Python |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (p, ratio) = match r.python_fps {
            Some(p) => (format!("{p:.1}"), format!("{:.2}×", r.nspg_fps / p)),
            None => ("n/a".into(), "n/a".into()),
        };
        s += &format!("| {} | {} | {}×{} | {:.1} | {} | {} |\n", r.case, r.preset, r.size, r.size, r.nspg_fps, p, ratio);
    }
    s
}
