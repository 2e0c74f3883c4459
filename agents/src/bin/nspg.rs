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
        /// An .npz with qpos and qvel to start from instead of the seeded reset noise.
        #[arg(long)]
        init_state: Option<PathBuf>,
        /// Output .npz (keys obs, reward, terminated, truncated, qpos, qvel, info/*).
        #[arg(long)]
        out: PathBuf,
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
        #[arg(long, default_value_t = 5000)]
        steps: usize,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Single-env steps/s beside the raw mj_step bound and Gymnasium (same run).
    Envs {
        /// Env ids to run (default: the four v5 locomotion envs).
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
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::List => {
            for id in nspg_envs::ids() {
                let reg = nspg_envs::registration(id)?;
                println!("{id:<28} max_episode_steps={:<5} {}", reg.max_episode_steps, reg.description);
            }
        }
        Command::Rollout { env, kwargs, seed, actions, init_state, out } => {
            let kwargs: serde_json::Value = serde_json::from_str(&kwargs).context("--kwargs is not valid JSON")?;
            let args = nspg_agents::rollout::RolloutArgs { env, kwargs, seed, actions, init_state, out };
            let t = nspg_agents::rollout::rollout(&args)?;
            eprintln!("wrote {} steps to {}", t.reward.len(), args.out.display());
        }
        Command::Bench { what: BenchCommand::Envs { env, steps, repeats, no_reference, json } } => {
            let rows = nspg_agents::bench::bench_envs(&env, steps, repeats.max(1), !no_reference)?;
            print!("{}", nspg_agents::bench::env_table(&rows));
            if let Some(path) = json {
                std::fs::write(&path, serde_json::to_string_pretty(&rows)?)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Command::Quickstart { out, steps, seed } => {
            let md = nspg_agents::quickstart::quickstart(&out, steps, seed)?;
            println!("{md}");
            println!("report: {}", out.join("report.md").display());
        }
    }
    Ok(())
}
