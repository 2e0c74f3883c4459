//! The environment registry: Gymnasium's ids, keyword arguments and time limits.

use serde_json::Value;

use crate::env::{Env, EnvSpec};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;
use crate::locomotion::antmaze::{AntMazeConfig, Maze};
use crate::locomotion::{ant, half_cheetah, hopper, render_kwargs, walker2d, Version};

/// The builder behind a registered id.
type Builder = fn(&mut Kwargs, EnvSpec) -> Result<Box<dyn Env>>;

/// One registered environment.
#[derive(Debug, Clone)]
pub struct Registration {
    /// The id passed to [`make`].
    pub id: &'static str,
    /// The time limit `make` applies.
    pub max_episode_steps: usize,
    /// The return at which the task counts as solved.
    pub reward_threshold: Option<f64>,
    /// D4RL reference (min, max) returns for normalised scores.
    pub ref_scores: Option<(f64, f64)>,
    /// One line on what the id is.
    pub description: &'static str,
    build: Builder,
}

macro_rules! builder {
    ($cfg:ty, $version:expr) => {
        |kw: &mut Kwargs, spec: EnvSpec| -> Result<Box<dyn Env>> {
            let cfg = <$cfg>::from_kwargs(kw, $version)?;
            let render = render_kwargs(kw)?;
            Ok(Box::new(cfg.build(spec)?.with_render(&render)?))
        }
    };
}

macro_rules! antmaze_builder {
    ($maze:expr, $per_reset:expr) => {
        |kw: &mut Kwargs, spec: EnvSpec| -> Result<Box<dyn Env>> {
            let cfg = AntMazeConfig::from_kwargs(kw, $maze, $per_reset)?;
            let render = render_kwargs(kw)?;
            Ok(Box::new(cfg.build(spec)?.with_render(&render)?))
        }
    };
}

const D4RL_DATASETS: [&str; 6] = ["random", "medium", "expert", "medium-replay", "full-replay", "medium-expert"];

/// D4RL `infos.py` reference scores per task family.
const D4RL_REF: [(&str, f64, f64); 4] = [
    ("halfcheetah", -280.178953, 12135.0),
    ("hopper", -20.272305, 3234.3),
    ("walker2d", 1.629008, 4592.3),
    ("ant", -325.6, 3879.7),
];

/// Every registered environment, in a stable order.
pub fn registrations() -> Vec<Registration> {
    let mut out = vec![
        Registration {
            id: "HalfCheetah-v5",
            max_episode_steps: 1000,
            reward_threshold: Some(4800.0),
            ref_scores: None,
            description: "Gymnasium 1.4.0 HalfCheetah-v5",
            build: builder!(half_cheetah::HalfCheetahConfig, Version::V5),
        },
        Registration {
            id: "Hopper-v5",
            max_episode_steps: 1000,
            reward_threshold: Some(3800.0),
            ref_scores: None,
            description: "Gymnasium 1.4.0 Hopper-v5",
            build: builder!(hopper::HopperConfig, Version::V5),
        },
        Registration {
            id: "Walker2d-v5",
            max_episode_steps: 1000,
            reward_threshold: None,
            ref_scores: None,
            description: "Gymnasium 1.4.0 Walker2d-v5",
            build: builder!(walker2d::Walker2dConfig, Version::V5),
        },
        Registration {
            id: "Ant-v5",
            max_episode_steps: 1000,
            reward_threshold: Some(6000.0),
            ref_scores: None,
            description: "Gymnasium 1.4.0 Ant-v5",
            build: builder!(ant::AntConfig, Version::V5),
        },
    ];
    for (family, lo, hi) in D4RL_REF {
        let build: Builder = match family {
            "halfcheetah" => builder!(half_cheetah::HalfCheetahConfig, Version::D4rlV2),
            "hopper" => builder!(hopper::HopperConfig, Version::D4rlV2),
            "walker2d" => builder!(walker2d::Walker2dConfig, Version::D4rlV2),
            _ => builder!(ant::AntConfig, Version::D4rlV2),
        };
        for dataset in D4RL_DATASETS {
            let id: &'static str = Box::leak(format!("{family}-{dataset}-v2").into_boxed_str());
            out.push(Registration {
                id,
                max_episode_steps: 1000,
                reward_threshold: None,
                ref_scores: Some((lo, hi)),
                description: "D4RL v2 env (gym 0.18.3 v2 dynamics, actions clipped to [-1, 1])",
                build,
            });
        }
    }
    for (name, maze) in ANTMAZE {
        for (version, per_reset) in [("v0", false), ("v2", true)] {
            let id: &'static str = Box::leak(format!("antmaze-{name}-{version}").into_boxed_str());
            let build: Builder = match (maze, per_reset) {
                (Maze::Umaze, false) => antmaze_builder!(Maze::Umaze, false),
                (Maze::Umaze, true) => antmaze_builder!(Maze::Umaze, true),
                (Maze::Medium, false) => antmaze_builder!(Maze::Medium, false),
                (Maze::Medium, true) => antmaze_builder!(Maze::Medium, true),
                (Maze::Large, false) => antmaze_builder!(Maze::Large, false),
                (Maze::Large, true) => antmaze_builder!(Maze::Large, true),
            };
            out.push(Registration {
                id,
                max_episode_steps: maze.max_episode_steps(),
                reward_threshold: None,
                ref_scores: Some((0.0, 1.0)),
                description: if per_reset {
                    "D4RL AntMaze v2 (sparse reward, a new goal at every reset)"
                } else {
                    "D4RL AntMaze v0 (sparse reward, one goal for the env's life)"
                },
                build,
            });
        }
    }
    out
}

/// D4RL's AntMaze ids (without the version) and their mazes; play/diverse name the datasets,
/// the eval envs are the same.
const ANTMAZE: [(&str, Maze); 6] = [
    ("umaze", Maze::Umaze),
    ("umaze-diverse", Maze::Umaze),
    ("medium-play", Maze::Medium),
    ("medium-diverse", Maze::Medium),
    ("large-play", Maze::Large),
    ("large-diverse", Maze::Large),
];

fn registry() -> &'static [Registration] {
    static REG: std::sync::OnceLock<Vec<Registration>> = std::sync::OnceLock::new();
    REG.get_or_init(registrations)
}

/// The registered ids.
pub fn ids() -> Vec<&'static str> {
    registry().iter().map(|r| r.id).collect()
}

/// The registration of `id`, or an error listing the registered ids.
pub fn registration(id: &str) -> Result<&'static Registration> {
    registry().iter().find(|r| r.id == id).ok_or_else(|| {
        let lower = id.to_ascii_lowercase();
        let hint = registry()
            .iter()
            .find(|r| r.id.to_ascii_lowercase() == lower || r.id.starts_with(id.split('-').next().unwrap_or(id)))
            .map(|r| format!(" (did you mean '{}'?)", r.id))
            .unwrap_or_default();
        EnvError::UnknownEnv { id: id.to_string(), hint, valid: ids().join(", ") }
    })
}

/// Builds `id` with Gymnasium-style keyword arguments (a JSON object, or null for the defaults),
/// applying the registered time limit like `gymnasium.make`.
pub fn make(id: &str, kwargs: &Value) -> Result<Box<dyn Env>> {
    make_with_limit(id, kwargs, true)
}

/// As [`make`]; with `time_limit = false` the env never truncates (for wrappers that do it,
/// such as Gymnasium's `TimeLimit` in the Python bindings).
pub fn make_with_limit(id: &str, kwargs: &Value, time_limit: bool) -> Result<Box<dyn Env>> {
    let reg = registration(id)?;
    let mut kw = Kwargs::new(id, kwargs)?;
    let max_episode_steps = kw.positive_usize("max_episode_steps", reg.max_episode_steps)?;
    let spec = EnvSpec {
        id: reg.id.to_string(),
        max_episode_steps: time_limit.then_some(max_episode_steps),
        reward_threshold: reg.reward_threshold,
        ref_scores: reg.ref_scores,
    };
    let env = (reg.build)(&mut kw, spec)?;
    kw.finish()?;
    Ok(env)
}

/// D4RL's normalised score: 100 · (return − min) / (max − min), for ids with reference scores.
pub fn normalized_score(id: &str, episode_return: f64) -> Result<Option<f64>> {
    Ok(registration(id)?.ref_scores.map(|(lo, hi)| 100.0 * (episode_return - lo) / (hi - lo)))
}
