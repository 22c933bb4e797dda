//! The typed errors of scenarios, files, heads and runs.

/// Errors of scenarios, files and runs. Messages are one line and name the file, line, column,
/// key and value involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Output could not be written.
    #[error("cannot write {what}: {source}")]
    Write {
        /// What was being written.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key, a missing key or a wrong type (the message names the key,
    /// line and column).
    #[error("{path}: {message}")]
    Toml {
        /// The scenario file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A scenario value is invalid.
    #[error("key `{key}`: {message}")]
    Scenario {
        /// The key.
        key: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// `theta0` is not valid for the chain.
    #[error("scenario key `theta0`: {source}")]
    Theta0 {
        /// The kinematics error (names the joint and value); boxed to keep `SimError` small.
        source: Box<sightline_kinematics::KinematicsError>,
    },
    /// A CSV file lacks a column.
    #[error("{file}: missing column `{column}` (header has: {found})")]
    CsvMissingColumn {
        /// The file.
        file: String,
        /// The missing column.
        column: String,
        /// The header found.
        found: String,
    },
    /// A CSV cell is invalid.
    #[error("{file}: line {line}, column `{column}`: {reason}: `{value}`")]
    CsvCell {
        /// The file.
        file: String,
        /// 1-based line.
        line: u64,
        /// The column name.
        column: String,
        /// The cell text.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A CSV file is malformed.
    #[error("{file}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// The CSV reader's message.
        message: String,
    },
    /// A reference or disturbance does not cover the run.
    #[error("{what} is shorter than the run: needs {needed}, has {got}")]
    ReferenceTooShort {
        /// Which input (file).
        what: String,
        /// What the run needs.
        needed: String,
        /// What there is.
        got: String,
    },
    /// A reference direction passed to [`ClosedLoop::step`](crate::ClosedLoop::step) is zero or not finite.
    #[error("reference direction at k = {k} is zero or not finite: {value:?}")]
    BadReference {
        /// Sample.
        k: usize,
        /// The value.
        value: [f64; 3],
    },
    /// The disturbance table ended before the run.
    #[error("the disturbance has no sample for k = {k}")]
    DisturbanceTooShort {
        /// Sample.
        k: usize,
    },
    /// Unknown preset target path.
    #[error("unknown preset path `{name}` (known: {known})")]
    UnknownPreset {
        /// The name given.
        name: String,
        /// Known names.
        known: String,
    },
    /// No controller kind of that name.
    #[error("unknown controller `{name}` (expected dismc, pid, smc, xu-abidi or dismc-tangent)")]
    UnknownController {
        /// The name given.
        name: String,
    },
    /// Two controllers share a label.
    #[error("two [[controller]] tables have the label `{label}`; give one a distinct `name`")]
    DuplicateLabel {
        /// The label.
        label: String,
    },
    /// A controller could not be built or stepped.
    #[error("controller `{label}`: {source}")]
    Control {
        /// Its label.
        label: String,
        /// The controller error (names the bound or value).
        source: sightline_control::ControlError,
    },
    /// Kinematics failed (URDF, θ).
    /// Boxed: the URDF variants carry several strings, and every `Result<_, SimError>` would
    /// otherwise pay for them.
    #[error(transparent)]
    Kinematics(Box<sightline_kinematics::KinematicsError>),
    /// [`ClosedLoop::set_row_extra`](crate::ClosedLoop::set_row_extra) got the wrong number of values.
    #[error("{got} extra values for {expected} extra columns")]
    ExtraColumns {
        /// Number of extra columns.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// The head refused a command or could not be read (its message names the device).
    #[error(transparent)]
    Head(#[from] sightline_head::HeadError),
    /// The head and the kinematic chain disagree on the number of joints.
    #[error("head {head} has {head_dof} joints but the chain has {chain_dof} ({joints})")]
    HeadMismatch {
        /// The head's device string.
        head: String,
        /// Joints of the head.
        head_dof: usize,
        /// Joints of the chain.
        chain_dof: usize,
        /// The chain's joint names.
        joints: String,
    },
    /// A head on the wall clock was given a clock that does not pace the loop.
    #[error(
        "head {head} runs on the wall clock: drive it with a real-time clock (WallClock), not simulated time"
    )]
    Unpaced {
        /// The head's device string.
        head: String,
    },
    /// A trace has no column of that name.
    #[error("trace `{label}` has no column `{column}` (columns: {known})")]
    UnknownColumn {
        /// The trace's label.
        label: String,
        /// The name asked for.
        column: String,
        /// The columns it has.
        known: String,
    },
    /// [`ClosedLoop::step`](crate::ClosedLoop::step) after the run diverged.
    #[error("run `{label}` diverged at k = {k}; no more steps")]
    Diverged {
        /// Trace label.
        label: String,
        /// Sample.
        k: usize,
    },
}

impl From<sightline_kinematics::KinematicsError> for SimError {
    fn from(e: sightline_kinematics::KinematicsError) -> Self {
        SimError::Kinematics(Box::new(e))
    }
}
