//! `nspg bench`: single-env steps/s beside the raw MuJoCo bound and beside Gymnasium (`envs`),
//! ms per update beside PyTorch (`update`), dataset generation (`dataset`) and render frames/s
//! (`render`), each measured beside its reference in the same run and printed as ratios.

use std::time::Instant;

use nspg_envs::locomotion::{Version, walker2d::Walker2dConfig};
use nspg_envs::locomotion::{ant::AntConfig, half_cheetah::HalfCheetahConfig, hopper::HopperConfig};
use nspg_envs::mujoco_env::{MujocoEnv, Task};
use nspg_envs::{Env, EnvSpec, ResetOptions, Rng, State, registration};
use serde::Serialize;

/// The Gymnasium reference measurement script (run with the project's Python).
const GYM_SCRIPT: &str = include_str!("../../benches/gym_envs.py");

/// One row of the env benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct EnvBenchRow {
    /// The env id.
    pub env: String,
    /// nspg env steps per second (best of the repeats).
    pub nspg_steps_per_s: f64,
    /// Raw bound: the same states and actions through `mj_step` × frame_skip only.
    pub raw_steps_per_s: f64,
    /// Gymnasium 1.4.0's env steps per second, if the reference could be run.
    pub gymnasium_steps_per_s: Option<f64>,
}

impl EnvBenchRow {
    /// Our overhead over the raw bound, in percent.
    pub fn overhead_percent(&self) -> f64 {
        100.0 * (self.raw_steps_per_s / self.nspg_steps_per_s - 1.0)
    }

    /// nspg / Gymnasium.
    pub fn speedup_vs_gymnasium(&self) -> Option<f64> {
        self.gymnasium_steps_per_s.map(|g| self.nspg_steps_per_s / g)
    }
}

/// Episode boundaries and actions of one timed run, replayed for the raw bound.
struct Recording {
    resets: Vec<(usize, State)>,
    actions: Vec<Vec<f64>>,
}

fn time_ours<T: Task>(env: &mut MujocoEnv<T>, steps: usize) -> anyhow::Result<(f64, Recording)> {
    let mut rng = Rng::seed_from_u64(0);
    let space = env.action_space().clone();
    let mut rec = Recording { resets: Vec::new(), actions: Vec::with_capacity(steps) };
    env.reset(Some(0), &ResetOptions::default())?;
    rec.resets.push((0, env.state()));
    let mut actions = Vec::with_capacity(steps);
    for _ in 0..steps {
        actions.push(space.sample(&mut rng));
    }
    let t0 = Instant::now();
    let mut reset_at = Vec::new();
    for (i, a) in actions.iter().enumerate() {
        let s = env.step(a)?;
        if s.terminated || s.truncated {
            env.reset(None, &ResetOptions::default())?;
            reset_at.push(i + 1);
        }
    }
    let rate = steps as f64 / t0.elapsed().as_secs_f64();
    // Re-run the same episode boundaries to record their reset states (outside the timing).
    env.reset(Some(0), &ResetOptions::default())?;
    for (i, a) in actions.iter().enumerate() {
        let s = env.step(a)?;
        if s.terminated || s.truncated {
            env.reset(None, &ResetOptions::default())?;
            rec.resets.push((i + 1, env.state()));
        }
    }
    debug_assert_eq!(rec.resets.len(), reset_at.len() + 1);
    rec.actions = actions;
    Ok((rate, rec))
}

fn time_raw<T: Task>(env: &mut MujocoEnv<T>, rec: &Recording, frame_skip: usize) -> anyhow::Result<f64> {
    // A separate physics instance of the same model, driven directly.
    let mut physics = nspg_envs::Physics::new(env.physics().model().clone())?;
    let mut next_reset = 0;
    let t0 = Instant::now();
    for (i, a) in rec.actions.iter().enumerate() {
        if let Some((at, state)) = rec.resets.get(next_reset)
            && *at == i
        {
            physics.reset();
            physics.set_qpos_qvel(&state.qpos, &state.qvel)?;
            next_reset += 1;
        }
        physics.data_mut().ctrl_mut().copy_from_slice(a);
        physics.raw_steps(frame_skip);
    }
    Ok(rec.actions.len() as f64 / t0.elapsed().as_secs_f64())
}

fn bench_typed<T: Task>(mut env: MujocoEnv<T>, frame_skip: usize, steps: usize, repeats: usize) -> anyhow::Result<(f64, f64)> {
    let (mut ours, mut raw) = (0.0f64, 0.0f64);
    for _ in 0..repeats {
        let (rate, rec) = time_ours(&mut env, steps)?;
        ours = ours.max(rate);
        raw = raw.max(time_raw(&mut env, &rec, frame_skip)?);
    }
    Ok((ours, raw))
}

fn gymnasium_rate(id: &str, steps: usize, repeats: usize) -> Option<f64> {
    let args = [id.to_string(), steps.to_string(), repeats.to_string()];
    crate::python::run_json_script(GYM_SCRIPT, &args, &[], "steps_per_s")
        .map_err(|e| eprintln!("gymnasium reference for {id} failed: {e}"))
        .ok()
}

/// An OGBench manipulation env: nspg steps/s (random actions) beside the raw bound, the MuJoCo work
/// ogbench's semantics require on the same states (25 × `mj_step` + `mj_rnePostConstraint`, plus
/// the `mj_forward` puzzles do after each step), and ogbench's rate. The two are interleaved step
/// by step: before each step the env's data is copied (`mj_copyData`, untimed) into a second
/// physics of the same model, the env steps (timed), then the copy steps with the controls the env
/// applied (timed). Load on a shared machine hits both alike; resets are timed for neither.
fn bench_manipulation(id: &str, steps: usize, repeats: usize, with_reference: bool) -> anyhow::Result<EnvBenchRow> {
    let puzzle = id.contains("puzzle");
    let objects = nspg_envs::manipulation::scene::Objects::from_env_id(id).ok_or_else(|| anyhow::anyhow!("{id} is not an OGBench id"))?;
    let model = nspg_envs::manipulation::scene::compile(objects, nspg_envs::manipulation::scene::SceneOptions::for_obs(false))?;
    let mut raw = nspg_envs::Physics::new(model)?;
    let (ours, bound) = match nspg_envs::manipulation::make_manip(id, &serde_json::Value::Null)? {
        nspg_envs::manipulation::ManipEnv::Cube(mut e) => interleaved(&mut e, &mut raw, puzzle, steps, repeats)?,
        nspg_envs::manipulation::ManipEnv::Puzzle(mut e) => interleaved(&mut e, &mut raw, puzzle, steps, repeats)?,
    };
    let reference = if with_reference { gymnasium_rate(id, steps, repeats) } else { None };
    Ok(EnvBenchRow { env: id.to_string(), nspg_steps_per_s: ours, raw_steps_per_s: bound, gymnasium_steps_per_s: reference })
}

/// Steps/s of `env` and of the raw bound on the same states (see [`bench_manipulation`]), over
/// `repeats` runs of `steps` random actions.
fn interleaved<T: Task>(
    env: &mut MujocoEnv<T>,
    raw: &mut nspg_envs::Physics,
    puzzle: bool,
    steps: usize,
    repeats: usize,
) -> anyhow::Result<(f64, f64)> {
    let mut rng = Rng::seed_from_u64(0);
    let actions: Vec<Vec<f64>> = (0..steps).map(|_| env.action_space().sample(&mut rng)).collect();
    let (mut t_ours, mut t_raw) = (0.0f64, 0.0f64);
    for _ in 0..repeats.max(1) {
        env.reset(Some(0), &ResetOptions::default())?;
        for a in &actions {
            env.physics().data().copy_to(raw.data_mut()).map_err(|e| anyhow::anyhow!("copying the env's data: {e}"))?;
            let t0 = Instant::now();
            let s = env.step(a)?;
            t_ours += t0.elapsed().as_secs_f64();
            raw.data_mut().ctrl_mut().copy_from_slice(env.physics().data().ctrl());
            let t0 = Instant::now();
            raw.raw_steps(25);
            raw.data_mut().rne_post_constraint();
            if puzzle {
                raw.forward();
            }
            t_raw += t0.elapsed().as_secs_f64();
            if s.terminated || s.truncated {
                env.reset(None, &ResetOptions::default())?;
            }
        }
    }
    let n = (steps * repeats.max(1)) as f64;
    Ok((n / t_ours, n / t_raw))
}

/// The fewest steps per measurement `nspg bench envs` accepts.
pub const MIN_BENCH_STEPS: usize = 2000;

/// Benchmarks the v5 locomotion envs and the named OGBench ids (`ids` filters the locomotion
/// ones; empty = all four; OGBench ids run only when named).
pub fn bench_envs(ids: &[String], steps: usize, repeats: usize, with_gymnasium: bool) -> anyhow::Result<Vec<EnvBenchRow>> {
    let all = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"];
    let mut rows = Vec::new();
    for id in ids.iter().filter(|id| nspg_envs::manipulation::scene::Objects::from_env_id(id).is_some()) {
        rows.push(bench_manipulation(id, steps, repeats, with_gymnasium)?);
    }
    let wanted = |id: &str| ids.is_empty() || ids.iter().any(|x| x == id);
    if !ids.is_empty() && !ids.iter().any(|x| all.contains(&x.as_str())) {
        return Ok(rows);
    }
    for id in all.iter().filter(|id| wanted(id)) {
        let reg = registration(id)?;
        let spec = EnvSpec {
            id: id.to_string(),
            max_episode_steps: Some(reg.max_episode_steps),
            reward_threshold: reg.reward_threshold,
            ref_scores: None,
        };
        let (ours, raw) = match *id {
            "HalfCheetah-v5" => bench_typed(HalfCheetahConfig::new(Version::V5).build(spec)?, 5, steps, repeats)?,
            "Hopper-v5" => bench_typed(HopperConfig::new(Version::V5).build(spec)?, 4, steps, repeats)?,
            "Walker2d-v5" => bench_typed(Walker2dConfig::new(Version::V5).build(spec)?, 4, steps, repeats)?,
            _ => bench_typed(AntConfig::new(Version::V5).build(spec)?, 5, steps, repeats)?,
        };
        let gym = if with_gymnasium { gymnasium_rate(id, steps, repeats) } else { None };
        rows.push(EnvBenchRow { env: id.to_string(), nspg_steps_per_s: ours, raw_steps_per_s: raw, gymnasium_steps_per_s: gym });
    }
    Ok(rows)
}

/// Formats the rows as a Markdown table.
pub fn env_table(rows: &[EnvBenchRow]) -> String {
    let mut s = String::from(
        "| env | nspg steps/s | raw mj_step bound | overhead vs raw | reference steps/s (Gymnasium 1.4.0 / ogbench 1.2.2) | nspg / reference |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (g, ratio) = match (r.gymnasium_steps_per_s, r.speedup_vs_gymnasium()) {
            (Some(g), Some(x)) => (format!("{g:.0}"), format!("{x:.2}×")),
            _ => ("n/a".into(), "n/a".into()),
        };
        s += &format!(
            "| {} | {:.0} | {:.0} | {:+.1} % | {} | {} |\n",
            r.env,
            r.nspg_steps_per_s,
            r.raw_steps_per_s,
            r.overhead_percent(),
            g,
            ratio
        );
    }
    s
}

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
    agent: crate::algo::agent::DiffusionAgent,
    batch: Box<dyn FnMut() -> crate::algo::agent::Batch>,
    warm: bool,
}

impl UpdateTimer {
    /// The state agent (obs 17, action 6) on 4096 random non-terminal transitions, batch 256.
    fn state(cfg: crate::algo::agent::AgentConfig, device: tch::Device) -> anyhow::Result<Self> {
        use crate::data::{DeviceData, EpochSampler, bandit};
        let (obs_dim, act_dim, n) = (17usize, 6usize, 4096usize);
        let mut rng = Rng::seed_from_u64(1);
        let acts: Vec<f32> = (0..n * act_dim).map(|_| rng.uniform(-0.99, 0.99) as f32).collect();
        let rewards: Vec<f32> = (0..n).map(|_| rng.uniform(0.0, 1.0) as f32).collect();
        let mut data = bandit(obs_dim, act_dim, acts, rewards);
        data.observations.iter_mut().chain(data.next_observations.iter_mut()).for_each(|x| *x = rng.standard_normal() as f32);
        data.terminals.iter_mut().for_each(|t| *t = false);
        let dev = DeviceData::new(&data, device);
        let mut sampler = EpochSampler::new(n, 0);
        let agent = crate::algo::agent::DiffusionAgent::new(cfg, obs_dim as i64, act_dim as i64, device, 0)?;
        Ok(Self { agent, batch: Box::new(move || dev.batch(&sampler.next_batch(256))), warm: false })
    }

    /// The pixel agent (`impala_small` per network, 64×64×9 uint8 frames: a 3-frame stack),
    /// batch `batch`, on random frames.
    fn visual(cfg: crate::algo::agent::AgentConfig, device: tch::Device, batch: i64) -> anyhow::Result<Self> {
        use crate::nn::encoder::EncoderKind;
        let cfg = crate::algo::agent::AgentConfig { encoder: EncoderKind::ImpalaSmall, ..cfg };
        let agent = crate::algo::agent::DiffusionAgent::with_obs_shape(cfg, &[64, 64, 9], 5, device, 0)?;
        tch::manual_seed(1);
        let f = (tch::Kind::Float, device);
        let frames = move |n: i64| tch::Tensor::randint(256, [n, 64, 64, 9], (tch::Kind::Uint8, device));
        let make = move || crate::algo::agent::Batch {
            obs: frames(batch),
            actions: tch::Tensor::rand([batch, 5], f) * 1.98 - 0.99,
            rewards: tch::Tensor::rand([batch], f) - 1.0,
            next_obs: frames(batch),
            masks: tch::Tensor::ones([batch], f),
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
            let _ = self.agent.q_value(&b.obs.narrow(0, 0, 1), &b.actions.narrow(0, 0, 1)).double_value(&[0]);
            let dt = t0.elapsed().as_secs_f64() * 1e3;
            anyhow::ensure!(m.values().all(|v| v.is_finite()), "non-finite metrics in the benchmark");
            if i >= warmup {
                times.push(dt);
            }
        }
        Ok(median(&mut times))
    }
}

/// The median of `v` (sorted in place; NaN for an empty slice).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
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
    let (mut ours, mut theirs, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds.max(1) {
        let o = timer.time(3, iters)?;
        let t = match reference() {
            Ok(t) => t,
            Err(e) => return Ok(Err(format!("{e:#}"))),
        };
        ours.push(o);
        theirs.push(t);
        ratios.push(t / o);
    }
    let round_speedups = ratios.clone();
    Ok(Ok(ReferenceComparison { ours_ms: median(&mut ours), torch_ms: median(&mut theirs), speedup: median(&mut ratios), round_speedups }))
}

/// ms per update of the pixel agents (NSAC N = 4 and DAC, `impala_small`, the paper's MLPs) at
/// batch `batch`, on the CPU (and CUDA when libtorch sees a GPU); with `rounds > 0`, DAC's CPU
/// update against PyTorch's in that many interleaved rounds first.
pub fn bench_update_visual(batch: i64, iters: usize, threads: i32, rounds: usize) -> anyhow::Result<UpdateBench> {
    use crate::algo::agent::{AgentConfig, Algo};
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
    }
    Ok(UpdateBench { rows, reference })
}

/// ms per update for NSAC with N ∈ `ns` and for DAC, with the paper's networks and batch 256, on
/// the CPU (and CUDA when libtorch sees a GPU); with `rounds > 0`, DAC's CPU update against
/// PyTorch's in that many interleaved rounds first.
pub fn bench_update(ns: &[i64], iters: usize, threads: i32, rounds: usize) -> anyhow::Result<UpdateBench> {
    use crate::algo::agent::{AgentConfig, Algo};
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
    }
    Ok(UpdateBench { rows, reference })
}

/// Formats the update rows as a Markdown table.
pub fn update_table(rows: &[UpdateBenchRow]) -> String {
    let mut s = String::from("| update | device | ms/update | / DAC |\n|---|---|---|---|\n");
    for r in rows {
        s += &format!(
            "| {} | {} | {:.2} | {} |\n",
            r.name,
            r.device,
            r.ms_per_update,
            r.ratio_to_dac.map(|x| format!("{x:.2}")).unwrap_or_else(|| "n/a".into())
        );
    }
    s
}

/// The same DAC update written in PyTorch (`agents/benches/torch_dac.py`), timed in a Python
/// subprocess of the project's interpreter; needs `torch` importable there.
pub fn torch_dac_reference(iters: usize, threads: i32) -> anyhow::Result<f64> {
    const SCRIPT: &str = include_str!("../../benches/torch_dac.py");
    crate::python::run_json_script(SCRIPT, &[iters.to_string(), threads.to_string()], &[], "ms_per_update")
}

/// The visual DAC update (an `impala_small` per network, 64×64×9 uint8 frames, batch `batch`)
/// in PyTorch, timed like [`torch_dac_reference`].
pub fn torch_dac_visual_reference(iters: usize, threads: i32, batch: i64) -> anyhow::Result<f64> {
    const SCRIPT: &str = include_str!("../../benches/torch_dac.py");
    crate::python::run_json_script(
        SCRIPT,
        &[iters.to_string(), threads.to_string(), "visual".into(), batch.to_string()],
        &[],
        "ms_per_update",
    )
}

/// Peak and current resident memory of this process (VmHWM, VmRSS) in bytes, from /proc.
fn memory_status() -> anyhow::Result<(u64, u64)> {
    let s = std::fs::read_to_string("/proc/self/status")?;
    let kb = |key: &str| -> anyhow::Result<u64> {
        let line = s.lines().find(|l| l.starts_with(key)).ok_or_else(|| anyhow::anyhow!("/proc/self/status has no {key}"))?;
        Ok(line.split_whitespace().nth(1).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0) * 1024)
    };
    Ok((kb("VmHWM:")?, kb("VmRSS:")?))
}

/// What loading a pixel dataset for training cost (`nspg bench load`).
#[derive(Debug, Clone, Serialize)]
pub struct LoadBenchRow {
    /// Frames in the file.
    pub frames: usize,
    /// Bytes of the uint8 frame array.
    pub frame_bytes: u64,
    /// Resident memory before loading (the binary and libtorch).
    pub base_rss: u64,
    /// Peak resident memory after loading and one frame-stacked, cropped batch.
    pub peak_rss: u64,
    /// Seconds to load.
    pub load_s: f64,
}

impl LoadBenchRow {
    /// (peak − base) / frame bytes: 1.0 means the frames were held exactly once.
    pub fn ratio(&self) -> f64 {
        (self.peak_rss.saturating_sub(self.base_rss)) as f64 / self.frame_bytes.max(1) as f64
    }
}

/// Loads `path` as training does (a 3-frame stack, crops) and measures this process's memory.
pub fn measure_load(path: &std::path::Path) -> anyhow::Result<LoadBenchRow> {
    use crate::data::pixels::{PixelData, PixelOptions};
    let (_, base_rss) = memory_status()?;
    let t0 = Instant::now();
    let data = PixelData::from_file(path, PixelOptions { frame_stack: 3, p_aug: 1.0, crop_pad: 3 }, 0)?;
    let load_s = t0.elapsed().as_secs_f64();
    let idx: Vec<i64> = (0..256.min(data.len() as i64)).collect();
    let b = data.batch(&idx, 0, tch::Device::Cpu);
    anyhow::ensure!(b.obs.size()[3] == 9, "unexpected batch shape {:?}", b.obs.size());
    let (peak_rss, _) = memory_status()?;
    Ok(LoadBenchRow { frames: data.frame_bytes() / (64 * 64 * 3), frame_bytes: data.frame_bytes() as u64, base_rss, peak_rss, load_s })
}

/// Writes a synthetic pixel dataset of `frames` 64×64×3 uint8 frames (episodes of 1001 rows,
/// stored uncompressed, as a D4RL-style npz) into `dir`, then loads it in a child process
/// (`nspg bench load --read`) so that the peak memory measured is the loader's alone.
pub fn bench_load(frames: usize, dir: &std::path::Path) -> anyhow::Result<LoadBenchRow> {
    use ndarray::{Array1, ArrayD, IxDyn};
    use nspg_datasets::{Array, write_npz};
    anyhow::ensure!(frames >= 2, "--frames must be at least 2");
    let path = dir.join(format!("nspg-bench-load-{frames}.npz"));
    {
        let mut px = vec![0u8; frames * 64 * 64 * 3];
        for (i, chunk) in px.chunks_mut(64 * 64 * 3).enumerate() {
            chunk.iter_mut().enumerate().for_each(|(j, p)| *p = ((i * 7 + j) % 251) as u8);
        }
        let arrays = vec![
            ("observations", Array::U8(ArrayD::from_shape_vec(IxDyn(&[frames, 64, 64, 3]), px)?)),
            ("actions", Array::F32(ArrayD::zeros(IxDyn(&[frames, 5])))),
            ("rewards", Array::F32(ArrayD::zeros(IxDyn(&[frames])))),
            ("terminals", Array::Bool(Array1::from_iter((0..frames).map(|i| i % 1001 == 1000)).into_dyn())),
        ];
        write_npz(&path, &arrays, false)?;
    }
    let out = std::process::Command::new(std::env::current_exe()?).args(["bench", "load", "--read"]).arg(&path).output()?;
    let _ = std::fs::remove_file(&path);
    anyhow::ensure!(out.status.success(), "the loading child failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| anyhow::anyhow!("child output '{line}': {e}"))?;
    let num = |k: &str| v[k].as_u64().unwrap_or(0);
    Ok(LoadBenchRow {
        frames,
        frame_bytes: num("frame_bytes"),
        base_rss: num("base_rss"),
        peak_rss: num("peak_rss"),
        load_s: v["load_s"].as_f64().unwrap_or(f64::NAN),
    })
}

/// One row of `nspg bench play`.
#[derive(Debug, Clone, Serialize)]
pub struct PlayBenchRow {
    /// What was timed.
    pub name: String,
    /// Worker threads (1 for the references).
    pub threads: usize,
    /// Rows (steps) per second.
    pub steps_per_s: f64,
    /// For generation: the share of the workers' time spent inside the env's step, over 0.9 (the
    /// target "≥ 0.9 × env × threads", measured inside the same run; ≥ 1 meets it).
    pub target: Option<f64>,
}

/// State play-data generation (`nspg dataset generate --env NAME`) with 1 and 2 threads, the same
/// env stepped alone with random actions (the bound the generator's target is set against), and
/// OGBench's generator loop with its own env and oracles (`agents/benches/ogbench_play.py`).
pub fn bench_play(dataset: &str, episodes: usize, episode_steps: usize, with_reference: bool) -> anyhow::Result<Vec<PlayBenchRow>> {
    use nspg_envs::manipulation::play::{PlayConfig, PlayDataset, generate_play};
    let ds = PlayDataset::parse(dataset)?;
    anyhow::ensure!(!ds.visual, "nspg bench play measures state datasets (visual generation is render-bound: see the README)");
    anyhow::ensure!(episodes >= 1 && episode_steps >= 2, "--episodes must be at least 1 and --episode-steps at least 2");
    let dir = tempfile::tempdir()?;
    let mut rows = Vec::new();
    let mut replay = None;
    for threads in [1usize, 2] {
        let path = dir.path().join(format!("{dataset}-{threads}.npz"));
        let mut cfg = PlayConfig::new(dataset, &path);
        (cfg.episodes, cfg.val_episodes, cfg.episode_steps, cfg.threads) = (episodes, 0, episode_steps, threads);
        let s = generate_play(&cfg, &mut |_| {})?;
        if replay.is_none() {
            // The env alone on the same states and actions (the target's denominator).
            let rate = nspg_envs::manipulation::play::replay_rate(&cfg, &path)?;
            rows.push(PlayBenchRow {
                name: format!("{} alone on the generated states", ds.env_id),
                threads: 1,
                steps_per_s: rate,
                target: None,
            });
            replay = Some(rate);
        }
        rows.push(PlayBenchRow {
            name: "nspg dataset generate".into(),
            threads,
            steps_per_s: s.steps_per_second,
            target: Some(s.env_share() / 0.9),
        });
    }
    if with_reference {
        const SCRIPT: &str = include_str!("../../benches/ogbench_play.py");
        let out = dir.path().join("ogbench.npz").display().to_string();
        let args = [ds.env_id.clone(), episodes.to_string(), episode_steps.to_string(), out];
        match crate::python::run_json_script(SCRIPT, &args, &[("MUJOCO_GL", "egl")], "steps_per_s") {
            Ok(r) => rows.push(PlayBenchRow { name: "ogbench 1.2.2 generator loop".into(), threads: 1, steps_per_s: r, target: None }),
            Err(e) => eprintln!("ogbench reference not run: {e}"),
        }
    }
    Ok(rows)
}

/// The play rows as a Markdown table with the targets' ratios.
pub fn play_table(rows: &[PlayBenchRow]) -> String {
    let env = rows.first().map_or(f64::NAN, |r| r.steps_per_s);
    let reference = rows.iter().find(|r| r.name.starts_with("ogbench")).map(|r| r.steps_per_s);
    let mut s = String::from(
        "| generator | threads | steps/s | env share / 0.9 (same run) | / (0.9 × replay × threads) | / ogbench |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let share = r.target.map_or("-".into(), |t| format!("{t:.2}"));
        let replay = if r.name.starts_with("nspg") { format!("{:.2}", r.steps_per_s / (0.9 * env * r.threads as f64)) } else { "-".into() };
        let vs = reference.filter(|_| !r.name.starts_with("ogbench")).map_or("-".into(), |x| format!("{:.2}×", r.steps_per_s / x));
        s += &format!("| {} | {} | {:.0} | {share} | {replay} | {vs} |\n", r.name, r.threads, r.steps_per_s);
    }
    s
}

/// The `nspg bench` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum BenchCommand {
    /// Single-env steps/s beside the raw mj_step bound and Gymnasium (same run).
    Envs {
        /// Env ids to run (default: the four v5 locomotion envs; OGBench state ids such as
        /// cube-single-v0 are measured against ogbench 1.2.2).
        #[arg(long)]
        env: Vec<String>,
        /// Steps per measurement.
        #[arg(long, default_value_t = 10000)]
        steps: usize,
        /// Measurements per env (the best is reported).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Skip the Gymnasium reference.
        #[arg(long)]
        no_reference: bool,
        /// Also write the rows as JSON here.
        #[arg(long)]
        json: Option<std::path::PathBuf>,
    },
    /// ms per update of NSAC (N = 2, 4, 8, 16) and DAC with the paper's networks, batch 256;
    /// with --visual, of the pixel agents (impala_small encoders, 64×64×9 frames).
    Update {
        /// Timed updates per row (--visual: default 3).
        #[arg(long)]
        iters: Option<usize>,
        /// The pixel agents instead of the state agents.
        #[arg(long)]
        visual: bool,
        /// Batch size of the --visual rows.
        #[arg(long, default_value_t = 256)]
        batch: i64,
        /// libtorch threads (1 = the single-thread comparison).
        #[arg(long, default_value_t = 1)]
        threads: i32,
        /// Skip the PyTorch reference.
        #[arg(long)]
        no_reference: bool,
        /// Rounds of DAC's CPU update against PyTorch's, interleaved (the speed-up is the median
        /// of the rounds' ratios).
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// Also write the rows and the comparison as JSON here.
        #[arg(long)]
        json: Option<std::path::PathBuf>,
    },
    /// Dataset generation steps/s (random actions, collect + HDF5 write) beside Gymnasium + h5py.
    Dataset {
        /// Steps per dataset.
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
        /// Measurements per env (the best is reported).
        #[arg(long, default_value_t = 2)]
        repeats: usize,
        /// Skip the Python reference.
        #[arg(long)]
        no_reference: bool,
    },
    /// AntMaze dataset generation rows/s (D4RL diverse and OGBench navigate, with a goal-reaching
    /// ant) beside the same env's raw steps/s, and the time for 1M rows.
    Antmaze {
        /// The goal-reaching ant (default: the committed agents/behaviour/ant-xy, compiled in).
        #[arg(long)]
        policy: Option<std::path::PathBuf>,
        /// Rows per measurement (whole 1001-row episodes).
        #[arg(long, default_value_t = 10_010)]
        steps: usize,
        /// Measurements (the best is reported).
        #[arg(long, default_value_t = 2)]
        repeats: usize,
    },
    /// Peak memory of loading a pixel dataset for training (a synthetic uint8 file of --frames
    /// 64×64×3 frames, written to --dir and removed after), against the frame array's size.
    Load {
        /// Frames in the synthetic file (1,000,000 = 12.3 GB).
        #[arg(long, default_value_t = 100_000)]
        frames: usize,
        /// Folder for the temporary file.
        #[arg(long, default_value = ".")]
        dir: std::path::PathBuf,
        /// Measure loading this file in this process and print one JSON line (the child's job).
        #[arg(long, hide = true)]
        read: Option<std::path::PathBuf>,
    },
    /// State play-data generation (OGBench's datasets made here) with 1 and 2 threads, beside the
    /// env alone on the generated states and OGBench's generator loop (ogbench 1.2.2's env and
    /// oracles) in the same run.
    Play {
        /// The OGBench dataset name (state ids: cube-single-play-v0, puzzle-3x3-play-v0, ...).
        #[arg(long, default_value = "cube-single-play-v0")]
        env: String,
        /// Episodes per measurement.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Rows per episode.
        #[arg(long, default_value_t = 101)]
        episode_steps: usize,
        /// Skip the ogbench reference.
        #[arg(long)]
        no_reference: bool,
    },
    /// Render frames/s (64×64, 256×256; reference and fast presets) beside Python's mujoco.Renderer.
    Render {
        /// The env for the single-env rows.
        #[arg(long, default_value = "Hopper-v5")]
        env: String,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Skip the Python reference.
        #[arg(long)]
        no_reference: bool,
        /// Also write the rows as JSON here.
        #[arg(long)]
        json: Option<std::path::PathBuf>,
    },
}

/// Runs one benchmark and prints its table.
pub fn run(what: BenchCommand) -> anyhow::Result<()> {
    match what {
        BenchCommand::Envs { env, steps, repeats, no_reference, json } => {
            // Shorter runs give figures that mean nothing on a shared machine (an env faster
            // than its own raw bound); refuse them rather than print them.
            anyhow::ensure!(
                steps >= MIN_BENCH_STEPS && repeats >= 3,
                "--steps {steps} --repeats {repeats}: too short to mean anything; use at least --steps {MIN_BENCH_STEPS} --repeats 3"
            );
            let rows = bench_envs(&env, steps, repeats, !no_reference)?;
            print!("{}", env_table(&rows));
            if let Some(path) = json {
                crate::cmd::write_json(&path, &rows)?;
            }
        }
        BenchCommand::Update { iters, visual, batch, threads, no_reference, rounds, json } => {
            let iters = iters.unwrap_or(if visual { 3 } else { 20 }).max(1);
            anyhow::ensure!(batch >= 1, "--batch must be at least 1");
            anyhow::ensure!(rounds >= 1, "--rounds must be at least 1");
            let rounds = if no_reference { 0 } else { rounds };
            let bench = if visual {
                bench_update_visual(batch, iters, threads, rounds)?
            } else {
                bench_update(&[2, 4, 8, 16], iters, threads, rounds)?
            };
            print!("{}", update_table(&bench.rows));
            let dac_name = if visual { "visual dac" } else { "dac" };
            match &bench.reference {
                Some(Ok(r)) => {
                    println!(
                        "{dac_name} update, CPU, {threads} thread(s), {} interleaved rounds of {iters}: nspg {:.2} ms, PyTorch {:.2} ms",
                        r.round_speedups.len(),
                        r.ours_ms,
                        r.torch_ms
                    );
                    let each: Vec<String> = r.round_speedups.iter().map(|x| format!("{x:.2}")).collect();
                    println!("tch / PyTorch speed-up: {:.2}x (median of the rounds: {})", r.speedup, each.join(", "));
                }
                Some(Err(e)) => eprintln!("PyTorch reference not run: {e}"),
                None => {}
            }
            if let Some(path) = json {
                crate::cmd::write_json(&path, &bench)?;
            }
        }
        BenchCommand::Dataset { steps, repeats, no_reference } => {
            // The same env on both sides, so only the collection and the write differ.
            let envs = [("Hopper-v5", "Hopper-v5"), ("HalfCheetah-v5", "HalfCheetah-v5"), ("Ant-v5", "Ant-v5")];
            let rows = crate::behaviour::generate::bench_dataset(&envs, steps, repeats, !no_reference)?;
            print!("{}", crate::behaviour::generate::dataset_table(&rows));
        }
        BenchCommand::Antmaze { policy, steps, repeats } => {
            let rows = crate::behaviour::antmaze::bench_antmaze(policy.as_deref(), steps, repeats)?;
            print!("{}", crate::behaviour::antmaze::antmaze_bench_table(&rows));
        }
        BenchCommand::Play { env, episodes, episode_steps, no_reference } => {
            print!("{}", play_table(&bench_play(&env, episodes, episode_steps, !no_reference)?));
        }
        BenchCommand::Load { frames, dir, read } => match read {
            Some(path) => println!("{}", serde_json::to_string(&measure_load(&path)?)?),
            None => {
                let r = bench_load(frames, &dir)?;
                let gb = |b: u64| b as f64 / 1e9;
                println!("| frames | uint8 array | RSS before | peak RSS | (peak − before) / array | load s |\n|---|---|---|---|---|---|");
                println!(
                    "| {} | {:.2} GB | {:.2} GB | {:.2} GB | {:.3} | {:.1} |",
                    r.frames,
                    gb(r.frame_bytes),
                    gb(r.base_rss),
                    gb(r.peak_rss),
                    r.ratio(),
                    r.load_s
                );
            }
        },
        BenchCommand::Render { env, seconds, no_reference, json } => {
            let rows = crate::cmd::render::bench_render(&env, seconds, !no_reference)?;
            print!("{}", crate::cmd::render::render_table(&rows));
            if let Some(path) = json {
                crate::cmd::write_json(&path, &rows)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::agent::{AgentConfig, Algo};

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
        assert_eq!(timer.agent.step, 3 + 3 * 2);
        assert_eq!(r.round_speedups.len(), 3);
        let mut sorted = r.round_speedups.clone();
        assert_eq!(r.speedup, median(&mut sorted));
        assert!(r.speedup > 1.0 && r.ours_ms < 1000.0 && r.torch_ms == 1000.0, "{r:?}");
        // A reference that cannot run is reported, not an error of the benchmark.
        let e = compare_with_reference(&mut timer, 1, 2, || anyhow::bail!("no module named torch")).expect("rounds");
        assert!(e.expect_err("reference failed").contains("no module named torch"));
        assert!(median(&mut []).is_nan());
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
    }
}
