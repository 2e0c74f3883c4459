//! `nspg dataset`: generate D4RL-style files, describe a file, export its transitions.

use std::path::PathBuf;

use crate::behaviour::generate::{GenerateArgs, convert_qlearning, describe, generate};

/// The `nspg dataset` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum DatasetCommand {
    /// Collect steps of a behaviour (uniform random, or a trained agent plus noise) in D4RL's layout.
    Generate(GenerateArgs),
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

/// Runs one subcommand.
pub fn run(what: DatasetCommand) -> anyhow::Result<()> {
    match what {
        DatasetCommand::Generate(args) => {
            let s = generate(&args)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Info { file, env } => print!("{}", describe(&file, env.as_deref())?),
        DatasetCommand::Qlearning { file, out } => {
            let n = convert_qlearning(&file, &out)?;
            eprintln!("wrote {n} transitions to {}", out.display());
        }
    }
    Ok(())
}
