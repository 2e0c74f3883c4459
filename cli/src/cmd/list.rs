//! `nspg list`: the registered environment ids.

/// Prints every registered id with its episode limit and description.
pub fn run() -> anyhow::Result<()> {
    for id in nspg_envs::ids() {
        let reg = nspg_envs::registration(id)?;
        println!("{id:<28} max_episode_steps={:<5} {}", reg.max_episode_steps, reg.description);
    }
    Ok(())
}
