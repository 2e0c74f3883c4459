//! `nspg list`: the registered environment ids.

use std::fmt::Write as _;
use std::io::Write as _;

/// Prints every registered id with its episode limit and description.
///
/// The listing goes out in one write: `nspg list | head` then never meets a pipe that `head`
/// closed half-way (under `set -o pipefail` that was an exit status of 141 some of the time).
pub fn run() -> anyhow::Result<()> {
    let mut out = String::new();
    for id in nspg_envs::ids() {
        let reg = nspg_envs::registration(id)?;
        writeln!(out, "{id:<28} max_episode_steps={:<5} {}", reg.max_episode_steps, reg.description)?;
    }
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(out.as_bytes())?;
    stdout.flush()?;
    Ok(())
}
