//! The environment registry: one table per env family (`locomotion`, `maze`, ...), each entry
//! owning its id, time limit, scores and a builder that may capture parameters.

use std::sync::Arc;

use serde_json::Value;

use crate::env::{Env, EnvSpec};
use crate::error::{EnvError, Result};
use crate::kwargs::Kwargs;

/// The builder behind a registered id: reads the keyword arguments it takes from `Kwargs`
/// (the registry rejects the rest) and builds the env with the given spec.
pub type Builder = Arc<dyn Fn(&mut Kwargs, EnvSpec) -> Result<Box<dyn Env>> + Send + Sync>;

/// One registered environment.
#[derive(Clone)]
pub struct Registration {
    /// The id passed to [`make`].
    pub id: String,
    /// The time limit `make` applies.
    pub max_episode_steps: usize,
    /// The return at which the task counts as solved.
    pub reward_threshold: Option<f64>,
    /// D4RL reference (min, max) returns for normalised scores.
    pub ref_scores: Option<(f64, f64)>,
    /// One line on what the id is.
    pub description: String,
    /// Builds the env.
    pub build: Builder,
}

impl std::fmt::Debug for Registration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registration").field("id", &self.id).field("max_episode_steps", &self.max_episode_steps).finish()
    }
}

/// Every registered environment, family by family, in a stable order.
pub fn registrations() -> Vec<Registration> {
    let mut out = crate::locomotion::registrations();
    out.extend(crate::maze::registrations());
    out.extend(crate::manipulation::registrations());
    out.extend(crate::adroit::registrations());
    out
}

fn registry() -> &'static [Registration] {
    static REG: std::sync::OnceLock<Vec<Registration>> = std::sync::OnceLock::new();
    REG.get_or_init(registrations)
}

/// The registered ids.
pub fn ids() -> Vec<&'static str> {
    registry().iter().map(|r| r.id.as_str()).collect()
}

/// The registration of `id`, or an error naming the closest registered id and the ids like it.
pub fn registration(id: &str) -> Result<&'static Registration> {
    registry().iter().find(|r| r.id == id).ok_or_else(|| unknown_env(id))
}

/// The error of an id that is not registered: a "did you mean" for a close id (a few edits away,
/// case ignored), the registered ids of its family (the same first word, narrowed to the first
/// two words when that family is large; the suggestion's family when the first word is misspelt),
/// or the families when none is found, and
/// where to list every id: the full list has hundreds, too many to read in a message.
pub fn unknown_env(id: &str) -> EnvError {
    let all = ids();
    let lower = id.to_ascii_lowercase();
    let near = all.iter().map(|r| (edit_distance(&lower, &r.to_ascii_lowercase()), *r)).min_by_key(|&(d, _)| d);
    // An OGBench dataset name (`antmaze-medium-navigate-v0`, `cube-single-play-singletask-v0`)
    // asked as an env: the dataset type is not part of the env id.
    let env_of_dataset = ["navigate", "stitch", "explore", "play", "noisy"]
        .iter()
        .map(|t| id.replacen(&format!("-{t}"), "", 1))
        .find(|e| e != id && all.contains(&e.as_str()));
    let close = near.filter(|&(d, _)| d <= (id.chars().count() / 3).max(2)).map(|(_, r)| r.to_string());
    let hint = match (&env_of_dataset, &close) {
        (Some(e), _) => format!(" (an OGBench dataset name: its env is '{e}')"),
        (None, Some(r)) => format!(" (did you mean '{r}'?)"),
        (None, None) => String::new(),
    };
    let words = |s: &str, n: usize| s.to_ascii_lowercase().split('-').take(n).collect::<Vec<_>>().join("-");
    // The asked id's family, or else (a misspelt first word, `Hoper-v5`) the suggested id's.
    let family_of = |like: &str| -> Vec<&str> { all.iter().copied().filter(|r| words(r, 1) == words(like, 1)).collect() };
    let mut family = family_of(id);
    if family.is_empty()
        && let Some(r) = env_of_dataset.as_ref().or(close.as_ref())
    {
        family = family_of(r);
    }
    if family.len() > 30 {
        let two: Vec<&str> = family.iter().copied().filter(|r| words(r, 2) == words(id, 2)).collect();
        if !two.is_empty() {
            family = two;
        }
    }
    let listed = if family.is_empty() {
        let mut firsts: Vec<&str> = Vec::new();
        for r in &all {
            let w = r.split('-').next().unwrap_or(r);
            if !firsts.contains(&w) {
                firsts.push(w);
            }
        }
        format!("the registered families: {}-…", firsts.join("-…, "))
    } else {
        format!("registered ids like it: {}", family.join(", "))
    };
    let valid = format!("{listed} ({} ids in all: `nspg list`, or nspg.ids() in Python)", all.len());
    EnvError::UnknownEnv { id: id.to_string(), hint, valid }
}

/// Levenshtein distance between two strings (by chars).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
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
        id: reg.id.clone(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn message(id: &str) -> String {
        registration(id).err().map(|e| e.to_string()).unwrap_or_else(|| panic!("{id} is registered"))
    }

    #[test]
    fn an_unknown_id_gets_the_closest_id_and_its_family_not_every_id() {
        let m = message("pen-human-v2");
        assert!(m.starts_with("unknown environment id 'pen-human-v2' (did you mean 'pen-human-v1'?)"), "{m}");
        assert!(m.contains("registered ids like it: pen-human-v1, pen-cloned-v1, pen-expert-v1 ("), "{m}");
        assert!(!m.contains("Hopper-v5") && m.contains(&format!("{} ids in all: `nspg list`", ids().len())), "{m}");
        assert!(message("hopper-medum-v2").contains("did you mean 'hopper-medium-v2'?"));
        assert!(message("HOPPER-v5").contains("did you mean 'Hopper-v5'?"));
        // A misspelt first word: the suggestion's family is listed.
        let m = message("Walker-v5");
        assert!(m.contains("did you mean 'Walker2d-v5'?") && m.contains("registered ids like it: Walker2d-v5, walker2d-random-v2"), "{m}");
        // OGBench dataset names asked as envs.
        for (dataset, env) in [
            ("cube-single-play-v0", "cube-single-v0"),
            ("antmaze-medium-navigate-v0", "antmaze-medium-v0"),
            ("puzzle-3x3-play-singletask-task4-v0", "puzzle-3x3-singletask-task4-v0"),
            ("visual-antmaze-giant-stitch-v0", "visual-antmaze-giant-v0"),
        ] {
            let m = message(dataset);
            assert!(m.contains(&format!("(an OGBench dataset name: its env is '{env}')")), "{m}");
        }
        // Hopper-v9: the family, in both spellings D4RL and Gymnasium use.
        let m = message("Hopper-v9");
        assert!(m.contains("Hopper-v5") && m.contains("hopper-medium-v2") && !m.contains("Walker2d-v5"), "{m}");
        // A large family is narrowed to its first two words.
        let m = message("visual-cube-single-v1");
        assert!(m.contains("visual-cube-single-v0") && !m.contains("visual-puzzle") && !m.contains("visual-antmaze"), "{m}");
        // No family: no guess, and the families to pick from.
        let m = message("Nope-v0");
        assert!(!m.contains("did you mean") && m.contains("the registered families: HalfCheetah-…, Hopper-…"), "{m}");
        assert!(m.contains("pen-…") && m.contains("cube-…") && m.len() < 600, "{m}");
    }

    #[test]
    fn edit_distance_counts_insertions_deletions_and_substitutions() {
        assert_eq!(edit_distance("", ""), 0);
        assert_eq!(edit_distance("abc", "abc"), 0);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("abc", "ab"), 1);
    }
}

/// The env a dataset must come from to train or evaluate on `id` (an env or dataset id): the
/// maze or manipulation scene (`antmaze-medium`, `cube-double`, `puzzle-3x3`, `scene`, pixels or
/// not, any dataset type or task), the locomotion body (`hopper`, `halfcheetah`, `walker2d`, ...;
/// Gymnasium's and D4RL's ids alike) or `pen`; None for the other ids. Two ids of different
/// families never share data, even where their shapes agree (HalfCheetah and Walker2d both have
/// 17 observations and 6 actions; antmaze-medium and antmaze-large one layout).
pub fn data_family(id: &str) -> Option<String> {
    const SCENES: [&str; 7] = ["antmaze", "pointmaze", "humanoidmaze", "antsoccer", "cube", "puzzle", "scene"];
    const NOT_PART: [&str; 9] = ["singletask", "play", "diverse", "navigate", "stitch", "explore", "noisy", "oraclerep", "v0"];
    const BODIES: [&str; 11] = [
        "hopper",
        "halfcheetah",
        "walker2d",
        "ant",
        "humanoid",
        "humanoidstandup",
        "swimmer",
        "reacher",
        "pusher",
        "invertedpendulum",
        "inverteddoublependulum",
    ];
    let id = id.strip_prefix("nspg/").unwrap_or(id);
    if crate::adroit::is_pen_id(id) {
        return Some("pen".into());
    }
    let words: Vec<&str> = id.strip_prefix("visual-").unwrap_or(id).split('-').collect();
    let first = words.first()?.to_ascii_lowercase();
    if BODIES.contains(&first.as_str()) {
        return Some(first);
    }
    if !SCENES.contains(&first.as_str()) {
        return None;
    }
    let end = words.iter().position(|w| NOT_PART.contains(w) || (w.starts_with('v') && w[1..].parse::<u32>().is_ok()));
    Some(words[..end.unwrap_or(words.len())].join("-"))
}

/// Why data recorded in `recorded` (a file's `env_id`) does not fit `id`, if it does not: their
/// [`data_family`] differ. Ids without a family (or equal ones) fit.
pub fn recorded_env_conflict(recorded: &str, id: &str) -> Option<String> {
    match (data_family(recorded), data_family(id)) {
        (Some(data), Some(want)) if data != want => {
            Some(format!("the dataset was recorded in '{recorded}' ({data}), but {id} is an env of {want}"))
        }
        _ => None,
    }
}

#[cfg(test)]
mod family_tests {
    use super::*;

    #[test]
    fn the_data_family_of_an_id_ignores_dataset_type_task_version_and_pixels() {
        for (id, family) in [
            ("antmaze-medium-play-v0", Some("antmaze-medium")),
            ("antmaze-umaze-diverse-v2", Some("antmaze-umaze")),
            ("antmaze-large-singletask-task3-v0", Some("antmaze-large")),
            ("visual-antmaze-giant-stitch-v0", Some("antmaze-giant")),
            ("cube-single-v0", Some("cube-single")),
            ("visual-cube-double-singletask-task1-v0", Some("cube-double")),
            ("puzzle-3x3-play-v0", Some("puzzle-3x3")),
            ("scene-singletask-v0", Some("scene")),
            ("antsoccer-arena-navigate-v0", Some("antsoccer-arena")),
            ("hopper-medium-v2", Some("hopper")),
            ("Hopper-v5", Some("hopper")),
            ("nspg/HalfCheetah-v5", Some("halfcheetah")),
            ("walker2d-random-v2", Some("walker2d")),
            ("Ant-v5", Some("ant")),
            ("pen-human-v1", Some("pen")),
            ("AdroitHandPen-v1", Some("pen")),
            ("online-antball-v0", None),
            ("Reach-test", None),
        ] {
            assert_eq!(data_family(id).as_deref(), family, "{id}");
        }
        let e = recorded_env_conflict("walker2d-random-v2", "halfcheetah-medium-v2").expect("bodies differ");
        assert!(e.contains("'walker2d-random-v2' (walker2d)") && e.contains("an env of halfcheetah"), "{e}");
        assert!(recorded_env_conflict("Hopper-v5", "hopper-medium-v2").is_none());
        assert!(recorded_env_conflict("online-antball-v0", "Ant-v5").is_none());
        assert!(recorded_env_conflict("antmaze-medium-v0", "antmaze-medium-play-v2").is_none());
    }
}
