//! The typed errors of the live crate. Every message is one line and names the source (its URI,
//! folder, file or device), the field and the value involved.

use std::path::PathBuf;

/// What can go wrong opening or reading a live source, serving a stream, pairing frames or
/// looking up the head's state.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// The URI's scheme is none of `http://`, `v4l2:`, `sbs:`, `dir:`.
    #[error(
        "`{uri}`: unknown source scheme `{scheme}` (expected http://HOST:PORT/PATH, v4l2:/dev/videoN, sbs:URI or dir:PATH)"
    )]
    UnknownScheme {
        /// The URI as given.
        uri: String,
        /// Its scheme (up to the first `:`), or the whole text when it has none.
        scheme: String,
    },
    /// The URI is malformed (no host, bad port, empty path, nested `sbs:`, ...).
    #[error("`{uri}`: {message}")]
    BadUri {
        /// The URI as given.
        uri: String,
        /// What is wrong, naming the part.
        message: String,
    },
    /// A query (or, for `http://`, fragment) parameter this scheme does not know.
    #[error("`{uri}`: unknown parameter `{key}` (allowed: {allowed})")]
    UnknownParameter {
        /// The URI as given.
        uri: String,
        /// The unknown key.
        key: String,
        /// The keys this scheme accepts.
        allowed: &'static str,
    },
    /// A parameter with a value out of its range or of the wrong type.
    #[error("`{uri}`: parameter `{key}` = `{value}`: {expected}")]
    BadParameter {
        /// The URI as given.
        uri: String,
        /// The key.
        key: String,
        /// The value as given.
        value: String,
        /// What is required.
        expected: &'static str,
    },
    /// A TCP connection could not be made (unreachable host, refused, timed out, DNS).
    #[error("{uri}: cannot connect: {message}")]
    Connect {
        /// The URL.
        uri: String,
        /// What the resolver or the socket said.
        message: String,
    },
    /// The HTTP exchange failed before the stream began (bad status, malformed response,
    /// connection closed before the headers).
    #[error("{uri}: {message}")]
    Http {
        /// The URL.
        uri: String,
        /// What went wrong.
        message: String,
    },
    /// The server answered, but not with an MJPEG stream.
    #[error(
        "{uri}: not an MJPEG stream: Content-Type is `{content_type}` (expected multipart/x-mixed-replace)"
    )]
    NotMjpeg {
        /// The URL.
        uri: String,
        /// The `Content-Type` the server sent (`<none>` when it sent none).
        content_type: String,
    },
    /// The multipart stream broke a rule that cannot be recovered from on this connection
    /// (oversized part, no boundary, bad chunked encoding).
    #[error("{uri}: {source}")]
    Multipart {
        /// The URL.
        uri: String,
        /// The parser's error.
        source: MultipartError,
    },
    /// The stream dropped and every reconnection attempt failed.
    #[error("{uri}: stream lost after {attempts} reconnection attempts; last error: {last}")]
    StreamLost {
        /// The URL.
        uri: String,
        /// Attempts made.
        attempts: u32,
        /// The last attempt's error, one line.
        last: String,
    },
    /// A file or folder could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image folder holds no image.
    #[error("{path}: no images (.png, .jpg, .jpeg, .bmp) in this folder")]
    NoImages {
        /// The folder.
        path: PathBuf,
    },
    /// A folder replayed in a loop where no file decodes.
    #[error("{uri}: none of the {count} images decodes")]
    NothingDecodable {
        /// The source.
        uri: String,
        /// Images in the folder.
        count: usize,
    },
    /// A side-by-side frame whose width cannot be split in two equal halves.
    #[error(
        "{uri}: side-by-side frame {seq} is {width}x{height}: the width must be even and > 0 to split at half width"
    )]
    SideBySideWidth {
        /// The source.
        uri: String,
        /// The frame's sequence number.
        seq: u64,
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
    },
    /// A stereo pair whose images differ in size, or differ from the calibration.
    #[error("stereo pair {left_seq}/{right_seq}: {message}")]
    FrameSize {
        /// The left frame's sequence number.
        left_seq: u64,
        /// The right frame's sequence number.
        right_seq: u64,
        /// The sizes involved.
        message: String,
    },
    /// A left and a right source were not given as the stereo input needs them.
    #[error("{message}")]
    StereoInput {
        /// What is wrong (`sbs:` with a right source, two sources without `--right`, ...).
        message: String,
    },
    /// `v4l2:` in a build without the `v4l2` feature.
    #[error(
        "{uri}: this build has no V4L2 support; rebuild with `--features v4l2` (needs libclang-dev)"
    )]
    NoV4l2 {
        /// The URI.
        uri: String,
    },
    /// The V4L2 device refused or failed an operation.
    #[error("{device}: {message}")]
    V4l2 {
        /// The device path.
        device: PathBuf,
        /// The operation and what the driver said.
        message: String,
    },
    /// JPEG/PNG encoding failed (server side).
    #[error("{what}: cannot encode JPEG: {message}")]
    Encode {
        /// What was being encoded (stream path).
        what: String,
        /// The encoder's message.
        message: String,
    },
    /// The MJPEG server could not bind or serve.
    #[error("MJPEG server {addr}: {source}")]
    Server {
        /// The address it was asked to bind.
        addr: String,
        /// The socket error.
        source: std::io::Error,
    },
    /// A capture thread stopped (its source ended or failed earlier); no more frames come.
    #[error("{uri}: the source has ended")]
    Ended {
        /// The source.
        uri: String,
    },
    /// A head state that cannot go into the history (non-finite, time going backwards, wrong
    /// number of joints), or a look-up in an empty history or at a non-finite time.
    #[error("head history: {message}")]
    History {
        /// What is wrong, naming the field and value.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = LiveError> = std::result::Result<T, E>;

/// An error of the stream's framing that cannot be recovered from on this connection.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MultipartError {
    /// A part's body exceeds the size limit (without `Content-Length`: no delimiter within it).
    #[error("multipart part {part} exceeds {limit} bytes{detail}")]
    PartTooLarge {
        /// 0-based index of the part.
        part: u64,
        /// The limit (bytes).
        limit: usize,
        /// ` (Content-Length N)` when the header announced it.
        detail: String,
    },
    /// A header line longer than the limit (no line end).
    #[error("multipart part {part}: header line longer than {limit} bytes")]
    HeaderTooLong {
        /// 0-based index of the part.
        part: u64,
        /// The limit (bytes).
        limit: usize,
    },
    /// A `Content-Length` that is not a decimal number.
    #[error("multipart part {part}: Content-Length `{value}` is not a byte count")]
    BadContentLength {
        /// 0-based index of the part.
        part: u64,
        /// The header's value.
        value: String,
    },
    /// No boundary delimiter within the limit (a stream that is not multipart).
    #[error("no multipart boundary{which} in the first {limit} bytes of the body")]
    NoBoundary {
        /// ` \`--B\`` when the boundary is known.
        which: String,
        /// Bytes searched.
        limit: usize,
    },
    /// The stream ended in the middle of a part.
    #[error("stream truncated in part {part} ({state}, {buffered} bytes buffered)")]
    Truncated {
        /// 0-based index of the cut part.
        part: u64,
        /// Where: `headers` or `body`.
        state: &'static str,
        /// Bytes of the unfinished part received.
        buffered: usize,
    },
    /// Chunked transfer coding broke its rules.
    #[error("chunked transfer coding: {message}")]
    Chunked {
        /// What is wrong, with the offending bytes.
        message: String,
    },
}
