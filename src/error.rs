//! The crate's one error type: every failure names what was wrong and where.

use std::fmt;

/// Where in an input file a problem was found (1-based line and field numbers).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file's name or path as given.
    pub file: String,
    /// 1-based line number.
    pub line: u64,
    /// 1-based field number and the column's name, when the problem is in one field.
    pub column: Option<(usize, String)>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.file, self.line)?;
        if let Some((n, name)) = &self.column {
            write!(f, ": column {n} ({name})")?;
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
/// Every failure of the crate: a file's bad row, an I/O error, unusable input or a model error.
pub enum Error {
    /// A malformed row or header of an NGSIM file.
    #[error("{at}: {message}{}", found(.text))]
    Parse {
        /// The file, line and field.
        at: Location,
        /// What is wrong.
        message: String,
        /// The offending text (empty when the message quotes the line).
        text: String,
    },
    /// Not `#[source]`: the message already says it, and a reporter that walks the chain
    /// would print it twice.
    #[error("{path}: {error}")]
    Io {
        /// The file or directory.
        path: String,
        /// What the system said.
        error: std::io::Error,
    },
    /// Input that is well-formed but unusable (an empty scene, an unknown ego id, ...).
    #[error("{0}")]
    Invalid(String),
    #[error("model: {0}")]
    /// A candle (tensor) operation failed.
    Model(#[from] candle_core::Error),
}

/// The offending value, shortened: `, found "abc"`.
fn found(text: &str) -> String {
    if text.is_empty() {
        String::new()
    } else {
        format!(", found {:?}", shortened(text))
    }
}

fn shortened(text: &str) -> String {
    text.chars().take(80).collect()
}

impl Error {
    /// An [`Error::Invalid`] with this message.
    pub fn invalid(msg: impl Into<String>) -> Self {
        Error::Invalid(msg.into())
    }

    /// A problem with a whole line (not one value): `at: message; the line reads "..."`.
    pub fn in_line(at: Location, message: impl Into<String>, line: &str) -> Self {
        Error::Parse { at, message: format!("{}; the line reads {:?}", message.into(), shortened(line)), text: String::new() }
    }

    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io { path: path.display().to_string(), error: source }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
