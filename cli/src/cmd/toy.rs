//! `nspg toy`: the paper's toy example (figure, estimator check, high-mode shares).

use std::path::PathBuf;

use crate::toy::{ToyTrainConfig, run_toy};

/// Arguments of `nspg toy`.
#[derive(Debug, Clone, clap::Args)]
pub struct ToyArgs {
    /// Output folder.
    #[arg(long, default_value = "runs/toy")]
    pub out: PathBuf,
    /// The training runs.
    #[command(flatten)]
    pub config: ToyTrainConfig,
}

/// Runs the toy and prints its metrics.
pub fn run(args: &ToyArgs) -> anyhow::Result<()> {
    let m = run_toy(&args.out, &args.config)?;
    println!("{}", serde_json::to_string_pretty(&m)?);
    Ok(())
}
