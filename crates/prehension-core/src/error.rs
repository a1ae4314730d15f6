//! The one error type of the core: every fallible public function returns it.

use thiserror::Error;

/// Everything that can go wrong in the core, by kind, with a one-line message.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A config key is unknown, of the wrong type or outside its allowed values.
    #[error("{0}")]
    Config(String),
    /// A genome or parameter array is not what the network expects.
    #[error("{0}")]
    Genome(String),
    /// A request names something that does not exist (a trial index, an object...).
    #[error("{0}")]
    Index(String),
}

/// Short alias used throughout the crate.
pub type Result<T> = std::result::Result<T, CoreError>;

pub(crate) fn config_err(key: &str, value: impl std::fmt::Display, allowed: &str) -> CoreError {
    CoreError::Config(format!("{key} = {value}: {allowed}"))
}
