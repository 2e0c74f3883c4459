//! The `nspg` command line: parses the arguments and hands the command to `nspg_cli::cmd`, where
//! each command's arguments and work live.

use clap::Parser;

#[derive(Parser)]
#[command(name = "nspg", version, about = "MuJoCo envs, offline datasets and diffusion-policy agents (NSAC)")]
struct Cli {
    #[command(subcommand)]
    command: nspg_cli::cmd::Command,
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
    nspg_agents::tune_allocator();
    nspg_cli::cmd::run(Cli::parse().command)
}
