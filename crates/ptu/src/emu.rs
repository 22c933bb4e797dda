//! The emulator seam: a unit as a pure state machine (bytes in, bytes out, a clock you pass in),
//! and the serial line between it and the host ([`Line`]: byte pacing at a baud rate).
//!
//! Time is a [`Duration`] since the emulator was created (integer nanoseconds, so runs are
//! exactly reproducible). Nothing here reads a clock or sleeps: the in-memory link drives an
//! emulator on virtual time, the servers of [`crate::server`] on the wall clock.

use std::collections::VecDeque;
use std::time::Duration;

/// A protocol-accurate emulated unit. Implementations never read a clock: every call says what
/// time it is, and time never goes backwards between calls.
pub trait Emulator: Send {
    /// Bytes from the host reach the unit at `now`.
    fn receive(&mut self, now: Duration, bytes: &[u8]);

    /// Advance the unit to `now` and append every byte it sends by then to `out`.
    fn poll(&mut self, now: Duration, out: &mut Vec<u8>);

    /// The earliest time at which [`Emulator::poll`] may produce output that it would not
    /// produce now (a late reply, a limit marker, the end of a reset); `None` when the unit is
    /// idle until more input arrives.
    fn next_event(&self) -> Option<Duration>;

    /// A host connected (a TCP client, a process opening the pty): a TCP unit sends its
    /// banner. The default does nothing.
    fn connected(&mut self, _now: Duration) {}

    /// Whether the emulated unit has cut the connection (fault `disconnect`).
    fn disconnected(&self) -> bool {
        false
    }

    /// The host's connection ended at `now` (it closed, or the server dropped it) while the
    /// unit stays powered: a unit served persistently ([`crate::server::TcpServer::run_persistent`])
    /// keeps its pose and modes for the next host, but output meant for the old host is
    /// discarded and a link the unit cut (fault `disconnect`) can be opened again. The default
    /// does nothing.
    fn hang_up(&mut self, _now: Duration) {}
}

/// What both emulators keep under the [`Emulator`] surface: a state they advance on the
/// caller's clock, a queue of timed replies, and a link they can cut. Both send through
/// [`Queued::poll_queued`], their [`Emulator::poll`].
pub(crate) trait Queued {
    /// Advance the unit's state (motion, pending replies) to `now`.
    fn advance(&mut self, now: Duration);

    /// The replies queued as `(send time, bytes)`, in time order.
    fn queue(&mut self) -> &mut VecDeque<(Duration, Vec<u8>)>;

    /// Whether the unit has cut the link (then it neither advances nor sends).
    fn is_cut(&self) -> bool;

    /// Advance to `now` unless the link is cut; whether it is still up (then the unit takes
    /// input and sends).
    fn wake(&mut self, now: Duration) -> bool {
        if self.is_cut() {
            return false;
        }
        self.advance(now);
        true
    }

    /// Advance to `now`, then move every reply due by `now` from the queue to `out`, in order;
    /// later ones stay queued. Nothing on a cut link.
    fn poll_queued(&mut self, now: Duration, out: &mut Vec<u8>) {
        if !self.wake(now) {
            return;
        }
        let queue = self.queue();
        while queue.front().is_some_and(|(t, _)| *t <= now) {
            if let Some((_, bytes)) = queue.pop_front() {
                out.extend_from_slice(&bytes);
            }
        }
    }
}

/// Implements [`Queued`] for an emulator whose reply queue is its field `out`, whose cut flag
/// is its field `disconnected`, and whose state advances with its method `advance_to`.
macro_rules! queued_by_fields {
    ($unit:ty) => {
        impl $crate::emu::Queued for $unit {
            fn advance(&mut self, now: ::std::time::Duration) {
                self.advance_to(now);
            }
            fn queue(
                &mut self,
            ) -> &mut ::std::collections::VecDeque<(::std::time::Duration, Vec<u8>)> {
                &mut self.out
            }
            fn is_cut(&self) -> bool {
                self.disconnected
            }
        }
    };
}
pub(crate) use queued_by_fields;

impl<E: Emulator + ?Sized> Emulator for Box<E> {
    fn receive(&mut self, now: Duration, bytes: &[u8]) {
        (**self).receive(now, bytes)
    }
    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        (**self).poll(now, out)
    }
    fn next_event(&self) -> Option<Duration> {
        (**self).next_event()
    }
    fn connected(&mut self, now: Duration) {
        (**self).connected(now)
    }
    fn disconnected(&self) -> bool {
        (**self).disconnected()
    }
    fn hang_up(&mut self, now: Duration) {
        (**self).hang_up(now)
    }
}

/// The time one byte takes on an asynchronous serial line with 10 bits per byte (start bit,
/// 8 data bits, stop bit: 8N1) at `baud`; zero for `baud == 0` (an unpaced line).
///
/// ```
/// use std::time::Duration;
/// use sightline_ptu::emu::byte_time;
/// // 9600 baud: 10 bits / 9600 bit/s = 1.041 666… ms per byte.
/// assert_eq!(byte_time(9600), Duration::from_nanos(1_041_667));
/// assert_eq!(byte_time(1_000_000), Duration::from_micros(10));
/// assert_eq!(byte_time(0), Duration::ZERO);
/// ```
pub fn byte_time(baud: u32) -> Duration {
    if baud == 0 {
        return Duration::ZERO;
    }
    Duration::from_nanos(10_000_000_000u64.div_ceil(u64::from(baud)))
}

/// An emulator behind a serial line paced at a baud rate, in both directions (full duplex):
/// each byte from the host reaches the unit one byte time after the previous one, and the
/// unit's output leaves at one byte per byte time, queued behind what is still being sent.
///
/// With `baud == 0` bytes move instantly. `Line` is itself an [`Emulator`], so the links and
/// servers need not know whether a line is paced.
///
/// Invariant: bytes are never reordered or lost, in either direction; input reaches the unit in
/// arrival order, and the unit sees time advance monotonically.
///
/// ```
/// use std::time::Duration;
/// use sightline_ptu::emu::{Emulator, Line};
/// use sightline_ptu::flir::{FlirEmu, FlirModel};
/// let mut line = Line::new(FlirEmu::new(FlirModel::d46()), 9600);
/// line.receive(Duration::ZERO, b"pp ");
/// let mut out = Vec::new();
/// line.poll(Duration::from_millis(5), &mut out);
/// // After 5 ms, the 3-byte query has arrived (3.1 ms) and 1 byte of `* 0\r\n` has left.
/// assert_eq!(out, b"*");
/// line.poll(Duration::from_millis(20), &mut out);
/// assert_eq!(out, b"* 0\r\n");
/// ```
#[derive(Debug, Clone)]
pub struct Line<E> {
    inner: E,
    byte_time: Duration,
    /// Bytes on their way to the unit, with their arrival times.
    inbound: VecDeque<(Duration, u8)>,
    /// When the host-to-unit wire is next free.
    rx_free: Duration,
    /// Bytes on their way to the host, with the time their last bit leaves the line.
    outbound: VecDeque<(Duration, u8)>,
    /// When the unit-to-host wire is next free.
    tx_free: Duration,
    scratch: Vec<u8>,
}

impl<E: Emulator> Line<E> {
    /// `inner` behind a line at `baud` (0 = unpaced).
    pub fn new(inner: E, baud: u32) -> Line<E> {
        Line {
            inner,
            byte_time: byte_time(baud),
            inbound: VecDeque::new(),
            rx_free: Duration::ZERO,
            outbound: VecDeque::new(),
            tx_free: Duration::ZERO,
            scratch: Vec::new(),
        }
    }

    /// The emulated unit.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The emulated unit, mutably (tests inspect and steer it).
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.inner
    }

    /// The time one byte takes on this line.
    pub fn byte_time(&self) -> Duration {
        self.byte_time
    }

    /// Collect the unit's output up to `t` into the outbound queue, pacing it.
    fn collect(&mut self, t: Duration) {
        self.scratch.clear();
        self.inner.poll(t, &mut self.scratch);
        for &b in &self.scratch {
            self.tx_free = self.tx_free.max(t) + self.byte_time;
            self.outbound.push_back((self.tx_free, b));
        }
    }
}

impl<E: Emulator> Emulator for Line<E> {
    fn receive(&mut self, now: Duration, bytes: &[u8]) {
        for &b in bytes {
            self.rx_free = self.rx_free.max(now) + self.byte_time;
            self.inbound.push_back((self.rx_free, b));
        }
    }

    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        // Walk the unit through every instant up to `now` at which something happens: an inbound
        // byte arrives or the unit has an event of its own. Bounded: each pass either delivers a
        // byte or moves the unit past an event time (events are strictly in the future of the
        // unit's clock after a poll at that time).
        let mut guard = 0usize;
        loop {
            guard += 1;
            let next_in = self.inbound.front().map(|&(t, _)| t).filter(|&t| t <= now);
            let next_ev = self.inner.next_event().filter(|&t| t <= now);
            match (next_in, next_ev) {
                (Some(ti), ev) if ev.is_none_or(|te| ti <= te) => {
                    self.collect(ti);
                    // Deliver every byte that arrives at the same instant in one call.
                    let mut bytes = Vec::new();
                    while let Some(&(t, b)) = self.inbound.front() {
                        if t != ti {
                            break;
                        }
                        bytes.push(b);
                        self.inbound.pop_front();
                    }
                    self.inner.receive(ti, &bytes);
                    self.collect(ti);
                }
                (_, Some(te)) if guard < 1_000_000 => self.collect(te),
                _ => break,
            }
        }
        self.collect(now);
        while let Some(&(t, b)) = self.outbound.front() {
            if t > now {
                break;
            }
            out.push(b);
            self.outbound.pop_front();
        }
    }

    fn next_event(&self) -> Option<Duration> {
        [
            self.inbound.front().map(|&(t, _)| t),
            self.outbound.front().map(|&(t, _)| t),
            self.inner.next_event(),
        ]
        .into_iter()
        .flatten()
        .min()
    }

    fn connected(&mut self, now: Duration) {
        self.inner.connected(now);
    }

    fn disconnected(&self) -> bool {
        self.inner.disconnected() && self.outbound.is_empty()
    }

    fn hang_up(&mut self, now: Duration) {
        // Bytes still on the wire in either direction are lost with the connection.
        self.inbound.clear();
        self.outbound.clear();
        self.rx_free = now;
        self.tx_free = now;
        self.inner.hang_up(now);
    }
}

/// Seconds as a [`Duration`], saturating at zero for negative or NaN input (emulator-internal
/// conversions of motion times).
pub(crate) fn secs(s: f64) -> Duration {
    if s.is_finite() && s > 0.0 {
        Duration::from_secs_f64(s.min(1.0e9))
    } else {
        Duration::ZERO
    }
}
