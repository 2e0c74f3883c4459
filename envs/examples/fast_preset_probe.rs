//! The fast render preset against the reference one on the same states of a visual OGBench env:
//! ms per 64×64 frame of each, the mean / max absolute pixel difference, and the `fast` env's
//! steps/s (each step renders its pixel observation)
//! (`cargo run --release -p nspg-envs --example fast_preset_probe [ENV] [STEPS]`).

use nspg_envs::{ResetOptions, Rng, make};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let id = args.get(1).map_or("visual-cube-single-v0", String::as_str);
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
    let mut fast = make(id, &serde_json::json!({"render_quality": "fast"}))?;
    let mut reference = make(id, &serde_json::json!({"render_quality": "reference"}))?;
    fast.reset(Some(0), &ResetOptions::default())?;
    reference.reset(Some(0), &ResetOptions::default())?;
    let mut rng = Rng::seed_from_u64(1);
    let (mut t_fast, mut t_ref, mut t_step, mut sum, mut max, mut n) = (0.0, 0.0, 0.0, 0.0, 0u8, 0usize);
    for _ in 0..steps {
        let a = fast.action_space().sample(&mut rng);
        let t0 = std::time::Instant::now();
        let s = fast.step(&a)?;
        t_step += t0.elapsed().as_secs_f64();
        if s.terminated || s.truncated {
            fast.reset(None, &ResetOptions::default())?;
        }
        reference.set_full_state(&fast.full_state())?;
        let t0 = std::time::Instant::now();
        let f = fast.render()?;
        t_fast += t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let r = reference.render()?;
        t_ref += t0.elapsed().as_secs_f64();
        for (x, y) in f.rgb.iter().zip(&r.rgb) {
            let d = x.abs_diff(*y);
            sum += f64::from(d);
            max = max.max(d);
        }
        n += f.rgb.len();
    }
    println!(
        "{id}: fast {:.2} ms/frame, reference {:.2} ms/frame, |fast - reference| mean {:.2} max {max}, fast env {:.0} steps/s",
        1e3 * t_fast / steps as f64,
        1e3 * t_ref / steps as f64,
        sum / n as f64,
        steps as f64 / t_step
    );
    Ok(())
}
