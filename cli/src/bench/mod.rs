//! `nspg bench`: each benchmark measures nspg beside its reference in the same run and prints
//! ratios; one module per benchmark, with the Python reference scripts beside the modules that
//! run them. The shared harness: [`interleaved`] rounds with medians and the per-round ratio,
//! `nspg_envs::stats` for the statistics and [`crate::table::Table`] for the tables.

pub mod antmaze;
pub mod dataset;
pub mod envs;
pub mod load;
pub mod play;
pub mod render;
pub mod update;
pub mod vector;

use envs::{MIN_BENCH_STEPS, bench_envs, env_table};
use load::{bench_load, measure_load};
use play::{bench_play, play_table};
use update::{bench_update, bench_update_visual, update_table};

use crate::table::Table;

/// What [`interleaved`] rounds measured: medians over the rounds and each round's ratio.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Rounds {
    /// The median of nspg's measurements.
    pub ours: f64,
    /// The median of the reference's measurements.
    pub reference: f64,
    /// reference / ours in each round.
    pub ratios: Vec<f64>,
    /// The median of `ratios`.
    pub ratio: f64,
}

/// Measures nspg (`ours`) and then its reference in each of `rounds` rounds (at least one), so
/// that a shared machine's swings hit both alike; the ratio of a round is reference / ours (for
/// times, the speed-up). A reference that cannot run is reported as `Err(why)`, not as an error of
/// the benchmark; an error of `ours` is one.
pub fn interleaved(
    rounds: usize,
    mut ours: impl FnMut() -> anyhow::Result<f64>,
    mut reference: impl FnMut() -> anyhow::Result<f64>,
) -> anyhow::Result<Result<Rounds, String>> {
    let (mut o, mut r) = (Vec::new(), Vec::new());
    for _ in 0..rounds.max(1) {
        o.push(ours()?);
        match reference() {
            Ok(x) => r.push(x),
            Err(e) => return Ok(Err(format!("{e:#}"))),
        }
    }
    let ratios: Vec<f64> = o.iter().zip(&r).map(|(a, b)| b / a).collect();
    let ratio = nspg_envs::stats::median(&ratios);
    Ok(Ok(Rounds { ours: nspg_envs::stats::median(&o), reference: nspg_envs::stats::median(&r), ratios, ratio }))
}

/// The `nspg bench` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum BenchCommand {
    /// Single-env steps/s beside the raw mj_step bound and Gymnasium (same run).
    Envs {
        /// Env ids to run (default: the four v5 locomotion envs; OGBench state ids such as
        /// cube-single-v0 or pointmaze-giant-v0 are measured against ogbench 1.2.2, and
        /// AdroitHandPen-v1 against Gymnasium-Robotics 1.4.2).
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
        /// Also time these baselines (rebrac, iql, fql; repeatable) on the same batches and
        /// threads, each as a ratio to DAC.
        #[arg(long = "algo")]
        algos: Vec<nspg_agents::algo::agent::Algo>,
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
    /// Maze dataset generation rows/s (D4RL diverse and OGBench navigate with a goal-reaching ant,
    /// OGBench's point navigate; HumanoidMaze and AntSoccer navigate when their policies are
    /// given) beside the same env's raw steps/s, and the time for 1M rows.
    Antmaze {
        /// The goal-reaching ant (default: the committed behaviour/policies/ant-xy, compiled in).
        #[arg(long)]
        policy: Option<std::path::PathBuf>,
        /// A goal-reaching humanoid (an `online-humanoid-xy-v0` SAC snapshot): adds a
        /// humanoidmaze-medium-navigate-v0 row (nspg ships none).
        #[arg(long)]
        humanoid_policy: Option<std::path::PathBuf>,
        /// A dribbler (an `online-antball-v0` SAC snapshot): adds an antsoccer-arena-navigate-v0
        /// row (nspg ships none).
        #[arg(long)]
        dribbler: Option<std::path::PathBuf>,
        /// Rows per measurement (whole episodes: 1001 rows, the humanoid's 2001).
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
        /// With --read: read the frames into memory instead of mapping them.
        #[arg(long, hide = true)]
        in_memory: bool,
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
    /// The native vector env's steps/s from Rust at N = 2, 8, 32: one thread, two threads with
    /// each schedule, and two free threads stepping half the envs each (the machine's ceiling),
    /// in interleaved rounds, with the machine as it is and beside a `nice -n 19` busy process
    /// that the benchmark starts and stops itself.
    Vector {
        /// The env id (repeatable).
        #[arg(long = "env", default_value = "HalfCheetah-v5")]
        envs: Vec<String>,
        /// Env steps per measurement.
        #[arg(long, default_value_t = 8000)]
        steps: usize,
        /// Interleaved rounds (medians over them).
        #[arg(long, default_value_t = 7)]
        rounds: usize,
        /// Also write the rows as JSON here.
        #[arg(long)]
        json: Option<std::path::PathBuf>,
        /// Only the machine as it is: no rounds beside the busy process.
        #[arg(long)]
        no_busy: bool,
        /// Env keyword arguments as a JSON object, for every env (e.g. `{"render_quality": "fast"}`
        /// for the visual scenes).
        #[arg(long, value_parser = crate::cmd::parse_json)]
        env_kwargs: Option<serde_json::Value>,
        /// The batch sizes N, comma separated (pixel envs hold a renderer each: ~90-160 MB).
        #[arg(long, value_delimiter = ',', default_values_t = [2usize, 8, 32])]
        num_envs: Vec<usize>,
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
        BenchCommand::Update { iters, visual, batch, threads, no_reference, rounds, algos, json } => {
            if let Some(a) = algos.iter().find(|a| a.is_diffusion()) {
                anyhow::bail!("--algo {}: NSAC and DAC are always timed; --algo adds the baselines rebrac, iql, fql", a.name());
            }
            let iters = iters.unwrap_or(if visual { 3 } else { 20 }).max(1);
            anyhow::ensure!(batch >= 1, "--batch must be at least 1");
            anyhow::ensure!(rounds >= 1, "--rounds must be at least 1");
            let rounds = if no_reference { 0 } else { rounds };
            let bench = if visual {
                bench_update_visual(batch, iters, threads, rounds, &algos)?
            } else {
                bench_update(&[2, 4, 8, 16], iters, threads, rounds, &algos)?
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
            let rows = dataset::bench_dataset(&envs, steps, repeats, !no_reference)?;
            print!("{}", dataset::dataset_table(&rows));
        }
        BenchCommand::Antmaze { policy, humanoid_policy, dribbler, steps, repeats } => {
            let policies =
                antmaze::MazePolicies { ant: policy.as_deref(), humanoid: humanoid_policy.as_deref(), dribbler: dribbler.as_deref() };
            let rows = antmaze::bench_antmaze(policies, steps, repeats)?;
            print!("{}", antmaze::antmaze_bench_table(&rows));
        }
        BenchCommand::Play { env, episodes, episode_steps, no_reference } => {
            print!("{}", play_table(&bench_play(&env, episodes, episode_steps, !no_reference)?));
        }
        BenchCommand::Load { frames, dir, read, in_memory } => match read {
            Some(path) => println!("{}", serde_json::to_string(&measure_load(&path, !in_memory)?)?),
            None => {
                let gb = |b: u64| format!("{:.2} GB", b as f64 / 1e9);
                let mut t = Table::new([
                    "frames",
                    "uint8 array",
                    "frames are",
                    "RSS before",
                    "peak RSS (load + 1 batch)",
                    "(peak − before) / array",
                    "anonymous growth after every frame / array",
                    "load s",
                ]);
                for r in bench_load(frames, &dir)? {
                    t.row([
                        r.frames.to_string(),
                        gb(r.frame_bytes),
                        if r.mapped { "mapped" } else { "read" }.to_string(),
                        gb(r.base_rss),
                        gb(r.peak_rss),
                        format!("{:.3}", r.ratio()),
                        format!("{:.3}", r.swept_ratio()),
                        format!("{:.1}", r.load_s),
                    ]);
                }
                print!("{}", t.markdown());
            }
        },
        BenchCommand::Vector { envs, steps, rounds, json, no_busy, env_kwargs, num_envs } => {
            let mut rows = Vec::new();
            let kwargs = env_kwargs.unwrap_or(serde_json::Value::Null);
            for env in &envs {
                rows.extend(vector::bench_vector(env, &kwargs, &num_envs, steps, rounds, !no_busy)?);
            }
            print!("{}", vector::vector_table(&rows));
            if let Some(path) = json {
                crate::cmd::write_json(&path, &rows)?;
            }
        }
        BenchCommand::Render { env, seconds, no_reference, json } => {
            let rows = render::bench_render(&env, seconds, !no_reference)?;
            print!("{}", render::render_table(&rows));
            if let Some(path) = json {
                crate::cmd::write_json(&path, &rows)?;
            }
        }
    }
    Ok(())
}
