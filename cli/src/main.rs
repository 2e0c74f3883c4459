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

/// Keeps libtorch's allocation failures (a panic inside tch, which `nspg train` turns into an
/// error naming the batch size and widths) off stderr; every other panic is reported as usual.
fn quiet_allocation_failures() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !nspg_agents::train::is_allocation_failure(info.payload()) {
            default(info);
        }
    }));
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", nspg_cli::error_report(&e));
            if e.backtrace().status() == std::backtrace::BacktraceStatus::Captured {
                eprintln!("\nStack backtrace:\n{}", e.backtrace());
            }
            std::process::ExitCode::FAILURE
        }
    }
}

/// Runs the command, an allocation failure (a libtorch panic) turned into an error.
fn run() -> anyhow::Result<()> {
    #[cfg(unix)]
    default_sigpipe();
    quiet_allocation_failures();
    nspg_agents::tune_allocator();
    let command = Cli::parse().command;
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| nspg_cli::cmd::run(command))) {
        Ok(r) => r,
        // An allocation failure that `nspg train` did not already turn into an error.
        Err(p) if nspg_agents::train::is_allocation_failure(p.as_ref()) => {
            let msg = p.downcast_ref::<String>().map_or("", String::as_str);
            let what = msg
                .split("can't allocate memory: ")
                .nth(1)
                .and_then(|r| r.split(". Error code").next())
                .unwrap_or("see --help for the sizes");
            anyhow::bail!("out of memory: libtorch could not allocate a tensor ({what})")
        }
        Err(p) => std::panic::resume_unwind(p),
    }
}
