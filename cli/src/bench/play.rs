//! `nspg bench play`: state play-data generation with 1 and 2 threads, beside the env alone on
//! the generated states and OGBench's generator loop, in the same run.

use serde::Serialize;

use crate::table::Table;

/// One row of `nspg bench play`.
#[derive(Debug, Clone, Serialize)]
pub struct PlayBenchRow {
    /// What was timed.
    pub name: String,
    /// Worker threads (1 for the references).
    pub threads: usize,
    /// Rows (steps) per second.
    pub steps_per_s: f64,
    /// For generation: the share of the workers' time spent inside the env's step, over 0.9 (the
    /// target "≥ 0.9 × env × threads", measured inside the same run; ≥ 1 meets it).
    pub target: Option<f64>,
}

/// State play-data generation (`nspg dataset generate --env NAME`) with 1 and 2 threads, the same
/// env stepped alone with random actions (the bound the generator's target is set against), and
/// OGBench's generator loop with its own env and oracles (`cli/src/bench/ogbench_play.py`).
pub fn bench_play(dataset: &str, episodes: usize, episode_steps: usize, with_reference: bool) -> anyhow::Result<Vec<PlayBenchRow>> {
    use nspg_behaviour::play::{PlayConfig, PlayDataset, generate_play};
    let ds = PlayDataset::parse(dataset)?;
    anyhow::ensure!(!ds.visual, "nspg bench play measures state datasets (visual generation is render-bound: see the README)");
    anyhow::ensure!(episodes >= 1 && episode_steps >= 2, "--episodes must be at least 1 and --episode-steps at least 2");
    let dir = tempfile::tempdir()?;
    // Compile the scene once, untimed: every later make copies it (the first measurement would
    // otherwise pay seconds of mesh parsing).
    drop(nspg_envs::manipulation::make_manip(&ds.env_id, &serde_json::Value::Null)?);
    let mut rows = Vec::new();
    let mut replay = None;
    for threads in [1usize, 2] {
        let path = dir.path().join(format!("{dataset}-{threads}.npz"));
        let mut cfg = PlayConfig::new(dataset, &path);
        (cfg.episodes, cfg.val_episodes, cfg.episode_steps, cfg.threads) = (episodes, 0, episode_steps, threads);
        let s = generate_play(&cfg, &mut |_| {})?;
        if replay.is_none() {
            // The env alone on the same states and actions (the target's denominator).
            let rate = nspg_behaviour::play::replay_rate(&cfg, &path)?;
            rows.push(PlayBenchRow {
                name: format!("{} alone on the generated states", ds.env_id),
                threads: 1,
                steps_per_s: rate,
                target: None,
            });
            replay = Some(rate);
        }
        rows.push(PlayBenchRow {
            name: "nspg dataset generate".into(),
            threads,
            steps_per_s: s.steps_per_second,
            target: Some(s.env_share() / 0.9),
        });
    }
    if with_reference {
        const SCRIPT: &str = include_str!("ogbench_play.py");
        let out = dir.path().join("ogbench.npz").display().to_string();
        let args = [ds.env_id.clone(), episodes.to_string(), episode_steps.to_string(), out];
        match crate::python::run_json_script(SCRIPT, &args, &[("MUJOCO_GL", "egl")], "steps_per_s") {
            Ok(r) => rows.push(PlayBenchRow { name: "ogbench 1.2.2 generator loop".into(), threads: 1, steps_per_s: r, target: None }),
            Err(e) => eprintln!("ogbench reference not run: {e}"),
        }
    }
    Ok(rows)
}

/// The play rows as a Markdown table with the targets' ratios.
pub fn play_table(rows: &[PlayBenchRow]) -> String {
    let env = rows.first().map_or(f64::NAN, |r| r.steps_per_s);
    let reference = rows.iter().find(|r| r.name.starts_with("ogbench")).map(|r| r.steps_per_s);
    let mut t = Table::new(["generator", "threads", "steps/s", "env share / 0.9 (same run)", "/ (0.9 × replay × threads)", "/ ogbench"]);
    for r in rows {
        let share = r.target.map_or("-".into(), |t| format!("{t:.2}"));
        let replay = if r.name.starts_with("nspg") { format!("{:.2}", r.steps_per_s / (0.9 * env * r.threads as f64)) } else { "-".into() };
        let vs = reference.filter(|_| !r.name.starts_with("ogbench")).map_or("-".into(), |x| format!("{:.2}×", r.steps_per_s / x));
        t.row([r.name.clone(), r.threads.to_string(), format!("{:.0}", r.steps_per_s), share, replay, vs]);
    }
    t.markdown()
}
