//! Typed errors of the crate.

use std::path::PathBuf;
use std::time::Duration;

/// What went wrong driving the browser. One line each, naming the file, URL or method.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BrowserError {
    /// The browser could not be started.
    #[error("cannot start {binary}: {source}")]
    Spawn {
        /// The binary.
        binary: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The browser started but did not open its DevTools endpoint (or exited).
    #[error("{binary} did not start its DevTools endpoint: {reason} (see {log})")]
    Startup {
        /// The binary.
        binary: PathBuf,
        /// What happened.
        reason: String,
        /// Its log file.
        log: PathBuf,
    },
    /// Reading or writing a socket or file failed.
    #[error("{what}: {source}")]
    Io {
        /// The socket, URL or file.
        what: String,
        /// The reason.
        source: std::io::Error,
    },
    /// The browser answered something unexpected.
    #[error("DevTools protocol: {what}")]
    Protocol {
        /// What was unexpected.
        what: String,
    },
    /// A DevTools method returned an error.
    #[error("DevTools `{method}` failed: {message}")]
    Cdp {
        /// The method.
        method: String,
        /// The browser's message.
        message: String,
    },
    /// A JavaScript expression threw.
    #[error("JavaScript `{expr}` threw: {message}")]
    Js {
        /// The expression (shortened).
        expr: String,
        /// The exception.
        message: String,
    },
    /// A wait ran out.
    #[error("timed out after {after:?} waiting for {what} (last value: {last})")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        after: Duration,
        /// The last value seen.
        last: String,
    },
}
