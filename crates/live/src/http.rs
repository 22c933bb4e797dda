//! The MJPEG-over-HTTP client: std TCP, the sans-IO [`crate::multipart`] parsers, the `image`
//! crate's JPEG decoder, reconnection with backoff.
//!
//! Timestamps: a part's `X-Timestamp` header (seconds, as mjpg-streamer and our
//! [`crate::MjpegServer`] send it) mapped by [`ClockMapper`] ([`StampSource::Stream`]); without
//! it, the instant the part's first bytes were read ([`StampSource::Arrival`]). Sequence
//! numbers: the part's `X-Sequence` header when present (our server; a part repeating the
//! last delivered number, as a server re-sending its newest frame to a new connection does, is
//! not delivered twice), else the count of parts received since the source was opened.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::time::Instant;

use crate::error::{LiveError, Result};
use crate::frame::{
    Camera, ClockMapper, Encoded, EventLog, Frame, Region, SourceEvent, SourceStats, StampSource,
};
use crate::multipart::{
    ChunkedDecoder, MultipartParser, Part, ResponseHead, content_type_boundary, parse_response_head,
};
use crate::uri::HttpSpec;

/// One open connection.
struct Conn {
    stream: TcpStream,
    parser: MultipartParser,
    chunked: Option<ChunkedDecoder>,
}

/// An MJPEG stream over HTTP (`http://…` URIs).
pub struct MjpegCamera {
    spec: HttpSpec,
    conn: Option<Conn>,
    buf: Vec<u8>,
    decoded: Vec<u8>,
    mapper: ClockMapper,
    parts: u64,
    /// When the current part's first bytes were read.
    part_started: Option<Instant>,
    /// When the last read returned.
    last_read: Instant,
    stats: SourceStats,
    events: EventLog,
    resyncs_seen: u64,
    /// The `X-Sequence` of the last frame delivered: a server that re-sends its newest frame
    /// on a new connection (ours does) would otherwise deliver it twice.
    last_stream_seq: Option<u64>,
}

impl MjpegCamera {
    /// Connect to the stream: the first connection must succeed (an unreachable URL, an HTTP
    /// error status or a response that is not `multipart/x-mixed-replace` is an error now);
    /// later drops are reconnected with backoff.
    pub fn open(spec: &HttpSpec) -> Result<Self> {
        let mut cam = Self {
            spec: spec.clone(),
            conn: None,
            buf: vec![0; 64 << 10],
            decoded: Vec::new(),
            mapper: ClockMapper::default(),
            parts: 0,
            part_started: None,
            last_read: Instant::now(),
            stats: SourceStats::default(),
            events: EventLog::default(),
            resyncs_seen: 0,
            last_stream_seq: None,
        };
        let conn = cam.connect()?;
        cam.conn = Some(conn);
        Ok(cam)
    }

    fn connect(&mut self) -> Result<Conn> {
        let (stream, peer, head, rest) = handshake(&self.spec)?;
        self.events.push(
            SourceEvent::Connected {
                peer: peer.to_string(),
            },
            &mut self.stats,
        );
        let ct = head.header("content-type").unwrap_or("<none>");
        let (media, boundary) = content_type_boundary(ct);
        if media != "multipart/x-mixed-replace" && media != "multipart/mixed" {
            return Err(LiveError::NotMjpeg {
                uri: self.spec.url.clone(),
                content_type: ct.to_owned(),
            });
        }
        let mut conn = Conn {
            stream,
            parser: MultipartParser::new(boundary.as_deref()),
            chunked: head.is_chunked().then(ChunkedDecoder::default),
        };
        self.mapper.reset();
        self.resyncs_seen = 0;
        self.part_started = None;
        self.last_read = Instant::now();
        if !rest.is_empty() {
            feed(&mut conn, &rest, &mut self.decoded).map_err(|source| LiveError::Multipart {
                uri: self.spec.url.clone(),
                source,
            })?;
        }
        Ok(conn)
    }

    /// Reconnect with backoff after a drop; `Err` when every attempt failed or the server now
    /// answers with something that is not MJPEG.
    fn reconnect(&mut self, reason: String) -> Result<()> {
        self.conn = None;
        self.stats.disconnects += 1;
        self.events.push(
            SourceEvent::Disconnected {
                reason: reason.clone(),
            },
            &mut self.stats,
        );
        let down = Instant::now();
        let mut last = reason;
        for attempt in 1..=self.spec.options.reconnect {
            std::thread::sleep(self.spec.options.backoff(attempt));
            match self.connect() {
                Ok(conn) => {
                    self.conn = Some(conn);
                    self.stats.reconnects += 1;
                    self.events.push(
                        SourceEvent::Reconnected {
                            attempts: attempt,
                            down_s: down.elapsed().as_secs_f64(),
                        },
                        &mut self.stats,
                    );
                    return Ok(());
                }
                Err(e @ LiveError::NotMjpeg { .. }) => return Err(e),
                Err(e) => last = e.to_string(),
            }
        }
        Err(LiveError::StreamLost {
            uri: self.spec.url.clone(),
            attempts: self.spec.options.reconnect,
            last,
        })
    }

    /// Turn a part into a frame; `None` (counted, with an event) when it is not a usable JPEG.
    fn frame_from(&mut self, part: Part, started: Instant) -> Option<Frame> {
        self.parts += 1;
        self.stats.bytes += part.body.len() as u64;
        let stream_seq = part
            .header("x-sequence")
            .and_then(|s| s.trim().parse::<u64>().ok());
        if stream_seq.is_some() && stream_seq == self.last_stream_seq {
            return None; // the same frame again, after a reconnection
        }
        let seq = stream_seq.unwrap_or(self.parts - 1);
        let skip = |me: &mut Self, reason: String| {
            me.stats.skipped += 1;
            me.events
                .push(SourceEvent::Skipped { seq, reason }, &mut me.stats);
            None
        };
        if let Some(ct) = part.header("content-type") {
            let media = ct
                .split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase();
            if media != "image/jpeg" && media != "image/jpg" {
                return skip(self, format!("part of type `{ct}` is not a JPEG"));
            }
        }
        let image = match crate::decode::decode_jpeg(&part.body) {
            Ok(img) => img,
            Err(e) => return skip(self, e),
        };
        let (captured, stamp) = match part
            .header("x-timestamp")
            .and_then(|s| s.trim().parse::<f64>().ok())
        {
            Some(ts) => match self.mapper.map(ts, started) {
                Some(at) => (at, StampSource::Stream),
                None => {
                    let from_s = self.mapper.last_stamp().unwrap_or(f64::NAN);
                    self.events.push(
                        SourceEvent::ClockReset { from_s, to_s: ts },
                        &mut self.stats,
                    );
                    match self.mapper.map(ts, started) {
                        Some(at) => (at, StampSource::Stream),
                        None => (started, StampSource::Arrival),
                    }
                }
            },
            None => (started, StampSource::Arrival),
        };
        self.stats.frames += 1;
        self.last_stream_seq = stream_seq;
        Some(Frame {
            image,
            captured,
            stamp,
            seq,
            received: Instant::now(),
            encoded: Some(Encoded {
                jpeg: Arc::from(part.body),
                region: Region::Whole,
            }),
        })
    }
}

/// Feed received bytes through the chunked decoder (when the response uses it) into the
/// multipart parser.
fn feed(
    conn: &mut Conn,
    data: &[u8],
    scratch: &mut Vec<u8>,
) -> std::result::Result<(), crate::multipart::MultipartError> {
    match conn.chunked.as_mut() {
        Some(dec) => {
            scratch.clear();
            dec.feed(data, scratch)?;
            conn.parser.feed(scratch);
        }
        None => conn.parser.feed(data),
    }
    Ok(())
}

impl Camera for MjpegCamera {
    fn uri(&self) -> &str {
        &self.spec.url
    }

    fn next_frame(&mut self) -> Result<Option<Frame>> {
        loop {
            let Some(conn) = self.conn.as_mut() else {
                self.reconnect("not connected".into())?;
                continue;
            };
            match conn.parser.next_part() {
                Ok(Some(part)) => {
                    let resyncs = conn.parser.stats().resyncs;
                    self.stats.resyncs += resyncs - self.resyncs_seen;
                    self.resyncs_seen = resyncs;
                    // The part's first bytes came with the read that found the parser between
                    // parts (or with the last read, when it began and ended in one read).
                    let started = self.part_started.take().unwrap_or(self.last_read);
                    if let Some(frame) = self.frame_from(part, started) {
                        return Ok(Some(frame));
                    }
                    continue;
                }
                Ok(None) => {
                    if !conn.parser.in_part() {
                        self.part_started = None;
                    } else if self.part_started.is_none() {
                        self.part_started = Some(self.last_read);
                    }
                }
                Err(source) => {
                    return Err(LiveError::Multipart {
                        uri: self.spec.url.clone(),
                        source,
                    });
                }
            }
            if conn.parser.is_closed() || conn.chunked.as_ref().is_some_and(|c| c.is_done()) {
                self.reconnect("the server ended the stream".into())?;
                continue;
            }
            let n = match conn.stream.read(&mut self.buf) {
                Ok(0) => {
                    let why = match conn.parser.finish() {
                        Ok(()) => "connection closed by the server".to_owned(),
                        Err(e) => format!("connection closed by the server: {e}"),
                    };
                    self.reconnect(why)?;
                    continue;
                }
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    let why = if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) {
                        format!("no data for {} ms", self.spec.options.timeout.as_millis())
                    } else {
                        e.to_string()
                    };
                    self.reconnect(why)?;
                    continue;
                }
            };
            self.last_read = Instant::now();
            if let Err(source) = feed(conn, &self.buf[..n], &mut self.decoded) {
                return Err(LiveError::Multipart {
                    uri: self.spec.url.clone(),
                    source,
                });
            }
        }
    }

    fn stats(&self) -> SourceStats {
        self.stats
    }

    fn take_events(&mut self) -> Vec<SourceEvent> {
        self.events.take()
    }
}

/// Connect, send the GET, read the response head. Returns the stream, the peer, the head and
/// the body bytes read past it.
fn handshake(spec: &HttpSpec) -> Result<(TcpStream, SocketAddr, ResponseHead, Vec<u8>)> {
    let uri = || spec.url.clone();
    let timeout = spec.options.timeout;
    let addrs: Vec<SocketAddr> = (spec.host.as_str(), spec.port)
        .to_socket_addrs()
        .map_err(|e| LiveError::Connect {
            uri: uri(),
            message: format!("cannot resolve `{}`: {e}", spec.host),
        })?
        .collect();
    let mut last = format!("`{}` resolves to no address", spec.host);
    let mut stream = None;
    for addr in &addrs {
        match TcpStream::connect_timeout(addr, timeout) {
            Ok(s) => {
                stream = Some((s, *addr));
                break;
            }
            Err(e) => last = format!("{addr}: {e}"),
        }
    }
    let (mut stream, peer) = stream.ok_or(LiveError::Connect {
        uri: uri(),
        message: last,
    })?;
    let io = |e: std::io::Error| LiveError::Http {
        uri: uri(),
        message: e.to_string(),
    };
    stream.set_read_timeout(Some(timeout)).map_err(io)?;
    stream.set_write_timeout(Some(timeout)).map_err(io)?;
    let _ = stream.set_nodelay(true);
    let host = if spec.host.contains(':') {
        format!("[{}]", spec.host)
    } else {
        spec.host.clone()
    };
    let mut req = format!(
        "GET {} HTTP/1.1\r\nHost: {host}:{}\r\nUser-Agent: sightline-live/{}\r\nAccept: multipart/x-mixed-replace, */*\r\nConnection: close\r\n",
        spec.target,
        spec.port,
        env!("CARGO_PKG_VERSION")
    );
    if let Some(u) = &spec.userinfo {
        req.push_str(&format!(
            "Authorization: Basic {}\r\n",
            base64(u.as_bytes())
        ));
    }
    req.push_str("\r\n");
    stream.write_all(req.as_bytes()).map_err(io)?;
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        match parse_response_head(&buf) {
            Ok(Some((head, n))) => {
                if head.status != 200 {
                    return Err(LiveError::Http {
                        uri: uri(),
                        message: format!("the server answered `{head}`"),
                    });
                }
                let rest = buf[n..].to_vec();
                return Ok((stream, peer, head, rest));
            }
            Ok(None) => {}
            Err(message) => {
                return Err(LiveError::Http {
                    uri: uri(),
                    message,
                });
            }
        }
        match stream.read(&mut chunk) {
            Ok(0) => {
                return Err(LiveError::Http {
                    uri: uri(),
                    message: format!(
                        "connection closed after {} bytes, before the response headers ended",
                        buf.len()
                    ),
                });
            }
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => {
                return Err(LiveError::Http {
                    uri: uri(),
                    message: format!("no response headers: {e}"),
                });
            }
        }
    }
}

/// Standard base64 (RFC 4648 §4, with padding), for HTTP Basic authorisation.
fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= c.len() {
                out.push(T[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::base64;

    #[test]
    fn base64_matches_rfc_4648_test_vectors() {
        // Expected values: RFC 4648 §10.
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }
}
