//! An MJPEG HTTP server on std TCP: frames published on a path are served to every client as
//! `multipart/x-mixed-replace`, as mjpg-streamer serves them, plus fixed files (a rig's
//! `/calib.yml`).
//!
//! - **Loopback by default**: [`DEFAULT_ADDR`] is `127.0.0.1:8080`; any other address is the
//!   caller's explicit choice.
//! - **A slow client never blocks the producer**: [`MjpegPublisher::publish_jpeg`] only swaps
//!   the newest frame into a slot (a mutex held for a pointer swap) and wakes the clients. Each
//!   client has its own thread that sends the newest frame when it is ready for one; frames
//!   published meanwhile are skipped *for that client* and counted
//!   ([`StreamStats::dropped`]).
//! - Every part carries `Content-Type: image/jpeg`, `Content-Length`, `X-Timestamp` (the
//!   capture instant, seconds since the server started, microseconds, as mjpg-streamer's
//!   `%d.%06d`) and `X-Sequence` (the publisher's frame number, from 0).
//!
//! ```
//! use std::time::Instant;
//! use sightline_live::{Camera, MjpegCamera, MjpegServer, SourceUri};
//!
//! let server = MjpegServer::bind("127.0.0.1:0").unwrap();
//! let left = server.stream("/left.mjpg");
//! left.publish_image(&image::RgbImage::new(64, 48), 90, Instant::now()).unwrap();
//! let uri = format!("http://{}/left.mjpg", server.local_addr());
//! let SourceUri::Http(spec) = SourceUri::parse(&uri).unwrap() else { unreachable!() };
//! let mut cam = MjpegCamera::open(&spec).unwrap();
//! let frame = cam.next_frame().unwrap().unwrap(); // the newest frame, sent on connect
//! assert_eq!((frame.seq, frame.image.dimensions()), (0, (64, 48)));
//! ```

use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;
use serde::Serialize;

use crate::error::{LiveError, Result};

/// The default address: loopback only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";

/// The boundary the server uses.
pub const BOUNDARY: &str = "sightlineframe";

/// Clients served at once; more get `503 Service Unavailable`.
pub const MAX_CLIENTS: usize = 32;

/// A write to a client that takes longer than this ends that client's connection.
const WRITE_TIMEOUT: Duration = Duration::from_secs(5);

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A client thread that panicked cannot leave the slot inconsistent (it only reads it).
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A published frame.
#[derive(Debug)]
struct Published {
    jpeg: Arc<[u8]>,
    /// Seconds since the server's epoch.
    stamp_s: f64,
    seq: u64,
}

#[derive(Debug, Default)]
struct Slot {
    frame: Option<Arc<Published>>,
    /// Frames published so far (the next sequence number).
    published: u64,
}

/// Counters of one stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct StreamStats {
    /// Frames published.
    pub published: u64,
    /// Parts written to clients (all clients).
    pub sent: u64,
    /// Frames a client never got because a newer one was published before it was ready
    /// (all clients).
    pub dropped: u64,
    /// Clients connected now.
    pub clients: u64,
    /// Clients connected so far.
    pub connections: u64,
}

#[derive(Debug, Default)]
struct Channel {
    slot: Mutex<Slot>,
    cv: Condvar,
    sent: AtomicU64,
    dropped: AtomicU64,
    clients: AtomicU64,
    connections: AtomicU64,
}

#[derive(Debug)]
enum Route {
    Stream(Arc<Channel>),
    File {
        content_type: String,
        body: Arc<[u8]>,
    },
}

#[derive(Debug)]
struct Shared {
    routes: Mutex<HashMap<String, Route>>,
    /// Open client sockets (clones), to shut them down on [`MjpegServer::drop_clients`].
    sockets: Mutex<HashMap<u64, TcpStream>>,
    next_client: AtomicU64,
    /// Incremented by [`MjpegServer::drop_clients`]: streams started before end.
    drop_gen: AtomicU64,
    stop: AtomicBool,
    epoch: Instant,
}

impl Shared {
    fn wake_all(&self) {
        for r in lock(&self.routes).values() {
            if let Route::Stream(c) = r {
                let _guard = lock(&c.slot);
                c.cv.notify_all();
            }
        }
    }
}

/// The MJPEG server (see the [module docs](self)). Dropping it stops accepting and closes
/// every connection.
pub struct MjpegServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
    accept: Option<JoinHandle<()>>,
}

impl MjpegServer {
    /// Bind `addr` (e.g. [`DEFAULT_ADDR`], or `127.0.0.1:0` for any free port) and start
    /// accepting.
    pub fn bind(addr: impl ToSocketAddrs + std::fmt::Debug) -> Result<Self> {
        let shown = format!("{addr:?}").trim_matches('"').to_owned();
        let err = |source| LiveError::Server {
            addr: shown.clone(),
            source,
        };
        let listener = TcpListener::bind(&addr).map_err(err)?;
        let local = listener.local_addr().map_err(err)?;
        let shared = Arc::new(Shared {
            routes: Mutex::new(HashMap::new()),
            sockets: Mutex::new(HashMap::new()),
            next_client: AtomicU64::new(0),
            drop_gen: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            epoch: Instant::now(),
        });
        let sh = shared.clone();
        let accept = std::thread::Builder::new()
            .name(format!("mjpeg-accept {local}"))
            .spawn(move || accept_loop(listener, sh))
            .map_err(err)?;
        Ok(Self {
            shared,
            addr: local,
            accept: Some(accept),
        })
    }

    /// The bound address (with the actual port when bound to port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The instant `X-Timestamp` counts from.
    pub fn epoch(&self) -> Instant {
        self.shared.epoch
    }

    /// The publisher of the stream on `path` (created on first use; `path` starts with `/`).
    pub fn stream(&self, path: &str) -> MjpegPublisher {
        let mut routes = lock(&self.shared.routes);
        let channel = match routes.get(path) {
            Some(Route::Stream(c)) => c.clone(),
            _ => {
                let c = Arc::new(Channel::default());
                routes.insert(path.to_owned(), Route::Stream(c.clone()));
                c
            }
        };
        MjpegPublisher {
            channel,
            epoch: self.shared.epoch,
            path: path.to_owned(),
        }
    }

    /// Serve fixed bytes on `path` (e.g. `/calib.yml`, `text/yaml`).
    pub fn add_file(&self, path: &str, content_type: &str, body: impl Into<Arc<[u8]>>) {
        lock(&self.shared.routes).insert(
            path.to_owned(),
            Route::File {
                content_type: content_type.to_owned(),
                body: body.into(),
            },
        );
    }

    /// Close every open client connection now (the clients see the stream drop; new
    /// connections are still accepted). The digital twin's "camera unplugged" and the
    /// reconnection tests use it.
    pub fn drop_clients(&self) {
        self.shared.drop_gen.fetch_add(1, Ordering::SeqCst);
        for (_, s) in lock(&self.shared.sockets).drain() {
            let _ = s.shutdown(Shutdown::Both);
        }
        self.shared.wake_all();
    }

    /// Connections open now.
    pub fn clients(&self) -> usize {
        lock(&self.shared.sockets).len()
    }
}

impl Drop for MjpegServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.drop_clients();
        // Wake the blocking accept with a connection of our own.
        let wake = if self.addr.ip().is_unspecified() {
            SocketAddr::new(std::net::Ipv4Addr::LOCALHOST.into(), self.addr.port())
        } else {
            self.addr
        };
        let _ = TcpStream::connect_timeout(&wake, Duration::from_millis(200));
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
    }
}

/// Publishes frames on one path of an [`MjpegServer`]: a cheap, cloneable, thread-safe handle
/// (the sending end of a newest-value channel; it never blocks on clients).
#[derive(Debug, Clone)]
pub struct MjpegPublisher {
    channel: Arc<Channel>,
    epoch: Instant,
    path: String,
}

impl MjpegPublisher {
    /// Publish an encoded JPEG captured at `captured`; returns its sequence number.
    pub fn publish_jpeg(&self, jpeg: impl Into<Arc<[u8]>>, captured: Instant) -> u64 {
        let stamp_s = captured.saturating_duration_since(self.epoch).as_secs_f64();
        let mut slot = lock(&self.channel.slot);
        let seq = slot.published;
        slot.published += 1;
        slot.frame = Some(Arc::new(Published {
            jpeg: jpeg.into(),
            stamp_s,
            seq,
        }));
        drop(slot);
        self.channel.cv.notify_all();
        seq
    }

    /// Encode `image` as JPEG (`quality` 1..=100, through the `image` crate) and publish it.
    pub fn publish_image(&self, image: &RgbImage, quality: u8, captured: Instant) -> Result<u64> {
        let jpeg = encode_jpeg(image, quality).map_err(|message| LiveError::Encode {
            what: self.path.clone(),
            message,
        })?;
        Ok(self.publish_jpeg(jpeg, captured))
    }

    /// Counters of this stream.
    pub fn stats(&self) -> StreamStats {
        let c = &self.channel;
        StreamStats {
            published: lock(&c.slot).published,
            sent: c.sent.load(Ordering::Relaxed),
            dropped: c.dropped.load(Ordering::Relaxed),
            clients: c.clients.load(Ordering::Relaxed),
            connections: c.connections.load(Ordering::Relaxed),
        }
    }

    /// Run `produce(n, due)` at `fps` on a thread of its own (frame `n` is due at
    /// `start + n/fps`; `due` is its capture instant) and publish what it returns, until it
    /// returns `None` or the handle is stopped/dropped. A late producer skips no frame numbers;
    /// it just publishes late.
    pub fn spawn_producer<F>(&self, fps: f64, quality: u8, mut produce: F) -> Producer
    where
        F: FnMut(u64, Instant) -> Option<RgbImage> + Send + 'static,
    {
        let me = self.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let st = stop.clone();
        let period = Duration::from_secs_f64(1.0 / fps.max(1e-3));
        let handle = std::thread::spawn(move || {
            let start = Instant::now();
            let mut n: u64 = 0;
            let mut errors = 0u64;
            while !st.load(Ordering::Relaxed) {
                let Some(due) = u32::try_from(n).ok().map(|k| start + period * k) else {
                    break;
                };
                let now = Instant::now();
                if due > now {
                    std::thread::sleep(due - now);
                }
                let Some(img) = produce(n, due) else { break };
                if me.publish_image(&img, quality, due).is_err() {
                    errors += 1;
                }
                n += 1;
            }
            errors
        });
        Producer {
            stop,
            handle: Some(handle),
        }
    }
}

/// A running [`MjpegPublisher::spawn_producer`] thread; dropping it stops the thread.
pub struct Producer {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<u64>>,
}

impl Producer {
    /// Stop and wait for the thread; returns how many frames failed to encode.
    pub fn stop(mut self) -> u64 {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.take().and_then(|h| h.join().ok()).unwrap_or(0)
    }
}

impl Drop for Producer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Encode RGB as a baseline JPEG through the `image` crate.
pub fn encode_jpeg(image: &RgbImage, quality: u8) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
        .encode_image(image)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

fn accept_loop(listener: TcpListener, shared: Arc<Shared>) {
    for conn in listener.incoming() {
        if shared.stop.load(Ordering::SeqCst) {
            break;
        }
        let Ok(stream) = conn else { continue };
        let sh = shared.clone();
        // One thread per client: a blocked write stalls only that client.
        let _ = std::thread::Builder::new()
            .name("mjpeg-client".into())
            .spawn(move || serve_client(stream, sh));
    }
}

/// Read the request head (bounded); returns the method and the path (query stripped).
fn read_request(stream: &mut TcpStream) -> Option<(String, String)> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 1024];
    while !buf.windows(4).any(|w| w == b"\r\n\r\n") && !buf.windows(2).any(|w| w == b"\n\n") {
        if buf.len() > 16 << 10 {
            return None;
        }
        let n = stream.read(&mut chunk).ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    }
    let text = String::from_utf8_lossy(&buf);
    let line = text.lines().next()?;
    let mut it = line.split_whitespace();
    let method = it.next()?.to_owned();
    let target = it.next()?;
    let path = target.split('?').next().unwrap_or(target).to_owned();
    Some((method, path))
}

fn respond(stream: &mut TcpStream, status: &str, content_type: &str, body: &[u8]) {
    let head = format!(
        "HTTP/1.0 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(body);
}

fn serve_client(mut stream: TcpStream, shared: Arc<Shared>) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let _ = stream.set_nodelay(true);
    let id = shared.next_client.fetch_add(1, Ordering::Relaxed);
    {
        let mut sockets = lock(&shared.sockets);
        if sockets.len() >= MAX_CLIENTS {
            drop(sockets);
            respond(
                &mut stream,
                "503 Service Unavailable",
                "text/plain",
                b"too many clients\n",
            );
            return;
        }
        if let Ok(clone) = stream.try_clone() {
            sockets.insert(id, clone);
        }
    }
    serve_request(&mut stream, &shared);
    lock(&shared.sockets).remove(&id);
    let _ = stream.shutdown(Shutdown::Both);
}

fn serve_request(stream: &mut TcpStream, shared: &Shared) {
    let Some((method, path)) = read_request(stream) else {
        return;
    };
    if method != "GET" {
        respond(
            stream,
            "405 Method Not Allowed",
            "text/plain",
            b"only GET is served\n",
        );
        return;
    }
    let route = match lock(&shared.routes).get(&path) {
        Some(Route::Stream(c)) => Some(Ok(c.clone())),
        Some(Route::File { content_type, body }) => Some(Err((content_type.clone(), body.clone()))),
        None => None,
    };
    match route {
        Some(Ok(channel)) => stream_to(stream, &channel, shared),
        Some(Err((ct, body))) => respond(stream, "200 OK", &ct, &body),
        None => {
            let mut paths: Vec<String> = lock(&shared.routes).keys().cloned().collect();
            paths.sort();
            let body = format!("no such path `{path}`; served: {}\n", paths.join(", "));
            respond(stream, "404 Not Found", "text/plain", body.as_bytes());
        }
    }
}

fn stream_to(stream: &mut TcpStream, channel: &Channel, shared: &Shared) {
    channel.clients.fetch_add(1, Ordering::Relaxed);
    channel.connections.fetch_add(1, Ordering::Relaxed);
    let head = format!(
        "HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary={BOUNDARY}\r\nCache-Control: no-cache, no-store, must-revalidate\r\nPragma: no-cache\r\nConnection: close\r\n\r\n"
    );
    let mut last: Option<u64> = None;
    let generation = shared.drop_gen.load(Ordering::SeqCst);
    if stream.write_all(head.as_bytes()).is_ok() {
        loop {
            let frame = {
                let mut slot = lock(&channel.slot);
                loop {
                    if shared.stop.load(Ordering::SeqCst)
                        || shared.drop_gen.load(Ordering::SeqCst) != generation
                    {
                        break None;
                    }
                    match &slot.frame {
                        Some(f) if last.is_none_or(|l| f.seq > l) => break Some(f.clone()),
                        _ => {}
                    }
                    // Bounded wait: re-check the stop flag and a dropped socket.
                    slot = channel
                        .cv
                        .wait_timeout(slot, Duration::from_millis(250))
                        .map(|(g, _)| g)
                        .unwrap_or_else(|e| e.into_inner().0);
                }
            };
            let Some(frame) = frame else { break };
            if let Some(l) = last {
                channel
                    .dropped
                    .fetch_add(frame.seq - l - 1, Ordering::Relaxed);
            }
            last = Some(frame.seq);
            let part = format!(
                "--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\nX-Timestamp: {:.6}\r\nX-Sequence: {}\r\n\r\n",
                frame.jpeg.len(),
                frame.stamp_s,
                frame.seq
            );
            let ok = stream.write_all(part.as_bytes()).is_ok()
                && stream.write_all(&frame.jpeg).is_ok()
                && stream.write_all(b"\r\n").is_ok();
            if !ok {
                break;
            }
            channel.sent.fetch_add(1, Ordering::Relaxed);
        }
    }
    channel.clients.fetch_sub(1, Ordering::Relaxed);
}
