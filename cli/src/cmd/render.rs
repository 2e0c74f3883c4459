//! `nspg render`: an episode as a GIF or a PNG sequence.

use std::path::{Path, PathBuf};

use anyhow::Context;
use nspg_envs::{Image, ResetOptions, Rng, make};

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
    /// Candidates per state of a nsac or dac policy's argmax-Q action choice (default: the run's
    /// `agent.eval_candidates`; 1 acts with one sample of the actor).
    #[arg(long, requires = "policy", value_parser = clap::value_parser!(i64).range(1..=nspg_agents::checkpoint::MAX_EVAL_CANDIDATES))]
    pub candidates: Option<i64>,
    /// An .npz with qpos and qvel to start from instead of the seeded reset noise, or a full
    /// state as `nspg rollout --init-state` reads it (the Adroit pen's `desired_orien`, OGBench's
    /// task keys).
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
    let policy =
        args.policy.as_deref().map(|p| nspg_agents::checkpoint::load_any_with_candidates(p, stochastic, args.candidates)).transpose()?;
    let mut env = make(&args.env, &args.kwargs)?;
    let (mut obs, _) = env.reset(Some(args.seed), options)?;
    if let Some(path) = &args.init_state {
        match crate::cmd::rollout::read_init_state(path)? {
            nspg_envs::InitState::QposQvel(s) => env.set_state(&s)?,
            nspg_envs::InitState::Full(entries) => env.set_full_state(&entries)?,
        }
        obs = env.observation();
    }
    if let (Some(agent), Some(path)) = (&policy, &args.policy) {
        nspg_agents::eval::policy::check_dims(agent.as_ref(), path, &args.env, env.observation_space().size(), env.action_space().size())?;
    }
    let mut rng = Rng::seed_from_u64(args.seed ^ 0x0005_eed0_fac7);
    let mut frames = vec![env.render()?];
    let mut input = nspg_agents::eval::policy::PolicyInput::default();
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
        let delay = (100.0 / fps.max(0.01)).round().clamp(2.0, 65535.0) as u16;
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
    if let Some(f) = args.fps {
        // A GIF's frame delay is whole hundredths of a second, and viewers treat under 2 as 10.
        anyhow::ensure!(
            f.is_finite() && (0.01..=50.0).contains(&f),
            "--fps {f}: must be in 0.01..=50 (a GIF's shortest frame delay is 0.02 s)"
        );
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
