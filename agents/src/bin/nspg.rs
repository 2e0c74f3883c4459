//! The `nspg` command line: parses arguments and calls the library.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "nspg", version, about = "MuJoCo envs, offline datasets and diffusion-policy agents (NSAC)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the registered environment ids.
    List,
    /// Write the compiled MuJoCo model (.mjb) of an OGBench manipulation scene (cube-single-v0,
    /// cube-double-v0, puzzle-3x3-v0, puzzle-4x4-v0, their visual- ids), for inspection and the
    /// model parity test; the envs on these scenes are not registered yet.
    Model {
        /// The OGBench env id whose scene to compile.
        #[arg(long)]
        env: String,
        /// Output .mjb file (load with mujoco.MjModel.from_binary_path).
        #[arg(long)]
        out: PathBuf,
    },
    /// Replay a float64 action sequence in an env and write the trajectory as .npz.
    Rollout {
        /// The env id, e.g. Hopper-v5.
        #[arg(long)]
        env: String,
        /// Keyword arguments as a JSON object, e.g. '{"ctrl_cost_weight": 0.1}'.
        #[arg(long, default_value = "{}")]
        kwargs: String,
        /// Reset seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A float64 .npy of shape (steps, action_dim).
        #[arg(long)]
        actions: PathBuf,
        /// An .npz to start from instead of the seeded reset: qpos and qvel, or a full state
        /// (the init/<key> arrays this command writes, or the same keys unprefixed).
        #[arg(long)]
        init_state: Option<PathBuf>,
        /// Reset options as a JSON object, as Gymnasium's options, e.g. '{"task_id": 3}'.
        #[arg(long, default_value = "{}")]
        reset_options: String,
        /// Output .npz (keys obs, reward, terminated, truncated, qpos, qvel, info/*).
        #[arg(long)]
        out: PathBuf,
    },
    /// Train NSAC, DAC or BC offline on a dataset and evaluate on the task's env.
    Train {
        /// nsac, dac or bc.
        #[arg(long)]
        algo: nspg_agents::agent::Algo,
        /// Task id (a registered env, e.g. hopper-medium-v2); selects the preset.
        #[arg(long)]
        task: String,
        /// Dataset (D4RL HDF5, or .npz with D4RL key names).
        #[arg(long)]
        dataset: Option<PathBuf>,
        /// A TOML file with [train] and [agent] tables, applied over the preset.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Gradient steps.
        #[arg(long)]
        steps: Option<i64>,
        /// Any field, e.g. --set agent.lambda=30 --set train.eval_every=5000 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Run directory (default runs/<task>-<algo>-s<seed>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the run in --out from its latest checkpoint.
        #[arg(long, conflicts_with = "force")]
        resume: bool,
        /// Replace a run already in --out (removed once the new run's first checkpoint is written).
        #[arg(long)]
        force: bool,
    },
    /// The paper's toy example: figure, estimator check, NSAC/DAC/BC high-mode shares.
    Toy {
        /// Output folder.
        #[arg(long, default_value = "runs/toy")]
        out: PathBuf,
        /// Gradient steps per training run.
        #[arg(long, default_value_t = 1500)]
        steps: i64,
        /// Guidance weights to try for NSAC and DAC (repeatable; default 1 and 10).
        #[arg(long = "lambda")]
        lambdas: Vec<f64>,
        /// Seeds per algorithm and λ (repeatable; default 0, 1, 2).
        #[arg(long = "seed")]
        seeds: Vec<u64>,
    },
    /// Record an episode (random actions) as a GIF or a PNG sequence.
    Render {
        /// The env id, e.g. Hopper-v5.
        #[arg(long)]
        env: String,
        /// Keyword arguments as a JSON object, e.g. '{"width": 256, "height": 256, "render_quality": "fast"}'.
        #[arg(long, default_value = "{}")]
        kwargs: String,
        /// A trained agent (a `nspg train` run directory or checkpoint); random actions without it.
        #[arg(long)]
        policy: Option<PathBuf>,
        /// Steps after the reset (the episode may end earlier).
        #[arg(long, default_value_t = 200)]
        steps: usize,
        /// Reset seed (also seeds the random actions).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// An .npz with qpos and qvel to start from instead of the seeded reset noise.
        #[arg(long)]
        init_state: Option<PathBuf>,
        /// Output: a .gif file, or a folder for PNG frames.
        #[arg(long)]
        out: Option<PathBuf>,
        /// A folder for PNG frames (frame_00000.png, ...), with or without --out.
        #[arg(long)]
        png_dir: Option<PathBuf>,
        /// GIF frames per second (default: the env's 1/dt, at most 50).
        #[arg(long)]
        fps: Option<f64>,
    },
    /// Train a SAC behaviour policy online; a snapshot per evaluation goes to OUT/policies/.
    Sac {
        /// The env id, e.g. Hopper-v5 (actions must be in [-1, 1]).
        #[arg(long)]
        env: String,
        /// Keyword arguments as a JSON object.
        #[arg(long, default_value = "{}")]
        kwargs: String,
        /// Env steps.
        #[arg(long, default_value_t = 300_000)]
        steps: usize,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Evaluate and save a policy snapshot every this many steps.
        #[arg(long, default_value_t = 10_000)]
        eval_every: usize,
        /// Episodes per evaluation.
        #[arg(long, default_value_t = 5)]
        eval_episodes: usize,
        /// Random-action steps before the first update.
        #[arg(long, default_value_t = 5000)]
        learning_starts: usize,
        /// Hidden widths, comma separated.
        #[arg(long, default_value = "256,256", value_delimiter = ',')]
        hidden: Vec<i64>,
        /// libtorch CPU threads.
        #[arg(long, default_value_t = 1)]
        threads: i32,
        /// Also write the replay buffer as OUT/replay.hdf5 (medium-replay/full-replay material).
        #[arg(long)]
        save_replay: bool,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Offline datasets: generate D4RL-style files, describe a file, export its transitions.
    Dataset {
        #[command(subcommand)]
        what: DatasetCommand,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// The main end-to-end job: datasets, (training, evaluation) and a report.
    Quickstart {
        /// Output folder.
        #[arg(long, default_value = "runs/quickstart")]
        out: PathBuf,
        /// Transitions per env.
        #[arg(long, default_value_t = 20000)]
        transitions: usize,
        /// NSAC gradient steps (0 skips training).
        #[arg(long, default_value_t = 3000)]
        train_steps: i64,
        /// Episodes per evaluation.
        #[arg(long, default_value_t = 5)]
        eval_episodes: usize,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Collect steps of a behaviour (uniform random, or a trained agent plus noise) in D4RL's layout.
    Generate {
        /// The env id, e.g. hopper-random-v2 (D4RL ids apply their v2 variant) or Hopper-v5.
        #[arg(long)]
        env: String,
        /// Keyword arguments as a JSON object.
        #[arg(long, default_value = "{}")]
        kwargs: String,
        /// Rows to collect.
        #[arg(long, default_value_t = 100_000)]
        steps: usize,
        /// Seed of the first reset and of the behaviour.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A trained agent: a SAC snapshot (OUT/policies/step-N of `nspg sac`, sampled from its
        /// Gaussian) or a `nspg train` run/checkpoint directory; uniform random actions without it.
        #[arg(long)]
        policy: Option<PathBuf>,
        /// Gaussian noise (standard deviation) added to the policy's actions.
        #[arg(long, default_value_t = 0.0)]
        noise: f64,
        /// Output: .hdf5 (D4RL layout) or .npz (same keys).
        #[arg(long)]
        out: PathBuf,
    },
    /// Print a dataset file's arrays, attributes, transitions and returns.
    Info {
        /// The file (.hdf5 or .npz).
        file: PathBuf,
        /// Env id for the D4RL-normalised score (default: the file's env_id attribute).
        #[arg(long)]
        env: Option<String>,
    },
    /// Write the transitions training uses (d4rl.qlearning_dataset's arrays) as .npz.
    Qlearning {
        /// The input file (.hdf5 or .npz).
        file: PathBuf,
        /// The output .npz.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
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
        json: Option<PathBuf>,
    },
    /// ms per update of NSAC (N = 2, 4, 8, 16) and DAC with the paper's networks, batch 256.
    Update {
        /// Timed updates per row.
        #[arg(long, default_value_t = 20)]
        iters: usize,
        /// libtorch threads (1 = the single-thread comparison).
        #[arg(long, default_value_t = 1)]
        threads: i32,
        /// Skip the PyTorch reference.
        #[arg(long)]
        no_reference: bool,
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
        json: Option<PathBuf>,
    },
}

/// A TOML string literal.
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Restores SIGPIPE's default action (Rust ignores it), so that output into a closed pipe
/// (`nspg dataset info F | head`) ends the process quietly, as Unix tools do, instead of a panic
/// inside `println!`.
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> anyhow::Result<()> {
    #[cfg(unix)]
    default_sigpipe();
    let cli = Cli::parse();
    match cli.command {
        Command::List => {
            for id in nspg_envs::ids() {
                let reg = nspg_envs::registration(id)?;
                println!("{id:<28} max_episode_steps={:<5} {}", reg.max_episode_steps, reg.description);
            }
        }
        Command::Model { env, out } => {
            let objects = nspg_envs::manipulation::scene::Objects::from_env_id(&env).with_context(|| {
                format!(
                    "'{env}' is not an OGBench manipulation id (cube-single-v0, cube-double-v0, puzzle-3x3-v0, puzzle-4x4-v0, visual-...)"
                )
            })?;
            let opts = nspg_envs::manipulation::scene::SceneOptions::for_obs(env.starts_with("visual-"));
            let model = nspg_envs::manipulation::scene::compile(objects, opts)?;
            model.save_to_file(&out).map_err(|e| anyhow::anyhow!("writing {}: {e}", out.display()))?;
            eprintln!("wrote the {} scene (nq {}, nbody {}) to {}", objects.family(), model.ffi().nq, model.ffi().nbody, out.display());
        }
        Command::Rollout { env, kwargs, seed, actions, init_state, reset_options, out } => {
            let kwargs: serde_json::Value = serde_json::from_str(&kwargs).context("--kwargs is not valid JSON")?;
            let reset_options = nspg_agents::rollout::parse_reset_options(&reset_options)?;
            let args = nspg_agents::rollout::RolloutArgs { env, kwargs, seed, actions, init_state, reset_options, out };
            let t = nspg_agents::rollout::rollout(&args)?;
            eprintln!("wrote {} steps to {}", t.reward.len(), args.out.display());
        }
        Command::Bench { what: BenchCommand::Envs { env, steps, repeats, no_reference, json } } => {
            let rows = nspg_agents::bench::bench_envs(&env, steps, repeats.max(1), !no_reference)?;
            print!("{}", nspg_agents::bench::env_table(&rows));
            if let Some(path) = json {
                std::fs::write(&path, serde_json::to_string_pretty(&rows)?).with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Command::Train { algo, task, dataset, config, seed, steps, mut overrides, out, resume, force } => {
            if let Some(d) = dataset {
                overrides.push(format!("train.dataset={}", toml_string(&d.display().to_string())));
            }
            if let Some(s) = seed {
                overrides.push(format!("train.seed={s}"));
            }
            if let Some(s) = steps {
                overrides.push(format!("train.steps={s}"));
            }
            let cfg = nspg_agents::train::resolve_config(algo, &task, config.as_deref(), &overrides)?;
            anyhow::ensure!(!cfg.train.dataset.as_os_str().is_empty(), "no dataset: pass --dataset PATH");
            let run_dir = out.unwrap_or_else(|| {
                PathBuf::from("runs").join(format!("{task}-{}-s{}", format!("{algo:?}").to_lowercase(), cfg.train.seed))
            });
            let opts = nspg_agents::train::TrainOptions { resume, force, ..Default::default() };
            let summary = nspg_agents::train::train(&cfg, &run_dir, opts)?;
            println!("{}", serde_json::to_string_pretty(&summary)?);
        }
        Command::Toy { out, steps, lambdas, seeds } => {
            let mut cfg = nspg_agents::toy::ToyTrainConfig { steps, ..Default::default() };
            if !lambdas.is_empty() {
                cfg.lambdas = lambdas;
            }
            if !seeds.is_empty() {
                cfg.seeds = seeds;
            }
            let m = nspg_agents::toy::run_toy(&out, &cfg)?;
            println!("{}", serde_json::to_string_pretty(&m)?);
        }
        Command::Bench { what: BenchCommand::Update { iters, threads, no_reference } } => {
            let rows = nspg_agents::bench::bench_update(&[2, 4, 8, 16], iters, threads)?;
            print!("{}", nspg_agents::bench::update_table(&rows));
            if !no_reference {
                match nspg_agents::bench::torch_dac_reference(iters, threads) {
                    Ok(ms) => {
                        let ours = rows.iter().find(|r| r.name == "dac" && r.device == "Cpu").map(|r| r.ms_per_update);
                        println!("PyTorch DAC update (CPU, {threads} thread(s)): {ms:.2} ms");
                        if let Some(o) = ours {
                            println!("tch / PyTorch speed-up: {:.2}x", ms / o);
                        }
                    }
                    Err(e) => eprintln!("PyTorch reference not run: {e}"),
                }
            }
        }
        Command::Render { env, kwargs, policy, steps, seed, init_state, out, png_dir, fps } => {
            let kwargs: serde_json::Value = serde_json::from_str(&kwargs).context("--kwargs is not valid JSON")?;
            let args = nspg_agents::render::RenderArgs { env, kwargs, seed, steps, policy, init_state, out, png_dir, fps };
            let s = nspg_agents::render::render(&args)?;
            let paths: Vec<String> = s.written.iter().map(|p| p.display().to_string()).collect();
            eprintln!("wrote {} frames to {}", s.frames, paths.join(", "));
        }
        Command::Bench { what: BenchCommand::Dataset { steps, repeats, no_reference } } => {
            // The same env on both sides, so only the collection and the write differ.
            let envs = [("Hopper-v5", "Hopper-v5"), ("HalfCheetah-v5", "HalfCheetah-v5"), ("Ant-v5", "Ant-v5")];
            let rows = nspg_agents::generate::bench_dataset(&envs, steps, repeats, !no_reference)?;
            print!("{}", nspg_agents::generate::dataset_table(&rows));
        }
        Command::Bench { what: BenchCommand::Render { env, seconds, no_reference, json } } => {
            let rows = nspg_agents::render::bench_render(&env, seconds, !no_reference)?;
            print!("{}", nspg_agents::render::render_table(&rows));
            if let Some(path) = json {
                std::fs::write(&path, serde_json::to_string_pretty(&rows)?).with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Command::Sac { env, kwargs, steps, seed, eval_every, eval_episodes, learning_starts, hidden, threads, save_replay, out } => {
            let kwargs: serde_json::Value = serde_json::from_str(&kwargs).context("--kwargs is not valid JSON")?;
            let agent = nspg_agents::sac::SacConfig { hidden_dims: hidden, learning_starts, ..Default::default() };
            let cfg = nspg_agents::sac::SacRunConfig { steps, seed, eval_every, eval_episodes, threads, save_replay, agent };
            let make_env = || -> anyhow::Result<Box<dyn nspg_envs::Env>> { Ok(nspg_envs::make(&env, &kwargs)?) };
            let s = nspg_agents::sac::train_sac(&make_env, &cfg, &out, false)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        Command::Dataset { what: DatasetCommand::Generate { env, kwargs, steps, seed, policy, noise, out } } => {
            let kwargs: serde_json::Value = serde_json::from_str(&kwargs).context("--kwargs is not valid JSON")?;
            let args = nspg_agents::generate::GenerateArgs { env, kwargs, steps, seed, policy, noise, out };
            let s = nspg_agents::generate::generate(&args)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        Command::Dataset { what: DatasetCommand::Info { file, env } } => {
            print!("{}", nspg_agents::generate::describe(&file, env.as_deref())?);
        }
        Command::Dataset { what: DatasetCommand::Qlearning { file, out } } => {
            let n = nspg_agents::generate::convert_qlearning(&file, &out)?;
            eprintln!("wrote {n} transitions to {}", out.display());
        }
        Command::Quickstart { out, transitions, train_steps, eval_episodes, seed } => {
            let q = nspg_agents::quickstart::QuickstartConfig { transitions, train_steps, eval_episodes, seed };
            let md = nspg_agents::quickstart::quickstart(&out, &q)?;
            println!("{md}");
            println!("report: {}", out.join("report.md").display());
        }
    }
    Ok(())
}
