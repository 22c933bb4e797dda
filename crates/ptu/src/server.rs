//! Serve an emulator on the wall clock: on a loopback TCP listener, or on a pseudo-terminal
//! with a symlink path (like socat's `link=`), so that any driver (ours, ROS flir_ptu, ViSP,
//! DynamixelSDK) can be pointed at it. Output is paced at the configured baud rate.
//!
//! Two TCP modes: [`TcpServer::run`] gives every connection a fresh emulator (a unit that just
//! powered up); [`TcpServer::run_persistent`] serves one [`SharedUnit`] whose state survives
//! reconnects and can be observed (and its connection dropped, its listener taken down) from
//! another thread through a [`ServerControl`] — what a digital twin and its fault tests need.
//!
//! ```
//! use std::sync::atomic::{AtomicBool, Ordering};
//! use std::sync::Arc;
//! use sightline_ptu::flir::{FlirEmu, FlirModel, Framing};
//! use sightline_ptu::fault::FaultSpec;
//! use sightline_ptu::server::{ServeOptions, TcpServer};
//! let server = TcpServer::bind("127.0.0.1:0", false).unwrap();
//! let addr = server.local_addr();
//! let stop = Arc::new(AtomicBool::new(false));
//! let s = stop.clone();
//! let t = std::thread::spawn(move || {
//!     server.run(
//!         || FlirEmu::with(FlirModel::d46(), Framing::Tcp, &FaultSpec::none()),
//!         &s,
//!         &ServeOptions::default(),
//!     )
//! });
//! let mut head = sightline_ptu::open::open(&format!("tcp://{addr}"), &Default::default())
//!     .unwrap();
//! assert_eq!(head.unit_info().unwrap().protocol, "flir");
//! drop(head);
//! stop.store(true, Ordering::Relaxed);
//! t.join().unwrap().unwrap();
//! // Refused unless asked for: serving beyond this machine.
//! assert!(TcpServer::bind("192.0.2.1:0", false).is_err());
//! ```

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serial2::SerialPort;

use crate::dxl::{DxlBus, DxlModel};
use crate::emu::{Emulator, Line};
use crate::error::PtuError;
use crate::fault::FaultSpec;
use crate::flir::{FlirEmu, FlirModel, Framing};
use crate::open::{Protocol, check_faults, dxl_model, flir_model, head_file_of};

/// How to serve.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeOptions {
    /// Pace the emulator's line at this baud rate (0: no pacing; TCP units answer at network
    /// speed, so 0 is right for them).
    pub baud: u32,
    /// Longest wait between checks of the stop flag.
    pub poll: Duration,
}

impl Default for ServeOptions {
    fn default() -> ServeOptions {
        ServeOptions {
            baud: 0,
            poll: Duration::from_millis(20),
        }
    }
}

/// What a server did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServeStats {
    /// Connections served (TCP) or 1 (pty).
    pub connections: u64,
    /// Bytes received from hosts.
    pub bytes_in: u64,
    /// Bytes sent to hosts.
    pub bytes_out: u64,
}

/// The byte side of a served connection.
trait Wire {
    /// Read with a timeout; `Ok(None)` = timeout, `Err` = the host went away.
    fn read_some(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<Option<usize>>;
    fn write_all_bytes(&mut self, bytes: &[u8]) -> std::io::Result<()>;
}

/// A read's result as [`Wire::read_some`] gives it: `n` bytes, `None` for a timeout (or an
/// interrupted or would-block read), the error otherwise.
fn timeout_is_none(r: std::io::Result<usize>) -> std::io::Result<Option<usize>> {
    match r {
        Ok(n) => Ok(Some(n)),
        Err(e) if crate::transport::timed_out(&e) => Ok(None),
        Err(e) => Err(e),
    }
}

impl Wire for TcpStream {
    fn read_some(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<Option<usize>> {
        self.set_read_timeout(Some(timeout.max(Duration::from_micros(100))))?;
        match self.read(buf) {
            // A TCP read of 0 bytes is the host's FIN.
            Ok(0) => Err(std::io::ErrorKind::UnexpectedEof.into()),
            r => timeout_is_none(r),
        }
    }
    fn write_all_bytes(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.write_all(bytes)
    }
}

impl Wire for SerialPort {
    fn read_some(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<Option<usize>> {
        self.set_read_timeout(timeout)?;
        match self.read(buf) {
            Ok(0) => Ok(None),
            // EIO on a pty master: no host has the other end open right now.
            Err(e) if e.raw_os_error() == Some(libc::EIO) => {
                std::thread::sleep(timeout.min(Duration::from_millis(5)));
                Ok(None)
            }
            r => timeout_is_none(r),
        }
    }
    fn write_all_bytes(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.write_all(bytes)
    }
}

/// Run the unit behind `line` on `wire`, its clock counting from `epoch`, while `go_on` says
/// so and until the host leaves or the emulator cuts the link.
fn serve<E: Emulator>(
    wire: &mut dyn Wire,
    line: &mut Line<E>,
    epoch: Instant,
    go_on: &dyn Fn() -> bool,
    opts: &ServeOptions,
    stats: &mut ServeStats,
) {
    line.connected(epoch.elapsed());
    let mut buf = [0u8; 512];
    let mut out = Vec::new();
    while go_on() {
        let now = epoch.elapsed();
        out.clear();
        line.poll(now, &mut out);
        if !out.is_empty() {
            stats.bytes_out += out.len() as u64;
            if wire.write_all_bytes(&out).is_err() {
                return;
            }
        }
        if line.disconnected() {
            return;
        }
        let wait = match line.next_event() {
            Some(t) if t > now => (t - now).min(opts.poll),
            Some(_) => Duration::ZERO,
            None => opts.poll,
        };
        if wait < Duration::from_millis(1) {
            // Sub-millisecond pacing (1 Mbaud: 10 µs a byte): sleep, then poll again; read
            // timeouts are too coarse for it. Input is picked up at the next pass.
            if !wait.is_zero() {
                std::thread::sleep(wait);
            }
            match wire.read_some(&mut buf, Duration::ZERO) {
                Ok(Some(n)) => {
                    stats.bytes_in += n as u64;
                    line.receive(epoch.elapsed(), &buf[..n]);
                }
                Ok(None) => {}
                Err(_) => return,
            }
            continue;
        }
        match wire.read_some(&mut buf, wait) {
            Ok(Some(n)) => {
                stats.bytes_in += n as u64;
                line.receive(epoch.elapsed(), &buf[..n]);
            }
            Ok(None) => {}
            Err(_) => return,
        }
    }
}

/// What `sightline ptu-emu` serves: a protocol, a model, faults and (Dynamixel) the servo IDs,
/// checked once; [`EmulatorSpec::make`] builds a fresh unit from it (one per TCP connection).
///
/// ```
/// use sightline_ptu::fault::FaultSpec;
/// use sightline_ptu::flir::Framing;
/// use sightline_ptu::open::Protocol;
/// use sightline_ptu::server::EmulatorSpec;
/// let spec = EmulatorSpec::new(Protocol::Flir, Some("e46"), FaultSpec::none(), None, Framing::Tcp)
///     .unwrap();
/// assert_eq!(spec.describe(), "flir E46");
/// let e = EmulatorSpec::new(Protocol::Dynamixel, None, FaultSpec::parse("banner").unwrap(), None,
///     Framing::Serial).unwrap_err();
/// assert_eq!(e.to_string(), "emu:dynamixel: fault Banner(None) is not a Dynamixel fault");
/// ```
#[derive(Debug, Clone)]
pub struct EmulatorSpec {
    unit: Unit,
    faults: FaultSpec,
}

#[derive(Debug, Clone)]
enum Unit {
    Flir(FlirModel, Framing),
    Dynamixel(DxlModel, [u8; 2]),
}

impl EmulatorSpec {
    /// Check `model` (default `d46` / `xm430-w350`), `faults` (those of the other protocol are
    /// refused) and the head file (Dynamixel IDs; default 1 and 2). `framing` is the FLIR
    /// unit's: [`Framing::Tcp`] (banner, replies starting with a line feed) for a network unit,
    /// [`Framing::Serial`] for RS-232. Errors start with `emu:flir` / `emu:dynamixel`, or the
    /// head file's path.
    pub fn new(
        protocol: Protocol,
        model: Option<&str>,
        faults: FaultSpec,
        head_file: Option<&Path>,
        framing: Framing,
    ) -> Result<EmulatorSpec, PtuError> {
        let label = format!("emu:{}", protocol.name());
        check_faults(&label, protocol, &faults)?;
        let unit = match protocol {
            Protocol::Flir => Unit::Flir(flir_model(&label, model)?, framing),
            Protocol::Dynamixel => {
                let head = head_file_of(head_file)?;
                Unit::Dynamixel(dxl_model(&label, model)?, [head.pan.id, head.tilt.id])
            }
        };
        Ok(EmulatorSpec { unit, faults })
    }

    /// A unit that just powered up.
    pub fn make(&self) -> Box<dyn Emulator> {
        match &self.unit {
            Unit::Flir(m, framing) => Box::new(FlirEmu::with(m.clone(), *framing, &self.faults)),
            Unit::Dynamixel(m, ids) => Box::new(DxlBus::with_faults(m.clone(), ids, &self.faults)),
        }
    }

    /// `flir D46`, `dynamixel XM430-W350 ×2 (IDs 1, 2)`.
    pub fn describe(&self) -> String {
        match &self.unit {
            Unit::Flir(m, _) => format!("flir {}", m.name),
            Unit::Dynamixel(m, [a, b]) => format!("dynamixel {} ×2 (IDs {a}, {b})", m.name),
        }
    }
}

/// A loopback (by default) TCP listener serving one emulator per connection.
#[derive(Debug)]
pub struct TcpServer {
    listener: TcpListener,
    addr: SocketAddr,
}

/// The addresses `addr` resolves to, for a server: refused (the reason, one line) when it
/// resolves to nothing or, unless `allow_non_loopback`, to any address beyond loopback. Shared
/// by every server of the rig (the emulators here, the twin's cameras).
///
/// ```
/// use sightline_ptu::server::serving_addresses;
/// assert!(serving_addresses("127.0.0.1:0", false).unwrap()[0].ip().is_loopback());
/// assert!(serving_addresses("192.0.2.1:0", false).unwrap_err().contains("not a loopback"));
/// ```
pub fn serving_addresses(addr: &str, allow_non_loopback: bool) -> Result<Vec<SocketAddr>, String> {
    let addrs: Vec<SocketAddr> = addr
        .to_socket_addrs()
        .map_err(|e| format!("not an address: {e}"))?
        .collect();
    let Some(first) = addrs.first() else {
        return Err("resolves to no address".into());
    };
    if !allow_non_loopback && !addrs.iter().all(|a| a.ip().is_loopback()) {
        return Err(format!(
            "{} is not a loopback address; serving beyond this machine must be asked for",
            first.ip()
        ));
    }
    Ok(addrs)
}

impl TcpServer {
    /// Bind `addr` (e.g. `127.0.0.1:4000`, `127.0.0.1:0` for any free port). Addresses that
    /// are not loopback are refused unless `allow_non_loopback`.
    pub fn bind(addr: &str, allow_non_loopback: bool) -> Result<TcpServer, PtuError> {
        let err = |message: String| PtuError::Server {
            endpoint: addr.to_owned(),
            message,
        };
        let addrs = serving_addresses(addr, allow_non_loopback).map_err(err)?;
        let listener =
            TcpListener::bind(&addrs[..]).map_err(|e| err(format!("cannot listen: {e}")))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| err(format!("cannot listen: {e}")))?;
        let addr = listener
            .local_addr()
            .map_err(|e| err(format!("cannot listen: {e}")))?;
        Ok(TcpServer { listener, addr })
    }

    /// The address bound (with the port chosen when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serve until `stop`: each connection gets a fresh emulator from `make` (a unit that
    /// just powered up), one connection at a time.
    pub fn run<E: Emulator>(
        self,
        mut make: impl FnMut() -> E,
        stop: &AtomicBool,
        opts: &ServeOptions,
    ) -> Result<ServeStats, PtuError> {
        let mut stats = ServeStats::default();
        while !stop.load(Ordering::Relaxed) {
            if let Some(mut stream) = accept_host(&self.listener, self.addr, opts, &mut stats)? {
                let mut line = Line::new(make(), opts.baud);
                let go_on = || !stop.load(Ordering::Relaxed);
                serve(
                    &mut stream,
                    &mut line,
                    Instant::now(),
                    &go_on,
                    opts,
                    &mut stats,
                );
                let _ = stream.shutdown(std::net::Shutdown::Both);
            }
        }
        Ok(stats)
    }
}

impl TcpServer {
    /// Serve **one** unit that persists across connections, as a real unit does: its pose,
    /// modes and fault counters survive a client's reconnect (each host gets the unit's banner
    /// on connect, as the Ethernet interface sends it). One connection at a time; the unit's
    /// clock counts from `unit`'s epoch, also between connections. `control` stops the server,
    /// drops the current connection, or takes the listener down (connections refused) and up
    /// again; when a connection ends the unit is told ([`Emulator::hang_up`]).
    ///
    /// ```
    /// use std::sync::Arc;
    /// use sightline_head::{Head, JointState};
    /// use sightline_ptu::flir::{FlirEmu, FlirModel, Framing};
    /// use sightline_ptu::fault::FaultSpec;
    /// use sightline_ptu::open::open;
    /// use sightline_ptu::server::{ServeOptions, ServerControl, SharedUnit, TcpServer};
    ///
    /// let server = TcpServer::bind("127.0.0.1:0", false).unwrap();
    /// let dev = format!("tcp://{}", server.local_addr());
    /// let unit = SharedUnit::new(FlirEmu::with(FlirModel::d46(), Framing::Tcp, &FaultSpec::none()));
    /// let control = Arc::new(ServerControl::default());
    /// let (u, c) = (unit.clone(), control.clone());
    /// let t = std::thread::spawn(move || server.run_persistent(&u, &c, &ServeOptions::default()));
    ///
    /// let mut head = open(&dev, &Default::default()).unwrap();
    /// head.goto(&[0.1, -0.05], None, true).unwrap();
    /// drop(head); // the client leaves; the unit stays where it is
    /// let mut head = open(&dev, &Default::default()).unwrap();
    /// let mut s = JointState::default();
    /// head.read_state(&mut s).unwrap();
    /// assert!((s.theta[0] - 0.1).abs() < 1e-3 && (s.theta[1] + 0.05).abs() < 1e-3);
    /// // The test side sees the same mechanism (positions of 185.1428 arc-s).
    /// assert!((unit.lock().positions()[0] - 111.0).abs() < 1e-9);
    /// drop(head);
    /// control.stop();
    /// assert_eq!(t.join().unwrap().unwrap().connections, 2);
    /// ```
    pub fn run_persistent<E: Emulator + 'static>(
        self,
        unit: &SharedUnit<E>,
        control: &ServerControl,
        opts: &ServeOptions,
    ) -> Result<ServeStats, PtuError> {
        let mut stats = ServeStats::default();
        let mut listener = Some(self.listener);
        while !control.is_stopped() {
            // Every request made before this instant is acted on by the end of this pass.
            let requests = control.requests.load(Ordering::SeqCst);
            if control.is_down() {
                // Unplugged: close the listener so that connecting is refused.
                listener = None;
                control.listening.store(false, Ordering::SeqCst);
                control.acted.store(requests, Ordering::SeqCst);
                std::thread::sleep(opts.poll.min(Duration::from_millis(10)));
                continue;
            }
            let Some(l) = listener.as_ref() else {
                // Back up: listen on the same address again (std sets SO_REUSEADDR).
                match TcpListener::bind(self.addr).and_then(|l| {
                    l.set_nonblocking(true)?;
                    Ok(l)
                }) {
                    Ok(l) => listener = Some(l),
                    Err(_) => std::thread::sleep(opts.poll.min(Duration::from_millis(10))),
                }
                continue;
            };
            control.listening.store(true, Ordering::SeqCst);
            control.acted.store(requests, Ordering::SeqCst);
            if let Some(mut stream) = accept_host(l, self.addr, opts, &mut stats)? {
                control.connections.fetch_add(1, Ordering::SeqCst);
                // Requests counted here were made before this connection: acted on
                // (a drop applied to an earlier connection), unless the server is being
                // taken down, which the next pass does.
                let requests = control.requests.load(Ordering::SeqCst);
                let generation = control.drops.load(Ordering::SeqCst);
                if !control.is_down() {
                    control.acted.store(requests, Ordering::SeqCst);
                }
                let go_on = || {
                    !control.is_stopped()
                        && !control.is_down()
                        && control.drops.load(Ordering::SeqCst) == generation
                };
                let mut line = Line::new(Locked(unit.inner.clone()), opts.baud);
                control.connected.store(true, Ordering::SeqCst);
                serve(&mut stream, &mut line, unit.epoch, &go_on, opts, &mut stats);
                let _ = stream.shutdown(std::net::Shutdown::Both);
                drop(stream);
                line.hang_up(unit.elapsed());
                control.connected.store(false, Ordering::SeqCst);
            }
        }
        control.listening.store(false, Ordering::SeqCst);
        Ok(stats)
    }
}

/// One poll of a non-blocking `listener` (bound to `endpoint`): a host that connected (counted
/// in `stats`, its stream blocking with `TCP_NODELAY`), or `None` after a short sleep when none
/// is waiting; an accept that fails otherwise ends the server.
fn accept_host(
    listener: &TcpListener,
    endpoint: SocketAddr,
    opts: &ServeOptions,
    stats: &mut ServeStats,
) -> Result<Option<TcpStream>, PtuError> {
    match listener.accept() {
        Ok((stream, _)) => {
            stats.connections += 1;
            let _ = stream.set_nonblocking(false);
            let _ = stream.set_nodelay(true);
            Ok(Some(stream))
        }
        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
            std::thread::sleep(opts.poll.min(Duration::from_millis(10)));
            Ok(None)
        }
        Err(e) => Err(PtuError::Server {
            endpoint: endpoint.to_string(),
            message: format!("accept failed: {e}"),
        }),
    }
}

/// One emulated unit shared between the server that serves it and whoever observes it (a
/// test, a digital twin rendering from its pose): cloning shares the unit. Its clock is the
/// wall clock since [`SharedUnit::epoch`].
#[derive(Debug)]
pub struct SharedUnit<E> {
    inner: Arc<Mutex<E>>,
    epoch: Instant,
}

impl<E> Clone for SharedUnit<E> {
    fn clone(&self) -> Self {
        SharedUnit {
            inner: self.inner.clone(),
            epoch: self.epoch,
        }
    }
}

impl<E: Emulator> SharedUnit<E> {
    /// Share `emu`, its clock starting now.
    pub fn new(emu: E) -> SharedUnit<E> {
        SharedUnit::with_epoch(emu, Instant::now())
    }

    /// Share `emu`, its clock counting from `epoch` (e.g. a twin's start, shared with its
    /// cameras' timestamps).
    pub fn with_epoch(emu: E, epoch: Instant) -> SharedUnit<E> {
        SharedUnit {
            inner: Arc::new(Mutex::new(emu)),
            epoch,
        }
    }

    /// Time zero of the unit's clock.
    pub fn epoch(&self) -> Instant {
        self.epoch
    }

    /// The unit's clock now (time since the epoch).
    pub fn elapsed(&self) -> Duration {
        self.epoch.elapsed()
    }

    /// Lock the unit (held briefly: the server locks it for every byte exchange). A unit whose
    /// previous holder panicked is still handed out: its state is whatever the last complete
    /// call left.
    pub fn lock(&self) -> MutexGuard<'_, E> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The shared unit as an [`Emulator`]: each call locks it.
struct Locked<E>(Arc<Mutex<E>>);

impl<E: Emulator> Locked<E> {
    fn get(&self) -> MutexGuard<'_, E> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl<E: Emulator> Emulator for Locked<E> {
    fn receive(&mut self, now: Duration, bytes: &[u8]) {
        self.get().receive(now, bytes)
    }
    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        self.get().poll(now, out)
    }
    fn next_event(&self) -> Option<Duration> {
        self.get().next_event()
    }
    fn connected(&mut self, now: Duration) {
        self.get().connected(now)
    }
    fn disconnected(&self) -> bool {
        self.get().disconnected()
    }
    fn hang_up(&mut self, now: Duration) {
        self.get().hang_up(now)
    }
}

/// Remote control of [`TcpServer::run_persistent`], shared with the serving thread (fault
/// hooks for tests: a dropped connection, an unplugged unit).
#[derive(Debug, Default)]
pub struct ServerControl {
    stop: AtomicBool,
    down: AtomicBool,
    drops: AtomicU64,
    connected: AtomicBool,
    listening: AtomicBool,
    connections: AtomicU64,
    /// Requests made ([`ServerControl::drop_connection`], [`ServerControl::set_down`]) and
    /// the count the server had acted on at its last pass.
    requests: AtomicU64,
    acted: AtomicU64,
}

impl ServerControl {
    /// Stop serving (the current connection is closed; the call returns at once).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Whether [`ServerControl::stop`] was called.
    pub fn is_stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// Close the current connection (the host sees the link drop; it may connect again).
    /// Takes effect within one poll interval.
    pub fn drop_connection(&self) {
        self.drops.fetch_add(1, Ordering::SeqCst);
        self.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// `true`: close the current connection and refuse new ones (the listener is closed);
    /// `false`: listen again on the same address.
    pub fn set_down(&self, down: bool) {
        self.down.store(down, Ordering::SeqCst);
        self.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// Whether the server has acted on every [`ServerControl::drop_connection`] and
    /// [`ServerControl::set_down`] made so far: the connection they dropped is closed, the
    /// listener is closed (down) or open again (up). A caller that needs the effect in place
    /// waits for this (the server passes every poll interval, 10 ms at most).
    pub fn is_settled(&self) -> bool {
        self.acted.load(Ordering::SeqCst) >= self.requests.load(Ordering::SeqCst)
    }

    /// Whether the server is held down.
    pub fn is_down(&self) -> bool {
        self.down.load(Ordering::SeqCst)
    }

    /// Whether the listener is open (connections are accepted or queued). False before the
    /// server runs, while it is held down, and after it stopped.
    pub fn is_listening(&self) -> bool {
        self.listening.load(Ordering::SeqCst)
    }

    /// Whether a host is connected now.
    pub fn is_connected(&self) -> bool {
        self.connected.load(Ordering::SeqCst)
    }

    /// Connections accepted so far.
    pub fn connections(&self) -> u64 {
        self.connections.load(Ordering::SeqCst)
    }
}

/// A pseudo-terminal whose device side is reachable at a symlink path.
#[derive(Debug)]
pub struct PtyServer {
    master: SerialPort,
    /// Kept open so the master does not see a hang-up while no host has the device open.
    _device: SerialPort,
    device_path: PathBuf,
    link: PathBuf,
}

impl PtyServer {
    /// Make a pty and the symlink `link` → its device. An existing symlink at `link` (a stale
    /// one from an earlier run) is replaced; any other file there is never touched: an error.
    pub fn create(link: impl AsRef<Path>) -> Result<PtyServer, PtuError> {
        let link = link.as_ref().to_path_buf();
        let err = |message: String| PtuError::Server {
            endpoint: link.display().to_string(),
            message,
        };
        let (master, device_path) =
            open_pty().map_err(|e| err(format!("cannot make a pty: {e}")))?;
        let device = crate::transport::open_serial(&device_path, 9600)
            .map_err(|e| err(format!("cannot open {}: {e}", device_path.display())))?;
        match std::fs::symlink_metadata(&link) {
            Ok(m) if m.file_type().is_symlink() => {
                std::fs::remove_file(&link).map_err(|e| err(format!("cannot replace: {e}")))?
            }
            Ok(_) => return Err(err("exists and is not a symlink; not replacing it".into())),
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&device_path, &link)
            .map_err(|e| err(format!("cannot make the symlink: {e}")))?;
        Ok(PtyServer {
            master,
            _device: device,
            device_path,
            link,
        })
    }

    /// The pty device the link points to (`/dev/pts/N`).
    pub fn device_path(&self) -> &Path {
        &self.device_path
    }

    /// The symlink.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// Serve `emu` until `stop` or until the emulator cuts the link (a unit unplugged).
    pub fn run<E: Emulator>(
        mut self,
        emu: E,
        stop: &AtomicBool,
        opts: &ServeOptions,
    ) -> Result<ServeStats, PtuError> {
        let mut stats = ServeStats {
            connections: 1,
            ..ServeStats::default()
        };
        let mut line = Line::new(emu, opts.baud);
        let go_on = || !stop.load(Ordering::Relaxed);
        serve(
            &mut self.master,
            &mut line,
            Instant::now(),
            &go_on,
            opts,
            &mut stats,
        );
        Ok(stats)
    }
}

impl Drop for PtyServer {
    fn drop(&mut self) {
        // Remove our symlink only if it still points at our pty.
        if std::fs::read_link(&self.link).is_ok_and(|t| t == self.device_path) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}

/// A new pty master (raw) and the path of its device side.
fn open_pty() -> std::io::Result<(SerialPort, PathBuf)> {
    use std::os::unix::io::{FromRawFd, OwnedFd};
    // SAFETY: plain libc calls on a descriptor we own; `ptsname_r` writes into our buffer
    // with its length.
    unsafe {
        let fd = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_CLOEXEC);
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        let owned = OwnedFd::from_raw_fd(fd);
        if libc::grantpt(fd) != 0 || libc::unlockpt(fd) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let mut name = [0 as libc::c_char; 128];
        if libc::ptsname_r(fd, name.as_mut_ptr(), name.len()) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let path = std::ffi::CStr::from_ptr(name.as_ptr())
            .to_string_lossy()
            .into_owned();
        let master = SerialPort::from(owned);
        let mut settings = master.get_configuration()?;
        settings.set_raw();
        master.set_configuration(&settings)?;
        Ok((master, PathBuf::from(path)))
    }
}
