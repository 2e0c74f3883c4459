//! The `Env` trait in Gymnasium's shape and the types it exchanges.

use crate::error::Result;
use crate::image::{DepthImage, Image, Observation};
use crate::space::BoxSpace;

/// One value of an info dict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum InfoValue {
    /// A float (most MuJoCo info keys).
    Float(f64),
    /// A flag.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A vector of floats.
    Vector(Vec<f64>),
    /// A message (for example a simulation warning).
    Text(String),
    /// An RGB frame (OGBench's rendered goal of a visual env); serialised as its shape only.
    Image(#[serde(serialize_with = "image_shape")] Image),
}

/// Serialises an image info value as `[height, width, 3]` (JSON reports carry no pixels).
fn image_shape<S: serde::Serializer>(img: &Image, s: S) -> std::result::Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&[img.height, img.width, 3], s)
}

/// An ordered info dict with static keys, like the dict Gymnasium envs return.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Info {
    entries: Vec<(&'static str, InfoValue)>,
}

impl Info {
    /// An empty info dict with room for `n` entries.
    pub fn with_capacity(n: usize) -> Self {
        Self { entries: Vec::with_capacity(n) }
    }

    /// Sets `key` (replacing an earlier value).
    pub fn insert(&mut self, key: &'static str, value: InfoValue) {
        if let Some(slot) = self.entries.iter_mut().find(|(k, _)| *k == key) {
            slot.1 = value;
        } else {
            self.entries.push((key, value));
        }
    }

    /// Sets a float entry.
    pub fn set(&mut self, key: &'static str, value: f64) {
        self.insert(key, InfoValue::Float(value));
    }

    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<&InfoValue> {
        self.entries.iter().find(|(k, _)| *k == key).map(|(_, v)| v)
    }

    /// The float value of `key`, if present and a float.
    pub fn get_f64(&self, key: &str) -> Option<f64> {
        match self.get(key) {
            Some(InfoValue::Float(x)) => Some(*x),
            _ => None,
        }
    }

    /// The keys in insertion order.
    pub fn keys(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.entries.iter().map(|(k, _)| *k)
    }

    /// The entries in insertion order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &InfoValue)> + '_ {
        self.entries.iter().map(|(k, v)| (*k, v))
    }

    /// The number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// What `step` returns: Gymnasium's `(obs, reward, terminated, truncated, info)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub obs: Observation,
    /// The reward of the step.
    pub reward: f64,
    /// Whether a terminal state of the MDP was reached.
    pub terminated: bool,
    /// Whether the episode was cut by the time limit.
    pub truncated: bool,
    /// Extra diagnostics with the reference env's keys.
    pub info: Info,
}

/// Options for `reset` (Gymnasium's `options`); envs without evaluation tasks take none.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ResetOptions {
    /// OGBench-style evaluation task selection (1-based, as `options={"task_id": i}`).
    pub task_id: Option<usize>,
    /// OGBench's `render_goal`: also return the goal state's `render()` frame as
    /// `info["goal_rendered"]` (task mode only).
    pub render_goal: bool,
}

/// The physical state that `state`/`set_state` exchange (Gymnasium's `set_state(qpos, qvel)`).
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Generalised positions (length `nq`).
    pub qpos: Vec<f64>,
    /// Generalised velocities (length `nv`).
    pub qvel: Vec<f64>,
}

/// The registration facts of an environment (Gymnasium's `EnvSpec`, reduced).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EnvSpec {
    /// The registered id, for example `Hopper-v5`.
    pub id: String,
    /// The time limit that `make` applies, if any.
    pub max_episode_steps: Option<usize>,
    /// The return at which the task counts as solved, if registered.
    pub reward_threshold: Option<f64>,
    /// D4RL's reference (min, max) returns for normalised scores, where they exist.
    pub ref_scores: Option<(f64, f64)>,
}

/// A MuJoCo environment with Gymnasium's API.
pub trait Env: Send + std::fmt::Debug {
    /// The registration facts.
    fn spec(&self) -> &EnvSpec;
    /// D4RL's `get_normalized_score`: (return − random) / (expert − random) as a fraction (D4RL's
    /// scripts print it ×100), for ids with D4RL reference scores (`*-v2`, AntMaze); else None.
    fn get_normalized_score(&self, episode_return: f64) -> Option<f64> {
        self.spec().ref_scores.map(|(lo, hi)| (episode_return - lo) / (hi - lo))
    }
    /// The observation space.
    fn observation_space(&self) -> &BoxSpace;
    /// The action space.
    fn action_space(&self) -> &BoxSpace;
    /// Seconds of simulated time per `step`.
    fn dt(&self) -> f64;
    /// Starts an episode. `Some(seed)` reseeds the env's generator; `None` continues its stream.
    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(Observation, Info)>;
    /// Advances one step with `action` (length = action dim, finite entries).
    fn step(&mut self, action: &[f64]) -> Result<Step>;
    /// The current qpos/qvel.
    fn state(&self) -> State;
    /// Sets qpos/qvel and recomputes derived quantities (Gymnasium's `set_state`, with `mj_forward`).
    fn set_state(&mut self, state: &State) -> Result<()>;
    /// Every array needed to continue the episode exactly (`qpos`, `qvel`, and for envs whose
    /// dynamics or task need more: `qacc_warmstart`, `mocap_pos`, `mocap_quat`, `cfrc_ext`,
    /// `elapsed_steps`, task keys such as `task_id`, `success`, `button_states`), flattened.
    fn full_state(&self) -> Vec<(String, Vec<f64>)> {
        let s = self.state();
        vec![("qpos".into(), s.qpos), ("qvel".into(), s.qvel)]
    }
    /// Restores what [`Env::full_state`] returned (a subset of its keys; `qpos` and `qvel` are
    /// required); an unknown key or a wrong length is an error naming it, and nothing moves.
    fn set_full_state(&mut self, entries: &[(String, Vec<f64>)]) -> Result<()> {
        let get = |k: &str| entries.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
        if let Some((k, _)) = entries.iter().find(|(k, _)| k != "qpos" && k != "qvel") {
            return Err(crate::error::EnvError::BadState(format!("this env's state has no key '{k}' (keys: qpos, qvel)")));
        }
        match (get("qpos"), get("qvel")) {
            (Some(qpos), Some(qvel)) => self.set_state(&State { qpos, qvel }),
            _ => Err(crate::error::EnvError::BadState("the state needs qpos and qvel".into())),
        }
    }
    /// The current observation, computed from the current state (pixel envs: the last frame).
    fn observation(&self) -> Observation;
    /// OGBench's `task_infos` of a goal-conditioned env: each evaluation task's name, start and
    /// goal under OGBench's keys; empty for envs without evaluation tasks.
    fn task_infos(&self) -> Vec<serde_json::Value> {
        Vec::new()
    }
    /// The compiled model as MuJoCo's binary `.mjb` bytes (for Python's `mujoco.MjModel` of the
    /// same model); None for envs without a MuJoCo model.
    fn model_mjb(&self) -> Option<Vec<u8>> {
        None
    }
    /// Copies the env's whole `mjData` (derived quantities as the last step left them) into
    /// `dest` with `mj_copyData`, after checking that `dest_model`'s sizes equal this env's
    /// model's; false when they differ or the env has no model.
    ///
    /// # Safety
    /// `dest_model` and `dest` must point to a live `mjModel` and an `mjData` made for it (for
    /// example Python's `mujoco.MjModel` loaded from [`Env::model_mjb`] and an `MjData` of it),
    /// and nothing else may use `dest` during the call.
    unsafe fn copy_data_into(&self, _dest_model: *const mujoco_rs::mujoco_c::mjModel, _dest: *mut mujoco_rs::mujoco_c::mjData) -> bool {
        false
    }
    /// Renders an RGB frame (H×W×3 bytes, top row first) of the current state with the env's
    /// camera and size (Gymnasium's `render()` in `rgb_array` mode).
    fn render(&mut self) -> Result<Image> {
        Err(crate::error::EnvError::RenderUnavailable(format!("{} has no renderer in this build", self.spec().id)))
    }
    /// Renders a depth frame (metres, top row first) with the same camera and size as `render`.
    fn render_depth(&mut self) -> Result<DepthImage> {
        Err(crate::error::EnvError::RenderUnavailable(format!("{} has no depth renderer in this build", self.spec().id)))
    }
}

/// Checks an action for shape and finiteness, naming the first problem.
pub fn check_action(action: &[f64], expected: usize) -> Result<()> {
    if action.len() != expected {
        return Err(crate::error::EnvError::ActionShape { expected, got: action.len() });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(crate::error::EnvError::NonFiniteAction { index, value });
    }
    Ok(())
}
