//! `nspg train`: resolves the run's config from the preset, a file and the flags, picks the run
//! folder and trains.

use std::path::PathBuf;

use nspg_agents::algo::agent::Algo;
use nspg_agents::config::{RunConfig, resolve_config};
use nspg_agents::train::{RunSummary, TrainOptions, train};

/// Arguments of `nspg train`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {
    /// nsac, dac, bc, or a baseline: rebrac, iql, fql.
    #[arg(long)]
    pub algo: Algo,
    /// Task id (a registered env, e.g. hopper-medium-v2); selects the preset.
    #[arg(long)]
    pub task: String,
    /// Dataset (D4RL HDF5, or .npz with D4RL key names).
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// A TOML file with [train] and [agent] tables, applied over the preset.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Gradient steps.
    #[arg(long)]
    pub steps: Option<i64>,
    /// Any field, e.g. --set agent.lambda=30 --set train.eval_every=5000 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Keyword arguments of the evaluation env as a JSON object, e.g. '{"obs_type": "pixels",
    /// "width": 64, "height": 64, "render_quality": "fast"}' (default: those the dataset records).
    #[arg(long, value_parser = crate::cmd::parse_json)]
    pub env_kwargs: Option<serde_json::Value>,
    /// Train although --env-kwargs asks for another render preset than the dataset was made with.
    #[arg(long)]
    pub allow_preset_mismatch: bool,
    /// Run directory (default runs/<task>-<algo>-s<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Resume or replace.
    #[command(flatten)]
    pub options: TrainFlags,
}

/// How a training call runs (not part of the run's config): [`TrainOptions`]' flags.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct TrainFlags {
    /// Continue the run in --out from its latest checkpoint; a folder without a checkpoint yet (a
    /// new folder, or a run killed before its first checkpoint) starts the run, unless its
    /// config.toml differs from the requested config.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace a run already in the run directory (it is removed once the new run's first
    /// checkpoint is safely written). Without it (or `resume`), an existing run is an error.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// libtorch intra-op threads for this call (overrides train.threads; not part of the run's
    /// config, so a resumed run may use another count).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=1024))]
    pub threads: Option<i32>,
}

impl TrainFlags {
    /// The library's options.
    pub fn options(&self) -> TrainOptions {
        TrainOptions { resume: self.resume, force: self.force, threads: self.threads, stop_after: None }
    }
}

/// Trains `cfg` in `run_dir` with a progress bar (none when `quiet`), drawing the learning curves
/// (`curves.png`) when the run finishes.
pub fn train_with_bar(cfg: &RunConfig, run_dir: &std::path::Path, options: TrainOptions, quiet: bool) -> anyhow::Result<RunSummary> {
    let bar = crate::progress::TrainBar::new(quiet);
    Ok(train(cfg, run_dir, options, &mut |p| bar.update(p))?)
}

/// A TOML string literal.
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

impl TrainArgs {
    /// The run's config: defaults ← preset ← `--config` ← the flags (`--dataset`, `--seed`,
    /// `--steps`, then every `--set`, in that order).
    pub fn resolve(&self) -> anyhow::Result<RunConfig> {
        let mut overrides = Vec::new();
        if let Some(d) = &self.dataset {
            overrides.push(format!("train.dataset={}", toml_string(&d.display().to_string())));
        }
        if let Some(s) = self.seed {
            overrides.push(format!("train.seed={s}"));
        }
        if let Some(s) = self.steps {
            overrides.push(format!("train.steps={s}"));
        }
        if self.allow_preset_mismatch {
            overrides.push("train.allow_preset_mismatch=true".into());
        }
        overrides.extend(self.overrides.iter().cloned());
        let mut cfg = resolve_config(self.algo, &self.task, self.config.as_deref(), &overrides)?;
        if let Some(kw) = &self.env_kwargs {
            cfg.train.env_kwargs = match kw {
                serde_json::Value::Object(_) => toml::Table::try_from(kw.clone()).map_err(|e| anyhow::anyhow!("--env-kwargs {kw}: {e}"))?,
                other => anyhow::bail!("--env-kwargs must be a JSON object, got {other}"),
            };
        }
        anyhow::ensure!(!cfg.train.dataset.as_os_str().is_empty(), "no dataset: pass --dataset PATH");
        Ok(cfg)
    }

    /// One warning per `--set` field the chosen algorithm never reads (`--set agent.lambda=3`
    /// with `--algo iql`): it changes nothing in the run.
    pub fn unread_overrides(&self) -> Vec<String> {
        self.overrides
            .iter()
            .filter_map(|o| {
                let key = o.split_once('=').map_or(o.as_str(), |(k, _)| k).trim();
                nspg_agents::config::ignored_by(self.algo, key)
                    .then(|| format!("--set {key}: --algo {} never reads this field, so it changes nothing in the run", self.algo.name()))
            })
            .collect()
    }

    /// `--out`, or `runs/<task>-<algo>-s<seed>`.
    pub fn run_dir(&self, cfg: &RunConfig) -> PathBuf {
        self.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-{}-s{}", self.task, self.algo.name(), cfg.train.seed)))
    }
}

/// Trains and prints the run's summary.
pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let cfg = args.resolve()?;
    for w in args.unread_overrides() {
        eprintln!("warning: {w}");
    }
    if let Some(w) = args.config.is_none().then(|| nspg_agents::config::missing_preset_warning(args.algo, &args.task)).flatten() {
        eprintln!("warning: {w}");
    }
    let summary = train_with_bar(&cfg, &args.run_dir(&cfg), args.options.options(), args.options.quiet)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}
