//! Typed errors of the output writer. Each message is one line naming the path.

use std::path::PathBuf;

/// Everything that can go wrong while planning, staging or committing an output set.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// An operating-system call failed on `path`.
    #[error("{}: cannot {op}: {error}", path.display())]
    Io {
        /// The path the call was about.
        path: PathBuf,
        /// What was being done (`create the directory`, `write`, `rename into place`, ...).
        op: &'static str,
        /// The operating-system error.
        error: std::io::Error,
    },
    /// The output path is an existing directory.
    #[error("{}: is a directory, not a file", path.display())]
    IsDirectory {
        /// The output path.
        path: PathBuf,
    },
    /// A component of the output's directory exists and is not a directory.
    #[error("{}: {} exists and is not a directory", path.display(), parent.display())]
    ParentNotDirectory {
        /// The output path.
        path: PathBuf,
        /// The component that is not a directory.
        parent: PathBuf,
    },
    /// The file name is longer than the file system allows.
    #[error("{}: the file name is {len} bytes, more than the file system's limit of {max}", path.display())]
    NameTooLong {
        /// The output path.
        path: PathBuf,
        /// Length of its last component in bytes.
        len: usize,
        /// The directory's `NAME_MAX`.
        max: usize,
    },
    /// The path has no file name (`/`, `..`, empty).
    #[error("{path:?}: not a file path")]
    NoFileName {
        /// The path as given.
        path: PathBuf,
    },
    /// The existing file is read-only: it is not replaced (as `cp` refuses to).
    #[error("{}: the existing file is read-only; not replacing it", path.display())]
    ReadOnly {
        /// The output path.
        path: PathBuf,
    },
    /// The path is a special file that cannot take output (a socket).
    #[error("{}: is a {kind}, which cannot take output", path.display())]
    Unsupported {
        /// The output path.
        path: PathBuf,
        /// What it is.
        kind: &'static str,
    },
    /// Two outputs of one set name the same file.
    #[error("{}: named twice in one output set ({first} and {second})", path.display())]
    Duplicate {
        /// The file both outputs resolve to.
        path: PathBuf,
        /// The first output's path as given.
        first: String,
        /// The second output's path as given.
        second: String,
    },
    /// A file name given to [`OutputSet::plan_in`](crate::OutputSet::plan_in) is not a plain name.
    #[error("output file name {name:?} must be a plain file name (no directories, not empty)")]
    BadFileName {
        /// The rejected name.
        name: String,
    },
}

/// Shorthand result type.
pub type Result<T, E = OutputError> = std::result::Result<T, E>;
