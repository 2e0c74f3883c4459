//! Rendering tests on the machine's EGL (Mesa llvmpipe on CPU machines).

use nspg_envs::{make, Env, Image, ResetOptions};
use serde_json::json;

fn env(id: &str, kw: serde_json::Value) -> Box<dyn Env> {
    let mut e = make(id, &kw).expect("make");
    e.reset(Some(0), &ResetOptions::default()).expect("reset");
    e
}

/// Mean and standard deviation of all bytes.
fn stats(img: &Image) -> (f64, f64) {
    let n = img.rgb.len() as f64;
    let mean = img.rgb.iter().map(|&b| f64::from(b)).sum::<f64>() / n;
    let var = img.rgb.iter().map(|&b| (f64::from(b) - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// Pixels that differ from the background frame by more than `tol` on some channel.
fn mask(a: &Image, background: &Image, tol: u8) -> Vec<bool> {
    a.rgb.chunks(3).zip(background.rgb.chunks(3)).map(|(p, q)| p.iter().zip(q).any(|(x, y)| x.abs_diff(*y) > tol)).collect()
}

#[test]
fn renders_default_size_and_is_deterministic() {
    let mut e = env("Hopper-v5", json!({"render_mode": "rgb_array"}));
    let a = e.render().expect("render");
    assert_eq!((a.width, a.height, a.rgb.len()), (480, 480, 480 * 480 * 3));
    let b = e.render().expect("render");
    assert_eq!(a, b, "same state, same bytes");
    let (mean, sd) = stats(&a);
    assert!(mean > 10.0 && mean < 245.0 && sd > 10.0, "blank image? mean {mean} sd {sd}");
}
