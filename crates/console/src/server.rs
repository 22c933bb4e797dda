//! The HTTP/1.1 server: accept loop, routes, the event stream, the MJPEG streams, the renderer.
//!
//! One thread accepts; each connection gets a thread (at most `max_clients`, further ones are
//! answered `503`); one renderer thread draws overlays and encodes JPEGs, and only while an
//! MJPEG client is connected. Every wait is bounded (≤ 250 ms between checks of the stop flag);
//! every write has the configured timeout, so a stalled client costs only its own connection.

use std::io::Write;
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::Ordering;
use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::command::{
    self, Command, RangeRequest, Side, check_keys, describe_set, learn_at, parse_object,
};
use crate::config::{ConsoleConfig, HaltHook, gain_set};
use crate::hub::{COMMAND_QUEUE, ConsoleStats, FramePair, Hub, Publisher, lock};
use crate::wire::{
    MJPEG_BOUNDARY, ReadError, Request, read_request, sse_event, write_mjpeg_part, write_response,
    write_stream_head,
};
use crate::{ApiError, ConsoleError};

/// Largest request head (request line + headers) accepted.
pub const MAX_HEAD: usize = 8 * 1024;
/// Largest request body accepted.
pub const MAX_BODY: usize = 4 * 1024;
/// The longest any server thread waits before re-checking the stop flag.
const TICK: Duration = Duration::from_millis(250);
/// Idle time after which a stream client gets a comment line (detects closed peers).
const KEEPALIVE: Duration = Duration::from_secs(2);
/// Samples written per stream wake-up at most.
const BATCH: usize = 256;

const SERVED: &str = "/, /api/state, /api/stream, /left.mjpg, /right.mjpg, POST /api/halt, \
                      /api/resume, /api/controller, /api/gain, /api/range";

const PAGE_HTML: &str = include_str!("page/index.html");
const PAGE_CSS: &str = include_str!("page/console.css");
const PAGE_JS: &str = include_str!("page/console.js");

/// The page: HTML with the stylesheet and the script inlined (one self-contained document).
fn page() -> String {
    PAGE_HTML
        .replace("/*CONSOLE_CSS*/", PAGE_CSS)
        .replace("/*CONSOLE_JS*/", PAGE_JS)
}

/// A running console. Dropping it stops the server (bounded: every thread checks the stop
/// flag at least every 250 ms and every write times out).
pub struct Console {
    hub: Arc<Hub>,
    addr: SocketAddr,
    accept: Option<JoinHandle<()>>,
    renderer: Option<JoinHandle<()>>,
    conns: Arc<Mutex<Vec<JoinHandle<()>>>>,
}

impl std::fmt::Debug for Console {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Console")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl Console {
    /// Validate `config`, bind its address, start the server and return it with the control
    /// thread's [`Publisher`]. `halt` runs on `POST /api/halt` (see [`HaltHook`]).
    ///
    /// ```
    /// use sightline_console::{Console, ConsoleConfig, ControllerInfo, HaltHook, Sample};
    /// use sightline_control::{DismcParams, LoopLaw};
    /// use sightline_vision::ColorSpec;
    /// use std::sync::{Arc, atomic::AtomicBool};
    ///
    /// let dismc = ControllerInfo { name: "dismc".into(), law: LoopLaw::Dismc(DismcParams::default()) };
    /// let range = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
    /// let mut cfg = ConsoleConfig::new(0.1, 2, vec![dismc], range);
    /// cfg.addr = "127.0.0.1:0".parse().unwrap(); // any free port
    /// let stop = Arc::new(AtomicBool::new(false));
    /// let (console, mut publisher) = Console::start(cfg, HaltHook::flag(stop.clone())).unwrap();
    /// assert!(console.url().starts_with("http://127.0.0.1:"));
    /// publisher.publish(&Sample { k: 0, gain: -0.5, ..Sample::default() });
    /// assert!(!publisher.wants_frames()); // nobody watches: no images are asked for
    /// assert!(publisher.poll().is_none());
    /// assert_eq!(console.stats().samples, 1);
    /// ```
    pub fn start(
        config: ConsoleConfig,
        halt: HaltHook,
    ) -> Result<(Console, Publisher), ConsoleError> {
        config.validate()?;
        let gain_sets = config
            .controllers
            .iter()
            .map(|c| gain_set(&c.law, config.sample_time))
            .collect();
        let listener = TcpListener::bind(config.addr).map_err(|source| ConsoleError::Bind {
            addr: config.addr,
            source,
        })?;
        let addr = listener.local_addr().map_err(|source| ConsoleError::Bind {
            addr: config.addr,
            source,
        })?;
        let (tx, rx) = sync_channel(COMMAND_QUEUE);
        let hub = Arc::new(Hub::new(config, gain_sets, halt, tx, page(), addr));
        // Warm the delay-margin cache for the configured gains (a few ms each), so the first
        // stream events do not wait for it.
        for (i, c) in hub.cfg.controllers.iter().enumerate() {
            hub.delay_margin_s(i, c.law.gain());
        }
        let conns = Arc::new(Mutex::new(Vec::new()));
        let renderer = spawn("console-render", {
            let hub = hub.clone();
            move || {
                crate::os::lower_priority(hub.cfg.limits.nice);
                render_loop(&hub)
            }
        })?;
        let accept = spawn("console-accept", {
            let hub = hub.clone();
            let conns = conns.clone();
            move || accept_loop(listener, &hub, &conns)
        });
        let accept = match accept {
            Ok(a) => a,
            Err(e) => {
                hub.stop.store(true, Ordering::SeqCst);
                hub.frames_cv.notify_all();
                let _ = renderer.join();
                return Err(e);
            }
        };
        let publisher = Publisher::new(hub.clone(), rx);
        Ok((
            Console {
                hub,
                addr,
                accept: Some(accept),
                renderer: Some(renderer),
                conns,
            },
            publisher,
        ))
    }

    /// The address listened on (with the actual port when `:0` was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR/`, the page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Whether the console listens on a loopback address only.
    pub fn is_loopback(&self) -> bool {
        self.addr.ip().is_loopback()
    }

    /// The console's counters.
    pub fn stats(&self) -> ConsoleStats {
        self.hub.stats()
    }
}

impl Drop for Console {
    fn drop(&mut self) {
        self.hub.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop with a connection of our own.
        let mut wake = self.addr;
        if wake.ip().is_unspecified() {
            wake.set_ip(match wake {
                SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
                SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
            });
        }
        let _ = TcpStream::connect_timeout(&wake, Duration::from_secs(1));
        self.hub.ring_cv.notify_all();
        self.hub.frames_cv.notify_all();
        self.hub.jpegs_cv.notify_all();
        if let Some(a) = self.accept.take() {
            let _ = a.join();
        }
        if let Some(r) = self.renderer.take() {
            let _ = r.join();
        }
        let conns = std::mem::take(&mut *lock(&self.conns));
        for c in conns {
            let _ = c.join();
        }
    }
}

fn spawn(
    name: &'static str,
    f: impl FnOnce() + Send + 'static,
) -> Result<JoinHandle<()>, ConsoleError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|source| ConsoleError::Thread { what: name, source })
}

fn accept_loop(listener: TcpListener, hub: &Arc<Hub>, conns: &Arc<Mutex<Vec<JoinHandle<()>>>>) {
    for conn in listener.incoming() {
        if hub.stop.load(Ordering::SeqCst) {
            break;
        }
        let Ok(mut stream) = conn else {
            // E.g. out of file descriptors: back off instead of spinning.
            std::thread::sleep(Duration::from_millis(20));
            continue;
        };
        let timeout = hub.cfg.limits.io_timeout;
        let _ = stream.set_write_timeout(Some(timeout));
        let _ = stream.set_read_timeout(Some(timeout));
        let _ = stream.set_nodelay(true);
        let mut list = lock(conns);
        list.retain(|h| !h.is_finished());
        if list.len() >= hub.cfg.limits.max_clients {
            drop(list);
            hub.counters.rejected.fetch_add(1, Ordering::Relaxed);
            // Read what the client has sent (briefly: this is the accept thread), so that
            // closing does not reset the connection before the 503 is read.
            let short = Some(Duration::from_millis(50));
            let _ = stream.set_write_timeout(short);
            let _ = stream.set_read_timeout(short);
            let mut head = [0u8; MAX_HEAD];
            let _ = std::io::Read::read(&mut stream, &mut head);
            let body = json!({
                "error": format!("too many clients: {} connections are open (the limit)",
                                 hub.cfg.limits.max_clients)
            })
            .to_string();
            let _ = write_response(
                &mut stream,
                (503, "Service Unavailable"),
                "application/json",
                "",
                body.as_bytes(),
            );
            let _ = stream.shutdown(Shutdown::Write);
            let _ = std::io::Read::read(&mut stream, &mut head);
            continue;
        }
        let h = hub.clone();
        let spawned = std::thread::Builder::new()
            .name("console-conn".into())
            .spawn(move || {
                crate::os::lower_priority(h.cfg.limits.nice);
                h.counters.connections.fetch_add(1, Ordering::Relaxed);
                serve(stream, &h);
                h.counters.connections.fetch_sub(1, Ordering::Relaxed);
            });
        if let Ok(j) = spawned {
            list.push(j);
        }
    }
}

/// Answer one connection (one request; `Connection: close`).
fn serve(mut stream: TcpStream, hub: &Hub) {
    let req = match read_request(&mut stream, MAX_HEAD, MAX_BODY) {
        Ok(r) => r,
        Err(ReadError::Closed) => return,
        Err(ReadError::Api(e)) => {
            reply_error(&mut stream, &e);
            linger_close(stream);
            return;
        }
    };
    if let Err(e) = check_host(&req, hub.listen) {
        reply_error(&mut stream, &e);
        linger_close(stream);
        return;
    }
    match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/") | ("GET", "/index.html") => {
            let _ = write_response(
                &mut stream,
                (200, "OK"),
                "text/html; charset=utf-8",
                "Content-Security-Policy: default-src 'self'; style-src 'unsafe-inline'; \
                 script-src 'unsafe-inline'; img-src 'self'; connect-src 'self'\r\n",
                hub.page.as_bytes(),
            );
        }
        ("GET", "/favicon.ico") => {
            let _ = write_response(&mut stream, (204, "No Content"), "image/x-icon", "", b"");
        }
        ("GET", "/api/state") => {
            let body = state_json(hub).to_string();
            reply_json(&mut stream, &body);
        }
        ("GET", "/api/stream") => stream_events(&mut stream, hub, &req),
        ("GET", "/left.mjpg") => stream_mjpeg(&mut stream, hub, Side::Left),
        ("GET", "/right.mjpg") => stream_mjpeg(&mut stream, hub, Side::Right),
        ("POST", path) if path.starts_with("/api/") => match post(hub, &req) {
            Ok(v) => reply_json(&mut stream, &v.to_string()),
            Err(e) => reply_error(&mut stream, &e),
        },
        (method, path) => {
            let allowed = match path {
                "/" | "/api/state" | "/api/stream" | "/left.mjpg" | "/right.mjpg" => Some("GET"),
                "/api/halt" | "/api/resume" | "/api/controller" | "/api/gain" | "/api/range" => {
                    Some("POST")
                }
                _ => None,
            };
            let e = match allowed {
                Some(allowed) => ApiError::MethodNotAllowed {
                    method: method.into(),
                    path: path.into(),
                    allowed,
                },
                None => ApiError::NotFound {
                    path: path.chars().take(100).collect(),
                    served: SERVED,
                },
            };
            reply_error(&mut stream, &e);
        }
    }
    linger_close(stream);
}

/// Close after a response without resetting the connection: stop writing, then read and
/// discard what the client still sends (bounded: 64 KiB or 200 ms), so that a response sent
/// before the request was read in full (e.g. `413`) reaches the client instead of an RST.
fn linger_close(mut stream: TcpStream) {
    let _ = stream.shutdown(Shutdown::Write);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let mut sink = [0u8; 4096];
    let mut total = 0;
    while total < 64 * 1024 {
        match std::io::Read::read(&mut stream, &mut sink) {
            Ok(0) | Err(_) => break,
            Ok(n) => total += n,
        }
    }
}

/// Whether the peer has closed the connection (a non-blocking peek sees end of stream).
/// A streaming response writes only when it has data; this notices a client that left while
/// nothing was sent.
fn peer_closed(stream: &TcpStream) -> bool {
    if stream.set_nonblocking(true).is_err() {
        return true;
    }
    let mut b = [0u8; 1];
    let closed = match stream.peek(&mut b) {
        Ok(0) => true,
        Ok(_) => false, // the client sent more bytes: still there
        Err(e) => e.kind() != std::io::ErrorKind::WouldBlock,
    };
    stream.set_nonblocking(false).is_err() || closed
}

fn reply_json(stream: &mut TcpStream, body: &str) {
    let _ = write_response(stream, (200, "OK"), "application/json", "", body.as_bytes());
}

fn reply_error(stream: &mut TcpStream, e: &ApiError) {
    let extra = match e {
        ApiError::MethodNotAllowed { allowed, .. } => format!("Allow: {allowed}\r\n"),
        _ => String::new(),
    };
    let _ = write_response(
        stream,
        e.status(),
        "application/json",
        &extra,
        e.json().as_bytes(),
    );
}

/// `GET /api/state`: `{"sample": <latest sample or null>, "console": {...}}`.
pub(crate) fn state_json(hub: &Hub) -> Value {
    let latest = lock(&hub.ring).latest();
    let sample = latest.map_or(Value::Null, |(seq, s)| hub.sample_json(seq, &s).to_value());
    let cfg = &hub.cfg;
    let controllers: Vec<Value> = cfg
        .controllers
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let set = hub.gain_sets[i].as_ref();
            json!({
                "name": c.name,
                "law": c.law.describe(),
                "gain_name": c.law.gain_name(),
                "gain": c.law.gain(),
                "stable_gains": set.map(|s| s.intervals.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>()),
                "stable_gains_text": set.map(describe_set),
                "exact": set.is_some_and(|s| s.exact),
                "delay_margin_ms": hub.delay_margin_s(i, c.law.gain()).map(|s| s * 1e3),
            })
        })
        .collect();
    let cameras = {
        let frames = lock(&hub.frames);
        let cam = |side: Side| {
            frames.pair.as_ref().map(|p| {
                let v = &p.views[side.index()];
                json!({
                    "k": p.k,
                    "width": v.image.width(),
                    "height": v.image.height(),
                    "overlay": v.overlay,
                    "age_ms": p.at.elapsed().as_secs_f64() * 1e3,
                })
            })
        };
        json!({ "left": cam(Side::Left), "right": cam(Side::Right) })
    };
    let range = lock(&hub.range).clone();
    json!({
        "sample": sample,
        "console": {
            "title": cfg.title,
            "listen": hub.listen.to_string(),
            "loopback": hub.listen.ip().is_loopback(),
            "sample_time_s": cfg.sample_time,
            "joints": cfg.joints,
            "controllers": controllers,
            "range": range.ranges.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(" "),
            "hue_full": range.hue_full,
            "cameras": cameras,
            "stats": hub.stats(),
            "commands_pending": hub.queued.load(Ordering::SeqCst),
        }
    })
}

/// On a loopback console, the `Host` must name a loopback address (`localhost`, `127.x.y.z`,
/// `[::1]`, with or without a port): a DNS-rebinding page sends its own name. A console the
/// user exposed on another address accepts any host.
fn check_host(req: &Request, listen: SocketAddr) -> Result<(), ApiError> {
    if !listen.ip().is_loopback() {
        return Ok(());
    }
    let host = req.header("host").unwrap_or("");
    let name = if let Some(rest) = host.strip_prefix('[') {
        rest.split(']').next().unwrap_or("")
    } else {
        host.rsplit_once(':').map_or(host, |(n, _)| n)
    };
    let loopback = name.eq_ignore_ascii_case("localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback());
    if loopback {
        Ok(())
    } else {
        Err(ApiError::ForeignHost {
            host: host.chars().take(100).collect(),
            listen: listen.to_string(),
        })
    }
}

/// Check that a POST comes from our own page (or from a non-browser client, which sends no
/// `Origin`), and that a body, if any, is JSON.
fn check_post(endpoint: &'static str, req: &Request) -> Result<(), ApiError> {
    if let Some(origin) = req.header("origin") {
        let host = req.header("host").unwrap_or("");
        let own = !host.is_empty() && origin.eq_ignore_ascii_case(&format!("http://{host}"));
        if !own {
            return Err(ApiError::CrossOrigin {
                path: endpoint.into(),
                origin: origin.chars().take(100).collect(),
                host: host.chars().take(100).collect(),
            });
        }
    }
    if !req.body.iter().all(u8::is_ascii_whitespace) {
        let ct = req.header("content-type").unwrap_or("");
        let mime = ct.split(';').next().unwrap_or("").trim();
        if !mime.eq_ignore_ascii_case("application/json") {
            return Err(ApiError::NotJson {
                endpoint,
                got: ct.chars().take(100).collect(),
            });
        }
    }
    Ok(())
}

/// The controller of the latest sample (0 before the first).
fn running_controller(hub: &Hub) -> usize {
    lock(&hub.ring).latest().map_or(0, |(_, s)| s.controller)
}

fn post(hub: &Hub, req: &Request) -> Result<Value, ApiError> {
    let endpoint: &'static str = match req.path.as_str() {
        "/api/halt" => "/api/halt",
        "/api/resume" => "/api/resume",
        "/api/controller" => "/api/controller",
        "/api/gain" => "/api/gain",
        "/api/range" => "/api/range",
        other => {
            return Err(ApiError::NotFound {
                path: other.chars().take(100).collect(),
                served: SERVED,
            });
        }
    };
    check_post(endpoint, req)?;
    let map = parse_object(endpoint, &req.body)?;
    let cfg = &hub.cfg;
    match endpoint {
        "/api/halt" => {
            check_keys(endpoint, &map, &[])?;
            // The hook first: the head stops through the Ctrl-C path whatever the queue does.
            hub.halt.halt();
            let queued = hub.send(endpoint, Command::Halt);
            Ok(json!({ "halted": true, "queued": queued.is_ok(),
                       "note": queued.err().map(|e| e.to_string()) }))
        }
        "/api/resume" => {
            check_keys(endpoint, &map, &[])?;
            hub.send(endpoint, Command::Resume)?;
            hub.halt.resume();
            Ok(json!({ "resumed": true, "queued": true }))
        }
        "/api/controller" => {
            let cmd = command::controller_command(cfg, &map)?;
            let name = match &cmd {
                Command::SetController { name, .. } => name.clone(),
                _ => String::new(),
            };
            hub.send(endpoint, cmd)?;
            Ok(json!({ "controller": name, "queued": true }))
        }
        "/api/gain" => {
            let cmd = command::gain_command(cfg, &hub.gain_sets, running_controller(hub), &map)?;
            let (index, gain) = match &cmd {
                Command::SetGain { index, gain, .. } => (*index, *gain),
                _ => (0, f64::NAN),
            };
            let margin = hub.delay_margin_s(index, gain);
            hub.send(endpoint, cmd)?;
            Ok(json!({
                "controller": cfg.controllers[index].name,
                "gain": gain,
                "delay_margin_ms": margin.map(|s| s * 1e3),
                "queued": true,
            }))
        }
        _ => {
            let (spec, extra) = match command::range_request(cfg, &map)? {
                RangeRequest::Ranges(spec) => (spec, json!({})),
                RangeRequest::Click { side, x, y } => {
                    let pair = frame_for_pick(hub, side)?;
                    let view = &pair.views[side.index()];
                    let r = learn_at(&view.image, side, x, y, cfg.limits.pick_radius, &cfg.learn)?;
                    let spec = sightline_vision::ColorSpec {
                        ranges: vec![r],
                        hue_full: cfg.range.hue_full,
                    };
                    (
                        spec,
                        json!({ "side": side.as_str(), "x": x, "y": y, "frame_k": pair.k }),
                    )
                }
            };
            let text = spec
                .ranges
                .iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()
                .join(" ");
            hub.send(endpoint, Command::SetRange(spec.clone()))?;
            *lock(&hub.range) = spec;
            let mut v = json!({ "range": text, "queued": true });
            if let (Value::Object(m), Value::Object(e)) = (&mut v, extra) {
                m.extend(e);
            }
            Ok(v)
        }
    }
}

/// The latest pair if it is recent (≤ 1 s old), else wait (bounded by `pick_wait`) for the
/// loop to publish one: the wait makes [`Publisher::wants_frames`] true.
fn frame_for_pick(hub: &Hub, side: Side) -> Result<Arc<FramePair>, ApiError> {
    let fresh = |p: &Option<Arc<FramePair>>| {
        p.as_ref()
            .filter(|p| p.at.elapsed() <= Duration::from_secs(1))
            .cloned()
    };
    let mut frames = lock(&hub.frames);
    if let Some(p) = fresh(&frames.pair) {
        return Ok(p);
    }
    let wait = hub.cfg.limits.pick_wait;
    let start = Instant::now();
    hub.pick_waiters.fetch_add(1, Ordering::SeqCst);
    hub.frames_cv.notify_all(); // let the renderer ask the loop for a pair
    let result = loop {
        if let Some(p) = fresh(&frames.pair) {
            break Ok(p);
        }
        let left = wait.saturating_sub(start.elapsed());
        if left.is_zero() || hub.stop.load(Ordering::SeqCst) {
            break Err(ApiError::NoFrame {
                side: side.as_str(),
                waited_ms: wait.as_millis() as u64,
            });
        }
        frames = hub
            .frames_cv
            .wait_timeout(frames, left.min(TICK))
            .map(|(g, _)| g)
            .unwrap_or_else(|e| e.into_inner().0);
    };
    hub.pick_waiters.fetch_sub(1, Ordering::SeqCst);
    result
}

/// `GET /api/stream`: one event per sample, from the latest (or after `Last-Event-ID`).
fn stream_events(stream: &mut TcpStream, hub: &Hub, req: &Request) {
    if write_stream_head(stream, "text/event-stream").is_err()
        || stream.write_all(b"retry: 1000\n\n").is_err()
    {
        return;
    }
    let resume_after = req
        .header("last-event-id")
        .and_then(|v| v.parse::<u64>().ok());
    hub.stream_clients.fetch_add(1, Ordering::SeqCst);
    let mut cursor = {
        let ring = lock(&hub.ring);
        match resume_after {
            Some(id) => id.saturating_add(1),
            None => ring.next.saturating_sub(1).max(ring.oldest()),
        }
    };
    let mut batch = Vec::with_capacity(BATCH);
    let mut out = Vec::with_capacity(16 * 1024);
    let mut idle = Instant::now();
    'stream: while !hub.stop.load(Ordering::SeqCst) {
        let mut gap = 0;
        {
            let mut ring = lock(&hub.ring);
            while ring.next <= cursor {
                if hub.stop.load(Ordering::SeqCst) {
                    break 'stream;
                }
                if idle.elapsed() >= KEEPALIVE {
                    break;
                }
                let (g, waited) = hub
                    .ring_cv
                    .wait_timeout(ring, TICK)
                    .unwrap_or_else(|e| e.into_inner());
                ring = g;
                if waited.timed_out() {
                    drop(ring);
                    if peer_closed(stream) {
                        break 'stream;
                    }
                    ring = lock(&hub.ring);
                }
            }
            if cursor < ring.oldest() {
                gap = ring.oldest() - cursor;
                cursor = ring.oldest();
            }
            batch.clear();
            while cursor < ring.next && batch.len() < BATCH {
                if let Some(s) = ring.get(cursor) {
                    batch.push((cursor, *s));
                }
                cursor += 1;
            }
        }
        out.clear();
        if gap > 0 {
            hub.counters.stream_gaps.fetch_add(1, Ordering::Relaxed);
            sse_event(
                &mut out,
                None,
                Some("gap"),
                &json!({ "missed": gap }).to_string(),
            );
        }
        for (seq, s) in &batch {
            let data = serde_json::to_string(&hub.sample_json(*seq, s)).unwrap_or_default();
            sse_event(&mut out, Some(*seq), None, &data);
        }
        if out.is_empty() {
            out.extend_from_slice(b": keep-alive\n\n");
        }
        if stream.write_all(&out).and_then(|_| stream.flush()).is_err() {
            break;
        }
        idle = Instant::now();
    }
    hub.stream_clients.fetch_sub(1, Ordering::SeqCst);
}

/// `GET /left.mjpg` / `/right.mjpg`: every JPEG the renderer makes, newest first; a slow
/// client skips JPEGs (counted as dropped), never delays anyone else.
fn stream_mjpeg(stream: &mut TcpStream, hub: &Hub, side: Side) {
    let ct = format!("multipart/x-mixed-replace; boundary={MJPEG_BOUNDARY}");
    if write_stream_head(stream, &ct).is_err() {
        return;
    }
    hub.mjpeg_clients.fetch_add(1, Ordering::SeqCst);
    hub.frames_cv.notify_all(); // the renderer starts asking for images
    let mut last = 0u64;
    'stream: while !hub.stop.load(Ordering::SeqCst) {
        let (seq, jpeg) = {
            let mut j = lock(&hub.jpegs);
            loop {
                if hub.stop.load(Ordering::SeqCst) {
                    break 'stream;
                }
                if j.seq > last
                    && let Some(b) = j.jpeg[side.index()].clone()
                {
                    break (j.seq, b);
                }
                let (g, waited) = hub
                    .jpegs_cv
                    .wait_timeout(j, TICK)
                    .unwrap_or_else(|e| e.into_inner());
                j = g;
                if waited.timed_out() {
                    // Idle: notice a client that has left (outside the lock).
                    drop(j);
                    if peer_closed(stream) {
                        break 'stream;
                    }
                    j = lock(&hub.jpegs);
                }
            }
        };
        if last > 0 && seq > last + 1 {
            hub.counters
                .frames_dropped
                .fetch_add(seq - last - 1, Ordering::Relaxed);
        }
        last = seq;
        if write_mjpeg_part(stream, &jpeg).is_err() {
            break;
        }
        hub.counters.frames_sent.fetch_add(1, Ordering::Relaxed);
    }
    hub.mjpeg_clients.fetch_sub(1, Ordering::SeqCst);
}

/// Ask for images only while someone watches, at most `max_fps` pairs per second; draw and
/// encode each pair off the control thread.
fn render_loop(hub: &Hub) {
    let period = Duration::from_secs_f64(1.0 / hub.cfg.limits.max_fps);
    let quality = hub.cfg.limits.jpeg_quality;
    let mut last_seq = 0u64;
    let mut next_due = Instant::now();
    while !hub.stop.load(Ordering::SeqCst) {
        let watching = hub.mjpeg_clients.load(Ordering::SeqCst) > 0;
        let want = watching || hub.pick_waiters.load(Ordering::SeqCst) > 0;
        let now = Instant::now();
        let ready = now >= next_due;
        hub.frame_wanted.store(want && ready, Ordering::Relaxed);
        let (pair, retired) = {
            let mut f = lock(&hub.frames);
            if f.seq == last_seq {
                let wait = if want && !ready {
                    (next_due - now).min(TICK)
                } else {
                    TICK
                };
                f = hub
                    .frames_cv
                    .wait_timeout(f, wait)
                    .map(|(g, _)| g)
                    .unwrap_or_else(|e| e.into_inner().0);
            }
            let retired = f.retired.take();
            let pair = if f.seq != last_seq {
                last_seq = f.seq;
                f.pair.clone()
            } else {
                None
            };
            (pair, retired)
        };
        drop(retired);
        let Some(pair) = pair else { continue };
        if hub.mjpeg_clients.load(Ordering::SeqCst) == 0 {
            continue;
        }
        let started = Instant::now();
        let l = pair.views[0].to_jpeg(quality);
        let r = pair.views[1].to_jpeg(quality);
        if let (Ok(l), Ok(r)) = (l, r) {
            let mut j = lock(&hub.jpegs);
            j.seq += 1;
            j.jpeg = [Some(l.into()), Some(r.into())];
            drop(j);
            hub.counters.frames_rendered.fetch_add(1, Ordering::Relaxed);
            hub.jpegs_cv.notify_all();
        }
        next_due = started + period;
    }
    hub.frame_wanted.store(false, Ordering::Relaxed);
}
