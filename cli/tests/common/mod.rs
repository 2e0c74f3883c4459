//! What several integration tests share.

use nspg_agents::train::TrainOptions;

/// The library's training loop without progress reports, its error as the binary shows it.
pub fn train(
    cfg: &nspg_agents::config::RunConfig,
    dir: &std::path::Path,
    opts: TrainOptions,
) -> anyhow::Result<nspg_agents::train::RunSummary> {
    Ok(nspg_agents::train::train(cfg, dir, opts, &mut |_| {})?)
}
