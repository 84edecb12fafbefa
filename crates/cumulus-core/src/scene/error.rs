//! Why a scene could not be loaded, and where the bad value came from.

use std::fmt;
use std::io;
use std::path::PathBuf;

/// Where a bad value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A position in the scene file (1-based line and column, columns counted in characters).
    File {
        /// The file name given to [`Scene::parse`](super::Scene::parse) (the path for
        /// [`Scene::load`](super::Scene::load)).
        origin: String,
        /// Line number, from 1.
        line: usize,
        /// Column number in characters, from 1.
        column: usize,
    },
    /// A `--set` override, by its text as given (`camera.fov_y_deg=500`).
    Override(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File { origin, line, column } => write!(f, "{origin}:{line}:{column}"),
            Location::Override(text) => write!(f, "--set {text}"),
        }
    }
}

/// Why a scene could not be loaded. The message is one line that starts with the [`Location`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The scene file could not be read.
    // The OS error is part of the message, not a `source`, so error chains print it once.
    #[error("{}: cannot read the scene file: {error}", path.display())]
    Read {
        /// The path as given.
        path: PathBuf,
        /// The operating system's error.
        error: io::Error,
    },
    /// The text is not valid TOML.
    #[error("{at}: TOML syntax error: {message}")]
    Syntax {
        /// Position of the error.
        at: Location,
        /// The TOML parser's message.
        message: String,
    },
    /// A `--set` override is not of the form `key.path=value`.
    #[error("--set {text}: malformed override: {reason}")]
    MalformedOverride {
        /// The override as given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A key that the scene format does not have.
    #[error("{at}: unknown key `{key}` in {table}; allowed keys: {}", allowed.join(", "))]
    UnknownKey {
        /// Position of the key.
        at: Location,
        /// The unknown key.
        key: String,
        /// The table holding it: `[camera]`, or `the top level`.
        table: String,
        /// The keys that table allows.
        allowed: Vec<String>,
    },
    /// A value of the wrong type (a string for a number, an array of the wrong length...).
    #[error("{at}: {path} = {value} has the wrong type: expected {expected}")]
    WrongType {
        /// Position of the value.
        at: Location,
        /// Key path of the value (`camera.size`, `camera.size[1]`).
        path: String,
        /// The value, in TOML syntax.
        value: String,
        /// What type the key takes.
        expected: String,
    },
    /// A number outside its allowed range (NaN and infinities are always outside).
    #[error("{at}: {path} = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Position of the value.
        at: Location,
        /// Key path of the value.
        path: String,
        /// The value, in TOML syntax (with `(default)` when it was not written).
        value: String,
        /// The allowed range, with units.
        allowed: String,
    },
    /// A name that is not one of the choices of the key (`tonemapper = "filmic"`).
    #[error("{at}: {path} = {value} is not a {}; choices: {}", last_key(path), choices.join(", "))]
    BadChoice {
        /// Position of the value.
        at: Location,
        /// Key path of the value.
        path: String,
        /// The value, in TOML syntax.
        value: String,
        /// The allowed names.
        choices: Vec<String>,
    },
}

/// The last key of a dotted key path, in words: what its value names (`tonemapper`).
fn last_key(path: &str) -> String {
    path.rsplit('.').next().unwrap_or(path).replace('_', " ")
}
