//! Helpers shared by the twin's integration tests.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use sightline_live::multipart::{
    MultipartParser, Part, content_type_boundary, parse_response_head,
};

/// The first `n` parts of the MJPEG stream at `addr` + `path` (HTTP/1.0, read timeout 10 s,
/// at most 2000 reads).
pub fn mjpeg_parts(addr: SocketAddr, path: &str, n: usize) -> Vec<Part> {
    let mut raw = TcpStream::connect(addr).unwrap();
    raw.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(raw, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut buf = Vec::new();
    let mut chunk = vec![0u8; 64 << 10];
    let (head, body_at) = loop {
        let k = raw.read(&mut chunk).unwrap();
        assert!(k > 0, "the stream ended before its head");
        buf.extend_from_slice(&chunk[..k]);
        if let Some(h) = parse_response_head(&buf).unwrap() {
            break h;
        }
    };
    let (_, boundary) = content_type_boundary(head.header("content-type").unwrap());
    let mut parser = MultipartParser::new(boundary.as_deref());
    parser.feed(&buf[body_at..]);
    let mut parts = Vec::new();
    for _ in 0..2000 {
        while let Some(p) = parser.next_part().unwrap() {
            parts.push(p);
        }
        if parts.len() >= n {
            parts.truncate(n);
            return parts;
        }
        let k = raw.read(&mut chunk).unwrap();
        assert!(k > 0, "the stream ended");
        parser.feed(&chunk[..k]);
    }
    panic!("fewer than {n} parts within 2000 reads of {path}");
}
