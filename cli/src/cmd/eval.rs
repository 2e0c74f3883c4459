//! `nspg eval`: a saved policy's score on an env with its task's protocol: the D4RL-normalised
//! score where the id has reference scores, the success rate (×100) where the env reports
//! `success`, over OGBench's evaluation tasks for goal-conditioned ids, else the return.

use std::path::{Path, PathBuf};

use anyhow::Context;
use nspg_envs::{Env, EnvError, ResetOptions, make, normalized_score, registration};
use serde::Serialize;
use tch::Device;

use nspg_agents::config::RunConfig;
use nspg_agents::eval::{Episodes, run_episodes_in_waves};
use nspg_envs::stats::Divisor;

/// Arguments of `nspg eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// The policy: a `nspg train` run folder or one of its checkpoints, or a SAC snapshot folder.
    #[arg(long)]
    pub policy: PathBuf,
    /// The env id (default: the run's task; required for a SAC snapshot).
    #[arg(long)]
    pub env: Option<String>,
    /// Env keyword arguments as a JSON object (default: the run's recorded `train.env_kwargs`).
    #[arg(long, value_parser = crate::cmd::parse_json)]
    pub env_kwargs: Option<serde_json::Value>,
    /// Episodes (for goal-conditioned ids: per task).
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Reset seed of the first episode (episode i gets seed + i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// OGBench evaluation tasks of a goal-conditioned id, comma separated (default: 1,2,3,4,5).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Option<Vec<usize>>,
    /// Candidates per state of a nsac or dac policy's argmax-Q action choice (default: the run's
    /// `agent.eval_candidates`; 1 acts with one sample of the actor, as bc does).
    #[arg(long, value_parser = clap::value_parser!(i64).range(1..=nspg_agents::checkpoint::MAX_EVAL_CANDIDATES))]
    pub candidates: Option<i64>,
    /// Records one episode (the first episode's seed, the first task) as a GIF at this path.
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// Prints the result as one JSON object instead of the summary lines.
    #[arg(long)]
    pub json: bool,
    /// libtorch intra-op threads for the policy (default: 1 for a state policy, libtorch's one per
    /// core for a pixel one). One thread is faster for the small MLP policies, on an idle machine
    /// too (the envs step on the other cores), and much faster beside another busy process, where
    /// libtorch's OpenMP threads spin at each parallel region waiting for a core the other holds.
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=1024))]
    pub threads: Option<i32>,
}

/// How the score is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// D4RL's normalised score, ×100: 100 (return − random) / (expert − random).
    D4rlNormalized,
    /// The share of episodes whose final step reported `success`, ×100.
    SuccessRate,
    /// The undiscounted return.
    Return,
}

/// One task's episodes (goal-conditioned ids have one per evaluation task).
#[derive(Debug, Clone, Serialize)]
pub struct TaskResult {
    /// The OGBench task id (None for ids without evaluation tasks).
    pub task: Option<usize>,
    /// Mean score of its episodes.
    pub mean: f64,
    /// Every episode's score.
    pub scores: Vec<f64>,
    /// Every episode's outcome.
    #[serde(flatten)]
    pub episodes: Episodes,
}

/// What `nspg eval` reports (`--json` prints it).
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    /// The env id.
    pub env: String,
    /// Its keyword arguments.
    pub env_kwargs: serde_json::Value,
    /// The policy path.
    pub policy: PathBuf,
    /// How each episode's score is computed.
    pub protocol: Protocol,
    /// Candidates per state the policy chose its action among (nsac and dac; None for policies
    /// that choose none).
    pub candidates: Option<i64>,
    /// Mean score over all episodes.
    pub mean: f64,
    /// Standard deviation (population) of the episode scores.
    pub std: f64,
    /// Episodes in all.
    pub episodes: usize,
    /// Every episode's return, in order (tasks one after the other).
    pub returns: Vec<f64>,
    /// Every episode's score, in the same order.
    pub scores: Vec<f64>,
    /// Per task.
    pub tasks: Vec<TaskResult>,
    /// The libtorch intra-op threads the policy ran with (`--threads`, or the default for its kind).
    pub threads: i32,
}

/// `nspg eval`: evaluates and prints the result.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let r = evaluate_policy(args)?;
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    let what = match r.protocol {
        Protocol::D4rlNormalized => "D4RL normalised score (×100; D4RL's get_normalized_score gives the fraction)",
        Protocol::SuccessRate => "success rate (×100)",
        Protocol::Return => "return",
    };
    let choice = match r.candidates {
        Some(1) => ", acting with one actor sample".to_string(),
        Some(n) => format!(", acting with the argmax of the critic over {n} candidates"),
        None => String::new(),
    };
    println!("{} on {}: {what} {:.2} ± {:.2} over {} episodes{choice}", r.policy.display(), r.env, r.mean, r.std, r.episodes);
    for t in &r.tasks {
        if let Some(id) = t.task {
            println!("  task {id}: {:.2} over {} episodes", t.mean, t.scores.len());
        }
    }
    let returns: Vec<String> = r.returns.iter().map(|x| format!("{x:.1}")).collect();
    println!("returns: {}", returns.join(" "));
    if let Some(v) = &args.video {
        eprintln!("wrote {}", v.display());
    }
    Ok(())
}

/// The run folder a policy path belongs to, if any: the folder itself (it holds `config.toml`)
/// or the run of a `checkpoints/step-N` folder.
fn run_dir_of(policy: &Path) -> Option<PathBuf> {
    std::iter::successors(Some(policy), |p| p.parent()).take(3).find(|p| p.join("config.toml").is_file()).map(Path::to_path_buf)
}

/// Whether `env` has OGBench evaluation tasks that `--tasks` picks from: it accepts a
/// `task_id` and its id does not fix one (`-singletask`).
fn has_eval_tasks(env: &mut dyn Env, id: &str) -> anyhow::Result<bool> {
    if id.contains("-singletask") {
        return Ok(false);
    }
    match env.reset(Some(0), &ResetOptions { task_id: Some(1), ..ResetOptions::default() }) {
        Ok(_) => Ok(true),
        Err(EnvError::BadResetOption { .. }) => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// Mean and population standard deviation over episodes (NumPy's `np.std`, as OGBench and D4RL
/// report an evaluation).
fn mean_std(xs: &[f64]) -> (f64, f64) {
    nspg_envs::stats::mean_std(xs, Divisor::Population)
}

/// The whole `nspg eval`: loads the policy, runs the episodes on the native vector env, and
/// records the video when asked.
pub fn evaluate_policy(args: &EvalArgs) -> anyhow::Result<EvalReport> {
    anyhow::ensure!(args.episodes > 0, "--episodes must be at least 1 (got 0)");
    anyhow::ensure!(args.policy.exists(), "--policy {}: no such file or folder", args.policy.display());
    if let Some(t) = &args.tasks {
        let mut seen = std::collections::BTreeSet::new();
        if let Some(d) = t.iter().find(|&&k| !seen.insert(k)) {
            anyhow::bail!("--tasks: task {d} is given twice");
        }
    }
    let run_cfg: Option<RunConfig> = match run_dir_of(&args.policy) {
        Some(dir) => {
            let path = dir.join("config.toml");
            let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
            Some(toml::from_str(&text).with_context(|| format!("{}: not a run config", path.display()))?)
        }
        None => None,
    };
    let env_id = match (&args.env, &run_cfg) {
        (Some(e), _) => e.clone(),
        (None, Some(c)) => c.train.task.clone(),
        (None, None) => anyhow::bail!("{}: not a `nspg train` run, so give the env with --env ID", args.policy.display()),
    };
    registration(&env_id)?;
    let kwargs = match (&args.env_kwargs, &run_cfg) {
        (Some(k), _) => k.clone(),
        (None, Some(c)) => serde_json::to_value(&c.train.env_kwargs)?,
        (None, None) => serde_json::Value::Object(Default::default()),
    };
    // SAC snapshots act deterministically (tanh of the mean), as SAC is evaluated; the
    // diffusion agents' candidate sampling draws from libtorch's generator, seeded here.
    let policy = nspg_agents::checkpoint::load_any_with_candidates(&args.policy, false, args.candidates)?;
    tch::manual_seed(args.seed as i64);
    let mut probe = make(&env_id, &kwargs)?;
    // A state policy's forward passes are small: one libtorch thread, measured faster than two
    // on a 2-core machine idle (50 cube episodes of NSAC, 10 candidates: 8.0 s against 10.1 s)
    // and 4.6x faster beside a busy process. A pixel policy's encoder (the env's observations
    // are images) keeps libtorch's default.
    let pixels = probe.observation_space().shape.len() > 1;
    match (args.threads, pixels) {
        (Some(n), _) => tch::set_num_threads(n),
        (None, false) => tch::set_num_threads(1),
        (None, true) => {}
    }
    let threads = tch::get_num_threads();
    nspg_agents::eval::policy::check_dims(
        policy.as_ref(),
        &args.policy,
        &env_id,
        probe.observation_space().size(),
        probe.action_space().size(),
    )?;
    let goal_tasks = has_eval_tasks(probe.as_mut(), &env_id)?;
    let tasks: Vec<Option<usize>> = match (&args.tasks, goal_tasks) {
        (None, false) => vec![None],
        (None, true) => (1..=5).map(Some).collect(),
        (Some(_), false) => anyhow::bail!("--tasks: {env_id} has no OGBench evaluation tasks to choose (singletask ids fix theirs)"),
        (Some(t), true) if t.is_empty() => anyhow::bail!("--tasks: no task ids given"),
        (Some(t), true) => t.iter().copied().map(Some).collect(),
    };
    drop(probe);
    let bar = indicatif::ProgressBar::new((args.episodes * tasks.len()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} eval {pos}/{len} episodes [{elapsed_precise}] {wide_bar}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut results = Vec::with_capacity(tasks.len());
    for task in &tasks {
        let options = ResetOptions { task_id: *task, ..ResetOptions::default() };
        let make_env = || Ok(make(&env_id, &kwargs)?);
        let episodes =
            run_episodes_in_waves(policy.as_ref(), &make_env, args.episodes, args.seed, &options, Device::Cpu, &mut || bar.inc(1))
                .with_context(|| match task {
                    Some(t) => format!("evaluating task {t}"),
                    None => "evaluating".into(),
                })?;
        results.push((*task, episodes));
    }
    bar.finish_and_clear();
    let with_success = results.iter().all(|(_, e)| e.success.iter().all(Option::is_some));
    let protocol = if with_success {
        Protocol::SuccessRate
    } else if registration(&env_id)?.ref_scores.is_some() {
        Protocol::D4rlNormalized
    } else {
        Protocol::Return
    };
    let mut tasks_out = Vec::with_capacity(results.len());
    for (task, episodes) in results {
        let scores: Vec<f64> = match protocol {
            Protocol::SuccessRate => episodes.success.iter().map(|s| if *s == Some(true) { 100.0 } else { 0.0 }).collect(),
            Protocol::D4rlNormalized => {
                episodes.returns.iter().map(|&r| normalized_score(&env_id, r).map(|s| s.unwrap_or(r))).collect::<Result<_, _>>()?
            }
            Protocol::Return => episodes.returns.clone(),
        };
        tasks_out.push(TaskResult { task, mean: mean_std(&scores).0, scores, episodes });
    }
    let scores: Vec<f64> = tasks_out.iter().flat_map(|t| t.scores.iter().copied()).collect();
    let returns: Vec<f64> = tasks_out.iter().flat_map(|t| t.episodes.returns.iter().copied()).collect();
    let (mean, std) = mean_std(&scores);
    if let Some(video) = &args.video {
        record_video(args, &env_id, &kwargs, tasks[0], video)?;
    }
    Ok(EvalReport {
        env: env_id,
        env_kwargs: kwargs,
        policy: args.policy.clone(),
        protocol,
        candidates: policy.eval_candidates(),
        mean,
        std,
        episodes: scores.len(),
        returns,
        scores,
        tasks: tasks_out,
        threads,
    })
}

/// Records one episode of the policy (reset seed `args.seed`, task `task`) as a GIF.
fn record_video(args: &EvalArgs, env_id: &str, kwargs: &serde_json::Value, task: Option<usize>, out: &Path) -> anyhow::Result<()> {
    let max_steps = registration(env_id)?.max_episode_steps;
    let render_args = crate::cmd::render::RenderArgs {
        env: env_id.to_string(),
        kwargs: kwargs.clone(),
        seed: args.seed,
        steps: max_steps,
        policy: Some(args.policy.clone()),
        candidates: args.candidates,
        init_state: None,
        out: Some(out.to_path_buf()),
        png_dir: None,
        fps: None,
    };
    let options = ResetOptions { task_id: task, ..ResetOptions::default() };
    let (frames, dt) = crate::cmd::render::record_episode_with(&render_args, &options, false)?;
    crate::cmd::render::write_gif(out, &frames, (1.0 / dt).min(50.0))
}
