//! `nspg sweep`: run a grid of training runs on a local process pool or a Slurm cluster, and
//! report where each cell stands.

use std::path::PathBuf;

use crate::sweep::pool::{SweepRunArgs, run_pool};
use crate::sweep::slurm::{SweepSlurmArgs, submit};
use crate::sweep::status::{DEFAULT_STALE_SECS, format_status, sweep_status};

/// Arguments of `nspg sweep status`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepStatusArgs {
    /// The sweep's folder (`--out` of `sweep run` / `sweep slurm`).
    pub dir: PathBuf,
    /// A heartbeat older than this many seconds means the cell's process is gone.
    #[arg(long, default_value_t = DEFAULT_STALE_SECS)]
    pub stale_after: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The `nspg sweep` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum SweepCommand {
    /// Train every cell on a bounded local process pool; finished cells are skipped, killed ones
    /// resume from their checkpoints.
    Run(SweepRunArgs),
    /// Write an sbatch job-array script (one task per cell) and submit it; prints the job id.
    Slurm(SweepSlurmArgs),
    /// Per cell: done, running, stale, failed or not started, with the last evaluation.
    Status(SweepStatusArgs),
}

/// Runs one `nspg sweep` subcommand.
pub fn run(what: SweepCommand) -> anyhow::Result<()> {
    let exe = std::env::current_exe().map_err(|e| anyhow::anyhow!("finding the nspg executable: {e}"))?;
    match what {
        SweepCommand::Run(a) => {
            let s = run_pool(&a, &exe)?;
            println!(
                "{} cells trained, {} already done, {} running elsewhere; `nspg report {}` makes the tables",
                s.finished.len(),
                s.skipped_done.len(),
                s.skipped_running.len(),
                a.out.display()
            );
            Ok(())
        }
        SweepCommand::Slurm(a) => {
            let (script, id) = submit(&a, &exe)?;
            match id {
                Some(id) => println!("{id}"),
                None => eprintln!("wrote {} (not submitted: --dry-run)", script.display()),
            }
            Ok(())
        }
        SweepCommand::Status(a) => {
            let rows = sweep_status(&a.dir, a.stale_after)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                print!("{}", format_status(&rows));
            }
            Ok(())
        }
    }
}
