//! Serve an emulator on the wall clock: on a loopback TCP listener, or on a pseudo-terminal
//! with a symlink path (like socat's `link=`), so that any driver (ours, ROS flir_ptu, ViSP,
//! DynamixelSDK) can be pointed at it. Output is paced at the configured baud rate.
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
//! assert!(TcpServer::bind("0.0.0.0:0", false).is_err());
//! ```

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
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

impl Wire for TcpStream {
    fn read_some(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<Option<usize>> {
        self.set_read_timeout(Some(timeout.max(Duration::from_micros(100))))?;
        match self.read(buf) {
            Ok(0) => Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => Ok(Some(n)),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(e),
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
            Ok(n) => Ok(Some(n)),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                Ok(None)
            }
            // EIO on a pty master: no host has the other end open right now.
            Err(e) if e.raw_os_error() == Some(libc::EIO) => {
                std::thread::sleep(timeout.min(Duration::from_millis(5)));
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }
    fn write_all_bytes(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.write_all(bytes)
    }
}

/// Run `emu` behind a paced line on `wire` until `stop`, the host leaves, or the emulator cuts
/// the link.
fn serve<E: Emulator>(
    wire: &mut dyn Wire,
    emu: E,
    stop: &AtomicBool,
    opts: &ServeOptions,
    stats: &mut ServeStats,
) {
    let epoch = Instant::now();
    let mut line = Line::new(emu, opts.baud);
    line.connected(Duration::ZERO);
    let mut buf = [0u8; 512];
    let mut out = Vec::new();
    while !stop.load(Ordering::Relaxed) {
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

impl TcpServer {
    /// Bind `addr` (e.g. `127.0.0.1:4000`, `127.0.0.1:0` for any free port). Addresses that
    /// are not loopback are refused unless `allow_non_loopback`.
    pub fn bind(addr: &str, allow_non_loopback: bool) -> Result<TcpServer, PtuError> {
        let err = |message: String| PtuError::Server {
            endpoint: addr.to_owned(),
            message,
        };
        let addrs: Vec<SocketAddr> = addr
            .to_socket_addrs()
            .map_err(|e| err(format!("not an address: {e}")))?
            .collect();
        let Some(first) = addrs.first() else {
            return Err(err("resolves to no address".into()));
        };
        if !allow_non_loopback && !addrs.iter().all(|a| a.ip().is_loopback()) {
            return Err(err(format!(
                "{} is not a loopback address; serving beyond this machine must be asked for",
                first.ip()
            )));
        }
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
            match self.listener.accept() {
                Ok((mut stream, _)) => {
                    stats.connections += 1;
                    let _ = stream.set_nonblocking(false);
                    let _ = stream.set_nodelay(true);
                    serve(&mut stream, make(), stop, opts, &mut stats);
                    let _ = stream.shutdown(std::net::Shutdown::Both);
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    std::thread::sleep(opts.poll.min(Duration::from_millis(10)));
                }
                Err(e) => {
                    return Err(PtuError::Server {
                        endpoint: self.addr.to_string(),
                        message: format!("accept failed: {e}"),
                    });
                }
            }
        }
        Ok(stats)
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
        serve(&mut self.master, emu, stop, opts, &mut stats);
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
