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
    /// A blob selection policy could not be parsed (see [`crate::SelectPolicy`]'s `FromStr`).
    #[error("{text:?}: {reason}")]
    BadPolicy {
        /// The whole text given.
        text: String,
        /// What was wrong with it.
        reason: String,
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

impl VisionError {
    /// `Ok(width·height)` when `data` holds a packed `width`×`height` image of `channels` bytes
    /// per pixel with no zero side, [`VisionError::BadImage`] otherwise.
    pub(crate) fn check_image(
        data: &[u8],
        width: u32,
        height: u32,
        channels: u32,
    ) -> Result<usize, VisionError> {
        let n = width as usize * height as usize;
        if width == 0 || height == 0 || data.len() != n * channels as usize {
            return Err(VisionError::BadImage {
                len: data.len(),
                width,
                height,
                channels,
            });
        }
        Ok(n)
    }
}

/// An image file (or in-memory image) that [`crate::image_io`] refuses: the file's name and what
/// is wrong with it. Displays as one line, `NAME: KIND`.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[error("{name}: {kind}")]
pub struct ImageLoadError {
    /// The file (its path as given) or the name given with the bytes.
    pub name: String,
    /// What is wrong.
    pub kind: ImageLoadErrorKind,
}

/// Why [`crate::image_io`] refused an image.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ImageLoadErrorKind {
    /// The file cannot be opened or read (the operating system's message).
    #[error("cannot read file: {0}")]
    Io(String),
    /// The file or buffer is empty.
    #[error("empty file (0 bytes)")]
    Empty,
    /// The content is neither PNG nor JPEG.
    #[error("not a PNG or JPEG image (unknown format)")]
    UnknownFormat,
    /// The file ends before the format's end marker (JPEG EOI, PNG IEND).
    #[error("truncated {format}: {detail}")]
    Truncated {
        /// The format.
        format: crate::image_io::ImageFormat,
        /// Where the file ends.
        detail: String,
    },
    /// The header announces more pixels than the budget.
    #[error(
        "image is {width}x{height} ({:.1} Mpx), over the pixel budget of {:.1} Mpx",
        *.width as f64 * *.height as f64 / 1e6,
        *.max_pixels as f64 / 1e6
    )]
    TooLarge {
        /// Width from the header.
        width: u32,
        /// Height from the header.
        height: u32,
        /// The budget (pixels).
        max_pixels: u64,
    },
    /// The file is larger than any image within the pixel budget needs.
    #[error(
        "file is {bytes} bytes, more than an image within the pixel budget can need ({max_bytes} bytes)"
    )]
    FileTooLarge {
        /// File size.
        bytes: u64,
        /// The bound.
        max_bytes: u64,
    },
    /// The decoder refused the data.
    #[error("cannot decode {format}: {message}")]
    Decode {
        /// The format.
        format: crate::image_io::ImageFormat,
        /// The decoder's message.
        message: String,
    },
}
