//! Env steps/s of the native vector env from Rust (no Python) at N = 2, 8, 32: one thread, two
//! threads with each schedule, and two free threads that step half the envs each with no hand-off
//! at all (the ceiling), interleaved over `REPS` rounds so that the machine's swings hit every
//! variant alike; medians, and the median of each round's ratio to one thread:
//! `cargo run --release -p nspg-envs --example vector_probe -- HalfCheetah-v5 [steps]`.
use nspg_envs::stats::median;
use nspg_envs::{Env, Schedule, VectorEnv};

const REPS: usize = 7;

fn make(id: &str, n: usize) -> Result<Vec<Box<dyn Env>>, Box<dyn std::error::Error>> {
    Ok((0..n).map(|_| nspg_envs::make(id, &serde_json::Value::Null)).collect::<Result<Vec<_>, _>>()?)
}

fn actions(n: usize, act_dim: usize, batches: usize) -> Vec<Vec<f64>> {
    let mut rng = nspg_envs::Rng::seed_from_u64(0);
    (0..batches).map(|_| (0..n * act_dim).map(|_| rng.uniform(-1.0, 1.0)).collect()).collect()
}

/// Env steps/s of one pass of `acts` through `v`.
fn vector_pass(v: &mut VectorEnv, obs: &mut [f64], acts: &[Vec<f64>]) -> Result<f64, Box<dyn std::error::Error>> {
    let t0 = std::time::Instant::now();
    for a in acts {
        v.step(a, obs)?;
    }
    Ok((acts.len() * v.num_envs()) as f64 / t0.elapsed().as_secs_f64())
}

/// Env steps/s of two threads stepping their halves of `halves` through `acts` independently.
fn free_pass(halves: &mut [Vec<Box<dyn Env>>; 2], acts: &[Vec<f64>], act_dim: usize) -> f64 {
    let n: usize = halves.iter().map(Vec::len).sum();
    let t0 = std::time::Instant::now();
    std::thread::scope(|s| {
        let mut offset = 0;
        for half in halves.iter_mut() {
            let start = offset;
            offset += half.len();
            s.spawn(move || {
                for a in acts {
                    for (k, env) in half.iter_mut().enumerate() {
                        let i = start + k;
                        let step = env.step(&a[i * act_dim..(i + 1) * act_dim]).expect("step");
                        if step.terminated || step.truncated {
                            env.reset(None, &Default::default()).expect("reset");
                        }
                    }
                }
            });
        }
    });
    (acts.len() * n) as f64 / t0.elapsed().as_secs_f64()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let id = std::env::args().nth(1).unwrap_or_else(|| "HalfCheetah-v5".into());
    let steps: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(8_000);
    println!("| env | N | 1 thread | 2 threads, static | 2 threads, dynamic | 2 free threads | static / 1 | dynamic / 1 | free / 1 |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for n in [2usize, 8, 32] {
        let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
        let mut vs = Vec::new();
        for (threads, schedule) in [(1, Schedule::Static), (2, Schedule::Static), (2, Schedule::Dynamic)] {
            let mut v = VectorEnv::with_schedule(make(&id, n)?, threads, schedule)?;
            let mut obs = vec![0.0; n * v.obs_dim()];
            v.reset(&seeds, &mut obs)?;
            vs.push((v, obs));
        }
        let act_dim = vs[0].0.act_dim();
        let acts = actions(n, act_dim, (steps / n).max(1));
        let mut all = make(&id, n)?;
        for (i, e) in all.iter_mut().enumerate() {
            e.reset(Some(i as u64), &Default::default())?;
        }
        let second = all.split_off(n / 2);
        let mut halves = [all, second];
        let mut rates = vec![Vec::new(); 4];
        for _ in 0..REPS {
            for (k, (v, obs)) in vs.iter_mut().enumerate() {
                rates[k].push(vector_pass(v, obs, &acts)?);
            }
            rates[3].push(free_pass(&mut halves, &acts, act_dim));
        }
        let ratio = |k: usize| median(&rates[k].iter().zip(&rates[0]).map(|(a, b)| a / b).collect::<Vec<_>>());
        let med: Vec<f64> = rates.iter().map(|r| median(r)).collect();
        println!(
            "| {id} | {n} | {:.0} | {:.0} | {:.0} | {:.0} | {:.2}× | {:.2}× | {:.2}× |",
            med[0],
            med[1],
            med[2],
            med[3],
            ratio(1),
            ratio(2),
            ratio(3)
        );
    }
    Ok(())
}
