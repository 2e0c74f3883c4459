//! `nspg bench update`: ms per update of NSAC and DAC (state and pixel agents), and of ReBRAC, IQL
//! and FQL with `--algo`, on the CPU (and
//! CUDA when libtorch sees a GPU), and DAC's CPU update beside the same update in PyTorch, timed
//! in interleaved rounds.

use std::time::Instant;

use nspg_envs::Rng;
use serde::Serialize;

use crate::table::Table;
use nspg_agents::algo::agent::Algo;

use nspg_envs::stats::median;

use super::interleaved;

/// One row of the update benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct UpdateBenchRow {
    /// "nsac N=4", "dac", ...
    pub name: String,
    /// Device used.
    pub device: String,
    /// Milliseconds per update (median of the timed updates).
    pub ms_per_update: f64,
    /// This row / DAC on the same device.
    pub ratio_to_dac: Option<f64>,
}

/// A warm agent and its batches, timed over and over (so that rounds interleaved with the
/// PyTorch reference time the same agent).
struct UpdateTimer {
    agent: Box<dyn nspg_agents::algo::Agent>,
    batch: Box<dyn FnMut() -> nspg_agents::algo::agent::Batch>,
    warm: bool,
}

impl UpdateTimer {
    /// The state agent (obs 17, action 6) on 4096 random non-terminal transitions, batch 256.
    fn state(cfg: nspg_agents::algo::agent::AgentConfig, device: tch::Device) -> anyhow::Result<Self> {
        use nspg_agents::data::{DeviceData, EpochSampler, bandit};
        let (obs_dim, act_dim, n) = (17usize, 6usize, 4096usize);
        let mut rng = Rng::seed_from_u64(1);
        let acts: Vec<f32> = (0..n * act_dim).map(|_| rng.uniform(-0.99, 0.99) as f32).collect();
        let rewards: Vec<f32> = (0..n).map(|_| rng.uniform(0.0, 1.0) as f32).collect();
        let mut data = bandit(obs_dim, act_dim, acts, rewards);
        data.observations.iter_mut().chain(data.next_observations.iter_mut()).for_each(|x| *x = rng.standard_normal() as f32);
        data.terminals.iter_mut().for_each(|t| *t = false);
        let dev = DeviceData::new(&data, device);
        let mut sampler = EpochSampler::new(n, 0);
        let agent = nspg_agents::algo::build(cfg, &[obs_dim as i64], act_dim as i64, device, 0)?;
        Ok(Self { agent, batch: Box::new(move || dev.batch(&sampler.next_batch(256))), warm: false })
    }

    /// The pixel agent (`impala_small` per network, 64×64×9 uint8 frames: a 3-frame stack),
    /// batch `batch`, on random frames.
    fn visual(cfg: nspg_agents::algo::agent::AgentConfig, device: tch::Device, batch: i64) -> anyhow::Result<Self> {
        use nspg_agents::nn::encoder::EncoderKind;
        let cfg = nspg_agents::algo::agent::AgentConfig { encoder: EncoderKind::ImpalaSmall, ..cfg };
        let agent = nspg_agents::algo::build(cfg, &[64, 64, 9], 5, device, 0)?;
        tch::manual_seed(1);
        let f = (tch::Kind::Float, device);
        let frames = move |n: i64| tch::Tensor::randint(256, [n, 64, 64, 9], (tch::Kind::Uint8, device));
        let make = move || nspg_agents::algo::agent::Batch {
            obs: frames(batch),
            actions: tch::Tensor::rand([batch, 5], f) * 1.98 - 0.99,
            rewards: tch::Tensor::rand([batch], f) - 1.0,
            next_obs: frames(batch),
            masks: tch::Tensor::ones([batch], f),
            next_actions: None,
        };
        Ok(Self { agent, batch: Box::new(make), warm: false })
    }

    /// Median ms of `iters` updates, after `warmup` updates the first time. Warm-up updates report
    /// their metrics (checked finite); timed ones run as training runs them between logging steps,
    /// then one scalar read synchronises the device for the clock.
    fn time(&mut self, warmup: usize, iters: usize) -> anyhow::Result<f64> {
        let warmup = if self.warm { 0 } else { warmup };
        self.warm = true;
        let mut times = Vec::with_capacity(iters);
        for i in 0..warmup + iters {
            let b = (self.batch)();
            let t0 = Instant::now();
            let m = self.agent.update_reporting(&b, i < warmup)?;
            if let tch::Device::Cuda(i) = b.actions.device() {
                tch::Cuda::synchronize(i as i64);
            }
            let dt = t0.elapsed().as_secs_f64() * 1e3;
            anyhow::ensure!(m.values().all(|v| v.is_finite()), "non-finite metrics in the benchmark");
            if i >= warmup {
                times.push(dt);
            }
        }
        Ok(median(&times))
    }
}

/// Sets libtorch's CPU threads (when `threads > 0`) and lists the devices to time: the CPU, and
/// CUDA when libtorch sees a GPU.
fn bench_devices(threads: i32) -> Vec<tch::Device> {
    if threads > 0 {
        tch::set_num_threads(threads);
    }
    let mut devices = vec![tch::Device::Cpu];
    if tch::Cuda::is_available() {
        devices.push(tch::Device::Cuda(0));
    }
    devices
}

/// DAC's CPU update beside the same update in PyTorch, timed in interleaved rounds (ours, then
/// PyTorch's subprocess, each round), so that this shared machine's swings hit both alike.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceComparison {
    /// Median over the rounds of nspg's median ms per update.
    pub ours_ms: f64,
    /// Median over the rounds of PyTorch's median ms per update.
    pub torch_ms: f64,
    /// PyTorch ms / nspg ms in each round.
    pub round_speedups: Vec<f64>,
    /// The median of `round_speedups` (> 1: nspg is faster).
    pub speedup: f64,
}

/// The rows of `nspg bench update` and, when asked, the PyTorch comparison.
#[derive(Debug, Clone, Serialize)]
pub struct UpdateBench {
    /// ms per update of each variant (each timed once, after the rounds).
    pub rows: Vec<UpdateBenchRow>,
    /// DAC against PyTorch on the CPU (`None` when skipped; `Err` text when the reference could not run).
    pub reference: Option<Result<ReferenceComparison, String>>,
}

/// Times DAC's CPU update against `reference` (one PyTorch run of `iters` updates per round) in
/// `rounds` interleaved rounds.
fn compare_with_reference(
    timer: &mut UpdateTimer,
    iters: usize,
    rounds: usize,
    reference: impl Fn() -> anyhow::Result<f64>,
) -> anyhow::Result<Result<ReferenceComparison, String>> {
    // Times: the reference's ms over ours is the speed-up.
    Ok(interleaved(rounds, || timer.time(3, iters), reference)?.map(|r| ReferenceComparison {
        ours_ms: r.ours,
        torch_ms: r.reference,
        speedup: r.ratio,
        round_speedups: r.ratios,
    }))
}

/// ms per update of the pixel agents (NSAC N = 4 and DAC, `impala_small`, the paper's MLPs, and
/// the baselines `algos` with their reference networks) at batch `batch`, on the CPU (and CUDA when libtorch sees a GPU); with `rounds > 0`, DAC's CPU
/// update against PyTorch's in that many interleaved rounds first.
pub fn bench_update_visual(batch: i64, iters: usize, threads: i32, rounds: usize, algos: &[Algo]) -> anyhow::Result<UpdateBench> {
    use nspg_agents::algo::agent::AgentConfig;
    let devices = bench_devices(threads);
    let mut rows = Vec::new();
    let mut reference = None;
    for device in devices {
        let mut dac_timer = UpdateTimer::visual(AgentConfig { algo: Algo::Dac, ..AgentConfig::default() }, device, batch)?;
        if device == tch::Device::Cpu && rounds > 0 {
            let r = compare_with_reference(&mut dac_timer, iters, rounds, || torch_dac_visual_reference(iters, threads, batch))?;
            reference = Some(r);
        }
        let dac = dac_timer.time(1, iters)?;
        rows.push(UpdateBenchRow { name: "visual dac".into(), device: format!("{device:?}"), ms_per_update: dac, ratio_to_dac: Some(1.0) });
        let ms = UpdateTimer::visual(AgentConfig { algo: Algo::Nsac, ..AgentConfig::default() }, device, batch)?.time(1, iters)?;
        rows.push(UpdateBenchRow {
            name: "visual nsac N=4".into(),
            device: format!("{device:?}"),
            ms_per_update: ms,
            ratio_to_dac: Some(ms / dac),
        });
        for &algo in algos {
            let ms = UpdateTimer::visual(AgentConfig { algo, ..AgentConfig::default() }, device, batch)?.time(1, iters)?;
            rows.push(UpdateBenchRow {
                name: format!("visual {}", algo.name()),
                device: format!("{device:?}"),
                ms_per_update: ms,
                ratio_to_dac: Some(ms / dac),
            });
        }
    }
    Ok(UpdateBench { rows, reference })
}

/// ms per update for NSAC with N ∈ `ns` and for DAC, with the paper's networks and batch 256, and
/// for the baselines `algos` (their reference networks, 4×512), on
/// the CPU (and CUDA when libtorch sees a GPU); with `rounds > 0`, DAC's CPU update against
/// PyTorch's in that many interleaved rounds first.
pub fn bench_update(ns: &[i64], iters: usize, threads: i32, rounds: usize, algos: &[Algo]) -> anyhow::Result<UpdateBench> {
    use nspg_agents::algo::agent::AgentConfig;
    let devices = bench_devices(threads);
    let mut rows = Vec::new();
    let mut reference = None;
    for device in devices {
        let mut dac_timer = UpdateTimer::state(AgentConfig { algo: Algo::Dac, ..AgentConfig::default() }, device)?;
        if device == tch::Device::Cpu && rounds > 0 {
            reference = Some(compare_with_reference(&mut dac_timer, iters, rounds, || torch_dac_reference(iters, threads))?);
        }
        let dac = dac_timer.time(3, iters)?;
        rows.push(UpdateBenchRow { name: "dac".into(), device: format!("{device:?}"), ms_per_update: dac, ratio_to_dac: Some(1.0) });
        for &n in ns {
            let mut cfg = AgentConfig { algo: Algo::Nsac, ..AgentConfig::default() };
            cfg.nsac.mc_samples = n;
            let ms = UpdateTimer::state(cfg, device)?.time(3, iters)?;
            rows.push(UpdateBenchRow {
                name: format!("nsac N={n}"),
                device: format!("{device:?}"),
                ms_per_update: ms,
                ratio_to_dac: Some(ms / dac),
            });
        }
        for &algo in algos {
            let ms = UpdateTimer::state(AgentConfig { algo, ..AgentConfig::default() }, device)?.time(3, iters)?;
            rows.push(UpdateBenchRow {
                name: algo.name().to_string(),
                device: format!("{device:?}"),
                ms_per_update: ms,
                ratio_to_dac: Some(ms / dac),
            });
        }
    }
    Ok(UpdateBench { rows, reference })
}

/// Formats the update rows as a Markdown table.
pub fn update_table(rows: &[UpdateBenchRow]) -> String {
    let mut t = Table::new(["update", "device", "ms/update", "/ DAC"]);
    for r in rows {
        let ratio = r.ratio_to_dac.map(|x| format!("{x:.2}")).unwrap_or_else(|| "n/a".into());
        t.row([r.name.clone(), r.device.clone(), format!("{:.2}", r.ms_per_update), ratio]);
    }
    t.markdown()
}

/// The same DAC update written in PyTorch (`cli/src/bench/torch_dac.py`), timed in a Python
/// subprocess of the project's interpreter; needs `torch` importable there.
pub fn torch_dac_reference(iters: usize, threads: i32) -> anyhow::Result<f64> {
    const SCRIPT: &str = include_str!("torch_dac.py");
    crate::python::run_json_script(SCRIPT, &[iters.to_string(), threads.to_string()], &[], "ms_per_update")
}

/// The visual DAC update (an `impala_small` per network, 64×64×9 uint8 frames, batch `batch`)
/// in PyTorch, timed like [`torch_dac_reference`].
pub fn torch_dac_visual_reference(iters: usize, threads: i32, batch: i64) -> anyhow::Result<f64> {
    const SCRIPT: &str = include_str!("torch_dac.py");
    crate::python::run_json_script(
        SCRIPT,
        &[iters.to_string(), threads.to_string(), "visual".into(), batch.to_string()],
        &[],
        "ms_per_update",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nspg_agents::algo::agent::{AgentConfig, Algo};

    #[test]
    fn reference_rounds_interleave_and_take_the_median_ratio() {
        let cfg = AgentConfig { algo: Algo::Dac, hidden_dims: vec![16], num_critics: 2, num_target_samples: 2, ..AgentConfig::default() };
        let mut timer = UpdateTimer::state(cfg, tch::Device::Cpu).expect("timer");
        let calls = std::cell::Cell::new(0);
        let r = compare_with_reference(&mut timer, 2, 3, || {
            calls.set(calls.get() + 1);
            Ok(1000.0)
        })
        .expect("rounds")
        .expect("reference ran");
        // One reference run per round; 3 warm-up updates once, then 2 timed updates per round.
        assert_eq!(calls.get(), 3);
        assert_eq!(timer.agent.steps_done(), 3 + 3 * 2);
        assert_eq!(r.round_speedups.len(), 3);
        let sorted = r.round_speedups.clone();
        assert_eq!(r.speedup, median(&sorted));
        assert!(r.speedup > 1.0 && r.ours_ms < 1000.0 && r.torch_ms == 1000.0, "{r:?}");
        // A reference that cannot run is reported, not an error of the benchmark.
        let e = compare_with_reference(&mut timer, 1, 2, || anyhow::bail!("no module named torch")).expect("rounds");
        assert!(e.expect_err("reference failed").contains("no module named torch"));
        assert!(median(&[]).is_nan());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
    }
}
