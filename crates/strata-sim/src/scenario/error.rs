//! Errors of loading or validating a scenario.

/// Errors of loading or validating a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, wrong type), with its location.
    #[error("{origin}: {message}")]
    Parse {
        /// File name or embedded scenario name.
        origin: String,
        /// The parser's message (line, column, what was expected).
        message: String,
    },
    /// A value that parses but makes no sense.
    #[error("{origin}: {at}: {reason}")]
    Invalid {
        /// File name or embedded scenario name.
        origin: String,
        /// Where in the file, e.g. `levels[2].tasks[1].stiffness`.
        at: String,
        /// What is wrong.
        reason: String,
    },
    /// No embedded scenario of that name and no such file.
    #[error(
        "no scenario '{name}': not a file, and not an embedded scenario{hint} (see `strata scenarios`)"
    )]
    NotFound {
        /// The name or path asked for.
        name: String,
        /// `; did you mean '…'?` for a near embedded name, else empty.
        hint: String,
    },
}

/// Result of loading or validating a scenario.
pub(crate) type Res<T> = std::result::Result<T, ScenarioError>;
