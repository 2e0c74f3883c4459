//! `nspg dataset`: generate D4RL-style files, describe a file, export its transitions.

use std::path::PathBuf;

use crate::behaviour::generate::{GenerateArgs, convert_qlearning, describe, generate, generate_play, is_play_dataset};

/// The `nspg dataset` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum DatasetCommand {
    /// Collect steps of a behaviour (uniform random, or a trained agent plus noise) in D4RL's
    /// layout; for an OGBench dataset name (cube-single-play-v0, visual-puzzle-3x3-noisy-v0, ...)
    /// the scripted oracles' play data in OGBench's layout, with its -val file.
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
        /// committed agents/behaviour/ant-xy, compiled in).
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
        navigator: crate::behaviour::antmaze::Navigation,
    },
    /// Write the transitions training uses (d4rl.qlearning_dataset's arrays) as .npz.
    Qlearning {
        /// The input file (.hdf5 or .npz).
        file: PathBuf,
        /// The output .npz.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs one subcommand.
pub fn run(what: DatasetCommand) -> anyhow::Result<()> {
    match what {
        DatasetCommand::Generate(args) if is_play_dataset(&args.env) => {
            let s = generate_play(&args)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) if crate::behaviour::antmaze::parse_navigate_id(&args.env).is_some() => {
            let s = crate::behaviour::antmaze::generate_navigate(&args)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) if crate::behaviour::antmaze::parse_id(&args.env).is_some() => {
            let steps = args.steps.unwrap_or(crate::behaviour::antmaze::DEFAULT_ANTMAZE_STEPS);
            let s = crate::behaviour::antmaze::generate_antmaze(&args, steps)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        DatasetCommand::Generate(args) => {
            let s = generate(&args)?;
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
                println!("{}", serde_json::to_string_pretty(&info)?);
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
            let mazes = names.iter().map(|m| nspg_envs::maze::antmaze::Maze::from_name(m)).collect::<Result<Vec<_>, _>>()?;
            let (agent, _) = crate::behaviour::antmaze::load_ant(policy.as_deref())?;
            for m in mazes {
                let r = crate::behaviour::antmaze::reach_rate(agent.as_ref(), m, episodes, seed, noise, navigator)?;
                println!("{}", serde_json::to_string(&r)?);
            }
        }
        DatasetCommand::Qlearning { file, out } => {
            let n = convert_qlearning(&file, &out)?;
            eprintln!("wrote {n} transitions to {}", out.display());
        }
    }
    Ok(())
}

/// The file's `env_id` attribute (HDF5 root attribute or npz record), if any.
fn file_env_id(file: &std::path::Path) -> Option<String> {
    let attrs = if nspg_datasets::is_hdf5(file) {
        nspg_datasets::read_hdf5(file).ok()?.attrs
    } else {
        nspg_datasets::info::npz_attributes(file).ok()?
    };
    attrs.get("env_id").cloned()
}

/// `nspg dataset export --to minari`: reads `file`, writes the Minari dataset, reports it.
pub fn export_minari(
    file: &std::path::Path,
    root: &std::path::Path,
    dataset_id: &str,
    env: Option<&str>,
) -> anyhow::Result<nspg_datasets::minari::MinariExport> {
    use anyhow::Context as _;
    let arrays = nspg_datasets::read_arrays(file)?;
    let env_id = env.map(str::to_string).or_else(|| file_env_id(file));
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
    nspg_datasets::minari::write_minari(&arrays, root, dataset_id, facts.as_ref()).with_context(|| format!("exporting {}", file.display()))
}
