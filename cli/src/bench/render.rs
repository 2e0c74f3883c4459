//! `nspg bench render`: frames/s at 64×64 and 256×256 for both render presets beside Python's
//! `mujoco.Renderer`, and 8 envs rendering round-robin in one process.

use std::time::Instant;

use nspg_envs::{Env, ResetOptions, make};
use serde::Serialize;

use crate::table::Table;

const PY_RENDER_SCRIPT: &str = include_str!("render_python.py");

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
    let mut t = Table::new(["case", "preset", "size", "nspg frames/s", "Python mujoco.Renderer frames/s", "nspg / Python"]);
    for r in rows {
        let (p, ratio) = match r.python_fps {
            Some(p) => (format!("{p:.1}"), format!("{:.2}×", r.nspg_fps / p)),
            None => ("n/a".into(), "n/a".into()),
        };
        t.row([r.case.clone(), r.preset.clone(), format!("{}×{}", r.size, r.size), format!("{:.1}", r.nspg_fps), p, ratio]);
    }
    t.markdown()
}
