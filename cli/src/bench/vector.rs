//! `nspg bench vector`: env steps/s of the native vector env from Rust (no Python) at N = 2, 8,
//! 32: one thread, two threads with each schedule, and two free threads that step half the envs
//! each with no hand-off at all (the ceiling two threads of this machine give), interleaved over
//! rounds so that the machine's swings hit every variant alike; medians, and the median of each
//! round's ratio to one thread. Each round measures the machine as it is, then the same beside a
//! `nice -n 19` busy loop that the benchmark starts for the measurement and stops after it (a
//! training run never has the machine to itself: the learner, a loader, a build share it).

use nspg_envs::stats::median;
use nspg_envs::{Env, ResetOptions, Schedule, VectorEnv};
use serde::Serialize;

use crate::table::Table;

/// One N of `nspg bench vector`.
#[derive(Debug, Clone, Serialize)]
pub struct VectorBenchRow {
    /// The env id.
    pub env: String,
    /// Sub-envs.
    pub num_envs: usize,
    /// `as is` (the machine as it is) or `busy` (beside the benchmark's own busy process).
    pub load: String,
    /// Median env steps/s: 1 thread, 2 threads static, 2 threads dynamic, 2 free threads.
    pub steps_per_s: [f64; 4],
    /// The median over the rounds of each variant's ratio to one thread (the first is 1).
    pub ratio_to_one: [f64; 4],
    /// The median over the rounds of the dynamic schedule's ratio to the two free threads.
    pub dynamic_to_free: f64,
}

/// A `nice -n 19` busy loop, stopped (killed and reaped) when dropped.
struct Busy(std::process::Child);

impl Busy {
    fn start() -> anyhow::Result<Self> {
        let child = std::process::Command::new("nice")
            .args(["-n", "19", "sh", "-c", "while :; do :; done"])
            .stdin(std::process::Stdio::null())
            .spawn()
            .map_err(|e| anyhow::anyhow!("starting the busy process (nice -n 19 sh): {e}"))?;
        // Let it reach its loop before the clock starts.
        std::thread::sleep(std::time::Duration::from_millis(50));
        Ok(Self(child))
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn make(id: &str, kwargs: &serde_json::Value, n: usize) -> anyhow::Result<Vec<Box<dyn Env>>> {
    Ok((0..n).map(|_| nspg_envs::make(id, kwargs)).collect::<Result<Vec<_>, _>>()?)
}

/// Env steps/s of one pass of `acts` through `v`.
fn vector_pass(v: &mut VectorEnv, obs: &mut [f64], acts: &[Vec<f64>]) -> anyhow::Result<f64> {
    let t0 = std::time::Instant::now();
    for a in acts {
        v.step(a, obs)?;
    }
    Ok((acts.len() * v.num_envs()) as f64 / t0.elapsed().as_secs_f64())
}

/// Env steps/s of two threads stepping their halves of the envs through `acts` independently.
fn free_pass(halves: &mut [Vec<Box<dyn Env>>; 2], acts: &[Vec<f64>], act_dim: usize) -> anyhow::Result<f64> {
    let n: usize = halves.iter().map(Vec::len).sum();
    let t0 = std::time::Instant::now();
    std::thread::scope(|s| -> anyhow::Result<()> {
        let mut offset = 0;
        let mut workers = Vec::new();
        for half in halves.iter_mut() {
            let start = offset;
            offset += half.len();
            workers.push(s.spawn(move || -> nspg_envs::Result<()> {
                for a in acts {
                    for (k, env) in half.iter_mut().enumerate() {
                        let i = start + k;
                        let step = env.step(&a[i * act_dim..(i + 1) * act_dim])?;
                        if step.terminated || step.truncated {
                            env.reset(None, &ResetOptions::default())?;
                        }
                    }
                }
                Ok(())
            }));
        }
        for w in workers {
            w.join().map_err(|_| anyhow::anyhow!("a free thread panicked"))??;
        }
        Ok(())
    })?;
    Ok((acts.len() * n) as f64 / t0.elapsed().as_secs_f64())
}

/// Runs the benchmark on `id` (made with `kwargs`) for each N in `sizes` (each at least 2) with
/// about `steps` env steps per measurement and `rounds` rounds, beside the busy process too when `busy` (its rows follow the
/// machine-as-is rows of each N). Pixel envs get the same variants: `static` is their default
/// (fixed chunks), `dynamic` claims them from the counter (a render context per env per thread).
pub fn bench_vector(
    id: &str,
    kwargs: &serde_json::Value,
    sizes: &[usize],
    steps: usize,
    rounds: usize,
    busy: bool,
) -> anyhow::Result<Vec<VectorBenchRow>> {
    anyhow::ensure!(steps >= 64 && rounds >= 1, "--steps {steps} --rounds {rounds}: use at least 64 steps and 1 round");
    anyhow::ensure!(
        !sizes.is_empty() && sizes.iter().all(|&n| n >= 2),
        "--num-envs {sizes:?}: every N must be at least 2 (two threads share it)"
    );
    let mut rows = Vec::new();
    for &n in sizes {
        let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
        let mut vs = Vec::new();
        for (threads, schedule) in [(1, Schedule::Static), (2, Schedule::Static), (2, Schedule::Dynamic)] {
            let mut v = VectorEnv::with_schedule(make(id, kwargs, n)?, threads, schedule)?;
            let mut obs = vec![0.0; n * v.obs_dim()];
            v.reset(&seeds, &mut obs)?;
            vs.push((v, obs));
        }
        let act_dim = vs[0].0.act_dim();
        let mut rng = nspg_envs::Rng::seed_from_u64(0);
        let acts: Vec<Vec<f64>> = (0..(steps / n).max(1)).map(|_| (0..n * act_dim).map(|_| rng.uniform(-1.0, 1.0)).collect()).collect();
        let mut all = make(id, kwargs, n)?;
        for (i, e) in all.iter_mut().enumerate() {
            e.reset(Some(i as u64), &ResetOptions::default())?;
        }
        let second = all.split_off(n / 2);
        let mut halves = [all, second];
        let loads: &[&str] = if busy { &["as is", "busy"] } else { &["as is"] };
        // rates[load][variant][round]
        let mut rates = vec![vec![Vec::new(); 4]; loads.len()];
        for _ in 0..rounds {
            for (l, load) in loads.iter().enumerate() {
                let _busy = if *load == "busy" { Some(Busy::start()?) } else { None };
                for (k, (v, obs)) in vs.iter_mut().enumerate() {
                    rates[l][k].push(vector_pass(v, obs, &acts)?);
                }
                rates[l][3].push(free_pass(&mut halves, &acts, act_dim)?);
            }
        }
        for (load, r) in loads.iter().zip(&rates) {
            let ratio = |k: usize, to: usize| median(&r[k].iter().zip(&r[to]).map(|(a, b)| a / b).collect::<Vec<_>>());
            rows.push(VectorBenchRow {
                env: id.to_string(),
                num_envs: n,
                load: (*load).to_string(),
                steps_per_s: [median(&r[0]), median(&r[1]), median(&r[2]), median(&r[3])],
                ratio_to_one: [1.0, ratio(1, 0), ratio(2, 0), ratio(3, 0)],
                dynamic_to_free: ratio(2, 3),
            });
        }
    }
    Ok(rows)
}

/// The rows as a Markdown table.
pub fn vector_table(rows: &[VectorBenchRow]) -> String {
    let mut t = Table::new([
        "env",
        "N",
        "load",
        "1 thread",
        "2 threads, static",
        "2 threads, dynamic",
        "2 free threads",
        "static / 1",
        "dynamic / 1",
        "free / 1",
        "dynamic / free",
    ]);
    for r in rows {
        let s = r.steps_per_s.map(|x| format!("{x:.0}"));
        let q = r.ratio_to_one.map(|x| format!("{x:.2}×"));
        t.row([
            r.env.clone(),
            r.num_envs.to_string(),
            r.load.clone(),
            s[0].clone(),
            s[1].clone(),
            s[2].clone(),
            s[3].clone(),
            q[1].clone(),
            q[2].clone(),
            q[3].clone(),
            format!("{:.2}", r.dynamic_to_free),
        ]);
    }
    t.markdown()
}
