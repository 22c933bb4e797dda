//! Typed errors of the scene crate.

use std::path::PathBuf;

/// Everything that can go wrong while loading or rendering a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A scene TOML file is malformed (syntax, unknown key, wrong type); also the tracking
    /// crate's scene and scenario files (`sightline_track::TrackError::Scene`).
    #[error("{path}: {message}")]
    Toml {
        /// The file (or `<inline>` for an embedded string).
        path: PathBuf,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A value in the scene is out of its valid range; also a value of the tracking crate's
    /// scene and scenario files (`sightline_track::TrackError::Scene`).
    #[error("{path}: `{key}` = {value}: {reason}")]
    InvalidValue {
        /// The file.
        path: PathBuf,
        /// The offending key.
        key: String,
        /// The offending value, formatted.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A points CSV is malformed.
    #[error("{path}:{line}: {message}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A backdrop image could not be decoded.
    #[error("cannot decode image {path}: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A render target buffer has the wrong size.
    #[error("image buffer is {got_w}×{got_h}, the camera is {want_w}×{want_h}")]
    BufferSize {
        /// Buffer width.
        got_w: u32,
        /// Buffer height.
        got_h: u32,
        /// Camera width.
        want_w: u32,
        /// Camera height.
        want_h: u32,
    },
    /// A rig's cameras are too large to render within the memory budget (estimated before
    /// anything is allocated).
    #[error(
        "the rig's cameras ({left_w}×{left_h} and {right_w}×{right_h} px) need about {need_mib} MiB \
         to render (ray maps, frames and segmentation buffers, {per_px} bytes per pixel), more \
         than the memory budget of {budget_mib} MiB"
    )]
    TooLarge {
        /// Left camera width (px).
        left_w: u32,
        /// Left camera height (px).
        left_h: u32,
        /// Right camera width (px).
        right_w: u32,
        /// Right camera height (px).
        right_h: u32,
        /// Estimated need (MiB).
        need_mib: u64,
        /// Bytes per pixel of the estimate.
        per_px: u64,
        /// The budget (MiB).
        budget_mib: u64,
    },
    /// A ray map was built with a zero or inconsistent size.
    #[error("ray map of {width}×{height} is invalid: {reason}")]
    RayMap {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Why.
        reason: String,
    },
}

/// Result alias of this crate.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

/// A `toml` parser error on one line: the position line of its report (`TOML parse error at
/// line L, column C`), then its message with line breaks as spaces; the report's source excerpt
/// and caret lines are left out (a multi-line report of an empty file was found by the
/// `scene_toml` fuzz target). Every [`SceneError::Toml`] message from a parser is made by it.
///
/// ```
/// let e = toml::from_str::<toml::Table>("a = ").unwrap_err();
/// let m = sightline_scene::toml_one_line(&e);
/// assert!(m.starts_with("TOML parse error at line 1, column "), "{m}");
/// assert!(!m.contains('\n'));
/// ```
pub fn toml_one_line(e: &toml::de::Error) -> String {
    let message = e.message().trim().replace(['\r', '\n'], " ");
    if e.span().is_none() {
        return message;
    }
    let report = e.to_string();
    let at = report.lines().next().unwrap_or_default();
    format!("{at}: {message}")
}
