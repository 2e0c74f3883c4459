//! `nspg dataset`: generate D4RL-style files, describe a file, export its transitions.

use std::path::PathBuf;

use crate::behaviour::generate::{GenerateArgs, convert_qlearning, describe, generate, generate_play, is_play_dataset};

/// The `nspg dataset` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum DatasetCommand {
    /// Collect steps of a behaviour (uniform random, or a trained agent plus noise) in D4RL's
    /// layout; for an OGBench dataset name (cube-single-play-v0, visual-puzzle-3x3-noisy-v0, ...)
    /// the scripted oracles' play data in OGBench's layout, with its -val file.
    Generate(GenerateArgs),
    /// Print a dataset file's arrays, attributes, transitions and returns.
    Info {
        /// The file (.hdf5 or .npz).
        file: PathBuf,
        /// Env id for the D4RL-normalised score (default: the file's env_id attribute).
        #[arg(long)]
        env: Option<String>,
        /// The loader semantics: d4rl (qlearning_dataset) or ogbench (load_dataset); guessed
        /// from the file when not given.
        #[arg(long)]
        format: Option<String>,
        /// Print one JSON object (format, episodes, transitions, obs_shape, obs_dtype,
        /// action_dim, reward_sum, attributes).
        #[arg(long)]
        json: bool,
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

/// Runs one subcommand.
pub fn run(what: DatasetCommand) -> anyhow::Result<()> {
    match what {
        DatasetCommand::Generate(args) if is_play_dataset(&args.env) => {
            let s = generate_play(&args)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) => {
            let s = generate(&args)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Info { file, env, format, json } => {
            let format = match format.as_deref() {
                None => None,
                Some(f) => {
                    Some(nspg_datasets::DatasetFormat::parse(f).ok_or_else(|| anyhow::anyhow!("--format {f}: expected d4rl or ogbench"))?)
                }
            };
            let info = nspg_datasets::dataset_info(&file, format)?;
            if json {
                println!("{}", serde_json::to_string(&info)?);
            } else if info.format == nspg_datasets::DatasetFormat::Ogbench {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                print!("{}", describe(&file, env.as_deref())?);
            }
        }
        DatasetCommand::Qlearning { file, out } => {
            let n = convert_qlearning(&file, &out)?;
            eprintln!("wrote {n} transitions to {}", out.display());
        }
    }
    Ok(())
}
