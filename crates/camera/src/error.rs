//! Typed errors of the camera crate.

use std::path::PathBuf;

/// Everything that can go wrong when reading, writing or interpreting camera files.
///
/// Every variant names what it is about: the file (when there is one), the key or field, and the
/// expected versus the found value, so that a CLI can print it as one clear line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// The file could not be read or written.
    ///
    /// The I/O error is part of the message and deliberately not a [`std::error::Error::source`]:
    /// a chain printer (`anyhow`'s `{:#}`) would otherwise print it twice.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        error: std::io::Error,
    },
    /// An output could not be planned, staged or committed (see `sightline-io`).
    #[error(transparent)]
    Output(#[from] sightline_io::OutputError),
    /// The file is not syntactically valid YAML / XML / text of the expected format.
    #[error("{file}: cannot parse {format}: {message}")]
    Parse {
        /// The file (or `<string>` when parsing from memory).
        file: String,
        /// The format that was expected ("OpenCV YAML", "OpenCV XML", "ROS camera_info", ...).
        format: &'static str,
        /// What the parser said (with line/column when known).
        message: String,
    },
    /// The document nests deeper than [`crate::MAX_DEPTH`] (refused before anything recursive
    /// can overflow the stack).
    #[error("{file}: {format} nests deeper than {limit} levels (at line {line})")]
    TooDeep {
        /// The file (or `<string>`).
        file: String,
        /// "OpenCV YAML" or "OpenCV XML".
        format: &'static str,
        /// The limit.
        limit: usize,
        /// 1-based line where the limit was passed.
        line: u64,
    },
    /// The file extension does not say which format it is.
    #[error("{file}: unknown calibration file type (expected .yml, .yaml or .xml)")]
    UnknownFormat {
        /// The file.
        file: String,
    },
    /// A required key is absent.
    #[error("{file}: missing key `{key}`")]
    MissingKey {
        /// The file.
        file: String,
        /// The key.
        key: String,
    },
    /// A key is present but its node has the wrong type (e.g. a string where a matrix is needed).
    #[error("{file}: `{key}`: expected {expected}, got {got}")]
    WrongType {
        /// The file.
        file: String,
        /// The key.
        key: String,
        /// What was expected.
        expected: String,
        /// What was found.
        got: String,
    },
    /// A matrix has the wrong shape (e.g. "R: expected 3x3 matrix, got 3x1").
    #[error("{file}: `{key}`: expected {expected} matrix, got {rows}x{cols}")]
    WrongShape {
        /// The file.
        file: String,
        /// The key.
        key: String,
        /// The expected shape, e.g. "3x3" or "1x4, 1x5, 1x8 or 1x14 (or transposed)".
        expected: String,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
    },
    /// A value is present and well-formed but not acceptable (non-finite, non-positive focal
    /// length, a matrix whose data length disagrees with rows × cols, unsupported coefficients...).
    #[error("{file}: `{key}`: {message}")]
    InvalidValue {
        /// The file.
        file: String,
        /// The key or field.
        key: String,
        /// Why it is not acceptable, with the offending value.
        message: String,
    },
}

/// A [`crate::Frame`] name that is neither `left` nor `right` (from `str::parse`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown frame {value:?} (expected left or right)")]
pub struct ParseFrameError {
    /// The text given.
    pub value: String,
}

impl CameraError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        CameraError::Io {
            path: path.to_path_buf(),
            error: source,
        }
    }
    pub(crate) fn invalid(file: &str, key: &str, message: impl Into<String>) -> Self {
        CameraError::InvalidValue {
            file: file.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }
}
