//! Env steps/s of the native vector env from Rust (no Python), 1 and 2 threads:
//! `cargo run --release -p nspg-envs --example vector_probe -- HalfCheetah-v5 8`.
fn rate(id: &str, n: usize, threads: usize, batches: usize) -> Result<f64, Box<dyn std::error::Error>> {
    let envs = (0..n).map(|_| nspg_envs::make(id, &serde_json::Value::Null)).collect::<Result<Vec<_>, _>>()?;
    let mut v = nspg_envs::VectorEnv::new(envs, threads)?;
    let mut obs = vec![0.0; n * v.obs_dim()];
    let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
    v.reset(&seeds, &mut obs)?;
    let mut rng = nspg_envs::Rng::seed_from_u64(0);
    let actions: Vec<Vec<f64>> = (0..batches).map(|_| (0..n * v.act_dim()).map(|_| rng.uniform(-1.0, 1.0)).collect()).collect();
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t0 = std::time::Instant::now();
        for a in &actions {
            v.step(a, &mut obs)?;
        }
        best = best.max((batches * n) as f64 / t0.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let id = std::env::args().nth(1).unwrap_or_else(|| "HalfCheetah-v5".into());
    for n in [2usize, 8, 32] {
        let batches = 16_000 / n;
        let (one, two) = (rate(&id, n, 1, batches)?, rate(&id, n, 2, batches)?);
        println!("{id} N={n}: 1 thread {one:.0}, 2 threads {two:.0} env-steps/s ({:.2}x)", two / one);
    }
    Ok(())
}
