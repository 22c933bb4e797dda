//! Typed errors of the report crate.

use std::path::PathBuf;

/// Everything that can go wrong while rendering figures or writing outputs.
///
/// Each variant carries the offending file, figure or panel so the CLI can print one clear line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The embedded font could not be registered with plotters (a corrupt build).
    #[error("the embedded DejaVu Sans font could not be registered with plotters")]
    Font,
    /// plotters failed while drawing a figure.
    #[error("figure `{figure}`: drawing failed: {message}")]
    Render {
        /// Title (or placeholder) of the figure being drawn.
        figure: String,
        /// The backend's message.
        message: String,
    },
    /// A figure was built inconsistently (e.g. more panels than grid cells, zero size).
    #[error("figure `{figure}`: {message}")]
    InvalidFigure {
        /// Title (or placeholder) of the figure.
        figure: String,
        /// What is wrong.
        message: String,
    },
    /// PNG encoding failed.
    #[error("figure `{figure}`: PNG encoding failed: {message}")]
    Encode {
        /// Title (or placeholder) of the figure.
        figure: String,
        /// The encoder's message.
        message: String,
    },
    /// A file or directory could not be created, written or renamed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The path that failed.
        path: PathBuf,
        /// The operating-system error (shown in the message, so it is not also a `source`).
        error: std::io::Error,
    },
    /// An output could not be planned, staged or committed (see `sightline-io`).
    #[error(transparent)]
    Output(#[from] sightline_io::OutputError),
    /// A file name given to an output directory is not a plain file name.
    #[error("output file name `{name}` must be a plain file name (no directories, not empty)")]
    BadFileName {
        /// The rejected name.
        name: String,
    },
    /// Two runs share one label, so their output files would collide.
    #[error("two runs are both labelled `{label}`: give the controllers distinct names")]
    DuplicateLabel {
        /// The repeated label.
        label: String,
    },
    /// A trace could not be written as CSV.
    #[error("trace `{label}`: {message}")]
    Trace {
        /// The trace's label.
        label: String,
        /// What failed.
        message: String,
    },
    /// Serialising a JSON output failed.
    #[error("{name}: JSON serialisation failed: {message}")]
    Json {
        /// The output being serialised.
        name: String,
        /// serde_json's message.
        message: String,
    },
    /// A trace lacks a column the report reads (boxed: the simulator's error is large).
    #[error(transparent)]
    Sim(Box<sightline_sim::SimError>),
    /// A tracking run's data could not be read (e.g. a trace without the tracking columns).
    #[error(transparent)]
    Track(Box<sightline_track::TrackError>),
    /// The latency analysis refused a law or timing (names the field and value).
    #[error("latency analysis: {0}")]
    Latency(#[from] sightline_sim::control::LatencyError),
}

impl From<sightline_sim::SimError> for ReportError {
    fn from(e: sightline_sim::SimError) -> Self {
        ReportError::Sim(Box::new(e))
    }
}

impl From<sightline_track::TrackError> for ReportError {
    fn from(e: sightline_track::TrackError) -> Self {
        ReportError::Track(Box::new(e))
    }
}

/// Shorthand result type.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;
