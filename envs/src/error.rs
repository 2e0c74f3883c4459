//! The error type of the environment crate.

use std::path::PathBuf;

/// Everything that can go wrong while building, resetting or stepping an environment.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// MuJoCo raised an error (`mju_error`) during a step, reset or state change: the simulation
    /// cannot go on until the next reset.
    #[error("MuJoCo error: {0} (the simulation cannot continue; reset the env)")]
    Mujoco(String),
    /// The environment id is not in the registry.
    #[error("unknown environment id '{id}'{hint}; {valid}")]
    UnknownEnv {
        /// The id that was asked for.
        id: String,
        /// A "did you mean" hint, possibly empty.
        hint: String,
        /// The registered ids like the asked one (or the id families), and where to list them all.
        valid: String,
    },
    /// A keyword argument that the environment does not take.
    #[error("{env}: unknown keyword argument '{key}'; valid keyword arguments: {valid}")]
    UnknownKwarg {
        /// The environment id or config name.
        env: String,
        /// The offending key.
        key: String,
        /// The keys the environment takes, comma separated.
        valid: String,
    },
    /// A keyword argument with a value of the wrong type or out of range.
    #[error("{env}: keyword argument '{key}': {reason}")]
    BadKwarg {
        /// The environment id or config name.
        env: String,
        /// The offending key.
        key: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// The keyword arguments were not a JSON object.
    #[error("keyword arguments must be a JSON object, got: {0}")]
    KwargsNotObject(String),
    /// An action with the wrong number of entries.
    #[error("action has {got} entries, expected shape ({expected},)")]
    ActionShape {
        /// The action dimension the env expects.
        expected: usize,
        /// The number of entries given.
        got: usize,
    },
    /// An action with a NaN or infinite entry.
    #[error("action entry {index} is not finite ({value}); actions must be finite numbers")]
    NonFiniteAction {
        /// The first bad index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A reset option the env does not take, or out of range.
    #[error("reset option '{key}': {reason}")]
    BadResetOption {
        /// The option's key (for example `task_id`).
        key: String,
        /// What is wrong with it.
        reason: String,
    },
    /// `step` was called before the first `reset` (Gymnasium's OrderEnforcing).
    #[error("cannot call step() before reset(): call reset() first")]
    StepBeforeReset,
    /// The state given to `set_state` has the wrong size or non-finite values.
    #[error("bad state: {0}")]
    BadState(String),
    /// The simulation produced non-finite values (Gymnasium would return NaN here).
    #[error("simulation diverged: {0}")]
    Diverged(String),
    /// A MuJoCo model could not be loaded or compiled.
    #[error("cannot load MuJoCo model {source_name}: {message}")]
    ModelLoad {
        /// The file path or asset name.
        source_name: String,
        /// MuJoCo's message.
        message: String,
    },
    /// A model file that does not exist.
    #[error("model file not found: {0}")]
    ModelNotFound(PathBuf),
    /// A model lacks a body/joint/geom the task needs.
    #[error("model has no {kind} named '{name}'")]
    MissingElement {
        /// What kind of element (body, geom, ...).
        kind: &'static str,
        /// Its name.
        name: String,
    },
    /// A model (a user's `xml_file`) lacks what the task reads.
    #[error("model {model} does not fit {task}: {reason}")]
    ModelMismatch {
        /// The model's file or asset name.
        model: String,
        /// The task that reads it.
        task: &'static str,
        /// What is missing.
        reason: String,
    },
    /// Rendering is not available for this environment (yet, or in this build).
    #[error("rendering is not available: {0}")]
    RenderUnavailable(String),
    /// Rendering failed (no EGL, bad camera, GL error); never a process exit.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// A step of a replayed episode failed ([`crate::rollout::run_episode`]).
    #[error("step {step}: {source}")]
    AtStep {
        /// The step's index (0 = the first action).
        step: usize,
        /// What went wrong.
        source: Box<EnvError>,
    },
    /// A step's info dict gained a numeric key the first step did not have.
    #[error("step {step}: info key '{key}' appeared after the first step")]
    LateInfoKey {
        /// The step's index.
        step: usize,
        /// The key.
        key: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, EnvError>;
