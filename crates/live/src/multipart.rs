//! Sans-IO parsers of an MJPEG HTTP stream: the response head, chunked transfer coding and the
//! `multipart/x-mixed-replace` body. Bytes go in (in pieces of any size, split anywhere), parts
//! come out; nothing here reads a socket or a clock, so every framing can be tested exhaustively
//! (and fuzzed).
//!
//! What real cameras send, and what is accepted (RFC 2046 §5.1.1 is the reference; the
//! deviations are those of IP cameras, mjpg-streamer and the ESP32-CAM example server):
//! - The boundary parameter with or without leading dashes (`boundary=frame`,
//!   `boundary=--frame`) and with or without quotes. The parser strips leading dashes and then
//!   recognises a delimiter line as *any number of dashes* + the boundary, optionally followed
//!   by `--` (the close delimiter) and white space. Without a boundary parameter, the first line
//!   that starts with `--` defines it.
//! - Line ends CRLF or bare LF, anywhere (delimiters, part headers, the head).
//! - Parts with `Content-Length` (the body is exactly that many bytes; anything between it and
//!   the next delimiter is skipped and counted as a resync), or without (the body ends where the
//!   next delimiter starts; the line break before the delimiter belongs to the delimiter, and
//!   the dashes of the delimiter are not part of the body).
//! - A delimiter glued to the end of the JPEG without a line break (`…\xFF\xD9--frame`).
//! - Parts with no header block at all (the JPEG's `FF D8` right after the delimiter line).
//!
//! ```
//! use sightline_live::multipart::MultipartParser;
//!
//! let mut p = MultipartParser::new(Some("--myboundary"));
//! // Split anywhere: here in the middle of the first part's headers.
//! p.feed(b"--myboundary\r\nContent-Type: image/jpeg\r\nContent-Len");
//! assert!(p.next_part().unwrap().is_none());
//! p.feed(b"gth: 3\r\n\r\nabc\r\n--myboundary\nContent-Type: image/jpeg\n\nxyz\n--myboundary--\n");
//! let a = p.next_part().unwrap().unwrap();
//! assert_eq!(a.body, b"abc");
//! assert_eq!(a.header("content-type"), Some("image/jpeg"));
//! let b = p.next_part().unwrap().unwrap();
//! assert_eq!(b.body, b"xyz"); // no Content-Length, LF only: ends at the delimiter
//! assert!(p.next_part().unwrap().is_none());
//! assert!(p.is_closed()); // the close delimiter `--myboundary--` was seen
//! ```

use std::fmt;

pub use crate::error::MultipartError;

/// Default largest part body accepted (32 MiB: a 4K JPEG is a few MiB).
pub const DEFAULT_MAX_PART: usize = 32 << 20;
/// Default largest header block (of the response or of one part).
pub const DEFAULT_MAX_HEADER: usize = 64 << 10;

/// One part of the multipart body.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Part {
    /// The part's headers in order, names as sent (compare case-insensitively, see
    /// [`Part::header`]), values trimmed.
    pub headers: Vec<(String, String)>,
    /// The body (for MJPEG: one JPEG).
    pub body: Vec<u8>,
}

impl Part {
    /// The first header called `name` (ASCII case-insensitive).
    pub fn header(&self, name: &str) -> Option<&str> {
        header_in(&self.headers, name)
    }
}

fn header_in<'a>(headers: &'a [(String, String)], name: &str) -> Option<&'a str> {
    headers
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case(name))
        .map(|(_, v)| v.as_str())
}

/// Counters of what the parser met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ParserStats {
    /// Parts returned.
    pub parts: u64,
    /// Times junk (not white space) was skipped to find the next delimiter: a wrong
    /// `Content-Length`, or a preamble.
    pub resyncs: u64,
    /// Bytes skipped that way.
    pub skipped_bytes: u64,
}

#[derive(Debug)]
enum State {
    /// Looking for a delimiter line (before the first part, and after a body).
    Seek,
    /// Reading a part's header lines.
    Headers(Vec<(String, String)>),
    /// Reading a body of known length.
    Sized(Vec<(String, String)>, usize),
    /// Reading a body up to the next delimiter; the `usize` is where the next search starts
    /// (relative to the body's start: no delimiter begins before it).
    Open(Vec<(String, String)>, usize),
    /// The close delimiter was seen.
    Closed,
    /// An error was returned: nothing more comes from this stream.
    Failed,
}

/// The `multipart/x-mixed-replace` parser (sans-IO). See the [module docs](self) for what it
/// accepts.
///
/// Invariants: parts come out in stream order, each exactly once, whatever the split of the
/// input into [`MultipartParser::feed`] calls; memory is bounded by the part and header limits.
#[derive(Debug)]
pub struct MultipartParser {
    /// The boundary without leading dashes (`None` until learnt from the body).
    core: Option<Vec<u8>>,
    buf: Vec<u8>,
    start: usize,
    state: State,
    max_part: usize,
    max_header: usize,
    stats: ParserStats,
}

impl MultipartParser {
    /// A parser for the boundary of the `Content-Type` header (leading dashes and quotes are
    /// ignored; `None` = learn it from the first `--…` line).
    pub fn new(boundary: Option<&str>) -> Self {
        let core = boundary
            .map(|b| b.trim().trim_matches('"').trim_start_matches('-'))
            .filter(|b| !b.is_empty())
            .map(|b| b.as_bytes().to_vec());
        Self {
            core,
            buf: Vec::new(),
            start: 0,
            state: State::Seek,
            max_part: DEFAULT_MAX_PART,
            max_header: DEFAULT_MAX_HEADER,
            stats: ParserStats::default(),
        }
    }

    /// Set the largest body (bytes) and header line accepted.
    pub fn with_limits(mut self, max_part: usize, max_header: usize) -> Self {
        self.max_part = max_part.max(1);
        self.max_header = max_header.max(16);
        self
    }

    /// The boundary without leading dashes, once known.
    pub fn boundary(&self) -> Option<&str> {
        self.core
            .as_deref()
            .and_then(|c| std::str::from_utf8(c).ok())
    }

    /// Counters so far.
    pub fn stats(&self) -> ParserStats {
        self.stats
    }

    /// Whether the close delimiter (`--B--`) was seen: no part follows.
    pub fn is_closed(&self) -> bool {
        matches!(self.state, State::Closed)
    }

    /// Whether the parser is inside a part (its headers or body have begun).
    pub fn in_part(&self) -> bool {
        matches!(
            self.state,
            State::Headers(_) | State::Sized(..) | State::Open(..)
        )
    }

    /// Bytes received and not yet returned as a part.
    pub fn buffered(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Append received bytes (any amount, split anywhere).
    pub fn feed(&mut self, data: &[u8]) {
        if matches!(self.state, State::Closed | State::Failed) {
            return;
        }
        // Compact before growing: the consumed prefix is dead.
        if self.start > 0 && (self.start >= self.buf.len() / 2 || self.start > 1 << 20) {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(data);
    }

    /// The end of the input: `Ok` when it fell between parts (also right after a delimiter
    /// line, or after the close delimiter), [`MultipartError::Truncated`] when a part was cut.
    pub fn finish(&self) -> Result<(), MultipartError> {
        let part = self.stats.parts;
        let buffered = self.buffered();
        match &self.state {
            State::Headers(h) if h.is_empty() && buffered == 0 => Ok(()),
            State::Headers(_) => Err(MultipartError::Truncated {
                part,
                state: "headers",
                buffered,
            }),
            State::Sized(..) | State::Open(..) => Err(MultipartError::Truncated {
                part,
                state: "body",
                buffered,
            }),
            State::Seek | State::Closed | State::Failed => Ok(()),
        }
    }

    /// The next complete part, `Ok(None)` when more bytes are needed (or the stream is closed).
    /// After an error the parser stays failed: `Ok(None)` from then on.
    pub fn next_part(&mut self) -> Result<Option<Part>, MultipartError> {
        let r = self.step();
        if r.is_err() {
            self.state = State::Failed;
        }
        r
    }

    fn step(&mut self) -> Result<Option<Part>, MultipartError> {
        loop {
            match std::mem::replace(&mut self.state, State::Closed) {
                State::Closed => return Ok(None),
                State::Failed => {
                    self.state = State::Failed;
                    return Ok(None);
                }
                State::Seek => match self.seek()? {
                    Some(next) => self.state = next,
                    None => {
                        self.state = State::Seek;
                        return Ok(None);
                    }
                },
                State::Headers(mut headers) => match self.headers(&mut headers)? {
                    Some(next) => self.state = next,
                    None => {
                        self.state = State::Headers(headers);
                        return Ok(None);
                    }
                },
                State::Sized(headers, len) => {
                    if self.buffered() < len {
                        self.state = State::Sized(headers, len);
                        return Ok(None);
                    }
                    let body = self.buf[self.start..self.start + len].to_vec();
                    self.start += len;
                    self.state = State::Seek;
                    self.stats.parts += 1;
                    return Ok(Some(Part { headers, body }));
                }
                State::Open(headers, scanned) => match self.open_body(scanned)? {
                    Ok((body_end, delim_start)) => {
                        let body = self.buf[self.start..self.start + body_end].to_vec();
                        self.start += delim_start;
                        self.state = State::Seek;
                        self.stats.parts += 1;
                        return Ok(Some(Part { headers, body }));
                    }
                    Err(scanned) => {
                        self.state = State::Open(headers, scanned);
                        return Ok(None);
                    }
                },
            }
        }
    }

    /// Seek state: find the next delimiter line; returns the state after it.
    fn seek(&mut self) -> Result<Option<State>, MultipartError> {
        let window = &self.buf[self.start..];
        if self.core.is_none() {
            // Learn the boundary from the first line that starts with `--`.
            let mut off = 0;
            while let Some(nl) = find_byte(&window[off..], b'\n') {
                let line = trim_line(&window[off..off + nl]);
                if line.len() > 2 && line.starts_with(b"--") {
                    let core = trim_close(trim_dashes(line));
                    if !core.is_empty() {
                        self.core = Some(core.to_vec());
                        break;
                    }
                }
                off += nl + 1;
                if off > self.max_part {
                    break;
                }
            }
            if self.core.is_none() {
                return self.no_boundary_yet(window.len());
            }
        }
        let core = self.core.clone().unwrap_or_default();
        match find_delimiter(window, &core, 0).ok() {
            // The limit holds for junk however the stream is split (found by fuzzing: a
            // delimiter arriving in the same read as the junk used to lift it).
            Some(d) if d.start > self.max_part => self.no_boundary_yet(d.start),
            Some(d) => {
                let junk = &window[..d.start];
                if junk.iter().any(|b| !b.is_ascii_whitespace()) {
                    self.stats.resyncs += 1;
                    self.stats.skipped_bytes += junk.len() as u64;
                }
                self.start += d.next;
                Ok(Some(if d.close {
                    State::Closed
                } else {
                    State::Headers(Vec::new())
                }))
            }
            None => self.no_boundary_yet(window.len()),
        }
    }

    fn no_boundary_yet(&mut self, buffered: usize) -> Result<Option<State>, MultipartError> {
        if buffered > self.max_part {
            return Err(MultipartError::NoBoundary {
                which: self
                    .boundary()
                    .map(|b| format!(" `--{b}`"))
                    .unwrap_or_default(),
                limit: self.max_part,
            });
        }
        Ok(None)
    }

    /// Headers state: consume complete header lines; returns the body state after the blank
    /// line.
    fn headers(
        &mut self,
        headers: &mut Vec<(String, String)>,
    ) -> Result<Option<State>, MultipartError> {
        loop {
            let window = &self.buf[self.start..];
            // A JPEG right after the delimiter line: no header block.
            if headers.is_empty() && window.len() >= 2 && window[..2] == [0xFF, 0xD8] {
                return Ok(Some(State::Open(std::mem::take(headers), 0)));
            }
            let Some(nl) = find_byte(window, b'\n') else {
                if window.len() > self.max_header {
                    return Err(MultipartError::HeaderTooLong {
                        part: self.stats.parts,
                        limit: self.max_header,
                    });
                }
                return Ok(None);
            };
            if nl > self.max_header {
                // As when the line end has not arrived yet: the limit does not depend on how
                // the stream is split.
                return Err(MultipartError::HeaderTooLong {
                    part: self.stats.parts,
                    limit: self.max_header,
                });
            }
            let line = trim_line(&window[..nl]);
            let line = String::from_utf8_lossy(line).into_owned();
            self.start += nl + 1;
            if line.is_empty() {
                let headers = std::mem::take(headers);
                return match header_in(&headers, "content-length") {
                    Some(v) => {
                        let len: usize =
                            v.trim()
                                .parse()
                                .map_err(|_| MultipartError::BadContentLength {
                                    part: self.stats.parts,
                                    value: v.to_owned(),
                                })?;
                        if len > self.max_part {
                            return Err(MultipartError::PartTooLarge {
                                part: self.stats.parts,
                                limit: self.max_part,
                                detail: format!(" (Content-Length {len})"),
                            });
                        }
                        Ok(Some(State::Sized(headers, len)))
                    }
                    None => Ok(Some(State::Open(headers, 0))),
                };
            }
            if let Some((k, v)) = line.split_once(':') {
                headers.push((k.trim().to_owned(), v.trim().to_owned()));
            }
        }
    }

    /// Open body: search the next delimiter from `from`. `Ok((body_end, delimiter_start))`
    /// relative to `start`, or `Err(resume)` when more bytes are needed (the next search starts
    /// there: a delimiter split across feeds, or one whose line end has not come, starts at or
    /// after it).
    fn open_body(&mut self, from: usize) -> Result<Result<(usize, usize), usize>, MultipartError> {
        let core = self.core.clone().unwrap_or_default();
        let window = &self.buf[self.start..];
        match find_delimiter(window, &core, from) {
            Ok(d) => {
                let mut end = d.start;
                // The delimiter's dashes and the line break before it are not the body's.
                while end > 0 && window[end - 1] == b'-' {
                    end -= 1;
                }
                if end > 0 && window[end - 1] == b'\n' {
                    end -= 1;
                    if end > 0 && window[end - 1] == b'\r' {
                        end -= 1;
                    }
                }
                if end > self.max_part {
                    // Found by fuzzing: a body and its delimiter arriving in one read were
                    // returned whatever their size.
                    return Err(MultipartError::PartTooLarge {
                        part: self.stats.parts,
                        limit: self.max_part,
                        detail: String::new(),
                    });
                }
                Ok(Ok((end, d.start)))
            }
            Err(resume) => {
                if window.len() > self.max_part {
                    return Err(MultipartError::PartTooLarge {
                        part: self.stats.parts,
                        limit: self.max_part,
                        detail: String::new(),
                    });
                }
                Ok(Err(resume))
            }
        }
    }
}

/// A delimiter found in a window: where its line (or its dashes) start, where the next line
/// starts, and whether it is the close delimiter.
struct Delimiter {
    start: usize,
    next: usize,
    close: bool,
}

/// Find the first delimiter at or after `from`: `--core` anywhere (its leading dashes may be
/// any number ≥ 2), or `core` alone at the start of a line, followed by an optional `--`,
/// optional white space and a line end. Returns `Err(resume)` when none is complete yet: no
/// delimiter starts before `resume`, so a later search of the grown window may start there.
/// `resume` is the first candidate still arriving (its `--` or the end of its line missing,
/// however long its white space), else where a core cut by the window's end could start.
fn find_delimiter(window: &[u8], core: &[u8], from: usize) -> Result<Delimiter, usize> {
    // Where a core cut by the window's end could start (its dashes are looked for backwards).
    let tail = window
        .len()
        .saturating_sub(core.len())
        .max(from.min(window.len()));
    if core.is_empty() {
        return Err(tail);
    }
    let mut i = from;
    while i + core.len() <= window.len() {
        let Some(rel) = find(&window[i..], core) else {
            return Err(tail);
        };
        let at = i + rel;
        // What precedes the core: ≥ 2 dashes, or a line start (or the window start in Seek).
        let mut d = at;
        while d > 0 && window[d - 1] == b'-' {
            d -= 1;
        }
        let dashes = at - d;
        let line_start = d == 0 || window[d - 1] == b'\n';
        if dashes >= 2 || (dashes == 0 && line_start) {
            // What follows: optional `--`, white space, then LF (must be present: complete).
            let mut j = at + core.len();
            if window[j..].len() < 2 && window[j..].iter().all(|&b| b == b'-') {
                // `--` may still come: this candidate is incomplete (found by fuzzing: with
                // more than 64 bytes of white space after a delimiter split across feeds, the
                // search used to restart past it, and the part depended on the split).
                return Err(at);
            }
            let mut close = false;
            if window.len() >= j + 2 && &window[j..j + 2] == b"--" {
                close = true;
                j += 2;
            }
            let mut k = j;
            while k < window.len()
                && (window[k] == b' ' || window[k] == b'\t' || window[k] == b'\r')
            {
                k += 1;
            }
            if k == window.len() {
                // Incomplete: the line end has not arrived.
                return Err(at);
            }
            if window[k] == b'\n' {
                return Ok(Delimiter {
                    start: d,
                    next: k + 1,
                    close,
                });
            }
            if close && k == j {
                // `--core--` followed by anything but a line end: treat as close (some servers
                // end the stream without a final line break and more junk).
                return Ok(Delimiter {
                    start: d,
                    next: k,
                    close,
                });
            }
        }
        i = at + 1;
    }
    Err(tail)
}

/// A line without its leading dashes.
fn trim_dashes(line: &[u8]) -> &[u8] {
    let n = line.iter().take_while(|&&b| b == b'-').count();
    &line[n..]
}

/// Strip a trailing `--` (close delimiter) from a boundary line.
fn trim_close(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"--").unwrap_or(line)
}

/// A line without its trailing CR and white space.
fn trim_line(line: &[u8]) -> &[u8] {
    line.trim_ascii_end()
}

fn find_byte(h: &[u8], b: u8) -> Option<usize> {
    h.iter().position(|&x| x == b)
}

/// First occurrence of `needle` in `hay` (needle non-empty).
fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    let first = needle[0];
    let mut i = 0;
    while i + needle.len() <= hay.len() {
        let rel = find_byte(&hay[i..=hay.len() - needle.len()], first)?;
        let at = i + rel;
        if &hay[at..at + needle.len()] == needle {
            return Some(at);
        }
        i = at + 1;
    }
    None
}

/// Decoder of HTTP/1.1 chunked transfer coding (RFC 9112 §7.1), sans-IO: feed received bytes,
/// get the decoded body bytes. Chunk extensions and trailers are skipped; CRLF or bare LF.
///
/// ```
/// use sightline_live::multipart::ChunkedDecoder;
/// let mut d = ChunkedDecoder::default();
/// let mut out = Vec::new();
/// d.feed(b"4;ext=1\r\nWiki\r\n5\r\npe", &mut out).unwrap();
/// d.feed(b"dia\r\n0\r\nTrailer: x\r\n\r\n", &mut out).unwrap();
/// assert_eq!(out, b"Wikipedia");
/// assert!(d.is_done());
/// ```
#[derive(Debug, Default)]
pub struct ChunkedDecoder {
    state: ChunkState,
    line: Vec<u8>,
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
enum ChunkState {
    /// Reading the chunk-size line.
    #[default]
    Size,
    /// `n` data bytes left in this chunk.
    Data(u64),
    /// Expecting the CRLF after a chunk's data.
    DataEnd,
    /// Reading trailer lines after the last chunk.
    Trailer,
    /// The last chunk and its trailers were read.
    Done,
}

impl ChunkedDecoder {
    /// Whether the terminating zero-size chunk (and trailers) were read.
    pub fn is_done(&self) -> bool {
        self.state == ChunkState::Done
    }

    /// Whether the input so far ended exactly between chunks (a cut elsewhere is a truncation).
    pub fn at_boundary(&self) -> bool {
        matches!(self.state, ChunkState::Size | ChunkState::Done) && self.line.is_empty()
    }

    /// Decode `input`, appending body bytes to `out`.
    pub fn feed(&mut self, mut input: &[u8], out: &mut Vec<u8>) -> Result<(), MultipartError> {
        while !input.is_empty() {
            match self.state {
                ChunkState::Done => return Ok(()),
                ChunkState::Data(n) => {
                    let take = (n.min(input.len() as u64)) as usize;
                    out.extend_from_slice(&input[..take]);
                    input = &input[take..];
                    let left = n - take as u64;
                    self.state = if left == 0 {
                        ChunkState::DataEnd
                    } else {
                        ChunkState::Data(left)
                    };
                }
                ChunkState::DataEnd => {
                    let b = input[0];
                    input = &input[1..];
                    match b {
                        b'\r' => {}
                        b'\n' => self.state = ChunkState::Size,
                        _ => {
                            return Err(MultipartError::Chunked {
                                message: format!(
                                    "byte 0x{b:02X} after a chunk's data (expected CRLF)"
                                ),
                            });
                        }
                    }
                }
                ChunkState::Size | ChunkState::Trailer => {
                    let Some(nl) = find_byte(input, b'\n') else {
                        self.line.extend_from_slice(input);
                        if self.line.len() > DEFAULT_MAX_HEADER {
                            return Err(MultipartError::Chunked {
                                message: format!(
                                    "chunk-size line longer than {DEFAULT_MAX_HEADER} bytes"
                                ),
                            });
                        }
                        return Ok(());
                    };
                    self.line.extend_from_slice(&input[..nl]);
                    input = &input[nl + 1..];
                    let line = std::mem::take(&mut self.line);
                    let line = trim_line(&line);
                    if self.state == ChunkState::Trailer {
                        if line.is_empty() {
                            self.state = ChunkState::Done;
                        }
                        continue;
                    }
                    let hex = line.split(|&b| b == b';').next().unwrap_or_default();
                    let hex = std::str::from_utf8(hex).unwrap_or("").trim();
                    let n = u64::from_str_radix(hex, 16).map_err(|_| MultipartError::Chunked {
                        message: format!(
                            "chunk size `{}` is not hexadecimal",
                            String::from_utf8_lossy(line)
                        ),
                    })?;
                    self.state = if n == 0 {
                        ChunkState::Trailer
                    } else {
                        ChunkState::Data(n)
                    };
                }
            }
        }
        Ok(())
    }
}

/// The status line and headers of an HTTP response.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResponseHead {
    /// `HTTP/1.0`, `HTTP/1.1`.
    pub version: String,
    /// Status code.
    pub status: u16,
    /// Reason phrase.
    pub reason: String,
    /// Headers in order, values trimmed.
    pub headers: Vec<(String, String)>,
}

impl ResponseHead {
    /// The first header called `name` (ASCII case-insensitive).
    pub fn header(&self, name: &str) -> Option<&str> {
        header_in(&self.headers, name)
    }

    /// Whether the body uses chunked transfer coding.
    pub fn is_chunked(&self) -> bool {
        self.header("transfer-encoding")
            .is_some_and(|v| v.to_ascii_lowercase().contains("chunked"))
    }
}

impl fmt::Display for ResponseHead {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {} {}", self.version, self.status, self.reason)
    }
}

/// Parse a response head from the start of `buf`: `Ok(Some((head, length)))` once the blank
/// line has arrived (`length` = bytes of the head including it), `Ok(None)` when more bytes are
/// needed, `Err(message)` when it is not HTTP or exceeds [`DEFAULT_MAX_HEADER`].
///
/// ```
/// use sightline_live::multipart::parse_response_head;
/// let raw = b"HTTP/1.0 200 OK\nContent-Type: multipart/x-mixed-replace;boundary=x\n\n--x";
/// let (head, n) = parse_response_head(raw).unwrap().unwrap();
/// assert_eq!(head.status, 200);
/// assert_eq!(&raw[n..], b"--x");
/// ```
pub fn parse_response_head(buf: &[u8]) -> Result<Option<(ResponseHead, usize)>, String> {
    let mut off = 0;
    let mut lines = Vec::new();
    loop {
        let Some(nl) = find_byte(&buf[off..], b'\n') else {
            if buf.len() > DEFAULT_MAX_HEADER {
                return Err(format!(
                    "response head longer than {DEFAULT_MAX_HEADER} bytes"
                ));
            }
            if !buf.is_empty() && !b"HTTP/".starts_with(&buf[..buf.len().min(5)]) {
                return Err(not_http(buf));
            }
            return Ok(None);
        };
        let line = trim_line(&buf[off..off + nl]);
        off += nl + 1;
        if line.is_empty() {
            if lines.is_empty() {
                continue; // stray blank lines before the status line
            }
            break;
        }
        lines.push(String::from_utf8_lossy(line).into_owned());
    }
    let status_line = &lines[0];
    let mut it = status_line.splitn(3, ' ');
    let version = it.next().unwrap_or_default();
    if !version.starts_with("HTTP/") {
        return Err(not_http(buf));
    }
    let status: u16 = it
        .next()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("malformed status line `{status_line}`"))?;
    let reason = it.next().unwrap_or_default().trim().to_owned();
    let headers = lines[1..]
        .iter()
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
        .collect();
    Ok(Some((
        ResponseHead {
            version: version.to_owned(),
            status,
            reason,
            headers,
        },
        off,
    )))
}

fn not_http(buf: &[u8]) -> String {
    let shown: String = String::from_utf8_lossy(&buf[..buf.len().min(24)])
        .chars()
        .map(|c| if c.is_control() { '.' } else { c })
        .collect();
    format!("not an HTTP response (starts with `{shown}`)")
}

/// The media type (lower case) and the `boundary` parameter of a `Content-Type` value
/// (unquoted; leading dashes kept, the parser strips them).
///
/// ```
/// use sightline_live::multipart::content_type_boundary;
/// assert_eq!(
///     content_type_boundary("Multipart/x-mixed-replace; charset=x; Boundary=\"--frame\""),
///     ("multipart/x-mixed-replace".to_owned(), Some("--frame".to_owned())),
/// );
/// ```
pub fn content_type_boundary(value: &str) -> (String, Option<String>) {
    let mut parts = value.split(';');
    let media = parts.next().unwrap_or_default().trim().to_ascii_lowercase();
    let boundary = parts.find_map(|p| {
        let (k, v) = p.split_once('=')?;
        k.trim()
            .eq_ignore_ascii_case("boundary")
            .then(|| v.trim().trim_matches('"').to_owned())
    });
    (media, boundary.filter(|b| !b.is_empty()))
}
