//! The one error type of pss-io.

use std::fmt;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Where in a file a problem was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line number, for text.
    Line(usize),
    /// A 0-based byte offset from the start of the file, for binary data.
    Byte(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(b) => write!(f, "byte {b}"),
        }
    }
}

/// What can go wrong when reading or writing a file.
///
/// Its `Display` is one line: the path when known, the position when there is one, then
/// what went wrong, e.g. `bunny.ply: byte 1234: vertex 17 of 35947: unexpected end of file`.
#[derive(Debug, Error)]
pub enum IoError {
    /// The operating system refused to open, read, write or rename a file.
    #[error("{}{source}", prefix(.path))]
    Io {
        /// The file, when known.
        path: Option<PathBuf>,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The content of a file is malformed: truncated, garbage, a header that lies, a face
    /// that refers to a missing vertex, text that is not UTF-8.
    #[error("{}{at}: {message}", prefix(.path))]
    Parse {
        /// The file, when known.
        path: Option<PathBuf>,
        /// Where in the file.
        at: Location,
        /// What is wrong there.
        message: String,
    },
    /// The format is unknown, or cannot do what was asked (writing LAS, reading a scan set
    /// from bytes).
    #[error("{}{message}", prefix(.path))]
    Unsupported {
        /// The file, when known.
        path: Option<PathBuf>,
        /// What cannot be done.
        message: String,
    },
    /// A model to be written is inconsistent (a face refers to a missing vertex, a scalar's
    /// name cannot be stored), or the values read do not make a valid point cloud.
    #[error("{}{message}", prefix(.path))]
    InvalidModel {
        /// The file, when known.
        path: Option<PathBuf>,
        /// What is wrong with the model.
        message: String,
    },
    /// The `las` crate rejected a LAS or LAZ file.
    #[error("{}{source}", prefix(.path))]
    Las {
        /// The file, when known.
        path: Option<PathBuf>,
        /// What the `las` crate said.
        #[source]
        source: las::Error,
    },
}

fn prefix(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

impl IoError {
    /// A parse error at `at`, without a path yet.
    pub(crate) fn parse(at: Location, message: impl Into<String>) -> Self {
        IoError::Parse {
            path: None,
            at,
            message: message.into(),
        }
    }

    /// This error with a binary position moved on by `base` bytes: for a decoder that read
    /// a buffer starting at byte `base` of the file.
    pub(crate) fn shifted(self, base: u64) -> Self {
        match self {
            IoError::Parse {
                path,
                at: Location::Byte(b),
                message,
            } => IoError::Parse {
                path,
                at: Location::Byte(b + base),
                message,
            },
            other => other,
        }
    }

    /// An unsupported-operation error, without a path yet.
    pub(crate) fn unsupported(message: impl Into<String>) -> Self {
        IoError::Unsupported {
            path: None,
            message: message.into(),
        }
    }

    /// An invalid-model error, without a path yet.
    pub(crate) fn invalid(message: impl Into<String>) -> Self {
        IoError::InvalidModel {
            path: None,
            message: message.into(),
        }
    }

    /// An operating-system error on `path`.
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        IoError::Io {
            path: Some(path.to_path_buf()),
            source,
        }
    }

    /// The same error, naming `file` unless it already names a file.
    pub fn with_path(mut self, file: &Path) -> Self {
        let slot = match &mut self {
            IoError::Io { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Unsupported { path, .. }
            | IoError::InvalidModel { path, .. }
            | IoError::Las { path, .. } => path,
        };
        if slot.is_none() {
            *slot = Some(file.to_path_buf());
        }
        self
    }

    /// The file the error is about, when known.
    pub fn path(&self) -> Option<&Path> {
        match self {
            IoError::Io { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Unsupported { path, .. }
            | IoError::InvalidModel { path, .. }
            | IoError::Las { path, .. } => path.as_deref(),
        }
    }
}

impl From<std::io::Error> for IoError {
    fn from(source: std::io::Error) -> Self {
        IoError::Io { path: None, source }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_with_path_and_position() {
        let e = IoError::parse(
            Location::Byte(1234),
            "vertex 17 of 35947: unexpected end of file",
        )
        .with_path(Path::new("bunny.ply"));
        assert_eq!(
            e.to_string(),
            "bunny.ply: byte 1234: vertex 17 of 35947: unexpected end of file"
        );
        let e = IoError::parse(Location::Line(3), "bad").with_path(Path::new("a.off"));
        assert_eq!(e.to_string(), "a.off: line 3: bad");
        // A path already set is kept.
        let e = e.with_path(Path::new("other"));
        assert_eq!(e.path(), Some(Path::new("a.off")));
        assert_eq!(IoError::unsupported("no").to_string(), "no");
    }
}
