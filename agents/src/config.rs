//! A run's configuration: the `[train]` and `[agent]` tables, the per-task presets shipped under
//! `agents/configs/`, `--set` overrides, and the range checks that run before anything is written.

use std::fs;
use std::path::{Path, PathBuf};

use crate::Context as _;
use tch::Device;

use crate::algo::agent::{AgentConfig, Algo};
use crate::data::RewardTune;

/// Settings of a training run (the `[train]` table of a config file).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// The task (a registered env id used for evaluation, e.g. hopper-medium-v2).
    pub task: String,
    /// The dataset file (D4RL HDF5, or .npz with D4RL/OGBench key names).
    pub dataset: PathBuf,
    /// Gradient steps.
    pub steps: i64,
    /// Batch size.
    pub batch_size: usize,
    /// Seed of networks, sampler and evaluation.
    pub seed: u64,
    /// Evaluate every this many steps (0 = only at the end).
    pub eval_every: i64,
    /// Episodes per evaluation (0 = no evaluation).
    pub eval_episodes: usize,
    /// The final score is the mean of the evaluations at steps in (steps − final_window, steps]
    /// (the paper: the last 50k of 2M steps with an evaluation every 10k, so five of them); a
    /// window that holds fewer than three is a warning ([`RunConfig::warnings`]).
    pub final_window: i64,
    /// Log metrics every this many steps.
    pub log_every: i64,
    /// Write a checkpoint every this many steps (0 = only at the end).
    pub checkpoint_every: i64,
    /// Reward rescaling applied to the dataset.
    pub reward_tune: RewardTune,
    /// Use CUDA when libtorch sees a GPU.
    pub cuda_if_available: bool,
    /// libtorch intra-op threads (0 = libtorch's default).
    pub threads: i32,
    /// Pixel agents: frames stacked on the channel axis, in the data and in the evaluation env
    /// (FQL's visual setting: 3).
    pub frame_stack: usize,
    /// Pixel agents: probability that a batch gets random-crop augmentation (FQL: 0.5).
    pub p_aug: f64,
    /// Train although `env_kwargs` asks for another render preset than the dataset was made with.
    pub allow_preset_mismatch: bool,
    /// Keyword arguments of the evaluation env (`nspg train --env-kwargs JSON`); empty means the
    /// kwargs the dataset records (a suite-made file), else the env's defaults.
    pub env_kwargs: toml::Table,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            task: String::new(),
            dataset: PathBuf::new(),
            steps: 2_000_000,
            batch_size: 256,
            seed: 0,
            eval_every: 10_000,
            eval_episodes: 10,
            final_window: 50_000,
            log_every: 1000,
            checkpoint_every: 50_000,
            reward_tune: RewardTune::IqlLocomotion,
            cuda_if_available: true,
            threads: 0,
            frame_stack: 1,
            p_aug: 0.0,
            allow_preset_mismatch: false,
            env_kwargs: toml::Table::new(),
        }
    }
}

/// A whole run's configuration: `[train]` and `[agent]`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Loop settings.
    pub train: TrainConfig,
    /// Agent settings.
    pub agent: AgentConfig,
}

macro_rules! presets {
    ($($algo:literal / $task:literal),* $(,)?) => {
        /// The per-task presets shipped under `agents/configs/<algo>/<task>.toml`.
        pub fn preset(algo: Algo, task: &str) -> Option<&'static str> {
            let a = algo.name();
            match (a, task) {
                $(($algo, $task) => Some(include_str!(concat!("../configs/", $algo, "/", $task, ".toml"))),)*
                _ => None,
            }
        }
        /// (algo, task) pairs that have presets.
        pub fn preset_names() -> Vec<(&'static str, &'static str)> {
            vec![$(($algo, $task)),*]
        }
    };
}

presets! {
    "nsac" / "halfcheetah-medium-v2", "nsac" / "hopper-medium-v2", "nsac" / "walker2d-medium-v2",
    "nsac" / "halfcheetah-medium-replay-v2", "nsac" / "hopper-medium-replay-v2", "nsac" / "walker2d-medium-replay-v2",
    "nsac" / "halfcheetah-medium-expert-v2", "nsac" / "hopper-medium-expert-v2", "nsac" / "walker2d-medium-expert-v2",
    "nsac" / "antmaze-medium-play-v0", "nsac" / "antmaze-medium-diverse-v0",
    "nsac" / "antmaze-large-play-v0", "nsac" / "antmaze-large-diverse-v0",
    "nsac" / "visual-cube-single-singletask-task1-v0", "nsac" / "visual-cube-double-singletask-task1-v0",
    "nsac" / "visual-puzzle-3x3-singletask-task1-v0", "nsac" / "visual-puzzle-4x4-singletask-task1-v0",
    "nsac" / "cube-single-singletask", "nsac" / "cube-double-singletask",
    "nsac" / "puzzle-3x3-singletask", "nsac" / "puzzle-4x4-singletask",
    "nsac" / "antmaze-medium-singletask", "nsac" / "antmaze-large-singletask",
    "nsac" / "pen-human-v1", "nsac" / "pen-cloned-v1", "nsac" / "pen-expert-v1",
    "dac" / "halfcheetah-medium-v2", "dac" / "hopper-medium-v2", "dac" / "walker2d-medium-v2",
    "dac" / "halfcheetah-medium-replay-v2", "dac" / "hopper-medium-replay-v2", "dac" / "walker2d-medium-replay-v2",
    "dac" / "halfcheetah-medium-expert-v2", "dac" / "hopper-medium-expert-v2", "dac" / "walker2d-medium-expert-v2",
    "dac" / "cube-single-singletask", "dac" / "cube-double-singletask",
    "dac" / "puzzle-3x3-singletask", "dac" / "puzzle-4x4-singletask",
    "dac" / "antmaze-medium-singletask", "dac" / "antmaze-large-singletask",
    "dac" / "antmaze-medium-play-v0", "dac" / "antmaze-medium-diverse-v0",
    "dac" / "antmaze-large-play-v0", "dac" / "antmaze-large-diverse-v0",
    "fql" / "cube-single-singletask", "fql" / "cube-double-singletask",
    "fql" / "puzzle-3x3-singletask", "fql" / "puzzle-4x4-singletask",
    "fql" / "visual-cube-single-singletask-task1-v0", "fql" / "visual-cube-double-singletask-task1-v0",
    "fql" / "visual-puzzle-3x3-singletask-task1-v0", "fql" / "visual-puzzle-4x4-singletask-task1-v0",
    "fql" / "antmaze-medium-play-v0", "fql" / "antmaze-medium-diverse-v0",
    "fql" / "antmaze-large-play-v0", "fql" / "antmaze-large-diverse-v0",
    "iql" / "visual-cube-single-singletask-task1-v0", "iql" / "cube-single-singletask",
    "rebrac" / "visual-cube-single-singletask-task1-v0", "rebrac" / "cube-single-singletask",
}

/// The preset a task reads, with its name: the task's own file, else its family's. Every task of
/// an OGBench family shares the paper's one row: `visual-cube-single-singletask-task3-v0` reads
/// `visual-cube-single-singletask-task1-v0`, the state `cube-single-singletask{,-taskN}-v0` ids
/// read `cube-single-singletask` (the visual row carried over), OGBench's
/// `antmaze-large-singletask{,-taskN}-v0` read `antmaze-large-singletask` (D4RL's `-play` row).
pub fn preset_for(algo: Algo, task: &str) -> Option<(String, &'static str)> {
    if let Some(p) = preset(algo, task) {
        return Some((task.to_string(), p));
    }
    let (head, tail) = task.split_once("-singletask")?;
    let task_part = tail.strip_suffix("-v0")?;
    if !(task_part.is_empty() || task_part.strip_prefix("-task").is_some_and(|t| t.parse::<u8>().is_ok())) {
        return None;
    }
    let family = if head.starts_with("visual-") { format!("{head}-singletask-task1-v0") } else { format!("{head}-singletask") };
    preset(algo, &family).map(|p| (family, p))
}

/// Whether `algo` has per-task coefficients that only a preset sets well (every algorithm but
/// BC, whose loss has none): without a preset it trains with the library's defaults.
pub fn needs_preset(algo: Algo) -> bool {
    algo != Algo::Bc
}

/// The warning for a run of `algo` on `task` that no preset covers, or `None` where one does (or
/// the algorithm needs none): the library's defaults are a starting point, not a tuned value.
pub fn missing_preset_warning(algo: Algo, task: &str) -> Option<String> {
    (needs_preset(algo) && preset_for(algo, &task_env_id(task)).is_none()).then(|| {
        format!(
            "{a} has no preset for {task} (agents/configs/{a}/): it trains with the library's defaults for every \
             coefficient; choose them with --config or --set",
            a = algo.name()
        )
    })
}

/// Every leaf of a TOML value under its dotted key (`agent.lambda`), as its TOML text, into `out`
/// (`prefix` is the key of `v`; "" for a whole document).
pub fn flatten_toml(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten_toml(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, v, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// Sets `path` (dotted, e.g. `agent.lambda`) in a TOML document to `value` (a TOML literal, or a
/// bare string).
pub fn set_override(doc: &mut toml::Value, path: &str, value: &str) -> crate::Result<()> {
    let parsed: toml::Value = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let mut cur = doc;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let table = cur.as_table_mut().with_context(|| format!("--set {path}: '{p}' is not inside a table"))?;
        if i + 1 == parts.len() {
            table.insert(p.to_string(), parsed);
            return Ok(());
        }
        cur = table.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    crate::bail!("--set needs KEY=VALUE with a non-empty key")
}

/// An OGBench combined task name split as `ogbench.make_env_and_datasets` does:
/// `visual-cube-single-play-singletask-task1-v0` → the env `visual-cube-single-singletask-task1-v0`
/// and the dataset `visual-cube-single-play-v0` (`-play`/`-noisy`, and AntMaze's
/// `-navigate`/`-stitch`/`-explore`, name the data, not the env).
/// Registered env ids (D4RL's `antmaze-medium-play-v0` among them, which names an env, not OGBench
/// data) and other names give `None`.
pub fn split_ogbench_task(task: &str) -> Option<(String, String)> {
    if nspg_envs::registration(task).is_ok() {
        return None;
    }
    let rest = task.strip_suffix("-v0")?;
    let (head, tail) = match rest.find("-singletask") {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, ""),
    };
    for kind in ["-play", "-noisy", "-navigate", "-stitch", "-explore"] {
        if let Some(env_base) = head.strip_suffix(kind) {
            return Some((format!("{env_base}{tail}-v0"), format!("{head}-v0")));
        }
    }
    None
}

/// The env id a task names: OGBench's combined names resolve to their env (see
/// [`split_ogbench_task`]); anything else is already an env id.
pub fn task_env_id(task: &str) -> String {
    split_ogbench_task(task).map_or_else(|| task.to_string(), |(env, _)| env)
}

/// Resolves a run config: defaults ← preset of (algo, task) ← `--config` file ← `--set` overrides.
/// Presets are keyed by the env id, so an OGBench combined name finds its env's preset; the
/// run's `train.task` is the env id.
pub fn resolve_config(algo: Algo, task: &str, file: Option<&Path>, overrides: &[String]) -> crate::Result<RunConfig> {
    let task = task_env_id(task);
    let task = task.as_str();
    let mut doc = toml::Value::try_from(RunConfig::default())?;
    let mut layers: Vec<(String, String)> = Vec::new();
    if let Some((name, p)) = preset_for(algo, task) {
        layers.push((format!("preset {}/{name}", algo.name()), p.to_string()));
    }
    if let Some(f) = file {
        layers.push((f.display().to_string(), fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?));
    }
    for (name, text) in layers {
        let layer: toml::Table = text.parse().with_context(|| format!("{name} is not valid TOML"))?;
        merge(&mut doc, toml::Value::Table(layer));
    }
    for o in overrides {
        let (k, v) = o.split_once('=').with_context(|| format!("--set '{o}': expected KEY=VALUE"))?;
        let k = k.trim();
        crate::ensure!(
            k != "train.task" && k != "agent.algo",
            "--set {k}: the {} is chosen by {} (its presets are looked up by it), not by --set",
            if k == "train.task" { "task" } else { "algorithm" },
            if k == "train.task" { "--task" } else { "--algo" }
        );
        set_override(&mut doc, k, v.trim())?;
    }
    set_override(&mut doc, "agent.algo", &format!("\"{}\"", format!("{algo:?}").to_lowercase()))?;
    set_override(&mut doc, "train.task", &format!("\"{task}\""))?;
    let cfg: RunConfig = doc.try_into().context("invalid configuration")?;
    cfg.validate()?;
    Ok(cfg)
}

impl RunConfig {
    /// Checks every count, size and rate against its allowed range, naming the field, so a bad
    /// value is an error before any run folder is touched (not a panic inside libtorch).
    pub fn validate(&self) -> crate::Result<()> {
        let (t, a) = (&self.train, &self.agent);
        at_least("train.steps", t.steps, 1)?;
        at_least("train.batch_size", t.batch_size as i64, 1)?;
        at_least("train.eval_every", t.eval_every, 0)?;
        at_least("train.log_every", t.log_every, 1)?;
        at_least("train.checkpoint_every", t.checkpoint_every, 0)?;
        at_least("train.final_window", t.final_window, 0)?;
        crate::ensure!((0..=1024).contains(&t.threads), "train.threads = {}: must be in 0..=1024 (0 = libtorch's default)", t.threads);
        crate::ensure!((1..=16).contains(&t.frame_stack), "train.frame_stack = {}: must be in 1..=16", t.frame_stack);
        in_unit("train.p_aug", t.p_aug, false)?;
        if t.frame_stack > 1 || t.p_aug > 0.0 {
            crate::ensure!(
                a.encoder != crate::nn::encoder::EncoderKind::None,
                "train.frame_stack and train.p_aug apply to pixel agents: set agent.encoder = \"impala_small\""
            );
        }
        validate_agent(a)
    }

    /// How many evaluations the final score averages: those at multiples of `train.eval_every`
    /// and at the last step inside the final window (0 without evaluation).
    pub fn final_evaluations(&self) -> i64 {
        let t = &self.train;
        if t.eval_episodes == 0 || t.final_window <= 0 {
            return 0;
        }
        let start = t.steps - t.final_window;
        let every = if t.eval_every > 0 { t.steps / t.eval_every - start.max(0) / t.eval_every } else { 0 };
        let last = i64::from(t.eval_every <= 0 || t.steps % t.eval_every != 0);
        every + last
    }

    /// What is legal but likely a mistake, one line each: a final window that averages fewer than
    /// three evaluations (the final score then rests on one or two); an OGBench singletask task
    /// whose −1/0 rewards a reward-reading algorithm rescales (the library's default rule, which
    /// only a preset or `train.reward_tune` replaces).
    pub fn warnings(&self) -> Vec<String> {
        let (t, n) = (&self.train, self.final_evaluations());
        let mut out = Vec::new();
        if t.task.contains("-singletask") && t.reward_tune != RewardTune::None && self.agent.algo != Algo::Bc {
            out.push(format!(
                "train.reward_tune = {} on {}: OGBench's singletask rewards are already -1 until success and 0 after, and its \
                 agents (and nspg's presets) use them unscaled; set train.reward_tune = \"none\" unless the rescaling is meant",
                toml::Value::try_from(t.reward_tune).map_or_else(|_| format!("{:?}", t.reward_tune), |v| v.to_string()),
                t.task
            ));
        }
        if t.eval_episodes > 0 && n < 3 {
            out.push(format!(
                "the final score averages {n} evaluation{} only: train.final_window = {} with train.eval_every = {} over {} steps \
                 (the paper averages five: the last 50k steps, an evaluation every 10k)",
                if n == 1 { "" } else { "s" },
                t.final_window,
                t.eval_every,
                t.steps
            ));
        }
        out
    }
}

fn at_least(field: &str, v: i64, min: i64) -> crate::Result<()> {
    crate::ensure!(v >= min, "{field} = {v}: must be at least {min}");
    Ok(())
}

fn in_unit(field: &str, v: f64, open_low: bool) -> crate::Result<()> {
    let ok = v.is_finite() && v <= 1.0 && if open_low { v > 0.0 } else { v >= 0.0 };
    crate::ensure!(ok, "{field} = {v}: must be in {}0, 1]", if open_low { "(" } else { "[" });
    Ok(())
}

fn non_negative(field: &str, v: f64) -> crate::Result<()> {
    crate::ensure!(v.is_finite() && v >= 0.0, "{field} = {v}: must be a finite number >= 0");
    Ok(())
}

/// Checks the agent's sizes, counts and rates (see [`RunConfig::validate`]).
pub fn validate_agent(a: &AgentConfig) -> crate::Result<()> {
    crate::ensure!(!a.hidden_dims.is_empty(), "agent.hidden_dims is empty: give at least one layer width");
    for (i, &w) in a.hidden_dims.iter().enumerate() {
        crate::ensure!((1..=1 << 16).contains(&w), "agent.hidden_dims[{i}] = {w}: must be in 1..=65536");
    }
    crate::ensure!(
        a.time_dim >= 2 && a.time_dim % 2 == 0,
        "agent.time_dim = {}: must be an even number >= 2 (sin and cos halves)",
        a.time_dim
    );
    at_least("agent.time_hidden", a.time_hidden, 1)?;
    crate::ensure!((1..=1000).contains(&a.diffusion_steps), "agent.diffusion_steps = {}: must be in 1..=1000", a.diffusion_steps);
    at_least("agent.num_critics", a.num_critics, 1)?;
    at_least("agent.num_target_samples", a.num_target_samples, 1)?;
    at_least("agent.eval_candidates", a.eval_candidates, 1)?;
    at_least("agent.actor_ema_every", a.actor_ema_every, 1)?;
    at_least("agent.actor_ema_start", a.actor_ema_start, 0)?;
    at_least("agent.lr_decay_steps", a.lr_decay_steps, 0)?;
    if a.algo == crate::algo::agent::Algo::Nsac {
        // One draw has advantage 0 against its own mean: NSAC would silently train as BC.
        crate::ensure!(
            a.nsac.mc_samples >= 2,
            "agent.nsac.mc_samples = {}: NSAC needs at least 2 draws (with one, every advantage Q(s,a_i) − mean_j Q(s,a_j) is 0 and the \
             guidance vanishes)",
            a.nsac.mc_samples
        );
    } else {
        at_least("agent.nsac.mc_samples", a.nsac.mc_samples, 1)?;
    }
    in_unit("agent.gamma", a.gamma, false)?;
    in_unit("agent.tau", a.tau, true)?;
    validate_baseline(a)?;
    for (field, v) in [
        ("agent.rho", a.rho),
        ("agent.eta", a.eta),
        ("agent.lambda", a.lambda),
        ("agent.weight_decay", a.weight_decay),
        ("agent.grad_clip", a.grad_clip),
    ] {
        non_negative(field, v)?;
    }
    for (field, v) in [("agent.actor_lr", a.actor_lr), ("agent.critic_lr", a.critic_lr)] {
        crate::ensure!(v.is_finite() && v > 0.0, "{field} = {v}: must be a finite number > 0");
    }
    Ok(())
}

/// Checks the section of the baseline `a.algo` names (ReBRAC, IQL, FQL): each weight, count and
/// rate against its range, naming the field.
fn validate_baseline(a: &AgentConfig) -> crate::Result<()> {
    let nets = |section: &str, hidden: &[i64], lr: f64| -> crate::Result<()> {
        crate::ensure!(!hidden.is_empty(), "agent.{section}.hidden_dims is empty: give at least one layer width");
        for (i, &w) in hidden.iter().enumerate() {
            crate::ensure!((1..=1 << 16).contains(&w), "agent.{section}.hidden_dims[{i}] = {w}: must be in 1..=65536");
        }
        crate::ensure!(lr.is_finite() && lr > 0.0, "agent.{section}.lr = {lr}: must be a finite number > 0");
        Ok(())
    };
    match a.algo {
        Algo::Rebrac => {
            let c = &a.rebrac;
            nets("rebrac", &c.hidden_dims, c.lr)?;
            for (field, v) in [
                ("agent.rebrac.alpha_actor", c.alpha_actor),
                ("agent.rebrac.alpha_critic", c.alpha_critic),
                ("agent.rebrac.actor_noise", c.actor_noise),
                ("agent.rebrac.actor_noise_clip", c.actor_noise_clip),
            ] {
                non_negative(field, v)?;
            }
            at_least("agent.rebrac.actor_freq", c.actor_freq, 1)?;
        }
        Algo::Iql => {
            let c = &a.iql;
            nets("iql", &c.hidden_dims, c.lr)?;
            crate::ensure!(
                c.expectile.is_finite() && c.expectile > 0.0 && c.expectile < 1.0,
                "agent.iql.expectile = {}: must be in (0, 1)",
                c.expectile
            );
            non_negative("agent.iql.alpha", c.alpha)?;
        }
        Algo::Fql => {
            let c = &a.fql;
            nets("fql", &c.hidden_dims, c.lr)?;
            non_negative("agent.fql.alpha", c.alpha)?;
            crate::ensure!((1..=1000).contains(&c.flow_steps), "agent.fql.flow_steps = {}: must be in 1..=1000", c.flow_steps);
        }
        Algo::Nsac | Algo::Dac | Algo::Bc => {}
    }
    Ok(())
}

/// Whether `algo` never reads the config field `key` (dotted, e.g. `agent.lambda`): a sweep grid
/// over it would only repeat cells, and `nspg train --set` of it is a warning. The baselines read
/// `agent.gamma`, `agent.tau`, `agent.encoder` and their own section; BC trains no critic and has
/// no guidance; each diffusion algorithm ignores the others' sections.
pub fn ignored_by(algo: Algo, key: &str) -> bool {
    let under = |p: &str| key == p || key.strip_prefix(p).is_some_and(|r| r.starts_with('.'));
    if !under("agent") {
        return false;
    }
    let baselines = ["agent.rebrac", "agent.iql", "agent.fql"];
    match algo {
        Algo::Rebrac | Algo::Iql | Algo::Fql => {
            let own = format!("agent.{}", algo.name());
            !(["agent.gamma", "agent.tau", "agent.encoder", "agent.algo"].iter().any(|p| under(p)) || under(&own))
        }
        Algo::Bc => [
            "agent.lambda",
            "agent.rho",
            "agent.num_critics",
            "agent.num_target_samples",
            "agent.target_reduction",
            "agent.guidance_norm",
            "agent.critic_lr",
            "agent.gamma",
            "agent.eval_candidates",
            "agent.nsac",
            "agent.dac",
        ]
        .iter()
        .chain(&baselines)
        .any(|p| under(p)),
        Algo::Dac => ["agent.nsac"].iter().chain(&baselines).any(|p| under(p)),
        Algo::Nsac => ["agent.dac"].iter().chain(&baselines).any(|p| under(p)),
    }
}

fn merge(base: &mut toml::Value, layer: toml::Value) {
    match (base, layer) {
        (toml::Value::Table(b), toml::Value::Table(l)) => {
            for (k, v) in l {
                match b.get_mut(&k) {
                    Some(slot @ toml::Value::Table(_)) if v.is_table() => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, l) => *b = l,
    }
}

/// Picks the device and thread count of a run, with a line saying which device and why: a run
/// that asked for CUDA (`train.cuda_if_available`, the default) on a machine where libtorch sees
/// no CUDA device says that it falls back to the CPU.
pub fn device_choice(cfg: &TrainConfig) -> (Device, String) {
    if cfg.threads > 0 {
        tch::set_num_threads(cfg.threads);
    }
    if !cfg.cuda_if_available {
        return (Device::Cpu, "training on the CPU (train.cuda_if_available = false)".into());
    }
    if tch::Cuda::is_available() {
        (Device::Cuda(0), format!("training on CUDA device 0 of {}", tch::Cuda::device_count()))
    } else {
        (
            Device::Cpu,
            "training on the CPU: libtorch sees no CUDA device (a CPU-only libtorch, no GPU, or CUDA_VISIBLE_DEVICES \
             hides them); train.cuda_if_available = false says so without this line"
                .into(),
        )
    }
}
