//! `nspg dataset`: generate D4RL-style files, describe a file, export its transitions.

use std::path::PathBuf;

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context as _;
use ndarray::{Array1, ArrayD, IxDyn};
use nspg_behaviour::generate::{GenerateConfig, PlayOptions, generate, generate_play, is_play_dataset};
use nspg_datasets::{Array, Dataset, DatasetFormat, write_npz};

use crate::progress::Bar;

/// The `nspg dataset` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum DatasetCommand {
    /// Collect steps of a behaviour (uniform random, or a trained agent plus noise) in D4RL's
    /// layout; for an OGBench dataset name (cube-single-play-v0, visual-puzzle-3x3-noisy-v0,
    /// pointmaze-giant-navigate-v0, antmaze-large-stitch-v0, ...) OGBench's recipe in its layout,
    /// with its -val file.
    Generate(GenerateArgs),
    /// Print a dataset file's arrays, attributes, transitions and returns.
    Info {
        /// The file (.hdf5 or .npz).
        file: PathBuf,
        /// Env id for the D4RL-normalised score (default: the file's env_id attribute).
        #[arg(long)]
        env: Option<String>,
        /// The loader semantics: d4rl (qlearning_dataset) or ogbench (load_dataset); guessed
        /// from the file when not given.
        #[arg(long)]
        format: Option<String>,
        /// Print one JSON object (format, episodes, transitions, obs_shape, obs_dtype,
        /// action_dim, reward_sum, attributes).
        #[arg(long)]
        json: bool,
    },
    /// Write a D4RL-style file as a Minari dataset (`ROOT/NAMESPACE/NAME-vN/data/`), which
    /// `minari.load_dataset` reads with `MINARI_DATASETS_PATH=ROOT`.
    Export {
        /// The input file (.hdf5 or .npz with observations, actions, rewards, terminals).
        file: PathBuf,
        /// The target format (minari).
        #[arg(long)]
        to: String,
        /// The datasets root (Minari's `MINARI_DATASETS_PATH`); the dataset folder is made in it.
        #[arg(long)]
        root: PathBuf,
        /// The dataset id, NAMESPACE/NAME-vN (e.g. nspg/hopper-medium-v0).
        #[arg(long)]
        dataset_id: String,
        /// The env id for the metadata's env_spec (default: the file's env_id attribute).
        #[arg(long)]
        env: Option<String>,
    },
    /// How often the BFS navigator drives a goal-reaching ant (--policy) to a random goal of each
    /// maze within D4RL's time limit (the check of an AntMaze data policy; fixed by --seed).
    Reach {
        /// The goal-reaching ant: a SAC snapshot trained on online-ant-xy-v0 (default: the
        /// committed behaviour/policies/ant-xy, compiled in).
        #[arg(long)]
        policy: Option<PathBuf>,
        /// Mazes (umaze, medium, large; default all three).
        #[arg(long, value_delimiter = ',')]
        maze: Vec<String>,
        /// Episodes per maze.
        #[arg(long, default_value_t = 50)]
        episodes: usize,
        /// Seed of the starts, goals, waypoints and noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Gaussian action noise σ (the datasets use 0.2).
        #[arg(long, default_value_t = 0.0)]
        noise: f64,
        /// The waypoint rule: d4rl (the D4RL datasets') or ogbench (the navigate datasets').
        #[arg(long, value_enum, default_value = "d4rl")]
        navigator: Navigator,
    },
    /// Concatenate whole D4RL-layout files, each --repeat times, into one: D4RL's `*-cloned`
    /// recipe (demonstrations and a cloned policy's rollouts, 50/50). The inputs must be recorded
    /// in one env and hold the same arrays.
    Mix {
        /// The input files (.hdf5 or .npz), in order.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Copies of each input, comma separated, one per file (default 1 each).
        #[arg(long, value_delimiter = ',')]
        repeat: Vec<usize>,
        /// The output file: .hdf5 (with attributes) or .npz.
        #[arg(long)]
        out: PathBuf,
        /// How the mix was made, in words, stored as the `recipe` attribute.
        #[arg(long)]
        recipe: Option<String>,
    },
    /// Write the transitions training uses (d4rl.qlearning_dataset's arrays) as .npz.
    Qlearning {
        /// The input file (.hdf5 or .npz).
        file: PathBuf,
        /// The output .npz.
        #[arg(long)]
        out: PathBuf,
    },
    /// Rewrite an .npz with every array stored uncompressed (--uncompressed: training then maps
    /// its frames from disk instead of reading them, for visual data larger than memory) or
    /// deflated, array by array in bounded memory, keeping its attributes.
    Repack {
        /// The input .npz.
        file: PathBuf,
        /// The output .npz (may be the input: it is replaced atomically).
        out: PathBuf,
        /// Store the arrays uncompressed (np.savez) instead of deflated (np.savez_compressed).
        #[arg(long)]
        uncompressed: bool,
    },
}

/// The waypoint rule of `nspg dataset reach` ([`nspg_behaviour::antmaze::Navigation`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Navigator {
    /// D4RL's (the D4RL datasets').
    D4rl,
    /// OGBench's oracle subgoal (the navigate datasets').
    Ogbench,
}

impl From<Navigator> for nspg_behaviour::antmaze::Navigation {
    fn from(n: Navigator) -> Self {
        match n {
            Navigator::D4rl => Self::D4rl,
            Navigator::Ogbench => Self::Ogbench,
        }
    }
}

/// What `nspg dataset generate` collects ([`GenerateConfig`]'s flags).
#[derive(Debug, Clone, clap::Args)]
pub struct GenerateArgs {
    /// The registered env id, e.g. hopper-random-v2 (D4RL ids apply their v2 variant) or Hopper-v5.
    #[arg(long)]
    pub env: String,
    /// Keyword arguments of the env as a JSON object.
    #[arg(long, default_value = "{}", value_parser = crate::cmd::parse_json)]
    pub kwargs: serde_json::Value,
    /// Steps (rows) to collect (default 100,000; AntMaze datasets 1,000,000 as D4RL's).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Seed of the first reset and of the behaviour's randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A trained agent: a SAC snapshot (OUT/policies/step-N of `nspg sac`, sampled from its
    /// Gaussian) or a `nspg train` run/checkpoint directory; uniform random actions without it.
    /// AntMaze ids: the goal-reaching ant, by default the committed behaviour/policies/ant-xy
    /// (pointmaze datasets take none: the point follows the subgoal direction). HumanoidMaze ids
    /// need one (a snapshot of online-humanoid-xy-v0); AntSoccer ids need the dribbler (a
    /// snapshot of online-antball-v0; the committed ant walks).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Standard deviation of Gaussian noise added to the policy's actions (then clipped to the
    /// action box); default 0. For OGBench oracle data, the plan oracle's noise (default 0.1);
    /// for OGBench maze data OGBench's (0.2 ant, humanoid and AntSoccer, 0.5 point, 1.0 explore).
    #[arg(long)]
    pub noise: Option<f64>,
    /// Output file: .hdf5 (D4RL layout) or .npz (same keys); for an OGBench dataset name the
    /// `.npz` training file, with `…-val.npz` written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Training episodes (default: OGBench's, 1000 for play and navigate data).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Validation episodes, written to `…-val.npz` (default episodes / 10).
    #[arg(long)]
    pub val_episodes: Option<usize>,
    /// Rows per episode (default: OGBench's, 1001 for play and navigate data).
    #[arg(long)]
    pub episode_steps: Option<usize>,
    /// The plan oracle's noise smoothing (default 0.5).
    #[arg(long)]
    pub noise_smoothing: Option<f64>,
    /// Worker threads (default: all cores; the files do not depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Render preset of visual datasets: fast (default) or reference.
    #[arg(long)]
    pub render_quality: Option<String>,
    /// Store the arrays uncompressed (np.savez instead of np.savez_compressed).
    #[arg(long)]
    pub uncompressed: bool,
}

impl GenerateArgs {
    /// The generator's config.
    pub fn config(&self) -> GenerateConfig {
        GenerateConfig {
            env: self.env.clone(),
            kwargs: self.kwargs.clone(),
            steps: self.steps,
            seed: self.seed,
            policy: self.policy.clone(),
            noise: self.noise,
            out: self.out.clone(),
            play: PlayOptions {
                episodes: self.episodes,
                val_episodes: self.val_episodes,
                episode_steps: self.episode_steps,
                noise_smoothing: self.noise_smoothing,
                threads: self.threads,
                render_quality: self.render_quality.clone(),
                uncompressed: self.uncompressed,
            },
        }
    }
}

/// Runs one subcommand.
pub fn run(what: DatasetCommand) -> anyhow::Result<()> {
    match what {
        DatasetCommand::Generate(args) if is_play_dataset(&args.env) => {
            let bar = Bar::new();
            let s = generate_play(&args.config(), &mut |p| bar.update(p))?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) if nspg_behaviour::locomaze::parse_id(&args.env).is_some() => {
            let s = nspg_behaviour::locomaze::generate_locomaze(&args.config())?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) if nspg_behaviour::soccer::parse_id(&args.env).is_some() => {
            let s = nspg_behaviour::soccer::generate_soccer(&args.config())?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) if nspg_behaviour::antmaze::parse_id(&args.env).is_some() => {
            let steps = args.steps.unwrap_or(nspg_behaviour::antmaze::DEFAULT_ANTMAZE_STEPS);
            let s = nspg_behaviour::antmaze::generate_antmaze(&args.config(), steps)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) => {
            let bar = Bar::new();
            let s = generate(&args.config(), &mut |p| bar.update(p))?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Info { file, env, format, json } => {
            let format = match format.as_deref() {
                None => None,
                Some(f) => {
                    Some(nspg_datasets::DatasetFormat::parse(f).ok_or_else(|| anyhow::anyhow!("--format {f}: expected d4rl or ogbench"))?)
                }
            };
            let info = nspg_datasets::dataset_info(&file, format)?;
            if json {
                println!("{}", serde_json::to_string(&info)?);
            } else if info.format == nspg_datasets::DatasetFormat::Ogbench {
                print!("{}", describe_ogbench(&info));
            } else {
                print!("{}", describe(&file, env.as_deref())?);
            }
        }
        DatasetCommand::Export { file, to, root, dataset_id, env } => {
            anyhow::ensure!(to == "minari", "--to {to}: the export formats are: minari");
            let s = export_minari(&file, &root, &dataset_id, env.as_deref())?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Reach { policy, maze, episodes, seed, noise, navigator } => {
            let names = if maze.is_empty() { vec!["umaze".into(), "medium".into(), "large".into()] } else { maze };
            let mazes = names.iter().map(|m| nspg_behaviour::nav::maze_from_name(m)).collect::<Result<Vec<_>, _>>()?;
            let (agent, _) = nspg_behaviour::antmaze::load_ant(policy.as_deref())?;
            for m in mazes {
                let r = nspg_behaviour::antmaze::reach_rate(agent.as_ref(), m, episodes, seed, noise, navigator.into())?;
                println!("{}", serde_json::to_string(&r)?);
            }
        }
        DatasetCommand::Mix { files, repeat, out, recipe } => {
            let s = mix_files(&files, &repeat, &out, recipe.as_deref())?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Qlearning { file, out } => {
            let n = convert_qlearning(&file, &out)?;
            eprintln!("wrote {n} transitions to {}", out.display());
        }
        DatasetCommand::Repack { file, out, uncompressed } => {
            anyhow::ensure!(
                nspg_datasets::Dataset::container_of(&file) == nspg_datasets::Container::Npz,
                "{}: repack rewrites .npz archives (this is an HDF5 file or a Minari folder)",
                file.display()
            );
            let bytes = nspg_datasets::repack_npz(&file, &out, !uncompressed)?;
            let how = if uncompressed { "uncompressed" } else { "deflated" };
            eprintln!("wrote {} ({how}, {:.2} GB)", out.display(), bytes as f64 / 1e9);
        }
    }
    Ok(())
}

/// `nspg dataset export --to minari`: reads `file`, writes the Minari dataset, reports it.
pub fn export_minari(
    file: &std::path::Path,
    root: &std::path::Path,
    dataset_id: &str,
    env: Option<&str>,
) -> anyhow::Result<nspg_datasets::minari::MinariExport> {
    use anyhow::Context as _;
    let dataset = nspg_datasets::Dataset::open_all(file)?;
    let env_id = env.map(str::to_string).or_else(|| dataset.attrs.get("env_id").cloned());
    let facts = match env_id {
        Some(id) => {
            let reg = nspg_envs::registration(&id)?;
            let made = nspg_envs::make(&id, &serde_json::Value::Null)?;
            let space = made.action_space();
            Some(nspg_datasets::minari::EnvFacts {
                id: id.clone(),
                max_episode_steps: Some(reg.max_episode_steps),
                reward_threshold: reg.reward_threshold,
                ref_scores: reg.ref_scores,
                action_bounds: (space.low.clone(), space.high.clone()),
            })
        }
        None => None,
    };
    nspg_datasets::minari::write_minari(&dataset.arrays, root, dataset_id, facts.as_ref())
        .with_context(|| format!("exporting {}", file.display()))
}

/// The text `dataset info` prints for an OGBench-layout file (`--json` prints the same facts as
/// one object): its counts under `load_dataset`'s semantics, then its attributes.
pub fn describe_ogbench(info: &nspg_datasets::DatasetInfo) -> String {
    let mut out = format!("{} (OGBench layout)\n", info.path);
    let rewards = info
        .reward_sum
        .map_or_else(|| "no rewards (play data: a task's relabelling gives them)".to_string(), |r| format!("reward sum {r:.2}"));
    let _ = writeln!(
        out,
        "  transitions (load_dataset): {}, episodes: {}, observations {:?} {}, action dim {}, {rewards}",
        info.transitions, info.episodes, info.obs_shape, info.obs_dtype, info.action_dim
    );
    for (k, v) in &info.attributes {
        let _ = writeln!(out, "  @{k} = {v}");
    }
    out
}

/// A text description of a dataset file: every array's shape and dtype, the root attributes,
/// and what training would see (transitions, episodes, returns, normalised score with `env`).
pub fn describe(path: &Path, env: Option<&str>) -> anyhow::Result<String> {
    let mut out = String::new();
    let _ = writeln!(out, "{}", path.display());
    let limits = nspg_datasets::ReadLimits::from_env(path)?;
    let Dataset { arrays, attrs, skipped, .. } = Dataset::open_with(path, Some(DatasetFormat::D4rl), &limits)?;
    for (k, a) in &arrays {
        let _ = writeln!(out, "  {k:<24} {:<14} {}", format!("{:?}", a.shape()), a.dtype_name());
    }
    for s in &skipped {
        let _ = writeln!(out, "  {s} (not read)");
    }
    for (k, v) in &attrs {
        let _ = writeln!(out, "  @{k} = {v}");
    }
    // `--env` sets the score's scale; where the rows do not fit that env's spaces, the score is
    // another env's scale applied to this file, and the output says so.
    let mut misfit = Vec::new();
    if let Some(id) = env {
        let e = nspg_envs::make(id, &serde_json::json!({}))?;
        for (key, space) in [("observations", e.observation_space()), ("actions", e.action_space())] {
            let per_row: Vec<usize> = arrays.get(key).map(|a| a.shape()[1..].to_vec()).unwrap_or_default();
            if per_row != space.shape {
                misfit.push(format!("its {key} have shape {per_row:?} per row, but --env {id} has {:?}", space.shape));
            }
        }
    }
    let rows = arrays.get("observations").or_else(|| arrays.get("rewards")).map_or(0, |a| a.shape().first().copied().unwrap_or(0));
    let frames = matches!(arrays.get("observations"), Some(Array::U8(o)) if o.ndim() >= 3);
    let (len, returns, terminals) = if frames {
        // Pixel files: the frames stay uint8 (no float copy for a summary).
        let data = nspg_agents::data::pixels::PixelData::from_arrays(path, arrays, Default::default(), 0)?;
        (data.len(), data.trajectory_returns(), data.terminal_transitions())
    } else {
        let data = nspg_agents::data::from_arrays(path, &arrays)?;
        (data.len(), data.trajectory_returns(), data.terminals.iter().filter(|&&t| t).count())
    };
    let mean = returns.iter().sum::<f64>() / returns.len().max(1) as f64;
    let (lo, hi) = returns.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    let _ = writeln!(
        out,
        "rows: {rows}, transitions (qlearning_dataset): {len}, terminals: {terminals}, trajectories: {}, return mean {mean:.2} min {lo:.2} max {hi:.2}",
        returns.len()
    );
    let env = env.or_else(|| attrs.get("env_id").map(String::as_str));
    if let Some(id) = env
        && let Some(score) = nspg_envs::normalized_score(id, mean)?
    {
        let _ = writeln!(out, "D4RL-normalised mean return ({id}): {score:.1}");
    }
    for m in &misfit {
        let _ = writeln!(
            out,
            "warning: {m}: the score above is {} scale, not this file's env's (a dataset of another env?)",
            env.unwrap_or("that env's")
        );
    }
    Ok(out)
}

/// Refuses an `--out` that is one of the command's inputs (the same file by any path): the
/// command would replace a file it reads with something else, and the input would be lost.
fn refuse_out_is_input(inputs: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    let Ok(target) = out.canonicalize() else { return Ok(()) };
    if let Some(same) = inputs.iter().find(|i| i.canonicalize().is_ok_and(|c| c == target)) {
        anyhow::bail!("--out {} is the input {}: writing it would replace that file; name another file", out.display(), same.display());
    }
    Ok(())
}

/// `nspg dataset mix`: reads every input, checks they come from one env with the same arrays,
/// and writes their concatenation with attributes naming each part; nothing is written on an error.
pub fn mix_files(files: &[PathBuf], repeat: &[usize], out: &Path, recipe: Option<&str>) -> anyhow::Result<serde_json::Value> {
    anyhow::ensure!(
        repeat.is_empty() || repeat.len() == files.len(),
        "--repeat has {} values for {} files: give one per file, in order",
        repeat.len(),
        files.len()
    );
    anyhow::ensure!(!out.is_dir(), "--out {} is a directory; name a file such as {}/mix.hdf5", out.display(), out.display());
    refuse_out_is_input(files, out)?;
    let mut sets = Vec::with_capacity(files.len());
    for f in files {
        let limits = nspg_datasets::ReadLimits::from_env(f)?;
        let d = Dataset::open_with(f, Some(DatasetFormat::D4rl), &limits)?;
        anyhow::ensure!(d.skipped.is_empty(), "{}: holds objects mix cannot copy: {}", f.display(), d.skipped.join(", "));
        sets.push(d);
    }
    let env_of = |d: &Dataset| d.attrs.get("env_id").cloned();
    for (f, d) in files.iter().zip(&sets).skip(1) {
        anyhow::ensure!(
            env_of(d) == env_of(&sets[0]),
            "{} was recorded in {} but {} in {}: mixed files must come from one env",
            f.display(),
            env_of(d).unwrap_or_else(|| "an unnamed env".into()),
            files[0].display(),
            env_of(&sets[0]).unwrap_or_else(|| "an unnamed env".into())
        );
    }
    let parts: Vec<nspg_datasets::d4rl::MixPart<'_>> = files
        .iter()
        .zip(&sets)
        .enumerate()
        .map(|(i, (f, d))| nspg_datasets::d4rl::MixPart { path: f, arrays: &d.arrays, repeat: repeat.get(i).copied().unwrap_or(1) })
        .collect();
    let mixed = nspg_datasets::d4rl::mix(&parts)?;
    let described: Vec<String> = parts
        .iter()
        .zip(&sets)
        .map(|(p, d)| {
            let rows = d.arrays.get("rewards").map_or(0, |a| a.shape()[0]);
            let behaviour = d.attrs.get("behaviour").map_or("unrecorded", String::as_str);
            format!("{} x {} ({rows} rows, behaviour {behaviour})", p.repeat, p.path.display())
        })
        .collect();
    let behaviour = format!("mix of {}", described.join(" + "));
    let rows = mixed.get("rewards").map_or(0, |a| a.shape()[0]);
    let mut attrs: Vec<(&str, &str)> =
        vec![("behaviour", &behaviour), ("generator", concat!("nspg ", env!("CARGO_PKG_VERSION"), " dataset mix"))];
    for key in ["env_id", "env_kwargs"] {
        if let Some(v) = sets[0].attrs.get(key) {
            attrs.push((key, v));
        }
    }
    if let Some(r) = recipe {
        attrs.push(("recipe", r));
    }
    let (names, values): (Vec<String>, Vec<Array>) = mixed.into_iter().unzip();
    let arrays: Vec<(&str, Array)> = names.iter().map(String::as_str).zip(values).collect();
    nspg_behaviour::generate::check_output(out)?;
    nspg_behaviour::generate::write_dataset(out, nspg_behaviour::generate::Format::from_path(out), &arrays, &attrs)?;
    Ok(serde_json::json!({ "out": out, "rows": rows, "behaviour": behaviour, "env_id": sets[0].attrs.get("env_id") }))
}

/// Writes the transitions training uses (`d4rl.qlearning_dataset`'s five arrays plus
/// `episode_ends`) of any dataset file as a compressed `.npz`.
pub fn convert_qlearning(input: &Path, out: &Path) -> anyhow::Result<usize> {
    refuse_out_is_input(&[input.to_path_buf()], out)?;
    // The file's own action values: no training-time clipping in an export.
    let d = Dataset::open(input)?.qlearning()?;
    let n = d.len();
    let f32_2d = |v: Vec<f32>, dim: usize| -> anyhow::Result<Array> { Ok(Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, dim]), v)?)) };
    let list = vec![
        ("observations", f32_2d(d.observations, d.obs_dim)?),
        ("actions", f32_2d(d.actions, d.act_dim)?),
        ("next_observations", f32_2d(d.next_observations, d.obs_dim)?),
        ("rewards", Array::F32(Array1::from(d.rewards).into_dyn())),
        ("terminals", Array::Bool(Array1::from(d.terminals).into_dyn())),
        ("episode_ends", Array::Bool(Array1::from(d.episode_ends).into_dyn())),
    ];
    write_npz(out, &list, true).with_context(|| format!("writing {}", out.display()))?;
    Ok(n)
}
