//! `nspg sac`: a SAC behaviour policy trained online, with a snapshot per evaluation.

use std::path::PathBuf;

use crate::behaviour::sac::{SacRunConfig, train_sac};

/// Arguments of `nspg sac`.
#[derive(Debug, Clone, clap::Args)]
pub struct SacArgs {
    /// The env id, e.g. Hopper-v5 (actions must be in [-1, 1]).
    #[arg(long)]
    pub env: String,
    /// Keyword arguments as a JSON object.
    #[arg(long, default_value = "{}", value_parser = crate::cmd::parse_json)]
    pub kwargs: serde_json::Value,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// The run.
    #[command(flatten)]
    pub run: SacRunConfig,
}

/// Trains and prints the summary.
pub fn run(args: &SacArgs) -> anyhow::Result<()> {
    let make_env = || -> anyhow::Result<Box<dyn nspg_envs::Env>> { Ok(nspg_envs::make(&args.env, &args.kwargs)?) };
    let s = train_sac(&make_env, &args.run, &args.out, false)?;
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(())
}
