//! Rendering memory test, alone in its own test binary: RSS is per process, so other tests
//! running in parallel threads would show up as growth.

use nspg_envs::{Env, Image, ResetOptions, make};
use serde_json::json;

fn env(id: &str, kw: serde_json::Value) -> Box<dyn Env> {
    let mut e = make(id, &kw).expect("make");
    e.reset(Some(0), &ResetOptions::default()).expect("reset");
    e
}

/// Standard deviation of all bytes.
fn spread(img: &Image) -> f64 {
    let n = img.rgb.len() as f64;
    let mean = img.rgb.iter().map(|&b| f64::from(b)).sum::<f64>() / n;
    (img.rgb.iter().map(|&b| (f64::from(b) - mean).powi(2)).sum::<f64>() / n).sqrt()
}

fn rss_bytes() -> usize {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("statm");
    let pages: usize = statm.split_whitespace().nth(1).and_then(|s| s.parse().ok()).expect("rss");
    pages * 4096
}

#[test]
fn create_render_drop_cycles_keep_memory_flat() {
    let kw = json!({"width": 64, "height": 64});
    let base = nspg_envs::render::live_renderers_on_this_thread();
    let cycle = || {
        let mut e = env("Ant-v5", kw.clone());
        let img = e.render().expect("render");
        assert!(spread(&img) > 5.0);
    };
    // Mesa and the allocator keep growing their caches for the first few dozen contexts (seen:
    // +20-25 MB over cycles 10-50, then flat at the same RSS for 160 more; on a loaded machine the
    // growth has reached past cycle 40), so warm up first and measure two windows after it. A
    // leak grows RSS in every window; caches that settle leave at least one window flat.
    for _ in 0..40 {
        cycle();
    }
    let mut growth = Vec::new();
    for _ in 0..2 {
        let before = rss_bytes();
        for _ in 0..40 {
            cycle();
        }
        growth.push(rss_bytes().saturating_sub(before) as f64 / 1e6);
    }

    assert_eq!(nspg_envs::render::live_renderers_on_this_thread(), base, "renderers were not freed");
    let least = growth.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(least < 20.0, "RSS grew {growth:.1?} MB over each of two windows of 40 create/render/drop cycles");
}
