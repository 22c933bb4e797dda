//! Test support: a tiny HTTP client over loopback, SSE and MJPEG readers, a configuration.
//! (`synthetic` is a loop that drives the console like a live tracker; `page_checks` the
//! browser checks, reusable against a twin-driven run.)
#![allow(dead_code)]

pub mod page_checks;
pub mod synthetic;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use sightline_console::{ConsoleConfig, ControllerInfo};
use sightline_control::{DismcParams, LoopLaw, PidParams};
use sightline_vision::ColorSpec;

/// The demo scene's colour (data/scenes/demo.toml): an orange ball.
pub const DEMO_RANGE: &str = "0,120,60:20,255,255";

/// Two controllers (the paper's DISMC G = −0.5 and PID 15/0.5/1) at `t`, on 127.0.0.1:0.
pub fn config(t: f64) -> ConsoleConfig {
    let controllers = vec![
        ControllerInfo {
            name: "dismc".into(),
            law: LoopLaw::Dismc(DismcParams::default()),
        },
        ControllerInfo {
            name: "pid".into(),
            law: LoopLaw::Pid(PidParams::default()),
        },
    ];
    let range = ColorSpec::parse(&[DEMO_RANGE], false).unwrap();
    let mut cfg = ConsoleConfig::new(t, 2, controllers, range);
    cfg.addr = "127.0.0.1:0".parse().unwrap();
    cfg.title = "test".into();
    cfg
}

/// A response: status, lower-case headers, body.
#[derive(Debug)]
pub struct Response {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Response {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }
    pub fn error(&self) -> String {
        self.json()["error"].as_str().unwrap_or("").to_string()
    }
}

/// One request with `Connection: close`, reading to EOF (bounded by a 10 s timeout).
pub fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> Response {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut head = format!("{method} {path} HTTP/1.1\r\n");
    if !headers.iter().any(|(n, _)| n.eq_ignore_ascii_case("host")) {
        head.push_str(&format!("Host: {addr}\r\n"));
    }
    head.push_str("Connection: close\r\n");
    for (n, v) in headers {
        head.push_str(&format!("{n}: {v}\r\n"));
    }
    if !body.is_empty() || method == "POST" {
        head.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body).unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    parse_response(&raw)
}

pub fn parse_response(raw: &[u8]) -> Response {
    let end = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("no end of head");
    let head = std::str::from_utf8(&raw[..end]).unwrap();
    let mut lines = head.split("\r\n");
    let status_line = lines.next().unwrap();
    let status = status_line.split(' ').nth(1).unwrap().parse().unwrap();
    let headers = lines
        .map(|l| {
            let (n, v) = l.split_once(':').unwrap();
            (n.trim().to_ascii_lowercase(), v.trim().to_string())
        })
        .collect();
    Response {
        status,
        headers,
        body: raw[end + 4..].to_vec(),
    }
}

pub fn get(addr: SocketAddr, path: &str) -> Response {
    request(addr, "GET", path, &[], b"")
}

pub fn post_json(addr: SocketAddr, path: &str, body: &str) -> Response {
    request(
        addr,
        "POST",
        path,
        &[("Content-Type", "application/json")],
        body.as_bytes(),
    )
}

/// A streamed response read incrementally.
pub struct StreamReader {
    pub stream: TcpStream,
    pub buf: Vec<u8>,
    pub headers: Vec<(String, String)>,
    pub status: u16,
}

impl StreamReader {
    pub fn open(addr: SocketAddr, path: &str, extra: &[(&str, &str)]) -> StreamReader {
        let mut s = TcpStream::connect(addr).unwrap();
        let mut head = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\n");
        for (n, v) in extra {
            head.push_str(&format!("{n}: {v}\r\n"));
        }
        head.push_str("\r\n");
        s.write_all(head.as_bytes()).unwrap();
        let mut r = StreamReader {
            stream: s,
            buf: Vec::new(),
            headers: Vec::new(),
            status: 0,
        };
        let end = r.read_until(b"\r\n\r\n", Duration::from_secs(10));
        let resp = parse_response(&r.buf[..end + 4]);
        r.buf.drain(..end + 4);
        r.status = resp.status;
        r.headers = resp.headers;
        r
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// Read until `needle` is in the buffer; its index. Panics after `timeout`.
    pub fn read_until(&mut self, needle: &[u8], timeout: Duration) -> usize {
        let start = Instant::now();
        let mut chunk = [0u8; 65536];
        loop {
            if let Some(i) = self.buf.windows(needle.len()).position(|w| w == needle) {
                return i;
            }
            let left = timeout.checked_sub(start.elapsed()).unwrap_or_else(|| {
                panic!(
                    "timed out waiting for {:?}",
                    String::from_utf8_lossy(needle)
                )
            });
            self.stream
                .set_read_timeout(Some(left.max(Duration::from_millis(1))))
                .unwrap();
            match self.stream.read(&mut chunk) {
                Ok(0) => panic!(
                    "stream closed while waiting for {:?}",
                    String::from_utf8_lossy(needle)
                ),
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => panic!("{e}"),
            }
        }
    }

    /// Read exactly `n` more bytes beyond the buffer start.
    pub fn read_exact_buf(&mut self, n: usize, timeout: Duration) {
        let start = Instant::now();
        let mut chunk = [0u8; 65536];
        while self.buf.len() < n {
            assert!(start.elapsed() < timeout, "timed out reading {n} bytes");
            self.stream
                .set_read_timeout(Some(Duration::from_millis(200)))
                .unwrap();
            match self.stream.read(&mut chunk) {
                Ok(0) => panic!("stream closed"),
                Ok(k) => self.buf.extend_from_slice(&chunk[..k]),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => panic!("{e}"),
            }
        }
    }

    /// The next server-sent event as (fields), comments skipped.
    pub fn next_event(&mut self, timeout: Duration) -> Vec<(String, String)> {
        loop {
            let end = self.read_until(b"\n\n", timeout);
            let block = String::from_utf8(self.buf[..end].to_vec()).unwrap();
            self.buf.drain(..end + 2);
            let fields: Vec<(String, String)> = block
                .lines()
                .filter(|l| !l.starts_with(':'))
                .map(|l| {
                    let (n, v) = l.split_once(':').unwrap_or((l, ""));
                    (n.to_string(), v.strip_prefix(' ').unwrap_or(v).to_string())
                })
                .collect();
            if !fields.is_empty() && fields.iter().any(|(n, _)| n != "retry") {
                return fields;
            }
        }
    }

    /// The next MJPEG part: (part headers, JPEG bytes).
    pub fn next_part(&mut self, timeout: Duration) -> (Vec<(String, String)>, Vec<u8>) {
        let start = self.read_until(b"--sightlineframe\r\n", timeout);
        self.buf.drain(..start + b"--sightlineframe\r\n".len());
        let end = self.read_until(b"\r\n\r\n", timeout);
        let head = String::from_utf8(self.buf[..end].to_vec()).unwrap();
        self.buf.drain(..end + 4);
        let headers: Vec<(String, String)> = head
            .split("\r\n")
            .map(|l| {
                let (n, v) = l.split_once(':').unwrap();
                (n.trim().to_ascii_lowercase(), v.trim().to_string())
            })
            .collect();
        let len: usize = headers
            .iter()
            .find(|(n, _)| n == "content-length")
            .unwrap()
            .1
            .parse()
            .unwrap();
        self.read_exact_buf(len + 2, timeout);
        let jpeg = self.buf[..len].to_vec();
        assert_eq!(&self.buf[len..len + 2], b"\r\n", "part ends with CRLF");
        self.buf.drain(..len + 2);
        (headers, jpeg)
    }
}

/// Poll `cond` every 10 ms until true; panics after `timeout` naming `what`.
pub fn wait_for(what: &str, timeout: Duration, mut cond: impl FnMut() -> bool) {
    let start = Instant::now();
    while !cond() {
        assert!(
            start.elapsed() < timeout,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}
