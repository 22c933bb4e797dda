//! Errors of this crate. Everything a head does at run time reports a
//! [`sightline_head::HeadError`] (messages start with the device string); [`PtuError`] covers
//! what comes before a head exists or beside it: device strings, head files, fault specs,
//! emulator servers. Every message is one line.

use sightline_head::HeadError;

/// A transport failure (below the protocol).
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The peer closed the connection or the device went away.
    #[error("connection lost: {0}")]
    Closed(String),
    /// An I/O error.
    #[error("{what}: {source}")]
    Io {
        /// What was being done (`write`, `read`, `discard input`).
        what: &'static str,
        /// The error.
        #[source]
        source: std::io::Error,
    },
}

impl TransportError {
    /// As the head error of `device`.
    pub fn into_head(self, device: &str) -> HeadError {
        match self {
            TransportError::Closed(message) => HeadError::Disconnected {
                head: device.to_owned(),
                message,
            },
            TransportError::Io { what, source } => {
                let message = format!("{what}: {source}");
                if is_disconnect(&source) {
                    HeadError::Disconnected {
                        head: device.to_owned(),
                        message,
                    }
                } else {
                    HeadError::Device {
                        head: device.to_owned(),
                        message,
                        source: Some(Box::new(source)),
                    }
                }
            }
        }
    }
}

fn is_disconnect(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        BrokenPipe | ConnectionReset | ConnectionAborted | UnexpectedEof | NotConnected
    ) || e.raw_os_error() == Some(libc::EIO)
}

/// Errors outside a running head.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PtuError {
    /// A fault spec item that does not parse.
    #[error("fault spec item `{item}`: {reason}")]
    FaultSpec {
        /// The item as written.
        item: String,
        /// What is wrong.
        reason: String,
    },
    /// A head file that cannot be read or is invalid.
    #[error("{path}: {message}")]
    HeadFile {
        /// The file.
        path: String,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A device string that names nothing we can open.
    #[error("{device}: {reason}")]
    Device {
        /// The device string.
        device: String,
        /// What is wrong.
        reason: String,
    },
    /// The device could not be opened (no such port, connection refused).
    #[error("{device}: cannot open: {source}")]
    Open {
        /// The device string.
        device: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// An emulator server could not be set up.
    #[error("{endpoint}: {message}")]
    Server {
        /// The address or pty link.
        endpoint: String,
        /// What went wrong.
        message: String,
    },
    /// An error of the head once it exists (start-up, a refused command).
    #[error(transparent)]
    Head(#[from] HeadError),
}
