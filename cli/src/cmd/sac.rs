//! `nspg sac`: a SAC behaviour policy trained online, with a snapshot and a resume checkpoint per evaluation.

use std::path::PathBuf;

use nspg_agents::algo::sac::SacConfig;
use nspg_agents::online::{SacRunConfig, train_sac};

/// Arguments of `nspg sac`.
#[derive(Debug, Clone, clap::Args)]
pub struct SacArgs {
    /// The env id, e.g. Hopper-v5 (actions must be in [-1, 1]).
    #[arg(long)]
    pub env: String,
    /// Keyword arguments as a JSON object.
    #[arg(long, default_value = "{}", value_parser = crate::cmd::parse_json)]
    pub kwargs: serde_json::Value,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Env steps in all.
    #[arg(long, default_value_t = SacRunConfig::default().steps)]
    pub steps: usize,
    /// Seed of the env, the replay sampler and libtorch.
    #[arg(long, default_value_t = SacRunConfig::default().seed)]
    pub seed: u64,
    /// Evaluate (deterministic actor) and save a policy snapshot every this many steps.
    #[arg(long, default_value_t = SacRunConfig::default().eval_every)]
    pub eval_every: usize,
    /// Episodes per evaluation.
    #[arg(long, default_value_t = SacRunConfig::default().eval_episodes)]
    pub eval_episodes: usize,
    /// libtorch CPU threads.
    #[arg(long, default_value_t = SacRunConfig::default().threads)]
    pub threads: i32,
    /// Also write the whole replay buffer as `replay.hdf5` (D4RL keys plus `next_observations`):
    /// the material of D4RL's `medium-replay`/`full-replay` datasets.
    #[arg(long)]
    pub save_replay: bool,
    /// Hidden widths of the actor and of each critic, comma separated.
    #[arg(long = "hidden", value_delimiter = ',', default_values_t = SacConfig::default().hidden_dims)]
    pub hidden_dims: Vec<i64>,
    /// Hidden widths of each critic where they differ from the actor's, comma separated
    /// (OGBench's humanoid: 1024,1024,1024).
    #[arg(long = "critic-hidden", value_delimiter = ',')]
    pub critic_hidden_dims: Option<Vec<i64>>,
    /// One update every this many env steps (OGBench's dribbler and humanoid: 4).
    #[arg(long, default_value_t = SacConfig::default().train_interval)]
    pub train_interval: usize,
    /// Store a time-limit truncation as a termination in the critics' targets (OGBench's dribbler).
    #[arg(long)]
    pub terminate_at_end: bool,
    /// The mean of the two critic heads instead of their minimum (OGBench's humanoid, `min_q=False`).
    #[arg(long)]
    pub mean_q: bool,
    /// One learning rate for the actor, the critics and α (OGBench: 1e-4); without it CleanRL's
    /// 3e-4, 1e-3 and 1e-3.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Uniform random actions before the first update.
    #[arg(long, default_value_t = SacConfig::default().learning_starts)]
    pub learning_starts: usize,
    /// Rewards are multiplied by this in the TD target (the replay keeps the env's rewards):
    /// `online-ant-xy-v0` pays the displacement of a 0.1 s step, so 10 makes it a velocity.
    #[arg(long, default_value_t = SacConfig::default().reward_scale)]
    pub reward_scale: f64,
    /// A fixed temperature α (no tuning); without it α starts at 0.2 and is tuned towards the target entropy.
    #[arg(long)]
    pub alpha: Option<f64>,
    /// The entropy α is tuned towards (default −|A|); lower makes a quieter policy.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "alpha")]
    pub target_entropy: Option<f64>,
    /// LayerNorm in the critics' hidden layers (RLPD's critics), against value targets that run away.
    #[arg(long)]
    pub critic_layer_norm: bool,
    /// Continue the run in --out from its last evaluation (the same flags; --steps may grow,
    /// --threads and --save-replay may change); a folder without a checkpoint starts the run.
    #[arg(long)]
    pub resume: bool,
}

impl SacArgs {
    /// The run's settings: the flags over SAC's defaults.
    pub fn config(&self) -> SacRunConfig {
        let d = SacConfig::default();
        SacRunConfig {
            steps: self.steps,
            seed: self.seed,
            eval_every: self.eval_every,
            eval_episodes: self.eval_episodes,
            threads: self.threads,
            save_replay: self.save_replay,
            agent: SacConfig {
                hidden_dims: self.hidden_dims.clone(),
                critic_hidden_dims: self.critic_hidden_dims.clone(),
                learning_starts: self.learning_starts,
                train_interval: self.train_interval,
                terminate_at_end: self.terminate_at_end,
                min_q: !self.mean_q,
                actor_lr: self.lr.unwrap_or(d.actor_lr),
                critic_lr: self.lr.unwrap_or(d.critic_lr),
                alpha_lr: self.lr.unwrap_or(d.alpha_lr),
                reward_scale: self.reward_scale,
                init_alpha: self.alpha.unwrap_or(d.init_alpha),
                autotune: self.alpha.is_none(),
                target_entropy: self.target_entropy,
                critic_layer_norm: self.critic_layer_norm,
                ..d
            },
        }
    }
}

/// Trains and prints the summary.
pub fn run(args: &SacArgs) -> anyhow::Result<()> {
    let make_env = || -> nspg_agents::Result<Box<dyn nspg_envs::Env>> { Ok(nspg_envs::make(&args.env, &args.kwargs)?) };
    let s = train_sac(&make_env, &args.config(), &args.out, args.resume, &mut |e| {
        eprintln!("sac step {}: eval return {:.1} (alpha {:.3})", e.step, e.eval_return, e.alpha);
    })?;
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(())
}
