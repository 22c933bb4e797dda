//! The bytes on the wire: HTTP/1.1 requests and responses, server-sent events, MJPEG parts.
//!
//! Small, std-only and sans-IO where possible (functions over `Read`/`Write` and buffers), so
//! that the framing is unit-tested without sockets.

use std::io::{self, Read, Write};

use crate::ApiError;
pub use crate::error::ReadError;

/// The multipart boundary of `/left.mjpg` and `/right.mjpg`.
pub const MJPEG_BOUNDARY: &str = "sightlineframe";

/// A parsed request: method, path (without the query), lower-case header names, body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The path, without `?query`.
    pub path: String,
    /// Headers, names lower-cased, values trimmed.
    pub headers: Vec<(String, String)>,
    /// The body (`Content-Length` bytes).
    pub body: Vec<u8>,
}

impl Request {
    /// The first header named `name` (lower case).
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Read one request: a head of at most `max_head` bytes (request line and headers up to the
/// blank line) and a body of exactly `Content-Length` ≤ `max_body` bytes. Chunked bodies are
/// refused. Timeouts are the stream's (`set_read_timeout`).
///
/// ```
/// use sightline_console::wire::read_request;
/// let raw = b"POST /api/gain?x=1 HTTP/1.1\r\nHost: h\r\nContent-Length: 13\r\n\r\n{\"gain\":-0.3}";
/// let r = read_request(&mut &raw[..], 8192, 4096).unwrap();
/// assert_eq!((r.method.as_str(), r.path.as_str()), ("POST", "/api/gain"));
/// assert_eq!(r.header("host"), Some("h"));
/// assert_eq!(r.body, b"{\"gain\":-0.3}");
/// ```
pub fn read_request(
    stream: &mut impl Read,
    max_head: usize,
    max_body: usize,
) -> Result<Request, ReadError> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    let head_end = loop {
        if let Some(i) = find(&buf, b"\r\n\r\n") {
            break i;
        }
        if buf.len() > max_head {
            return Err(ReadError::Api(ApiError::TooLarge {
                what: "request head",
                got: buf.len(),
                limit: max_head,
            }));
        }
        match stream.read(&mut chunk) {
            Ok(0) => return Err(ReadError::Closed),
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => return Err(ReadError::Closed),
        }
    };
    if head_end > max_head {
        return Err(ReadError::Api(ApiError::TooLarge {
            what: "request head",
            got: head_end,
            limit: max_head,
        }));
    }
    let bad = |reason: String| ReadError::Api(ApiError::BadRequest { reason });
    let head = std::str::from_utf8(&buf[..head_end])
        .map_err(|_| bad("the request head is not UTF-8".into()))?;
    let mut lines = head.split("\r\n");
    let line = lines.next().unwrap_or("");
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(bad(format!("malformed request line {:?}", short(line))));
    };
    if !version.starts_with("HTTP/1.") {
        return Err(bad(format!("unsupported protocol {:?}", short(version))));
    }
    if method.is_empty() || !method.bytes().all(|b| b.is_ascii_uppercase()) {
        return Err(bad(format!("malformed method {:?}", short(method))));
    }
    if !target.starts_with('/') {
        return Err(bad(format!("the target {:?} is not a path", short(target))));
    }
    let path = target.split(['?', '#']).next().unwrap_or("/").to_string();
    let mut headers = Vec::new();
    for l in lines {
        let Some((n, v)) = l.split_once(':') else {
            return Err(bad(format!("malformed header line {:?}", short(l))));
        };
        headers.push((n.trim().to_ascii_lowercase(), v.trim().to_string()));
    }
    let mut req = Request {
        method: method.to_string(),
        path,
        headers,
        body: Vec::new(),
    };
    if req.header("transfer-encoding").is_some() {
        return Err(bad(
            "chunked request bodies are not accepted; send Content-Length".into(),
        ));
    }
    let len = match req.header("content-length") {
        None => 0,
        Some(v) => v
            .parse::<usize>()
            .map_err(|_| bad(format!("Content-Length {:?} is not a byte count", short(v))))?,
    };
    if len > max_body {
        return Err(ReadError::Api(ApiError::TooLarge {
            what: "body",
            got: len,
            limit: max_body,
        }));
    }
    let mut body = buf[head_end + 4..].to_vec();
    body.truncate(len);
    while body.len() < len {
        let want = (len - body.len()).min(chunk.len());
        match stream.read(&mut chunk[..want]) {
            Ok(0) => return Err(ReadError::Closed),
            Ok(n) => body.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => return Err(ReadError::Closed),
        }
    }
    req.body = body;
    Ok(req)
}

fn short(s: &str) -> String {
    s.chars().take(80).collect()
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// Write a complete response with `Content-Length` and `Connection: close`.
pub fn write_response(
    out: &mut impl Write,
    (code, reason): (u16, &str),
    content_type: &str,
    extra_headers: &str,
    body: &[u8],
) -> io::Result<()> {
    let head = format!(
        "HTTP/1.1 {code} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n{extra_headers}\
         Connection: close\r\n\r\n",
        body.len()
    );
    out.write_all(head.as_bytes())?;
    out.write_all(body)?;
    out.flush()
}

/// The head of a streamed response (no length; the body ends when the connection closes).
pub fn write_stream_head(out: &mut impl Write, content_type: &str) -> io::Result<()> {
    let head = format!(
        "HTTP/1.1 200 OK\r\nContent-Type: {content_type}\r\nCache-Control: no-store\r\n\
         X-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n"
    );
    out.write_all(head.as_bytes())?;
    out.flush()
}

/// Append one server-sent event to `out`: optional `id:` and `event:` lines, one `data:` line
/// per line of `data`, then a blank line (the WHATWG EventSource framing).
///
/// ```
/// let mut out = Vec::new();
/// sightline_console::wire::sse_event(&mut out, Some(7), None, "{\"k\":6}");
/// assert_eq!(out, b"id: 7\ndata: {\"k\":6}\n\n");
/// let mut out = Vec::new();
/// sightline_console::wire::sse_event(&mut out, None, Some("gap"), "a\nb");
/// assert_eq!(out, b"event: gap\ndata: a\ndata: b\n\n");
/// ```
pub fn sse_event(out: &mut Vec<u8>, id: Option<u64>, event: Option<&str>, data: &str) {
    if let Some(id) = id {
        out.extend_from_slice(format!("id: {id}\n").as_bytes());
    }
    if let Some(ev) = event {
        out.extend_from_slice(b"event: ");
        out.extend_from_slice(ev.replace(['\r', '\n'], " ").as_bytes());
        out.push(b'\n');
    }
    for line in data.split('\n') {
        out.extend_from_slice(b"data: ");
        out.extend_from_slice(line.strip_suffix('\r').unwrap_or(line).as_bytes());
        out.push(b'\n');
    }
    out.push(b'\n');
}

/// Write one part of a `multipart/x-mixed-replace; boundary=`[`MJPEG_BOUNDARY`] stream: the
/// delimiter line, `Content-Type: image/jpeg`, `Content-Length`, a blank line, the JPEG and
/// CRLF. (The only MJPEG writer of this crate: swap it for `sightline-live`'s once shared.)
///
/// ```
/// let mut out = Vec::new();
/// sightline_console::wire::write_mjpeg_part(&mut out, &[0xFF, 0xD8, 0xFF, 0xD9]).unwrap();
/// assert!(out.starts_with(b"--sightlineframe\r\nContent-Type: image/jpeg\r\nContent-Length: 4\r\n\r\n"));
/// assert!(out.ends_with(&[0xFF, 0xD8, 0xFF, 0xD9, b'\r', b'\n']));
/// ```
pub fn write_mjpeg_part(out: &mut impl Write, jpeg: &[u8]) -> io::Result<()> {
    let head = format!(
        "--{MJPEG_BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n",
        jpeg.len()
    );
    out.write_all(head.as_bytes())?;
    out.write_all(jpeg)?;
    out.write_all(b"\r\n")?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reader that returns at most `n` bytes per call (a request split across reads).
    struct Trickle<'a>(&'a [u8], usize);
    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            let n = self.0.len().min(self.1).min(buf.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn requests_split_across_reads_parse_the_same() {
        // Reference: RFC 9112 message framing (request line, headers, CRLF CRLF, Content-Length).
        let raw = b"POST /api/range HTTP/1.1\r\nContent-Type: application/json\r\nContent-Length: 27\r\n\r\n{\"side\":\"left\",\"x\":1,\"y\":2}";
        let whole = read_request(&mut &raw[..], 8192, 4096).unwrap();
        for n in [1, 2, 3, 7, 64] {
            let r = read_request(&mut Trickle(raw, n), 8192, 4096).unwrap();
            assert_eq!(r, whole, "split every {n} bytes");
        }
        assert_eq!(whole.body, b"{\"side\":\"left\",\"x\":1,\"y\":2}");
        assert_eq!(whole.header("content-type"), Some("application/json"));
    }

    #[test]
    fn limits_and_malformed_requests_are_refused() {
        // Expected statuses: 413 for oversized heads/bodies, 400 for malformed framing.
        let status = |raw: &[u8]| match read_request(&mut &raw[..], 256, 16) {
            Err(ReadError::Api(e)) => Some(e.status().0),
            Err(ReadError::Closed) => None,
            Ok(_) => Some(200),
        };
        let long = format!("GET / HTTP/1.1\r\nX: {}\r\n\r\n", "a".repeat(400));
        assert_eq!(status(long.as_bytes()), Some(413));
        assert_eq!(
            status(b"POST / HTTP/1.1\r\nContent-Length: 17\r\n\r\n"),
            Some(413)
        );
        assert_eq!(status(b"GET /\r\n\r\n"), Some(400));
        assert_eq!(status(b"GET / SPDY/3\r\n\r\n"), Some(400));
        assert_eq!(status(b"get / HTTP/1.1\r\n\r\n"), Some(400));
        assert_eq!(status(b"GET http://x/ HTTP/1.1\r\n\r\n"), Some(400));
        assert_eq!(status(b"GET / HTTP/1.1\r\nnocolon\r\n\r\n"), Some(400));
        assert_eq!(
            status(b"POST / HTTP/1.1\r\nContent-Length: x\r\n\r\n"),
            Some(400)
        );
        assert_eq!(
            status(b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n"),
            Some(400)
        );
        assert_eq!(
            status(b"GET / HTTP/1.1\r\n"),
            None,
            "truncated head: nothing to answer"
        );
        assert_eq!(
            status(b"POST / HTTP/1.1\r\nContent-Length: 5\r\n\r\nab"),
            None
        );
        assert_eq!(status(b"GET /?a=b HTTP/1.0\r\n\r\n"), Some(200));
    }

    #[test]
    fn sse_framing_follows_the_eventsource_grammar() {
        // Reference: WHATWG HTML "Server-sent events" §9.2.6 — each line `field: value`, an
        // event ends with a blank line; CR/LF inside data become separate data lines.
        let mut out = Vec::new();
        sse_event(&mut out, Some(1), Some("sample"), "x\r\ny");
        sse_event(&mut out, None, None, "");
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "id: 1\nevent: sample\ndata: x\ndata: y\n\ndata: \n\n"
        );
    }

    #[test]
    fn responses_carry_length_and_close() {
        // Reference: RFC 9112 §6.3 (Content-Length delimits the body).
        let mut out = Vec::new();
        write_response(
            &mut out,
            (400, "Bad Request"),
            "application/json",
            "",
            b"{}",
        )
        .unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.starts_with("HTTP/1.1 400 Bad Request\r\n"), "{s}");
        assert!(
            s.contains("\r\nContent-Length: 2\r\n") && s.contains("Connection: close\r\n\r\n{}")
        );
    }
}
