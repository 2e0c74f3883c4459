//! `nspg quickstart`: the main end-to-end job of the README. It generates a small random-policy
//! dataset from each locomotion env and a medium-level Hopper dataset from the committed SAC
//! behaviour policy (D4RL's HDF5 layout, `nspg dataset generate`), trains NSAC on the medium one
//! with CPU-sized networks, evaluates it on `hopper-medium-v2` with the paper's protocol
//! (D4RL-normalised score), times the envs, and writes `report.md` / `report.json` beside the
//! run directory.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nspg_datasets::read_arrays;

use nspg_behaviour::generate::{DatasetSummary, GenerateConfig, generate};

/// A random-policy dataset of `env` in D4RL's layout (HDF5 or, for a `.npz` path, npz).
pub fn random_dataset(env: &str, steps: usize, seed: u64, path: &Path) -> anyhow::Result<DatasetSummary> {
    let args = GenerateConfig {
        env: env.to_string(),
        kwargs: serde_json::Value::Null,
        steps: Some(steps),
        seed,
        policy: None,
        noise: None,
        play: Default::default(),
        out: path.to_path_buf(),
    };
    Ok(generate(&args, &mut |_| {})?)
}

/// Quickstart sizes.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct QuickstartConfig {
    /// Transitions collected per env.
    #[arg(long, default_value_t = QuickstartConfig::default().transitions)]
    pub transitions: usize,
    /// NSAC gradient steps (0 skips training).
    #[arg(long, default_value_t = QuickstartConfig::default().train_steps)]
    pub train_steps: i64,
    /// Evaluation episodes per evaluation.
    #[arg(long, default_value_t = QuickstartConfig::default().eval_episodes)]
    pub eval_episodes: usize,
    /// Seed.
    #[arg(long, default_value_t = QuickstartConfig::default().seed)]
    pub seed: u64,
}

/// Arguments of `nspg quickstart`.
#[derive(Debug, Clone, clap::Args)]
pub struct QuickstartArgs {
    /// Output folder.
    #[arg(long, default_value = "runs/quickstart")]
    pub out: PathBuf,
    /// The sizes.
    #[command(flatten)]
    pub sizes: QuickstartConfig,
}

/// `nspg quickstart`: runs the job and prints the report.
pub fn run(args: &QuickstartArgs) -> anyhow::Result<()> {
    let md = quickstart(&args.out, &args.sizes)?;
    println!("{md}");
    println!("report: {}", args.out.join("report.md").display());
    Ok(())
}

impl Default for QuickstartConfig {
    fn default() -> Self {
        Self { transitions: 20_000, train_steps: 3000, eval_episodes: 5, seed: 0 }
    }
}

/// The NSAC config of the quickstart: the paper's algorithm with CPU-sized networks.
pub fn quick_nsac_config(dataset: &Path, task: &str, q: &QuickstartConfig) -> anyhow::Result<nspg_agents::config::RunConfig> {
    let sets = vec![
        "agent.hidden_dims=[128, 128, 128]".to_string(),
        "agent.num_critics=5".into(),
        "agent.num_target_samples=4".into(),
        "agent.eval_candidates=10".into(),
        "agent.lambda=3.0".into(),
        "agent.rho=1.0".into(),
        format!("train.dataset={}", toml::Value::String(dataset.display().to_string())),
        format!("train.steps={}", q.train_steps),
        format!("train.seed={}", q.seed),
        "train.batch_size=256".into(),
        format!("train.eval_every={}", (q.train_steps / 3).max(1)),
        format!("train.eval_episodes={}", q.eval_episodes),
        // The final score averages all three evaluations.
        format!("train.final_window={}", q.train_steps.max(1)),
        "train.log_every=100".into(),
        format!("train.checkpoint_every={}", q.train_steps.max(1)),
        "train.reward_tune=\"iql_locomotion\"".into(),
    ];
    Ok(nspg_agents::config::resolve_config(nspg_agents::algo::agent::Algo::Nsac, task, None, &sets)?)
}

/// Runs the quickstart into `out_dir` and returns the report's Markdown.
pub fn quickstart(out_dir: &Path, q: &QuickstartConfig) -> anyhow::Result<String> {
    let (steps, seed) = (q.transitions, q.seed);
    let (min, max) = (nspg_behaviour::generate::MIN_STEPS, nspg_behaviour::generate::MAX_STEPS);
    anyhow::ensure!((min..=max).contains(&steps), "--transitions {steps} is outside {min}..={max}");
    std::fs::create_dir_all(out_dir)?;
    let ids = ["HalfCheetah-v5", "hopper-random-v2", "Walker2d-v5", "Ant-v5"];
    let mut summaries = Vec::new();
    for id in ids {
        let path = out_dir.join(format!("{id}_random.hdf5"));
        let summary = random_dataset(id, steps, seed, &path)?;
        // Read the file back: the dataset must round-trip exactly.
        let back = read_arrays(&path)?;
        let n = back.get("rewards").map(|a| a.shape()[0]).unwrap_or(0);
        anyhow::ensure!(n == summary.transitions, "{}: wrote {} transitions, read {n}", path.display(), summary.transitions);
        summaries.push(summary);
    }
    // Medium-level data: the committed SAC behaviour policy, sampled from its Gaussian (D4RL's way).
    let task = "hopper-medium-v2";
    let policy_dir = out_dir.join("behaviour").join("hopper-sac-medium");
    let (policy_step, policy_return) = nspg_behaviour::builtin::HOPPER_MEDIUM.write(&policy_dir)?;
    let data = out_dir.join(format!("{task}_sac.hdf5"));
    let args = GenerateConfig {
        env: task.to_string(),
        kwargs: serde_json::Value::Null,
        steps: Some(steps),
        seed,
        policy: Some(policy_dir.clone()),
        noise: None,
        play: Default::default(),
        out: data.clone(),
    };
    let bar = crate::progress::Bar::new();
    summaries.push(generate(&args, &mut |p| bar.update(p))?);
    let mut train_md = String::new();
    let mut train_json = serde_json::Value::Null;
    if q.train_steps > 0 {
        let cfg = quick_nsac_config(&data, task, q)?;
        let run_dir = out_dir.join("nsac-hopper-medium");
        let t0 = std::time::Instant::now();
        // The quickstart is rerun as a whole: its own run folder is replaced, not refused.
        let opts = nspg_agents::train::TrainOptions { force: true, ..Default::default() };
        let summary = crate::cmd::train::train_with_bar(&cfg, &run_dir, opts, false)?;
        let secs = t0.elapsed().as_secs_f64();
        let _ = writeln!(train_md, "\n## NSAC on {task} (SAC behaviour data, CPU-sized networks)\n");
        let _ = writeln!(
            train_md,
            "- data: {steps} steps of the committed SAC snapshot `behaviour/policies/hopper-sac-medium` (SAC step {policy_step}, evaluation return {policy_return:.0})"
        );
        let _ = writeln!(
            train_md,
            "- {} gradient steps in {secs:.0} s ({:.1} steps/s), run directory `{}`",
            summary.steps,
            summary.steps as f64 / secs,
            run_dir.display()
        );
        let evals: Vec<String> = summary.evals.iter().map(|(s, v)| format!("{s}: {v:.1}")).collect();
        let _ = writeln!(train_md, "- evaluations (step: D4RL-normalised score, {} episodes each): {}", q.eval_episodes, evals.join(", "));
        if let Some(f) = summary.final_score {
            let n = cfg.final_evaluations();
            let _ = writeln!(
                train_md,
                "- final score (the mean of the {n} evaluation(s) in the last {} steps, `train.final_window`): **{f:.1}**",
                cfg.train.final_window
            );
        }
        let _ = writeln!(train_md, "- learning curves: `{}`", run_dir.join("curves.png").display());
        train_json = serde_json::to_value(&summary)?;
    }
    let mut md = String::from("# nspg quickstart report\n\n## Datasets\n\n");
    md += "D4RL layout (HDF5: observations, actions, rewards, terminals, timeouts, infos/qpos, infos/qvel), made by `nspg dataset generate`: uniform random actions for the four envs, and the committed SAC behaviour policy for hopper-medium-v2.\n\n";
    md += "| env | transitions | episodes | mean return | D4RL score | file |\n|---|---|---|---|---|---|\n";
    for s in &summaries {
        let score = s.normalized_score.map_or("n/a".to_string(), |x| format!("{x:.1}"));
        let _ =
            writeln!(md, "| {} | {} | {} | {:.1} | {score} | {} |", s.env, s.transitions, s.episodes, s.mean_return, s.dataset.display());
    }
    md += &train_md;
    // No env speed table here: a run short enough for a quickstart gives figures that mean
    // nothing on a shared machine (seen: faster than the raw bound). The benchmarks measure it.
    md += "\n## Env speed\n\nNot measured here: `nspg bench envs` times the envs against the raw `mj_step` bound and Gymnasium, interleaved over repeated runs (the book's results page \"Env step speed\", `docs/src/results/env-speed.md`).\n";
    std::fs::write(out_dir.join("report.md"), &md)?;
    let json = serde_json::json!({"datasets": summaries, "training": train_json});
    std::fs::write(out_dir.join("report.json"), serde_json::to_string_pretty(&json)?)?;
    Ok(md)
}
