//! Byte transports with read deadlines: a serial port, a TCP socket, and an in-memory duplex
//! to an [`Emulator`] on a virtual clock.
//!
//! Drivers need only four things from a link: write bytes, read what has arrived within a
//! timeout, throw away stale input, and tell the time on the link's own clock (the wall clock
//! for real links, the virtual clock for [`MemLink`], so that tests never sleep).

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serial2::SerialPort;
use sightline_head::TimeBase;

use crate::emu::{Emulator, byte_time};
use crate::error::TransportError;

/// A byte link to a unit.
pub trait Transport: Send {
    /// Write all of `bytes`.
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError>;

    /// Read what is available into `buf`, waiting at most `timeout` for the first byte.
    /// `Ok(0)` means the timeout passed with nothing to read; a closed link is an error.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError>;

    /// Throw away everything received and not yet read.
    fn discard_input(&mut self) -> Result<(), TransportError>;

    /// Time on the link's clock (since the link was opened).
    fn now(&self) -> Duration;

    /// The time axis of [`Transport::now`], for the head's [`TimeBase`].
    fn time_base(&self) -> TimeBase;

    /// Time per byte on the wire (0 where it is negligible, e.g. TCP): used to date when a
    /// unit received a query inside a batch.
    fn byte_time(&self) -> Duration {
        Duration::ZERO
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        (**self).write_all(bytes)
    }
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        (**self).read(buf, timeout)
    }
    fn discard_input(&mut self) -> Result<(), TransportError> {
        (**self).discard_input()
    }
    fn now(&self) -> Duration {
        (**self).now()
    }
    fn time_base(&self) -> TimeBase {
        (**self).time_base()
    }
    fn byte_time(&self) -> Duration {
        (**self).byte_time()
    }
}

fn io(what: &'static str) -> impl FnOnce(std::io::Error) -> TransportError {
    move |source| TransportError::Io { what, source }
}

/// Open `path` as a raw 8N1 serial port at `baud`, no flow control.
pub fn open_serial(path: impl AsRef<Path>, baud: u32) -> std::io::Result<SerialPort> {
    SerialPort::open(path, |mut s: serial2::Settings| {
        s.set_raw();
        s.set_baud_rate(baud)?;
        s.set_char_size(serial2::CharSize::Bits8);
        s.set_stop_bits(serial2::StopBits::One);
        s.set_parity(serial2::Parity::None);
        s.set_flow_control(serial2::FlowControl::None);
        Ok(s)
    })
}

/// A serial port (RS-232 adapter, or one end of a pty pair in tests), on the wall clock.
#[derive(Debug)]
pub struct SerialTransport {
    port: SerialPort,
    epoch: Instant,
    byte_time: Duration,
}

impl SerialTransport {
    /// Open `path` at `baud`, 8N1 (the FLIR default is 9600).
    pub fn open(path: impl AsRef<Path>, baud: u32) -> std::io::Result<SerialTransport> {
        Ok(SerialTransport::new(open_serial(path, baud)?, baud))
    }

    /// Wrap an open port running at `baud` (e.g. from [`SerialPort::pair`]).
    pub fn new(port: SerialPort, baud: u32) -> SerialTransport {
        SerialTransport {
            port,
            epoch: Instant::now(),
            byte_time: byte_time(baud),
        }
    }
}

/// Whether a read error only means "nothing yet": the read timed out, would block, or was
/// interrupted by a signal (every reader here then tries again or reports a timeout).
pub(crate) fn timed_out(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::TimedOut
            | std::io::ErrorKind::WouldBlock
            | std::io::ErrorKind::Interrupted
    )
}

/// One read from `r`, its timeout already set: the bytes read, 0 when none came in time
/// ([`timed_out`]), [`TransportError::Closed`] with `eof` at end of file.
fn read_within(r: &mut impl Read, buf: &mut [u8], eof: &str) -> Result<usize, TransportError> {
    match r.read(buf) {
        Ok(0) => Err(TransportError::Closed(eof.into())),
        Ok(n) => Ok(n),
        Err(e) if timed_out(&e) => Ok(0),
        Err(e) => Err(TransportError::Io {
            what: "read",
            source: e,
        }),
    }
}

impl Transport for SerialTransport {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.port.write_all(bytes).map_err(io("write"))
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        self.port
            .set_read_timeout(timeout.max(Duration::from_millis(1)))
            .map_err(io("set read timeout"))?;
        read_within(&mut self.port, buf, "end of file on the serial port")
    }

    fn discard_input(&mut self) -> Result<(), TransportError> {
        self.port
            .discard_input_buffer()
            .map_err(io("discard input"))
    }

    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }

    fn time_base(&self) -> TimeBase {
        TimeBase::Wall { epoch: self.epoch }
    }

    fn byte_time(&self) -> Duration {
        self.byte_time
    }
}

/// A TCP connection (FLIR E-series, D48E, PTU-5 on port 4000), with `TCP_NODELAY` so that
/// small commands are not held back by Nagle's algorithm.
#[derive(Debug)]
pub struct TcpTransport {
    stream: TcpStream,
    epoch: Instant,
}

impl TcpTransport {
    /// Connect to `addr` (`host:port`), waiting at most `timeout`.
    pub fn connect(addr: &str, timeout: Duration) -> std::io::Result<TcpTransport> {
        use std::net::ToSocketAddrs;
        let mut last = None;
        for a in addr.to_socket_addrs()? {
            match TcpStream::connect_timeout(&a, timeout) {
                Ok(s) => return TcpTransport::new(s),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, "no address to connect to")
        }))
    }

    /// Wrap a connected stream (sets `TCP_NODELAY`).
    pub fn new(stream: TcpStream) -> std::io::Result<TcpTransport> {
        stream.set_nodelay(true)?;
        Ok(TcpTransport {
            stream,
            epoch: Instant::now(),
        })
    }
}

impl Transport for TcpTransport {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.stream.write_all(bytes).map_err(io("write"))
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        self.stream
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))))
            .map_err(io("set read timeout"))?;
        read_within(&mut self.stream, buf, "the unit closed the connection")
    }

    fn discard_input(&mut self) -> Result<(), TransportError> {
        self.stream
            .set_nonblocking(true)
            .map_err(io("discard input"))?;
        let mut buf = [0u8; 256];
        // Bounded: a unit cannot outpace 1 MiB of discarding.
        let mut result = Ok(());
        for _ in 0..4096 {
            match self.stream.read(&mut buf) {
                Ok(0) => {
                    result = Err(TransportError::Closed(
                        "the unit closed the connection".into(),
                    ));
                    break;
                }
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(e) => {
                    result = Err(TransportError::Io {
                        what: "discard input",
                        source: e,
                    });
                    break;
                }
            }
        }
        self.stream
            .set_nonblocking(false)
            .map_err(io("discard input"))?;
        result
    }

    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }

    fn time_base(&self) -> TimeBase {
        TimeBase::Wall { epoch: self.epoch }
    }
}

/// The shared state of a [`MemLink`]: the emulator, the virtual clock, the bytes the unit has
/// sent and the host has not read.
#[derive(Debug)]
pub struct MemState<E> {
    /// The emulated unit (usually behind a [`crate::emu::Line`]).
    pub emu: E,
    /// Virtual time since the link was made.
    pub clock: Duration,
    rx: VecDeque<u8>,
    scratch: Vec<u8>,
}

impl<E: Emulator> MemState<E> {
    fn pump(&mut self) {
        self.scratch.clear();
        self.emu.poll(self.clock, &mut self.scratch);
        self.rx.extend(self.scratch.iter().copied());
    }

    /// Let `dt` of virtual time pass (the unit moves; what it sends meanwhile waits to be read).
    pub fn advance(&mut self, dt: Duration) {
        self.clock += dt;
        self.pump();
    }

    /// Bytes the unit has sent that the host has not read yet.
    pub fn pending(&self) -> usize {
        self.rx.len()
    }
}

/// An in-memory duplex link to an emulator on a **virtual clock**: reads that would wait move
/// the clock forward to the emulator's next event (or to the deadline), so a test that times out
/// takes no wall time and always behaves the same.
///
/// Cloning gives another handle on the same link (the emulated heads keep one to advance time
/// and tests one to look at the emulator).
///
/// ```
/// use std::time::Duration;
/// use sightline_ptu::emu::Line;
/// use sightline_ptu::flir::{FlirEmu, FlirModel};
/// use sightline_ptu::transport::{MemLink, Transport};
/// let mut link = MemLink::new(Line::new(FlirEmu::new(FlirModel::d46()), 9600));
/// link.write_all(b"pr ").unwrap();
/// let mut buf = [0u8; 64];
/// let mut got = Vec::new();
/// while !got.ends_with(b"\n") {
///     let n = link.read(&mut buf, Duration::from_secs(1)).unwrap();
///     assert!(n > 0);
///     got.extend_from_slice(&buf[..n]);
/// }
/// assert_eq!(got, b"* 185.1428\r\n");
/// // 3 bytes in, 12 bytes out at 9600 baud: the reply ends 15 byte times after the write.
/// assert_eq!(link.now(), Duration::from_nanos(15 * 1_041_667));
/// ```
#[derive(Debug)]
pub struct MemLink<E> {
    state: Arc<Mutex<MemState<E>>>,
    byte_time: Duration,
}

impl<E> Clone for MemLink<E> {
    fn clone(&self) -> Self {
        MemLink {
            state: Arc::clone(&self.state),
            byte_time: self.byte_time,
        }
    }
}

impl<E: Emulator> MemLink<E> {
    /// Connect to `emu` at virtual time 0.
    pub fn new(mut emu: E) -> MemLink<E> {
        emu.connected(Duration::ZERO);
        MemLink {
            state: Arc::new(Mutex::new(MemState {
                emu,
                clock: Duration::ZERO,
                rx: VecDeque::new(),
                scratch: Vec::new(),
            })),
            byte_time: Duration::ZERO,
        }
    }

    /// Declare the line's byte time (what [`Transport::byte_time`] reports).
    pub fn with_byte_time(mut self, byte_time: Duration) -> MemLink<E> {
        self.byte_time = byte_time;
        self
    }

    /// Lock the shared state (emulator, clock).
    pub fn state(&self) -> MutexGuard<'_, MemState<E>> {
        // A poisoned lock means a test panicked while holding it; the state is still usable.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl<E: Emulator> Transport for MemLink<E> {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        let mut s = self.state();
        if s.emu.disconnected() {
            return Err(TransportError::Closed("the emulator cut the link".into()));
        }
        let now = s.clock;
        s.emu.receive(now, bytes);
        s.pump();
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        let mut s = self.state();
        let deadline = s.clock + timeout;
        // Bounded: each pass moves the clock to a strictly later event, or ends.
        for _ in 0..1_000_000 {
            s.pump();
            if !s.rx.is_empty() {
                let n = buf.len().min(s.rx.len());
                for (dst, src) in buf.iter_mut().zip(s.rx.drain(..n)) {
                    *dst = src;
                }
                return Ok(n);
            }
            if s.emu.disconnected() {
                return Err(TransportError::Closed("the emulator cut the link".into()));
            }
            match s.emu.next_event() {
                Some(t) if t > s.clock && t <= deadline => s.clock = t,
                _ => {
                    s.clock = s.clock.max(deadline);
                    s.pump();
                    if s.rx.is_empty() {
                        return Ok(0);
                    }
                }
            }
        }
        Ok(0)
    }

    fn discard_input(&mut self) -> Result<(), TransportError> {
        let mut s = self.state();
        s.pump();
        s.rx.clear();
        Ok(())
    }

    fn now(&self) -> Duration {
        self.state().clock
    }

    fn time_base(&self) -> TimeBase {
        TimeBase::Simulated
    }

    fn byte_time(&self) -> Duration {
        self.byte_time
    }
}
