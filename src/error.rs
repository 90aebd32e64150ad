//! The crate's error type: every failure a user can cause, with where it is.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input a problem was found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Location {
    /// The file, if the problem is in one.
    pub file: Option<PathBuf>,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// The key (`light[2].cutoff`), when known.
    pub key: Option<String>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{}", file.display())?;
            if let Some(line) = self.line {
                write!(f, ":{line}")?;
            }
            write!(f, ": ")?;
        }
        if let Some(key) = &self.key {
            write!(f, "`{key}`: ")?;
        }
        Ok(())
    }
}

/// Everything that can go wrong, by what failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input is wrong: a scene, mesh or image that cannot be used.
    #[error("{at}{message}")]
    Input {
        /// Where.
        at: Location,
        /// What is wrong, in words.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The caller asks for something impossible: an option or argument out
    /// of its range, images of different sizes, an output that would
    /// overwrite an input.
    #[error("{0}")]
    Usage(String),
    /// The work would need more memory than the process may have (the
    /// least of the system's available memory, the cgroup's and
    /// `RLIMIT_AS`): refused before it allocates, the estimate in the
    /// message ([`crate::budget`]).
    #[error("{0}")]
    Memory(String),
    /// The work was cancelled through its [`crate::Cancel`] token (in the
    /// command line: SIGINT or SIGTERM); nothing was written.
    #[error("cancelled")]
    Cancelled,
    /// No GPU can run the wgpu backend (no adapter, none of the name asked
    /// for, a colour format it cannot render into, a mesh beyond its
    /// limits), or the GPU reported an error; the message says what to do.
    #[error("GPU: {0}")]
    Gpu(String),
    /// Something failed that no input or argument explains: a thread pool,
    /// a plot or JSON encoding, a benchmark peer library.
    #[error("internal error: {0}")]
    Internal(String),
}

/// Shorthand for this crate's results.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An input error in `file` (line and key unknown).
    pub(crate) fn in_file(file: &Path, message: impl Into<String>) -> Self {
        Error::Input {
            at: Location {
                file: Some(file.to_path_buf()),
                ..Location::default()
            },
            message: message.into(),
        }
    }
    /// An input error at a line of `file`.
    pub(crate) fn at_line(file: &Path, line: usize, message: impl Into<String>) -> Self {
        Error::Input {
            at: Location {
                file: Some(file.to_path_buf()),
                line: Some(line),
                key: None,
            },
            message: message.into(),
        }
    }
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
