//! Typed errors of the vision crate.

/// Everything that can go wrong in `sightline-vision`. Every variant carries the offending
/// text or value so a caller can print one clear line.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum VisionError {
    /// A colour range string could not be parsed.
    #[error("bad colour range {text:?}: {field}: {reason}")]
    BadRange {
        /// The whole text given.
        text: String,
        /// Which field was wrong (`"low H"`, `"high V"`, `"format"`, ...).
        field: String,
        /// What was wrong with it.
        reason: String,
    },
    /// A colour specification has no range, or more than [`crate::MAX_RANGES`].
    #[error("colour specification has {count} ranges; need 1..={max}")]
    RangeCount {
        /// Ranges given.
        count: usize,
        /// Maximum supported.
        max: usize,
    },
    /// An image buffer does not have `width * height * channels` bytes, or has a zero side.
    #[error("image buffer of {len} bytes does not hold {width}x{height}x{channels} pixels")]
    BadImage {
        /// Buffer length in bytes.
        len: usize,
        /// Declared width in pixels.
        width: u32,
        /// Declared height in pixels.
        height: u32,
        /// Bytes per pixel.
        channels: u32,
    },
    /// A sample region for learning a range is empty or outside the image.
    #[error("sample region {what} is empty or outside the {width}x{height} image")]
    BadRegion {
        /// Description of the region (rectangle or mask).
        what: String,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// A learning parameter is out of its documented domain.
    #[error("learning parameter {name} = {value} is out of range ({expected})")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given (formatted).
        value: String,
        /// The allowed domain.
        expected: &'static str,
    },
}
