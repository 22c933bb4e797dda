//! Where the stereo calibration comes from: a file (OpenCV FileStorage, YAML or XML) or an
//! `http://` URL serving one, as the digital twin serves `/calib.yml`.
//!
//! The HTTP client is the smallest that does the job: one `GET` over std TCP with the URL's
//! timeout (`#timeout_ms=…`, default 5 s), HTTP/1.0 or 1.1, `Content-Length`, chunked or
//! close-delimited bodies, at most [`MAX_CALIBRATION_BYTES`], status 200 only (no redirects).

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::path::Path;
use std::time::Instant;

use sightline_camera::FileStorage;
use sightline_camera::StereoRig;
use sightline_live::multipart::{ChunkedDecoder, parse_response_head};
use sightline_live::{HttpSpec, SourceUri};

use crate::error::RigError;

/// The largest calibration body accepted over HTTP (bytes).
pub const MAX_CALIBRATION_BYTES: usize = 1 << 20;

/// Read the stereo calibration named by `spec`: an `http://` URL (fetched, then parsed as
/// OpenCV YAML) or a file path. Also returns the text when it was fetched (to keep beside the
/// outputs).
///
/// ```
/// let e = sightline_rig::load_calibration("http://127.0.0.1:1/calib.yml#timeout_ms=200")
///     .unwrap_err().to_string();
/// assert!(e.starts_with("calibration http://127.0.0.1:1/calib.yml: "), "{e}");
/// assert!(!e.contains('\n'));
/// let e = sightline_rig::load_calibration("no/such/stereo.yml").unwrap_err().to_string();
/// assert!(e.starts_with("calibration no/such/stereo.yml: "), "{e}");
/// ```
pub fn load_calibration(spec: &str) -> Result<(StereoRig, Option<String>), RigError> {
    if !spec.starts_with("http://") && !spec.starts_with("https://") {
        let path = Path::new(spec);
        return StereoRig::from_file(path)
            .map(|r| (r, None))
            .map_err(|source| RigError::Calibration {
                path: path.to_path_buf(),
                source,
            });
    }
    let http = match SourceUri::parse(spec) {
        Ok(SourceUri::Http(h)) => h,
        other => {
            return Err(RigError::CalibrationFetch {
                url: spec.to_owned(),
                message: other
                    .err()
                    .map_or("not an http:// URL".into(), |e| e.to_string()),
            });
        }
    };
    let fail = |message: String| RigError::CalibrationFetch {
        url: http.url.clone(),
        message,
    };
    let text = fetch(&http).map_err(fail)?;
    let rig = FileStorage::from_yaml_str(&text)
        .and_then(|fs| StereoRig::from_storage(&fs))
        .map_err(|source| RigError::Calibration {
            path: http.url.clone().into(),
            source,
        })?;
    Ok((rig, Some(text)))
}

/// `GET` the URL's body as UTF-8 text.
fn fetch(h: &HttpSpec) -> Result<String, String> {
    let timeout = h.options.timeout;
    let addr = (h.host.as_str(), h.port)
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {}:{}: {e}", h.host, h.port))?
        .next()
        .ok_or_else(|| format!("{} has no address", h.host))?;
    let mut s = TcpStream::connect_timeout(&addr, timeout)
        .map_err(|e| format!("cannot connect to {addr}: {e}"))?;
    s.set_read_timeout(Some(timeout))
        .map_err(|e| e.to_string())?;
    s.set_write_timeout(Some(timeout))
        .map_err(|e| e.to_string())?;
    let host = if h.host.contains(':') {
        format!("[{}]:{}", h.host, h.port)
    } else {
        format!("{}:{}", h.host, h.port)
    };
    let req = format!(
        "GET {} HTTP/1.1\r\nHost: {host}\r\nAccept: text/yaml, */*\r\nConnection: close\r\n\r\n",
        h.target
    );
    s.write_all(req.as_bytes())
        .map_err(|e| format!("sending the request: {e}"))?;
    let started = Instant::now();
    let mut raw = Vec::new();
    let mut buf = [0u8; 8192];
    loop {
        if started.elapsed() > timeout * 4 {
            return Err(format!("no complete response within {:?}", timeout * 4));
        }
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => raw.extend_from_slice(&buf[..n]),
            Err(e) => return Err(format!("reading the response: {e}")),
        }
        if raw.len() > MAX_CALIBRATION_BYTES + 64 * 1024 {
            return Err(format!(
                "response larger than {MAX_CALIBRATION_BYTES} bytes"
            ));
        }
        if let Some(body) = complete_body(&raw)? {
            return text(body);
        }
    }
    match complete_body(&raw)? {
        Some(body) => text(body),
        None => match parse_response_head(&raw)? {
            // Close-delimited body (no length, not chunked): everything after the head.
            Some((head, n)) if head.header("content-length").is_none() && !head.is_chunked() => {
                status_ok(head.status, &head.reason)?;
                text(raw[n..].to_vec())
            }
            Some(_) => Err("the connection closed before the whole body came".into()),
            None => Err("the connection closed before a complete HTTP response head".into()),
        },
    }
}

fn status_ok(status: u16, reason: &str) -> Result<(), String> {
    if status == 200 {
        Ok(())
    } else {
        Err(format!("HTTP status {status} {reason}"))
    }
}

/// The body once it is complete (by `Content-Length` or chunked coding); `None` while more is
/// needed or the body is close-delimited.
fn complete_body(raw: &[u8]) -> Result<Option<Vec<u8>>, String> {
    let Some((head, n)) = parse_response_head(raw)? else {
        return Ok(None);
    };
    status_ok(head.status, &head.reason)?;
    if let Some(ct) = head.header("content-type")
        && ct.trim().to_ascii_lowercase().starts_with("multipart/")
    {
        return Err(format!(
            "Content-Type `{ct}` is a stream, not a calibration file"
        ));
    }
    let rest = &raw[n..];
    if head.is_chunked() {
        let mut d = ChunkedDecoder::default();
        let mut out = Vec::new();
        d.feed(rest, &mut out).map_err(|e| e.to_string())?;
        return Ok(d.is_done().then_some(out));
    }
    match head.header("content-length") {
        Some(v) => {
            let len: usize = v
                .trim()
                .parse()
                .map_err(|_| format!("Content-Length `{v}` is not a number"))?;
            if len > MAX_CALIBRATION_BYTES {
                return Err(format!(
                    "Content-Length {len} is larger than {MAX_CALIBRATION_BYTES} bytes"
                ));
            }
            Ok((rest.len() >= len).then(|| rest[..len].to_vec()))
        }
        None => Ok(None),
    }
}

fn text(body: Vec<u8>) -> Result<String, String> {
    String::from_utf8(body).map_err(|_| "the body is not UTF-8 text".into())
}
