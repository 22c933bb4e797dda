//! Open a head from a device string, and the operations the command line offers (`info`,
//! `goto`, `jog`, `halt`, `home`, `watch`) as library calls returning data.
//!
//! Device strings:
//! | string | what |
//! |---|---|
//! | `tcp://HOST:PORT` (`:PORT` optional, default 4000) | a FLIR unit's Ethernet interface |
//! | a serial device path (`/dev/ttyUSB0`, a pty link) | FLIR (default, 9600 baud) or Dynamixel (57 600 baud) per [`OpenOptions::protocol`] |
//! | `emu:flir` | an emulated FLIR unit (model [`OpenOptions::model`], default `d46`) on simulated time |
//! | `emu:dynamixel` | two emulated XM430 servos on simulated time |

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use sightline_head::{Head, HeadError, JointLimits, JointState, TimeBase};

use crate::dxl::{DxlBus, DxlConfig, DxlHeadFile, DxlModel, DynamixelHead};
use crate::emulated::{EmulatedDynamixel, EmulatedFlir};
use crate::error::PtuError;
use crate::fault::FaultSpec;
use crate::flir::{FlirConfig, FlirModel, FlirPtu, Framing};
use crate::transport::{SerialTransport, TcpTransport, Transport};

/// Which protocol a serial device speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Protocol {
    /// FLIR / Directed Perception ASCII.
    #[default]
    Flir,
    /// Dynamixel Protocol 2.0.
    Dynamixel,
}

impl Protocol {
    /// `flir` or `dynamixel`.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Flir => "flir",
            Protocol::Dynamixel => "dynamixel",
        }
    }
}

/// How to open a device.
#[derive(Debug, Clone, Default)]
pub struct OpenOptions {
    /// Protocol of a serial device (`emu:` and `tcp://` imply theirs).
    pub protocol: Option<Protocol>,
    /// Baud rate of a serial device (default 9600 FLIR, 57 600 Dynamixel).
    pub baud: Option<u32>,
    /// Dynamixel head file (default: ID 1 pan, ID 2 tilt, sign +1, zero 2048).
    pub head_file: Option<PathBuf>,
    /// Faults for an emulated device.
    pub faults: FaultSpec,
    /// Emulated model: `d46`, `e46` (FLIR), `xm430-w350`, `xm430-w210` (Dynamixel).
    pub model: Option<String>,
    /// FLIR driver options.
    pub flir: FlirConfig,
    /// Dynamixel driver options.
    pub dxl: DxlConfig,
}

/// One joint as `info` reports it (radians, rad/s). Serialises for `--json` (infinite
/// values, "no bound", become `null` in JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JointInfo {
    /// `pan` or `tilt`.
    pub name: &'static str,
    /// Position now (rad).
    pub position: f64,
    /// Limits (rad, rad/s).
    pub limits: JointLimits,
    /// One count of the unit (rad).
    pub resolution: f64,
    /// Lowest commandable speed (rad/s; 0 where any speed down to zero is accepted).
    pub min_speed: f64,
    /// Acceleration the unit ramps its speed with (rad/s²; infinite for an instant change).
    /// A loop should not ask for more than `max_acceleration · T` of speed change per sample,
    /// or it winds up against the ramp.
    pub max_acceleration: f64,
}

/// What `sightline ptu info` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UnitInfo {
    /// Device string.
    pub device: String,
    /// `flir` or `dynamixel`.
    pub protocol: String,
    /// Model as reported.
    pub model: Option<String>,
    /// Firmware as reported.
    pub firmware: Option<String>,
    /// Pan, tilt.
    pub joints: Vec<JointInfo>,
}

/// A head with the operations beyond the [`Head`] seam that every driver here has.
pub trait PtuHead: Head + Send {
    /// Move to `positions` (rad) at `speed` (rad/s; `None`: the unit's current/default speed);
    /// with `wait`, return when the move is done. Refused (and the unit halted if it was
    /// moving) outside the limits or speed bounds.
    fn goto(&mut self, positions: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError>;

    /// Move to 0 rad on both joints and wait.
    fn home(&mut self) -> Result<(), HeadError> {
        self.goto(&[0.0, 0.0], None, true)
    }

    /// What the unit is and where it is now.
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError>;
}

impl std::fmt::Debug for dyn PtuHead {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PtuHead")
            .field("info", self.info())
            .finish_non_exhaustive()
    }
}

/// Per-joint figures of a unit: resolution (rad), lowest speed (rad/s), acceleration (rad/s²).
struct Figures {
    resolution: [f64; 2],
    min_speed: [f64; 2],
    accel: [f64; 2],
}

fn joint_infos(head: &mut dyn Head, f: &Figures) -> Result<Vec<JointInfo>, HeadError> {
    let mut s = JointState::default();
    head.read_state(&mut s)?;
    Ok((0..2)
        .map(|j| JointInfo {
            name: ["pan", "tilt"][j],
            position: s.theta[j],
            limits: head.limits()[j],
            resolution: f.resolution[j],
            min_speed: f.min_speed[j],
            max_acceleration: f.accel[j],
        })
        .collect())
}

fn unit_info_of(head: &mut dyn Head, f: &Figures) -> Result<UnitInfo, HeadError> {
    let joints = joint_infos(head, f)?;
    let i = head.info();
    Ok(UnitInfo {
        device: i.device.clone(),
        protocol: i.protocol.clone(),
        model: i.model.clone(),
        firmware: i.firmware.clone(),
        joints,
    })
}

fn flir_figures<T: Transport>(p: &FlirPtu<T>) -> Figures {
    let a = &p.unit_info().axes;
    let r = [a[0].rad_per_position(), a[1].rad_per_position()];
    Figures {
        resolution: r,
        // PL bounds position moves; in pure velocity mode any speed down to 0 is sent.
        min_speed: [
            a[0].lower_speed as f64 * r[0],
            a[1].lower_speed as f64 * r[1],
        ],
        accel: [a[0].accel as f64 * r[0], a[1].accel as f64 * r[1]],
    }
}

impl<T: Transport> PtuHead for FlirPtu<T> {
    fn goto(&mut self, p: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError> {
        FlirPtu::goto(self, p, speed, wait)
    }
    fn home(&mut self) -> Result<(), HeadError> {
        FlirPtu::home(self)
    }
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError> {
        let f = flir_figures(self);
        unit_info_of(self, &f)
    }
}

impl PtuHead for EmulatedFlir {
    fn goto(&mut self, p: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError> {
        self.driver().goto(p, speed, wait)
    }
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError> {
        let f = flir_figures(self.driver_ref());
        unit_info_of(self, &f)
    }
}

/// The driver leaves Profile Acceleration at 0 in velocity mode: an instant change.
const DXL: Figures = Figures {
    resolution: [crate::dxl::table::RAD_PER_PULSE; 2],
    min_speed: [0.0; 2],
    accel: [f64::INFINITY; 2],
};

impl PtuHead for DynamixelHead {
    fn goto(&mut self, p: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError> {
        DynamixelHead::goto(self, p, speed, wait)
    }
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError> {
        unit_info_of(self, &DXL)
    }
}

impl PtuHead for EmulatedDynamixel {
    fn goto(&mut self, p: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError> {
        self.driver().goto(p, speed, wait)
    }
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError> {
        unit_info_of(self, &DXL)
    }
}

fn device_err(device: &str, reason: impl Into<String>) -> PtuError {
    PtuError::Device {
        device: device.to_owned(),
        reason: reason.into(),
    }
}

/// Open `device` (see the [module docs](self) for the strings).
///
/// ```
/// use sightline_ptu::open::{open, OpenOptions};
/// let e = open("udp://10.0.0.1", &OpenOptions::default()).unwrap_err();
/// assert_eq!(e.to_string(), "udp://10.0.0.1: unknown device scheme `udp` (expected \
///     tcp://HOST:PORT, a serial device path, emu:flir or emu:dynamixel)");
/// let e = open("/dev/does-not-exist", &OpenOptions::default()).unwrap_err();
/// assert!(e.to_string().starts_with("/dev/does-not-exist: cannot open: "), "{e}");
/// let mut head = open("emu:dynamixel", &OpenOptions::default()).unwrap();
/// assert_eq!(head.unit_info().unwrap().protocol, "dynamixel");
/// ```
pub fn open(device: &str, opts: &OpenOptions) -> Result<Box<dyn PtuHead>, PtuError> {
    if let Some(emu) = device.strip_prefix("emu:") {
        return open_emulated(device, emu, opts);
    }
    if !opts.faults.faults().is_empty() {
        return Err(device_err(
            device,
            "faults can only be injected into an emulated device (emu:flir, emu:dynamixel)",
        ));
    }
    if let Some((scheme, rest)) = device.split_once("://") {
        if scheme != "tcp" {
            return Err(device_err(
                device,
                format!(
                    "unknown device scheme `{scheme}` (expected tcp://HOST:PORT, a serial device \
                     path, emu:flir or emu:dynamixel)"
                ),
            ));
        }
        if opts.protocol == Some(Protocol::Dynamixel) {
            return Err(device_err(
                device,
                "Dynamixel over TCP is not supported (use the serial device)",
            ));
        }
        let addr = if rest.contains(':') {
            rest.to_owned()
        } else {
            format!("{rest}:4000")
        };
        let link = TcpTransport::connect(&addr, opts.flir.reply_timeout).map_err(|source| {
            PtuError::Open {
                device: device.to_owned(),
                source,
            }
        })?;
        let link: Box<dyn Transport> = Box::new(link);
        return Ok(Box::new(FlirPtu::connect(link, device, opts.flir.clone())?));
    }
    if device.contains(':') && !device.starts_with('/') && !device.starts_with('.') {
        let scheme = device.split(':').next().unwrap_or("");
        return Err(device_err(
            device,
            format!(
                "unknown device scheme `{scheme}` (expected tcp://HOST:PORT, a serial device \
                 path, emu:flir or emu:dynamixel)"
            ),
        ));
    }
    let protocol = opts.protocol.unwrap_or_default();
    match protocol {
        Protocol::Flir => {
            let baud = opts.baud.unwrap_or(9600);
            let link = SerialTransport::open(device, baud).map_err(|source| PtuError::Open {
                device: device.to_owned(),
                source,
            })?;
            let link: Box<dyn Transport> = Box::new(link);
            Ok(Box::new(FlirPtu::connect(link, device, opts.flir.clone())?))
        }
        Protocol::Dynamixel => {
            let head = head_file(opts)?;
            let baud = opts.baud.unwrap_or(57_600);
            let port =
                crate::transport::open_serial(device, baud).map_err(|source| PtuError::Open {
                    device: device.to_owned(),
                    source,
                })?;
            Ok(Box::new(DynamixelHead::new(
                port,
                baud,
                head,
                device,
                opts.dxl.clone(),
            )?))
        }
    }
}

fn head_file(opts: &OpenOptions) -> Result<DxlHeadFile, PtuError> {
    head_file_of(opts.head_file.as_deref())
}

/// The emulated FLIR model named `model` (default `d46`), for the emulator behind `device`.
pub(crate) fn flir_model(device: &str, model: Option<&str>) -> Result<FlirModel, PtuError> {
    match model {
        None => Ok(FlirModel::d46()),
        Some(name) => FlirModel::by_name(name).ok_or_else(|| {
            device_err(
                device,
                format!("unknown FLIR model `{name}` (expected d46, e46)"),
            )
        }),
    }
}

/// The emulated servo model named `model` (default `xm430-w350`).
pub(crate) fn dxl_model(device: &str, model: Option<&str>) -> Result<DxlModel, PtuError> {
    match model {
        None => Ok(DxlModel::xm430_w350()),
        Some(name) => DxlModel::by_name(name).ok_or_else(|| {
            device_err(
                device,
                format!("unknown Dynamixel model `{name}` (expected xm430-w350, xm430-w210)"),
            )
        }),
    }
}

/// Refuse faults of the other protocol (`banner` for Dynamixel, `bad-crc` for FLIR).
pub(crate) fn check_faults(
    device: &str,
    protocol: Protocol,
    faults: &FaultSpec,
) -> Result<(), PtuError> {
    match faults.foreign_to(protocol.name()) {
        Some(f) => Err(device_err(
            device,
            format!(
                "fault {f:?} is not a {} fault",
                match protocol {
                    Protocol::Flir => "FLIR",
                    Protocol::Dynamixel => "Dynamixel",
                }
            ),
        )),
        None => Ok(()),
    }
}

/// The head file of `opts` (default: ID 1 pan, ID 2 tilt).
pub(crate) fn head_file_of(path: Option<&std::path::Path>) -> Result<DxlHeadFile, PtuError> {
    match path {
        Some(p) => DxlHeadFile::load(p),
        None => Ok(DxlHeadFile::default()),
    }
}

fn open_emulated(
    device: &str,
    emu: &str,
    opts: &OpenOptions,
) -> Result<Box<dyn PtuHead>, PtuError> {
    let model = opts.model.as_deref();
    match emu {
        "flir" => {
            check_faults(device, Protocol::Flir, &opts.faults)?;
            Ok(Box::new(EmulatedFlir::with_device(
                device,
                flir_model(device, model)?,
                Framing::Serial,
                &opts.faults,
                opts.flir.clone(),
            )?))
        }
        "dynamixel" => {
            check_faults(device, Protocol::Dynamixel, &opts.faults)?;
            let m = dxl_model(device, model)?;
            let head = head_file(opts)?;
            let bus = DxlBus::with_faults(m, &[head.pan.id, head.tilt.id], &opts.faults);
            Ok(Box::new(EmulatedDynamixel::with_device(device, bus, head)?))
        }
        other => Err(device_err(
            device,
            format!("unknown emulator `{other}` (expected emu:flir or emu:dynamixel)"),
        )),
    }
}

/// How an interruptible move ([`goto_until`]) ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoveEnd {
    /// Both joints reached the target (the whole count of the unit nearest to it).
    Reached,
    /// `stop` was set: the unit was halted and has come to rest where it was.
    Halted,
}

/// How long [`goto_until`] waits for a move: 60 s (the FLIR driver's `A` timeout), or twice
/// the time the longest joint needs at `speed` plus 10 s when that is longer.
fn move_timeout(from: &[f64], to: &[f64], speed: Option<f64>) -> Duration {
    let d = from
        .iter()
        .zip(to)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let at_speed = speed.map_or(0.0, |v| 2.0 * d / v + 10.0);
    Duration::from_secs_f64(at_speed.clamp(60.0, 3600.0))
}

/// Sleep until `due` in slices of at most 20 ms; `true` as soon as `stop` is set.
fn sleep_until(due: Instant, stop: &AtomicBool) -> bool {
    while let Some(wait) = due.checked_duration_since(Instant::now()) {
        if stop.load(Ordering::SeqCst) {
            return true;
        }
        std::thread::sleep(wait.min(Duration::from_millis(20)));
    }
    stop.load(Ordering::SeqCst)
}

/// Halt `head` and wait (at most 3 s, polling every 20 ms) until two readings in a row give
/// the same position, so that the unit has come to rest when this returns; `out` is the
/// last state read. A unit decelerates when halted (a D46 from its 2.6 rad/s top speed at
/// 1.8 rad/s² takes 1.45 s).
pub fn halt_and_settle(head: &mut dyn Head, out: &mut JointState) -> Result<(), HeadError> {
    head.halt()?;
    head.read_state(out)?;
    if head.time_base() == TimeBase::Simulated {
        return Ok(());
    }
    let never = AtomicBool::new(false);
    let mut before = out.theta.clone();
    for _ in 0..150 {
        sleep_until(Instant::now() + Duration::from_millis(20), &never);
        head.read_state(out)?;
        if out.theta == before {
            return Ok(());
        }
        before.clone_from(&out.theta);
    }
    Err(HeadError::Device {
        head: head.info().device.clone(),
        message: "still moving 3 s after the halt".into(),
        source: None,
    })
}

/// A waited goto that `stop` (e.g. set by a Ctrl-C handler) interrupts: the move is sent
/// without waiting, then the position is polled every 50 ms until both joints are within
/// half a count of `positions` (the count the driver sent), or `stop` is set (then the unit
/// is halted and settles, [`halt_and_settle`]), or the move takes too long (60 s, or twice
/// the time at `speed` plus 10 s; then the unit is halted and the error is a timeout). On a
/// simulated time base no wall time passes: the move is the driver's own waited goto.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use sightline_head::Head;
/// use sightline_ptu::open::{goto_until, open, MoveEnd, OpenOptions};
/// let mut head = open("emu:flir", &OpenOptions::default()).unwrap();
/// let end = goto_until(&mut *head, &[0.5, -0.2], Some(1.0), &AtomicBool::new(false)).unwrap();
/// assert_eq!(end, MoveEnd::Reached);
/// let mut s = sightline_head::JointState::default();
/// head.read_state(&mut s).unwrap();
/// let count = 185.1428_f64.to_radians() / 3600.0; // one D46 position
/// assert!((s.theta[0] - 0.5).abs() <= count / 2.0);
/// ```
pub fn goto_until(
    head: &mut dyn PtuHead,
    positions: &[f64],
    speed: Option<f64>,
    stop: &AtomicBool,
) -> Result<MoveEnd, HeadError> {
    if head.time_base() == TimeBase::Simulated {
        head.goto(positions, speed, true)?;
        return Ok(MoveEnd::Reached);
    }
    let info = head.unit_info()?;
    let from: Vec<f64> = info.joints.iter().map(|j| j.position).collect();
    let tolerance: Vec<f64> = info
        .joints
        .iter()
        .map(|j| 0.5 * j.resolution * (1.0 + 1e-9))
        .collect();
    let timeout = move_timeout(&from, positions, speed);
    head.goto(positions, speed, false)?;
    let start = Instant::now();
    let mut s = JointState::default();
    let mut k = 0u32;
    loop {
        k += 1;
        let due = start + Duration::from_millis(50) * k;
        if sleep_until(due, stop) {
            halt_and_settle(&mut *head, &mut s)?;
            return Ok(MoveEnd::Halted);
        }
        head.read_state(&mut s)?;
        let at = s
            .theta
            .iter()
            .zip(positions)
            .zip(&tolerance)
            .all(|((a, b), tol)| (a - b).abs() <= *tol);
        if at {
            return Ok(MoveEnd::Reached);
        }
        if start.elapsed() >= timeout {
            head.halt()?;
            return Err(HeadError::Timeout {
                head: head.info().device.clone(),
                command: "goto (waiting for the target)".into(),
                timeout_ms: timeout.as_millis() as u64,
            });
        }
    }
}

/// Run `rates` (rad/s) for `seconds` in steps of `period`, recording the state each step, then
/// halt (also on error). On a simulated head no wall time passes; on a real one the calls are
/// paced to the wall clock.
pub fn jog(
    head: &mut dyn Head,
    rates: &[f64],
    seconds: f64,
    period: f64,
) -> Result<Vec<JointState>, HeadError> {
    let mut trace = Vec::new();
    jog_with(
        head,
        rates,
        seconds,
        period,
        &AtomicBool::new(false),
        &mut |s| trace.push(s.clone()),
    )?;
    Ok(trace)
}

/// [`jog`] for a command line: each state is handed to `each` as it is read, and the run ends
/// early (still halting) when `stop` is set, e.g. by a Ctrl-C handler. Returns the number of
/// samples taken.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use sightline_ptu::open::{jog_with, open, OpenOptions};
/// let mut head = open("emu:flir", &OpenOptions::default()).unwrap();
/// let stop = AtomicBool::new(false);
/// let mut last = 0.0;
/// let n = jog_with(&mut *head, &[0.1, 0.0], 1.0, 0.1, &stop, &mut |s| last = s.theta[0]).unwrap();
/// assert_eq!(n, 10);
/// assert!(last > 0.05 && last < 0.1, "{last}"); // 0.1 rad/s for 1 s, less the ramp
/// // Stopped before the first sample: nothing runs, the head is still halted.
/// stop.store(true, std::sync::atomic::Ordering::Relaxed);
/// assert_eq!(jog_with(&mut *head, &[0.1, 0.0], 1.0, 0.1, &stop, &mut |_| ()).unwrap(), 0);
/// ```
pub fn jog_with(
    head: &mut dyn Head,
    rates: &[f64],
    seconds: f64,
    period: f64,
    stop: &AtomicBool,
    each: &mut dyn FnMut(&JointState),
) -> Result<usize, HeadError> {
    let result = step_count(head, seconds, period).and_then(|steps| {
        run_steps(head, steps, period, stop, each, |h, dt, s| {
            h.apply_and_read(rates, dt, s)
        })
    });
    let halted = head.halt();
    let n = result?;
    halted?;
    Ok(n)
}

/// Read the state at `hz` for `seconds` (the head holds still on a simulated time base).
pub fn watch(head: &mut dyn Head, hz: f64, seconds: f64) -> Result<Vec<JointState>, HeadError> {
    let mut trace = Vec::new();
    watch_with(head, hz, seconds, &AtomicBool::new(false), &mut |s| {
        trace.push(s.clone())
    })?;
    Ok(trace)
}

/// [`watch`] for a command line: each state is handed to `each` as it is read (so a CSV can be
/// streamed), and the run ends early when `stop` is set. Returns the number of samples.
pub fn watch_with(
    head: &mut dyn Head,
    hz: f64,
    seconds: f64,
    stop: &AtomicBool,
    each: &mut dyn FnMut(&JointState),
) -> Result<usize, HeadError> {
    let period = 1.0 / hz;
    let steps = step_count(head, seconds, period)?;
    let zero = vec![0.0; head.dof()];
    let simulated = head.time_base() == TimeBase::Simulated;
    run_steps(head, steps, period, stop, each, |h, dt, s| {
        if simulated {
            // Time passes on a simulated head only through apply_rates.
            h.apply_and_read(&zero, dt, s)
        } else {
            h.read_state(s)
        }
    })
}

fn step_count(head: &dyn Head, seconds: f64, period: f64) -> Result<usize, HeadError> {
    if !(seconds.is_finite() && seconds >= 0.0 && period.is_finite() && period > 0.0) {
        return Err(HeadError::Device {
            head: head.info().device.clone(),
            message: format!("duration {seconds} s at period {period} s is not a valid schedule"),
            source: None,
        });
    }
    let n = (seconds / period).round();
    if n > 1.0e7 {
        return Err(HeadError::Device {
            head: head.info().device.clone(),
            message: format!("{n} samples is more than 10 million"),
            source: None,
        });
    }
    Ok(n as usize)
}

fn run_steps(
    head: &mut dyn Head,
    steps: usize,
    period: f64,
    stop: &AtomicBool,
    each: &mut dyn FnMut(&JointState),
    mut step: impl FnMut(&mut dyn Head, f64, &mut JointState) -> Result<(), HeadError>,
) -> Result<usize, HeadError> {
    let wall = head.time_base() != TimeBase::Simulated;
    let start = Instant::now();
    let mut s = JointState::default();
    for k in 0..steps {
        if wall {
            // Sleep in slices so that a stop request is seen within 50 ms even at low rates.
            let due = start + Duration::from_secs_f64(period * k as f64);
            while let Some(wait) = due.checked_duration_since(Instant::now()) {
                if stop.load(Ordering::Relaxed) {
                    return Ok(k);
                }
                std::thread::sleep(wait.min(Duration::from_millis(50)));
            }
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(k);
        }
        step(head, period, &mut s)?;
        each(&s);
    }
    Ok(steps)
}
