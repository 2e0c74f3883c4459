//! Times one visual manipulation env's reset and steps (a development probe):
//! `cargo run --release -p nspg-envs --example visual_probe -- visual-cube-single-v0 fast`.
fn main() {
    let id = std::env::args().nth(1).unwrap_or_else(|| "visual-cube-single-v0".into());
    let q = std::env::args().nth(2).unwrap_or_else(|| "reference".into());
    let mut e = match nspg_envs::make(&id, &serde_json::json!({"render_quality": q})) {
        Ok(e) => e,
        Err(err) => return eprintln!("{err}"),
    };
    let t0 = std::time::Instant::now();
    match e.reset(Some(0), &nspg_envs::ResetOptions::default()) {
        Ok((obs, _)) => println!("reset {:?}, observation of {} entries", t0.elapsed(), obs.len()),
        Err(err) => return eprintln!("{err}"),
    }
    let t0 = std::time::Instant::now();
    for _ in 0..10 {
        if let Err(err) = e.step(&[0.1; 5]) {
            return eprintln!("{err}");
        }
    }
    println!("10 steps {:?}", t0.elapsed());
}
