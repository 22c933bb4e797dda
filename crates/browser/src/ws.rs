//! A minimal WebSocket client (RFC 6455): the opening handshake, masked text frames out,
//! fragmented/unfragmented text frames in, ping → pong, close. Enough for the DevTools protocol.

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::BrowserError;

/// Largest message accepted (a full-page PNG screenshot in base64 is a few MiB).
const MAX_MESSAGE: usize = 64 << 20;

/// A connected WebSocket.
pub(crate) struct WebSocket {
    stream: TcpStream,
    /// Bytes received and not yet parsed into frames.
    buf: Vec<u8>,
    /// The message being assembled from fragments.
    partial: Vec<u8>,
    /// Mask key state (any unpredictable-enough 32-bit sequence; RFC 6455 §5.3).
    mask_state: u32,
    what: String,
}

fn io_err(what: &str, source: io::Error) -> BrowserError {
    BrowserError::Io {
        what: what.to_string(),
        source,
    }
}

impl WebSocket {
    /// Open `ws://{host_port}{path}`.
    pub(crate) fn connect(
        host_port: &str,
        path: &str,
        timeout: Duration,
    ) -> Result<WebSocket, BrowserError> {
        let what = format!("ws://{host_port}{path}");
        let addr = host_port.parse().map_err(|_| BrowserError::Protocol {
            what: format!("{what}: not a socket address"),
        })?;
        let mut stream =
            TcpStream::connect_timeout(&addr, timeout).map_err(|e| io_err(&what, e))?;
        stream.set_nodelay(true).map_err(|e| io_err(&what, e))?;
        stream
            .set_write_timeout(Some(timeout))
            .map_err(|e| io_err(&what, e))?;
        let seed = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0)
            ^ ((std::process::id() as u64) << 32);
        let key_bytes: Vec<u8> = (0..16)
            .map(|i| (seed.rotate_left(i * 4) >> (i % 8)) as u8)
            .collect();
        let key = crate::base64_encode(&key_bytes);
        let req = format!(
            "GET {path} HTTP/1.1\r\nHost: {host_port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        );
        stream
            .write_all(req.as_bytes())
            .map_err(|e| io_err(&what, e))?;
        let deadline = Instant::now() + timeout;
        let mut buf = Vec::new();
        let mut chunk = [0u8; 4096];
        let end = loop {
            if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                break i + 4;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() || buf.len() > 16 * 1024 {
                return Err(BrowserError::Protocol {
                    what: format!("{what}: no handshake reply"),
                });
            }
            stream
                .set_read_timeout(Some(left))
                .map_err(|e| io_err(&what, e))?;
            match stream.read(&mut chunk) {
                Ok(0) => {
                    return Err(BrowserError::Protocol {
                        what: format!("{what}: closed during the handshake"),
                    });
                }
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io_err(&what, e)),
            }
        };
        let head = String::from_utf8_lossy(&buf[..end]).to_string();
        if !head.starts_with("HTTP/1.1 101") {
            let line = head.lines().next().unwrap_or("").to_string();
            return Err(BrowserError::Protocol {
                what: format!("{what}: handshake refused: {line}"),
            });
        }
        Ok(WebSocket {
            stream,
            buf: buf[end..].to_vec(),
            partial: Vec::new(),
            mask_state: (seed as u32) | 1,
            what,
        })
    }

    fn next_mask(&mut self) -> [u8; 4] {
        // xorshift32
        let mut x = self.mask_state;
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        self.mask_state = x;
        x.to_le_bytes()
    }

    fn send_frame(&mut self, opcode: u8, payload: &[u8]) -> Result<(), BrowserError> {
        let mut f = Vec::with_capacity(payload.len() + 14);
        f.push(0x80 | opcode);
        let n = payload.len();
        if n < 126 {
            f.push(0x80 | n as u8);
        } else if n <= u16::MAX as usize {
            f.push(0x80 | 126);
            f.extend_from_slice(&(n as u16).to_be_bytes());
        } else {
            f.push(0x80 | 127);
            f.extend_from_slice(&(n as u64).to_be_bytes());
        }
        let mask = self.next_mask();
        f.extend_from_slice(&mask);
        f.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        let what = self.what.clone();
        self.stream.write_all(&f).map_err(|e| io_err(&what, e))
    }

    /// Send one text message.
    pub(crate) fn send_text(&mut self, text: &str) -> Result<(), BrowserError> {
        self.send_frame(0x1, text.as_bytes())
    }

    /// Parse one frame from `buf`, if complete: (fin, opcode, payload).
    fn parse_frame(&mut self) -> Result<Option<(bool, u8, Vec<u8>)>, BrowserError> {
        let b = &self.buf;
        if b.len() < 2 {
            return Ok(None);
        }
        let fin = b[0] & 0x80 != 0;
        let opcode = b[0] & 0x0f;
        let masked = b[1] & 0x80 != 0;
        let (len, mut at) = match b[1] & 0x7f {
            126 if b.len() >= 4 => (u16::from_be_bytes([b[2], b[3]]) as u64, 4),
            127 if b.len() >= 10 => (
                u64::from_be_bytes(b[2..10].try_into().unwrap_or([0; 8])),
                10,
            ),
            126 | 127 => return Ok(None),
            n => (n as u64, 2),
        };
        if len as usize > MAX_MESSAGE {
            return Err(BrowserError::Protocol {
                what: format!("{}: frame of {len} bytes exceeds {MAX_MESSAGE}", self.what),
            });
        }
        let mask = if masked {
            if b.len() < at + 4 {
                return Ok(None);
            }
            let m = [b[at], b[at + 1], b[at + 2], b[at + 3]];
            at += 4;
            Some(m)
        } else {
            None
        };
        let end = at + len as usize;
        if b.len() < end {
            return Ok(None);
        }
        let mut payload = b[at..end].to_vec();
        if let Some(m) = mask {
            for (i, x) in payload.iter_mut().enumerate() {
                *x ^= m[i % 4];
            }
        }
        self.buf.drain(..end);
        Ok(Some((fin, opcode, payload)))
    }

    /// The next text message, or `None` if none arrives before `deadline`.
    pub(crate) fn recv_text(&mut self, deadline: Instant) -> Result<Option<String>, BrowserError> {
        let mut chunk = vec![0u8; 64 * 1024];
        loop {
            while let Some((fin, opcode, payload)) = self.parse_frame()? {
                match opcode {
                    0x0..=0x2 => {
                        self.partial.extend_from_slice(&payload);
                        if self.partial.len() > MAX_MESSAGE {
                            return Err(BrowserError::Protocol {
                                what: format!("{}: message exceeds {MAX_MESSAGE} bytes", self.what),
                            });
                        }
                        if fin {
                            let msg = std::mem::take(&mut self.partial);
                            return String::from_utf8(msg).map(Some).map_err(|_| {
                                BrowserError::Protocol {
                                    what: format!("{}: a text message is not UTF-8", self.what),
                                }
                            });
                        }
                    }
                    0x8 => {
                        return Err(BrowserError::Protocol {
                            what: format!("{}: the browser closed the connection", self.what),
                        });
                    }
                    0x9 => self.send_frame(0xA, &payload)?,
                    _ => {} // pong or reserved: ignore
                }
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            let what = self.what.clone();
            self.stream
                .set_read_timeout(Some(left.max(Duration::from_millis(1))))
                .map_err(|e| io_err(&what, e))?;
            match self.stream.read(&mut chunk) {
                Ok(0) => {
                    return Err(BrowserError::Protocol {
                        what: format!("{}: the browser closed the connection", self.what),
                    });
                }
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock
                            | io::ErrorKind::TimedOut
                            | io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Err(io_err(&what, e)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    /// A server frame (unmasked, as RFC 6455 §5.1 requires from servers).
    fn frame(fin: bool, opcode: u8, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![(if fin { 0x80 } else { 0 }) | opcode];
        match payload.len() {
            n if n < 126 => f.push(n as u8),
            n if n <= 65535 => {
                f.push(126);
                f.extend_from_slice(&(n as u16).to_be_bytes());
            }
            n => {
                f.push(127);
                f.extend_from_slice(&(n as u64).to_be_bytes());
            }
        }
        f.extend_from_slice(payload);
        f
    }

    /// Read one client frame and unmask it: (opcode, payload).
    fn read_client_frame(s: &mut TcpStream) -> (u8, Vec<u8>) {
        let mut h = [0u8; 2];
        s.read_exact(&mut h).unwrap();
        assert!(h[1] & 0x80 != 0, "client frames are masked (RFC 6455 §5.3)");
        let len = match h[1] & 0x7f {
            126 => {
                let mut b = [0u8; 2];
                s.read_exact(&mut b).unwrap();
                u16::from_be_bytes(b) as usize
            }
            127 => {
                let mut b = [0u8; 8];
                s.read_exact(&mut b).unwrap();
                u64::from_be_bytes(b) as usize
            }
            n => n as usize,
        };
        let mut mask = [0u8; 4];
        s.read_exact(&mut mask).unwrap();
        let mut p = vec![0u8; len];
        s.read_exact(&mut p).unwrap();
        for (i, b) in p.iter_mut().enumerate() {
            *b ^= mask[i % 4];
        }
        (h[0] & 0x0f, p)
    }

    #[test]
    fn frames_of_every_length_encoding_fragments_and_pings() {
        // Expected: RFC 6455 §5.2 (7-bit, 16-bit and 64-bit lengths, FIN and continuation
        // frames), §5.5.2/5.5.3 (a ping is answered with a pong carrying its payload).
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let big: String = "x".repeat(70_000);
        let mid: String = "y".repeat(300);
        let (big2, mid2) = (big.clone(), mid.clone());
        let server = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            let mut head = Vec::new();
            let mut b = [0u8; 1];
            while !head.ends_with(b"\r\n\r\n") {
                s.read_exact(&mut b).unwrap();
                head.push(b[0]);
            }
            let head = String::from_utf8(head).unwrap();
            assert!(
                head.starts_with("GET /devtools/page/X HTTP/1.1\r\n"),
                "{head}"
            );
            assert!(
                head.contains("Upgrade: websocket") && head.contains("Sec-WebSocket-Version: 13")
            );
            s.write_all(b"HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\r\n")
                .unwrap();
            let mut out = frame(false, 0x1, b"hel");
            out.extend(frame(false, 0x0, b"l"));
            out.extend(frame(true, 0x9, b"are you there")); // a ping between fragments
            out.extend(frame(true, 0x0, b"o"));
            out.extend(frame(true, 0x1, mid2.as_bytes()));
            out.extend(frame(true, 0x1, big2.as_bytes()));
            // Split the bytes across writes at awkward places.
            for chunk in out.chunks(777) {
                s.write_all(chunk).unwrap();
                s.flush().unwrap();
            }
            let pong = read_client_frame(&mut s);
            let text = read_client_frame(&mut s);
            s.write_all(&frame(true, 0x8, b"")).unwrap();
            (pong, text)
        });
        let mut ws = WebSocket::connect(
            &addr.to_string(),
            "/devtools/page/X",
            Duration::from_secs(10),
        )
        .unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        assert_eq!(ws.recv_text(deadline).unwrap().as_deref(), Some("hello"));
        assert_eq!(
            ws.recv_text(deadline).unwrap().as_deref(),
            Some(mid.as_str())
        );
        assert_eq!(
            ws.recv_text(deadline).unwrap().as_deref(),
            Some(big.as_str())
        );
        let long = "z".repeat(200);
        ws.send_text(&long).unwrap();
        let err = ws.recv_text(deadline).unwrap_err().to_string();
        assert!(err.contains("closed the connection"), "{err}");
        let (pong, text) = server.join().unwrap();
        assert_eq!(pong, (0xA, b"are you there".to_vec()));
        assert_eq!(text, (0x1, long.into_bytes()));
    }
}
