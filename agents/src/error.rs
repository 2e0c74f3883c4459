//! The library's error type: what went wrong in a run, a checkpoint, a config, a policy or its
//! data, with the context it happened in ("reading RUN/config.toml") kept as a chain of
//! [`std::error::Error::source`]s, so that a binary printing the chain (anyhow's `{:?}`) shows
//! every step.

use std::fmt;

/// Every error of `nspg-agents`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A message naming the problem and the value or file behind it (a config field out of range,
    /// a dataset that does not fit the env, a checkpoint that is not one).
    #[error("{0}")]
    Msg(String),
    /// What the library was doing when its source happened (the message says the file or
    /// field); `{:#}` shows the whole chain, as anyhow's does.
    #[error(transparent)]
    Context(ContextError),
    /// A file or folder operation.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// libtorch.
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    /// The diffusion agent (its config or an update).
    #[error(transparent)]
    Agent(#[from] crate::algo::agent::AgentError),
    /// The diffusion schedule or sampler.
    #[error(transparent)]
    Diffusion(#[from] crate::nn::diffusion::DiffusionError),
    /// A dataset file.
    #[error(transparent)]
    Dataset(#[from] nspg_datasets::DatasetError),
    /// An env.
    #[error(transparent)]
    Env(#[from] nspg_envs::EnvError),
    /// The vector env of an evaluation.
    #[error(transparent)]
    Vector(#[from] nspg_envs::VectorError),
    /// Training data that does not fit (shapes, dims, the env).
    #[error(transparent)]
    Data(#[from] crate::data::DataError),
    /// An array of the wrong shape.
    #[error(transparent)]
    Shape(#[from] ndarray::ShapeError),
    /// JSON (checkpoint state, metrics, attributes).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A TOML config that does not parse or does not fit the run config.
    #[error(transparent)]
    TomlParse(#[from] toml::de::Error),
    /// A run config that cannot be written as TOML.
    #[error(transparent)]
    TomlWrite(#[from] toml::ser::Error),
    /// An error of a crate built on this one (the dataset generators' oracles and navigators),
    /// shown as it is.
    #[error(transparent)]
    Other(Box<dyn std::error::Error + Send + Sync + 'static>),
}

/// An error with what was being done when it happened.
#[derive(Debug)]
pub struct ContextError {
    /// What was being done.
    pub context: String,
    /// What went wrong.
    pub source: Box<dyn std::error::Error + Send + Sync + 'static>,
}

impl fmt::Display for ContextError {
    /// The context; with `{:#}`, the context and every cause after it, separated by `: `.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.context)?;
        if f.alternate() {
            let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(self.source.as_ref());
            while let Some(c) = cause {
                write!(f, ": {c}")?;
                cause = c.source();
            }
        }
        Ok(())
    }
}

impl std::error::Error for ContextError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(self.source.as_ref())
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An error with this message.
    pub fn msg(m: impl fmt::Display) -> Self {
        Error::Msg(m.to_string())
    }
}

/// Adds what was being done to an error or a missing value (anyhow's `Context`, for the
/// library's own [`Error`]).
pub trait Context<T> {
    /// Wraps the error with `context`.
    fn context<C: fmt::Display>(self, context: C) -> Result<T>;
    /// Wraps the error with the context `f` makes (only on the error path).
    fn with_context<C: fmt::Display, F: FnOnce() -> C>(self, f: F) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context<C: fmt::Display>(self, context: C) -> Result<T> {
        self.map_err(|e| Error::Context(ContextError { context: context.to_string(), source: Box::new(e) }))
    }

    fn with_context<C: fmt::Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.map_err(|e| Error::Context(ContextError { context: f().to_string(), source: Box::new(e) }))
    }
}

impl<T> Context<T> for Option<T> {
    fn context<C: fmt::Display>(self, context: C) -> Result<T> {
        self.ok_or_else(|| Error::Msg(context.to_string()))
    }

    fn with_context<C: fmt::Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.ok_or_else(|| Error::Msg(f().to_string()))
    }
}

/// Returns early with an [`Error::Msg`] made by `format!`.
#[macro_export]
macro_rules! bail {
    ($($arg:tt)+) => {
        return Err($crate::Error::Msg(format!($($arg)+)))
    };
}

/// Returns early with an [`Error::Msg`] made by `format!` unless the condition holds.
#[macro_export]
macro_rules! ensure {
    ($cond:expr, $($arg:tt)+) => {
        if !$cond {
            return Err($crate::Error::Msg(format!($($arg)+)));
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_keeps_the_cause_as_source() {
        let r: Result<()> = Err(std::io::Error::other("disk full")).context("writing run/config.toml");
        let e = r.expect_err("an error");
        assert_eq!(e.to_string(), "writing run/config.toml");
        assert_eq!(std::error::Error::source(&e).map(|s| s.to_string()).as_deref(), Some("disk full"));
        assert_eq!(format!("{e:#}"), "writing run/config.toml: disk full");
        let none: Result<i32> = None.context("checkpoint lacks agent.act_dim");
        assert_eq!(none.expect_err("missing").to_string(), "checkpoint lacks agent.act_dim");
    }
}
