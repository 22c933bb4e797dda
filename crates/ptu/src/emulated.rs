//! Emulated heads on **simulated time**: the real driver, the real protocol bytes, an emulator
//! instead of the unit, and a virtual clock that advances only by the `dt` of
//! [`Head::apply_rates`]. The closed loop runs on them deterministically and as fast as the
//! CPU allows, and what it sees is what a unit really does (position quantisation, speed
//! bounds, acceleration).
//!
//! - [`EmulatedFlir`]: [`FlirPtu`] over an in-memory [`MemLink`] to a [`FlirEmu`].
//! - [`EmulatedDynamixel`]: [`DynamixelHead`] (on `dynamixel2`, which needs a real serial
//!   port) over an in-process pseudo-terminal pair to a [`DxlBus`] served by a thread on the
//!   virtual clock. Its servos run with Return Delay Time 0, so exchanges take no simulated
//!   time.
//!
//! In both, `JointState::t` is the simulated time since the head was made.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serial2::SerialPort;
use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase};

use crate::dxl::{DxlBus, DxlConfig, DxlHeadFile, DynamixelHead, table};
use crate::emu::{Emulator, Line};
use crate::fault::FaultSpec;
use crate::flir::{FlirConfig, FlirEmu, FlirModel, FlirPtu, Framing};
use crate::transport::{MemLink, Transport};

/// The in-memory link of an emulated FLIR unit.
pub type FlirMemLink = MemLink<Line<FlirEmu>>;

fn check_dt(device: &str, dt: f64) -> Result<Duration, HeadError> {
    if dt.is_finite() && (0.0..1.0e6).contains(&dt) {
        Ok(Duration::from_secs_f64(dt))
    } else {
        Err(HeadError::Device {
            head: device.to_owned(),
            message: format!("sample time {dt} s is not a finite, non-negative duration"),
            source: None,
        })
    }
}

/// A FLIR unit emulated in memory on simulated time.
///
/// ```
/// use sightline_head::{Head, JointState, TimeBase};
/// use sightline_ptu::emulated::EmulatedFlir;
/// use sightline_ptu::fault::FaultSpec;
/// use sightline_ptu::flir::{FlirConfig, FlirModel};
/// let mut head = EmulatedFlir::new(FlirModel::d46(), &FaultSpec::none(), FlirConfig::default())
///     .unwrap();
/// assert_eq!(head.time_base(), TimeBase::Simulated);
/// let mut s = JointState::default();
/// for _ in 0..10 {
///     head.apply_and_read(&[0.1, 0.0], 0.22, &mut s).unwrap();
/// }
/// assert!((s.t - 2.2).abs() < 1e-9);
/// // 0.1 rad/s = 111 positions/s (185.1428 arc-s each), reached at 2000 pos/s²: after 2.2 s
/// // the unit is at 111·2.2 − 111²/(2·2000) = 241.1 → reports 241 positions.
/// let rad = 185.1428 * std::f64::consts::PI / 648_000.0;
/// assert!((s.theta[0] - 241.0 * rad).abs() < 1e-12, "{}", s.theta[0]);
/// ```
#[derive(Debug)]
pub struct EmulatedFlir {
    ptu: FlirPtu<FlirMemLink>,
    link: FlirMemLink,
    t0: Duration,
}

impl EmulatedFlir {
    /// Start the driver against an emulated `model` with `faults` (device string `emu:flir`).
    pub fn new(
        model: FlirModel,
        faults: &FaultSpec,
        config: FlirConfig,
    ) -> Result<EmulatedFlir, HeadError> {
        EmulatedFlir::with_device("emu:flir", model, Framing::Serial, faults, config)
    }

    /// As [`EmulatedFlir::new`], naming the device `device`, with `framing`.
    pub fn with_device(
        device: &str,
        model: FlirModel,
        framing: Framing,
        faults: &FaultSpec,
        config: FlirConfig,
    ) -> Result<EmulatedFlir, HeadError> {
        let link = MemLink::new(Line::new(FlirEmu::with(model, framing, faults), 0));
        let ptu = FlirPtu::connect(link.clone(), device, config)?;
        let t0 = link.now();
        Ok(EmulatedFlir { ptu, link, t0 })
    }

    /// The driver (for goto, reset, unit info, events, wire statistics).
    pub fn driver(&mut self) -> &mut FlirPtu<FlirMemLink> {
        &mut self.ptu
    }

    /// The driver, shared.
    pub fn driver_ref(&self) -> &FlirPtu<FlirMemLink> {
        &self.ptu
    }

    /// The link (emulator and virtual clock).
    pub fn link(&self) -> &FlirMemLink {
        &self.link
    }

    fn now(&self) -> f64 {
        (self.link.now() - self.t0).as_secs_f64()
    }
}

impl Head for EmulatedFlir {
    fn info(&self) -> &HeadInfo {
        self.ptu.info()
    }
    fn limits(&self) -> &[JointLimits] {
        self.ptu.limits()
    }
    fn time_base(&self) -> TimeBase {
        TimeBase::Simulated
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.ptu.read_state(out)?;
        out.t = self.now();
        Ok(())
    }
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        let dt = check_dt(&self.ptu.info().device, dt)?;
        self.ptu.apply_rates(rates, 0.0)?;
        self.link.state().advance(dt);
        Ok(())
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        self.ptu.halt()
    }
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        self.ptu.max_acceleration()
    }
}

/// The virtual-time Dynamixel bus shared by the head and its server thread.
struct DxlSim {
    bus: DxlBus,
    clock: Duration,
    /// What the bus sent while time advanced (a late status), for the server thread to write.
    pending: Vec<u8>,
}

struct DxlShared {
    sim: Mutex<DxlSim>,
    processed: Condvar,
    stop: AtomicBool,
}

impl DxlShared {
    fn lock(&self) -> MutexGuard<'_, DxlSim> {
        self.sim.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Advance the shared bus by `dt` (the servos move; nothing is sent meanwhile).
fn advance(shared: &DxlShared, dt: Duration) {
    let mut s = shared.lock();
    s.clock += dt;
    let now = s.clock;
    let mut out = std::mem::take(&mut s.pending);
    s.bus.poll(now, &mut out);
    s.pending = out;
}

/// Two X-series servos emulated on a pseudo-terminal on simulated time.
///
/// ```
/// use sightline_head::{Head, JointState};
/// use sightline_ptu::dxl::{DxlBus, DxlHeadFile};
/// use sightline_ptu::emulated::EmulatedDynamixel;
/// let mut head = EmulatedDynamixel::new(DxlBus::pan_tilt(), DxlHeadFile::default()).unwrap();
/// let mut s = JointState::default();
/// head.apply_and_read(&[1.0, -0.5], 0.5, &mut s).unwrap();
/// // 1 rad/s = 41.7 → 42 units of 0.229 rpm = 1.00725 rad/s; Profile Acceleration 0 is an
/// // instant speed change, so θ = 0.5 s × 1.00725 rad/s to one count (2π/4096).
/// assert!((s.theta[0] - 0.5036).abs() < 2e-3, "{}", s.theta[0]);
/// assert!((s.t - 0.5).abs() < 1e-9);
/// ```
pub struct EmulatedDynamixel {
    head: DynamixelHead,
    shared: Arc<DxlShared>,
    thread: Option<JoinHandle<()>>,
    t0: Duration,
    offset: i64,
}

impl std::fmt::Debug for EmulatedDynamixel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmulatedDynamixel")
            .field("head", &self.head)
            .finish_non_exhaustive()
    }
}

impl EmulatedDynamixel {
    /// Start the driver on `bus` (its servos get Return Delay Time 0) with the joints of `head`
    /// (device string `emu:dynamixel`).
    pub fn new(bus: DxlBus, head: DxlHeadFile) -> Result<EmulatedDynamixel, HeadError> {
        EmulatedDynamixel::with_device("emu:dynamixel", bus, head)
    }

    /// As [`EmulatedDynamixel::new`], naming the device `device`.
    pub fn with_device(
        device: &str,
        bus: DxlBus,
        head: DxlHeadFile,
    ) -> Result<EmulatedDynamixel, HeadError> {
        // Exchanges take no simulated time, but the host may wait on a thread of a busy
        // machine: a generous wall-clock deadline.
        let config = DxlConfig {
            reply_timeout: Duration::from_secs(2),
            ..DxlConfig::default()
        };
        EmulatedDynamixel::with_config(device, bus, head, config)
    }

    /// As [`EmulatedDynamixel::with_device`], with the driver's timeouts (a test of a missing
    /// status wants a short one).
    pub fn with_config(
        device: &str,
        mut bus: DxlBus,
        head: DxlHeadFile,
        config: DxlConfig,
    ) -> Result<EmulatedDynamixel, HeadError> {
        let io = |e: std::io::Error| HeadError::Device {
            head: device.to_owned(),
            message: format!("cannot make a pseudo-terminal pair: {e}"),
            source: None,
        };
        for id in bus.ids() {
            bus.poke(id, table::RETURN_DELAY, &[0]);
        }
        bus.set_status_byte_time(Duration::ZERO);
        let (host, unit) = SerialPort::pair().map_err(io)?;
        let shared = Arc::new(DxlShared {
            sim: Mutex::new(DxlSim {
                bus,
                clock: Duration::ZERO,
                pending: Vec::new(),
            }),
            processed: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let thread = {
            let shared = Arc::clone(&shared);
            std::thread::Builder::new()
                .name("emu-dynamixel".into())
                .spawn(move || serve_virtual(unit, &shared))
                .map_err(io)?
        };
        let mut em = EmulatedDynamixel {
            head: match DynamixelHead::new(host, 1_000_000, head, device, config) {
                Ok(h) => h,
                Err(e) => {
                    shared.stop.store(true, Ordering::Relaxed);
                    let _ = thread.join();
                    return Err(e);
                }
            },
            shared: Arc::clone(&shared),
            thread: Some(thread),
            t0: Duration::ZERO,
            offset: 0,
        };
        let pause_shared = Arc::clone(&shared);
        em.head
            .set_pause(Box::new(move |dt| advance(&pause_shared, dt)));
        em.t0 = em.shared.lock().clock;
        em.offset = em.head.wire_stats().instructions as i64
            - em.shared.lock().bus.instructions_received() as i64;
        Ok(em)
    }

    /// The driver (goto, servo info, wire statistics).
    pub fn driver(&mut self) -> &mut DynamixelHead {
        &mut self.head
    }

    /// Look at the emulated bus.
    pub fn with_bus<R>(&self, f: impl FnOnce(&mut DxlBus) -> R) -> R {
        f(&mut self.shared.lock().bus)
    }

    fn now(&self) -> f64 {
        (self.shared.lock().clock - self.t0).as_secs_f64()
    }

    /// Wait (wall clock, bounded) until the emulator has processed every instruction sent.
    fn barrier(&self) -> Result<(), HeadError> {
        let want = self.head.wire_stats().instructions as i64 - self.offset;
        let deadline = Instant::now() + Duration::from_secs(5);
        let mut s = self.shared.lock();
        while (s.bus.instructions_received() as i64) < want {
            let now = Instant::now();
            if now >= deadline || s.bus.disconnected() {
                return Err(HeadError::Timeout {
                    head: self.head.info().device.clone(),
                    command: "sync write (the emulator did not take it)".into(),
                    timeout_ms: 5000,
                });
            }
            s = self
                .shared
                .processed
                .wait_timeout(s, deadline - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
        Ok(())
    }
}

impl Drop for EmulatedDynamixel {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The emulator side of the pty: feed what arrives to the bus at the virtual time, write back
/// what it answers. Ends at the stop flag or when the link breaks.
fn serve_virtual(mut port: SerialPort, shared: &DxlShared) {
    let mut buf = [0u8; 512];
    let mut out = Vec::new();
    let _ = port.set_read_timeout(Duration::from_millis(20));
    while !shared.stop.load(Ordering::Relaxed) {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if crate::transport::timed_out(&e) => 0,
            Err(_) => break,
        };
        out.clear();
        {
            let mut s = shared.lock();
            out.append(&mut s.pending);
            let now = s.clock;
            if n > 0 {
                s.bus.receive(now, &buf[..n]);
            }
            s.bus.poll(now, &mut out);
        }
        shared.processed.notify_all();
        if !out.is_empty() && port.write_all(&out).is_err() {
            break;
        }
    }
}

impl Head for EmulatedDynamixel {
    fn info(&self) -> &HeadInfo {
        self.head.info()
    }
    fn limits(&self) -> &[JointLimits] {
        self.head.limits()
    }
    fn time_base(&self) -> TimeBase {
        TimeBase::Simulated
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.head.read_state(out)?;
        out.t = self.now();
        Ok(())
    }
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        let dt = check_dt(&self.head.info().device, dt)?;
        self.head.send_rates(rates)?;
        self.barrier()?;
        advance(&self.shared, dt);
        Ok(())
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        self.head.halt()?;
        self.barrier()
    }
}

// Both emulated heads can move to another thread (the live loop runs heads on a worker).
const _: fn() = || {
    fn send<T: Send>() {}
    send::<EmulatedFlir>();
    send::<EmulatedDynamixel>();
};
