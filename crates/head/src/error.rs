//! The errors every head reports.

/// What can go wrong talking to a head. Messages are one line and name the head (its device
/// string, e.g. `tcp://127.0.0.1:4000` or `sim:physical`), the joint and the value involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HeadError {
    /// A command or state had the wrong number of joints.
    #[error("{head}: {what} has {got} joints, the head has {expected}")]
    Dimension {
        /// The head.
        head: String,
        /// What was wrong (`"rate command"`, `"position command"`).
        what: &'static str,
        /// Joints given.
        got: usize,
        /// Joints of the head.
        expected: usize,
    },
    /// A commanded value was NaN or infinite.
    #[error("{head}: joint {joint} {what} {value} is not a finite number")]
    NonFinite {
        /// The head.
        head: String,
        /// Joint index (0-based: 0 = pan on a PTU).
        joint: usize,
        /// `"rate"` or `"position"`.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A position target outside the joint's limits (refused before anything was sent).
    #[error(
        "{head}: joint {joint} position {value} rad is outside the limits [{lower}, {upper}] rad"
    )]
    PositionLimit {
        /// The head.
        head: String,
        /// Joint index.
        joint: usize,
        /// The requested position (rad).
        value: f64,
        /// Lower limit (rad).
        lower: f64,
        /// Upper limit (rad).
        upper: f64,
    },
    /// A rate above the joint's speed bound (refused before anything was sent).
    #[error("{head}: joint {joint} rate {value} rad/s exceeds the speed bound {max} rad/s")]
    RateLimit {
        /// The head.
        head: String,
        /// Joint index.
        joint: usize,
        /// The requested rate (rad/s).
        value: f64,
        /// The bound (rad/s).
        max: f64,
    },
    /// No reply within the deadline (the driver has re-synchronised, or tried to).
    #[error("{head}: no reply to `{command}` within {timeout_ms} ms")]
    Timeout {
        /// The head.
        head: String,
        /// The command that went unanswered (as sent, trimmed).
        command: String,
        /// The deadline (ms).
        timeout_ms: u64,
    },
    /// The connection is gone (closed by the peer, unplugged).
    #[error("{head}: connection lost: {message}")]
    Disconnected {
        /// The head.
        head: String,
        /// What the transport said.
        message: String,
    },
    /// The unit refused a command with its own message (e.g. FLIR `! Illegal Command Entered`,
    /// a Dynamixel status error byte).
    #[error("{head}: the unit refused `{command}`: {message}")]
    Refused {
        /// The head.
        head: String,
        /// The command (as sent, trimmed).
        command: String,
        /// The unit's message, verbatim.
        message: String,
    },
    /// The unit reports a hardware fault (e.g. a Dynamixel alert bit / hardware error status).
    #[error("{head}: hardware fault on joint {joint}: {message}")]
    Fault {
        /// The head.
        head: String,
        /// Joint index.
        joint: usize,
        /// What the unit reports.
        message: String,
    },
    /// Anything else the device or its transport reports (a reply that does not parse, an I/O
    /// error opening the port, ...).
    #[error("{head}: {message}")]
    Device {
        /// The head.
        head: String,
        /// One line naming what went wrong.
        message: String,
        /// The underlying error, if any.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
}

impl HeadError {
    /// The head this error is about.
    pub fn head(&self) -> &str {
        match self {
            HeadError::Dimension { head, .. }
            | HeadError::NonFinite { head, .. }
            | HeadError::PositionLimit { head, .. }
            | HeadError::RateLimit { head, .. }
            | HeadError::Timeout { head, .. }
            | HeadError::Disconnected { head, .. }
            | HeadError::Refused { head, .. }
            | HeadError::Fault { head, .. }
            | HeadError::Device { head, .. } => head,
        }
    }
}

/// A [`crate::Mount`] that cannot be built or used: a bad sign or offset in a mount file, or a
/// vector of the wrong length. Messages are one line naming the field and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MountError {
    /// A sign other than 1 or -1.
    #[error("mount sign = {value}: must be 1 or -1")]
    Sign {
        /// The value given.
        value: i64,
    },
    /// An offset that is NaN or infinite.
    #[error("mount offset = {value} rad: must be a finite number")]
    Offset {
        /// The value given (rad).
        value: f64,
    },
    /// Both `offset` and `offset_deg` were given.
    #[error("mount: give `offset` (rad) or `offset_deg` (degrees), not both")]
    BothOffsets,
    /// A vector whose length is not the mount's number of axes.
    #[error("mount: {what} has {got} joints, the mount has {expected}")]
    Dimension {
        /// What was mapped (`"unit angle vector"`, `"chain rate vector"`, …).
        what: &'static str,
        /// Its length.
        got: usize,
        /// The mount's number of axes.
        expected: usize,
    },
}
