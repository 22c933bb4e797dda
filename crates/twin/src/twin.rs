//! The running twin: a persistent emulated FLIR PTU on a TCP address, two MJPEG streams of
//! the scene rendered from its current pose on an HTTP address, timed faults, and the hooks
//! tests use to break and inspect it.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;
use nalgebra::Vector3;
use serde::Serialize;
use sightline_head::Mount;
use sightline_kinematics::Chain;
use sightline_live::{MjpegPublisher, MjpegServer, StreamStats};
use sightline_ptu::PtuError;
use sightline_ptu::flir::{FlirEmu, FlirModel, Framing};
use sightline_ptu::server::{ServeOptions, ServeStats, ServerControl, SharedUnit, TcpServer};

use crate::capture::Capture;
use crate::error::TwinError;
use crate::faults::{RigFault, TwinFaults};
use crate::world::TwinScene;

/// Where the emulated PTU listens by default (FLIR's TCP port; loopback).
pub const DEFAULT_PTU_ADDR: &str = "127.0.0.1:4000";
/// Where the cameras are served by default (loopback).
pub const DEFAULT_HTTP_ADDR: &str = sightline_live::DEFAULT_ADDR;
/// Frames per second of each camera by default.
pub const DEFAULT_FPS: f64 = 10.0;
/// JPEG quality of the served frames by default.
pub const DEFAULT_JPEG_QUALITY: u8 = 90;
/// The left camera's path.
pub const LEFT_PATH: &str = "/left.mjpg";
/// The right camera's path.
pub const RIGHT_PATH: &str = "/right.mjpg";
/// The side-by-side stereo stream's path: each part one JPEG of the left image and the right
/// image side by side (twice the width), as a ZED or an ELP stereo board sends it, for an
/// `sbs:` source. Rendered from the same pose and instant as the two single streams, and
/// encoded only while a client is connected.
pub const SBS_PATH: &str = "/sbs.mjpg";
/// The calibration file's path (OpenCV YAML of the rig).
pub const CALIB_PATH: &str = "/calib.yml";
/// How long a PTU hook waits for its effect (the server checks its controls every 5 ms).
const HOOK_TIMEOUT: Duration = Duration::from_secs(2);
/// Frame records kept for [`TwinHandle::frames`].
pub const FRAME_LOG: usize = 1024;
/// The nice value of the twin's camera threads (Linux): rendering yields to the emulated PTU
/// and to a tracking loop in the same process, as separate hardware would not compete.
pub const CAMERA_NICE: i32 = 10;

/// Everything the twin is made of. Field by field this is what `sightline twin` takes on its
/// command line (`--scene`, `--ptu-tcp`, `--http`, `--fps`, `--model`, `--faults`).
#[derive(Debug, Clone)]
pub struct TwinOptions {
    /// The world rendered (default: the embedded demo scene).
    pub scene: TwinScene,
    /// The kinematic chain whose camera is the rig's right camera (default: the paper's PTU).
    pub chain: Chain,
    /// How the unit's angles map onto the chain's (default: [`Mount::flir_ptu`], the unit's
    /// zero looking horizontally along +e1).
    pub mount: Mount,
    /// The PTU's TCP address (default [`DEFAULT_PTU_ADDR`]; port 0 = any free port).
    pub ptu_addr: String,
    /// The cameras' HTTP address (default [`DEFAULT_HTTP_ADDR`]; port 0 = any free port).
    pub http_addr: String,
    /// Serve on addresses other than loopback (default `false`: refused).
    pub allow_non_loopback: bool,
    /// Frames per second of both cameras (default [`DEFAULT_FPS`]; in (0, 120]).
    pub fps: f64,
    /// JPEG quality (default [`DEFAULT_JPEG_QUALITY`]).
    pub jpeg_quality: u8,
    /// The emulated unit (default a D46).
    pub model: FlirModel,
    /// Fault spec ([`TwinFaults`] grammar: timed rig faults and the unit's faults; default
    /// none).
    pub faults: String,
    /// Where the unit is at power-up, in its own angles (rad; default its zero). Rounded to
    /// whole positions, as a real unit stands.
    pub unit_start: [f64; 2],
    /// Threads that render and encode (default: the machine's parallelism).
    pub render_threads: usize,
    /// The nice value of the camera threads (Linux; default [`CAMERA_NICE`]: rendering yields
    /// to the emulated PTU and to a tracking loop in the same process). A twin sharing a
    /// loaded machine with other processes at nice 0 (a test beside compilers) may set 0: at
    /// nice 10 a thread gets about a tenth of a nice-0 thread's share of the CPU, which made
    /// its frames arrive over 2T old under a load average of 16 on 2 cores.
    pub camera_nice: i32,
}

impl TwinOptions {
    /// The options for `scene`, everything else at its default.
    pub fn new(scene: TwinScene) -> TwinOptions {
        TwinOptions {
            scene,
            chain: Chain::ptu(),
            mount: Mount::flir_ptu(),
            ptu_addr: DEFAULT_PTU_ADDR.into(),
            http_addr: DEFAULT_HTTP_ADDR.into(),
            allow_non_loopback: false,
            fps: DEFAULT_FPS,
            jpeg_quality: DEFAULT_JPEG_QUALITY,
            model: FlirModel::d46(),
            faults: String::new(),
            unit_start: [0.0, 0.0],
            render_threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
            camera_nice: CAMERA_NICE,
        }
    }

    /// The defaults with the embedded demo scene.
    pub fn demo() -> Result<TwinOptions, TwinError> {
        Ok(TwinOptions::new(TwinScene::demo()?))
    }

    /// Both addresses on port 0 (any free loopback port), for tests and parallel twins.
    pub fn on_free_ports(mut self) -> TwinOptions {
        self.ptu_addr = "127.0.0.1:0".into();
        self.http_addr = "127.0.0.1:0".into();
        self
    }
}

/// The emulated unit as a test sees it, at the instant it was asked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitSnapshot {
    /// Time since the twin started (s): the unit's clock.
    pub t: f64,
    /// The mechanism's angles in the unit's terms (rad; true positions, not rounded to counts).
    pub unit_theta: [f64; 2],
    /// Its actual speeds in the unit's terms (rad/s).
    pub unit_rates: [f64; 2],
    /// The same angles through the mount: the chain's θ (rad).
    pub chain_theta: [f64; 2],
    /// The actual speeds as chain rates (rad/s).
    pub chain_rates: [f64; 2],
    /// Whether pure velocity mode (`CV`) is on.
    pub velocity_mode: bool,
    /// Whether the unit is held stopped ([`TwinHandle::halt_unit`], a console's halt).
    pub held: bool,
    /// Commands the unit received since power-up.
    pub commands: u64,
    /// Whether a host is connected now.
    pub connected: bool,
    /// Connections accepted so far.
    pub connections: u64,
}

/// What one served stereo frame showed: the ground truth of a pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameRecord {
    /// The twin's frame number (pairs rendered since the start, all camera sessions).
    pub index: u64,
    /// The camera session (0 at the start, +1 each time the cameras come up again).
    pub session: u64,
    /// The `X-Sequence` of both parts (from 0 in each session).
    pub seq: u64,
    /// The capture instant: when the pose was sampled and the scene's time frozen.
    #[serde(skip)]
    pub captured: Instant,
    /// The capture time in s since the twin started (the target path's time).
    pub t: f64,
    /// The `X-Timestamp` of both parts (s since this session's server started).
    pub stamp_s: f64,
    /// The unit's angles at capture (rad, unit terms).
    pub unit_theta: [f64; 2],
    /// The unit's actual speeds at capture (rad/s, unit terms).
    pub unit_rates: [f64; 2],
    /// The chain's θ at capture (rad): the pose the pair was rendered from.
    pub chain_theta: [f64; 2],
    /// The target's centre at capture (base frame, m).
    pub target: [f64; 3],
    /// Whether the target was drawn.
    pub visible: bool,
    /// Render time of the pair (ms).
    pub render_ms: f64,
    /// Encode time of the pair (ms).
    pub encode_ms: f64,
    /// The `X-Sequence` of the side-by-side part of this pair ([`SBS_PATH`]), when one was
    /// served (only while a client is connected: its numbers then differ from `seq`).
    pub sbs_seq: Option<u64>,
}

/// Mean and maximum of a duration (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Timing {
    /// Samples.
    pub count: u64,
    /// Mean (ms).
    pub mean_ms: f64,
    /// Largest (ms).
    pub max_ms: f64,
}

impl Timing {
    fn add(&mut self, d: Duration) {
        let ms = d.as_secs_f64() * 1e3;
        self.count += 1;
        self.mean_ms += (ms - self.mean_ms) / self.count as f64;
        self.max_ms = self.max_ms.max(ms);
    }
}

/// A rig fault as it was applied.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AppliedFault {
    /// When (s since the start).
    pub t: f64,
    /// Which (its spec name).
    pub fault: &'static str,
    /// `None` if it took effect, else why not (e.g. the port could not be bound again).
    pub error: Option<String>,
}

/// Counters of a running twin.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct TwinStats {
    /// Time since the start (s).
    pub elapsed_s: f64,
    /// Stereo pairs rendered and published.
    pub frames: u64,
    /// Frame deadlines skipped because rendering and encoding took longer than a period.
    pub skipped: u64,
    /// Frames that failed (render or encode error).
    pub errors: u64,
    /// The last such error.
    pub last_error: Option<String>,
    /// Frame rate reached over the last frame records of this camera session (pairs/s).
    pub fps: f64,
    /// Rendering both images.
    pub render: Timing,
    /// Encoding both images (in parallel).
    pub encode: Timing,
    /// Camera sessions (1 + times the cameras came up again).
    pub camera_sessions: u64,
    /// Whether the cameras are up.
    pub cameras_up: bool,
    /// The left stream of the current session.
    pub left: StreamStats,
    /// The right stream of the current session.
    pub right: StreamStats,
    /// PTU connections accepted.
    pub ptu_connections: u64,
    /// Whether a host is connected to the PTU.
    pub ptu_connected: bool,
    /// Rig faults applied (timed or by a hook).
    pub faults: Vec<AppliedFault>,
}

struct Cameras {
    server: MjpegServer,
    left: MjpegPublisher,
    right: MjpegPublisher,
    sbs: MjpegPublisher,
    session: u64,
}

impl Cameras {
    /// The twin's routes on `server`.
    fn on(server: MjpegServer, rig_yaml: &Arc<[u8]>, session: u64) -> Cameras {
        server.add_file(CALIB_PATH, "text/yaml", rig_yaml.clone());
        Cameras {
            left: server.stream(LEFT_PATH),
            right: server.stream(RIGHT_PATH),
            sbs: server.stream(SBS_PATH),
            server,
            session,
        }
    }
}

#[derive(Default)]
struct Counters {
    frames: u64,
    skipped: u64,
    errors: u64,
    last_error: Option<String>,
    render: Timing,
    encode: Timing,
    faults: Vec<AppliedFault>,
}

/// A stop flag that sleeping threads wake on at once.
#[derive(Default)]
pub(crate) struct Stopper {
    stopped: Mutex<bool>,
    cv: Condvar,
}

impl Stopper {
    pub(crate) fn stop(&self) {
        *lock(&self.stopped) = true;
        self.cv.notify_all();
    }

    fn is_stopped(&self) -> bool {
        *lock(&self.stopped)
    }

    /// Sleep until `deadline`; `false` if stopped meanwhile (or before).
    pub(crate) fn sleep_until(&self, deadline: Instant) -> bool {
        let mut stopped = lock(&self.stopped);
        loop {
            if *stopped {
                return false;
            }
            let now = Instant::now();
            if now >= deadline {
                return true;
            }
            stopped = self
                .cv
                .wait_timeout(stopped, deadline - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
    }
}

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Nothing here can be left half-updated by a panicking holder: hand the value on.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The unit at one instant, in its own terms (rad, rad/s).
#[derive(Debug, Clone, Copy)]
pub(crate) struct UnitNow {
    pub at: Instant,
    pub theta: [f64; 2],
    pub rates: [f64; 2],
    pub velocity_mode: bool,
    pub commands: u64,
    pub held: bool,
}

/// The last rendered pair, shared with a console ([`crate::TwinConsole`]) while it wants
/// images.
#[derive(Clone)]
pub(crate) struct Views {
    pub index: u64,
    pub left: Arc<RgbImage>,
    pub right: Arc<RgbImage>,
}

/// Lock order: `frames` before `cameras` (the camera thread publishes a pair while holding
/// the frame log, so that a client holding a frame finds its record); `counters`, `unit` and
/// the stopper are leaves, never held while another lock is taken.
pub(crate) struct Inner {
    pub(crate) scene: TwinScene,
    pub(crate) chain: Chain,
    pub(crate) mount: Mount,
    model: FlirModel,
    pub(crate) fps: f64,
    pub(crate) epoch: Instant,
    unit: SharedUnit<FlirEmu>,
    ptu: Arc<ServerControl>,
    ptu_addr: SocketAddr,
    http_addr: SocketAddr,
    rig_yaml: Arc<[u8]>,
    cameras: Mutex<Option<Cameras>>,
    sessions: AtomicU64,
    frames: Mutex<VecDeque<FrameRecord>>,
    counters: Mutex<Counters>,
    pub(crate) stopper: Stopper,
    /// Whether a console wants the rendered images (`views`, a leaf lock).
    pub(crate) want_views: AtomicBool,
    pub(crate) views: Mutex<Option<Views>>,
}

impl Inner {
    /// Radians per position of each axis.
    fn rad_per_position(&self) -> [f64; 2] {
        let r = |arcsec: f64| arcsec * std::f64::consts::PI / 648_000.0;
        [
            r(self.model.pan.resolution_arcsec),
            r(self.model.tilt.resolution_arcsec),
        ]
    }

    /// The unit advanced to now.
    pub(crate) fn sample_unit(&self) -> UnitNow {
        let k = self.rad_per_position();
        let mut u = self.unit.lock();
        let now = Instant::now();
        u.advance(now.saturating_duration_since(self.epoch));
        let (p, v) = (u.positions(), u.speeds());
        UnitNow {
            at: now,
            theta: [p[0] * k[0], p[1] * k[1]],
            rates: [v[0] * k[0], v[1] * k[1]],
            velocity_mode: u.velocity_mode(),
            commands: u.commands_received(),
            held: u.is_held(),
        }
    }

    /// Hold the unit stopped or release it (`FlirEmu::set_held`: the halt the host's `H`
    /// does, kept while held).
    pub(crate) fn hold_unit(&self, held: bool) {
        let mut u = self.unit.lock();
        u.set_held(Instant::now().saturating_duration_since(self.epoch), held);
    }

    fn bind_cameras(&self, addr: &str) -> Result<Cameras, TwinError> {
        let server = MjpegServer::bind(addr).map_err(|source| TwinError::Http {
            addr: addr.to_owned(),
            source,
        })?;
        let session = self.sessions.fetch_add(1, Ordering::SeqCst);
        Ok(Cameras::on(server, &self.rig_yaml, session))
    }

    fn cameras_down(&self) {
        let old = lock(&self.cameras).take();
        drop(old); // closes the listener and every client (outside the lock)
    }

    fn cameras_up(&self) -> Result<(), TwinError> {
        if self.stopper.is_stopped() {
            return Err(TwinError::Stopped);
        }
        let mut cams = lock(&self.cameras);
        if cams.is_none() {
            *cams = Some(self.bind_cameras(&self.http_addr.to_string())?);
        }
        Ok(())
    }

    /// Wait until the PTU's server has acted on the control requests, at most
    /// [`HOOK_TIMEOUT`]: the hooks return once their effect is in place, so a test may act on
    /// it at once.
    fn until(&self, what: &str) -> Option<String> {
        let deadline = Instant::now() + HOOK_TIMEOUT;
        while !self.ptu.is_settled() {
            if Instant::now() >= deadline || self.ptu.is_stopped() {
                return Some(format!("not done within {HOOK_TIMEOUT:?}: {what}"));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        None
    }

    fn apply(&self, fault: RigFault) {
        let error = match fault {
            RigFault::CamerasDown => {
                self.cameras_down();
                None
            }
            RigFault::CamerasUp => self.cameras_up().err().map(|e| e.to_string()),
            RigFault::CamerasDrop => {
                if let Some(c) = lock(&self.cameras).as_ref() {
                    c.server.drop_clients();
                }
                None
            }
            RigFault::PtuDrop => {
                self.ptu.drop_connection();
                self.until("the PTU connection closed")
            }
            RigFault::PtuDown => {
                self.ptu.set_down(true);
                self.until("the PTU listener closed")
            }
            RigFault::PtuUp => {
                self.ptu.set_down(false);
                self.until("the PTU listening again")
            }
        };
        lock(&self.counters).faults.push(AppliedFault {
            t: self.epoch.elapsed().as_secs_f64(),
            fault: fault.name(),
            error,
        });
    }
}

/// Starts the digital twin (see [`Twin::start`]).
pub struct Twin;

impl Twin {
    /// Check `options`, bind both addresses, and start serving: the PTU on its thread, the
    /// cameras on theirs (rendering at `fps` from the unit's pose at each capture instant),
    /// and the timed faults. Returns once both listeners are bound, so a client may connect
    /// at once.
    ///
    /// ```
    /// use sightline_twin::{Twin, TwinOptions};
    /// let twin = Twin::start(TwinOptions::demo().unwrap().on_free_ports()).unwrap();
    /// assert!(twin.ptu_device().starts_with("tcp://127.0.0.1:"));
    /// assert!(twin.left_url().ends_with("/left.mjpg"));
    /// let unit = twin.unit();
    /// assert_eq!((unit.unit_theta, unit.velocity_mode), ([0.0, 0.0], false));
    /// twin.stop();
    /// // Loopback only, unless asked:
    /// let mut opts = TwinOptions::demo().unwrap().on_free_ports();
    /// opts.http_addr = "192.0.2.1:0".into(); // RFC 5737 documentation address, refused before any bind
    /// assert!(Twin::start(opts).is_err());
    /// ```
    pub fn start(options: TwinOptions) -> Result<TwinHandle, TwinError> {
        let o = options;
        if !(o.fps.is_finite() && o.fps > 0.0 && o.fps <= 120.0) {
            return Err(TwinError::Option {
                field: "fps",
                value: o.fps.to_string(),
                reason: "must be a number of frames per second in (0, 120]".into(),
            });
        }
        if o.render_threads == 0 {
            return Err(TwinError::Option {
                field: "render_threads",
                value: "0".into(),
                reason: "must be at least 1".into(),
            });
        }
        let faults = TwinFaults::parse(&o.faults)?;
        let capture = Capture::new(&o.scene, &o.chain, &o.mount, o.jpeg_quality)?;
        let start = unit_start_positions(&o.model, o.unit_start)?;
        check_address("PTU", &o.ptu_addr, o.allow_non_loopback)?;
        check_address("HTTP", &o.http_addr, o.allow_non_loopback)?;

        // Bind both before anything runs; the cameras' server epoch is the twin's epoch, so
        // the first session's X-Timestamp is the twin's time exactly.
        let server = MjpegServer::bind(o.http_addr.as_str()).map_err(|source| TwinError::Http {
            addr: o.http_addr.clone(),
            source,
        })?;
        let ptu_server =
            TcpServer::bind(&o.ptu_addr, o.allow_non_loopback).map_err(TwinError::Ptu)?;
        let epoch = server.epoch();
        let mut emu = FlirEmu::with(o.model.clone(), Framing::Tcp, faults.unit());
        emu.place(start);
        let unit = SharedUnit::with_epoch(emu, epoch);
        let nice = o.camera_nice;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(o.render_threads)
            .thread_name(|i| format!("twin-render-{i}"))
            .start_handler(move |_| renice(nice))
            .build()
            .map_err(|e| TwinError::Option {
                field: "render_threads",
                value: o.render_threads.to_string(),
                reason: format!("cannot start the render threads: {e}"),
            })?;
        let rig_yaml: Arc<[u8]> = o.scene.rig_yaml().into_bytes().into();
        let cameras = Cameras::on(server, &rig_yaml, 0);
        let inner = Arc::new(Inner {
            http_addr: cameras.server.local_addr(),
            ptu_addr: ptu_server.local_addr(),
            scene: o.scene,
            chain: o.chain,
            mount: o.mount,
            model: o.model,
            fps: o.fps,
            epoch,
            unit,
            ptu: Arc::new(ServerControl::default()),
            rig_yaml,
            cameras: Mutex::new(Some(cameras)),
            sessions: AtomicU64::new(1),
            frames: Mutex::new(VecDeque::with_capacity(FRAME_LOG)),
            counters: Mutex::new(Counters::default()),
            stopper: Stopper::default(),
            want_views: AtomicBool::new(false),
            views: Mutex::new(None),
        });

        let (u, c) = (inner.unit.clone(), inner.ptu.clone());
        let serve = ServeOptions {
            baud: 0,
            poll: Duration::from_millis(5),
        };
        let ptu_thread = std::thread::Builder::new()
            .name("twin-ptu".into())
            .spawn(move || ptu_server.run_persistent(&u, &c, &serve))
            .map_err(|e| thread_error("PTU", e))?;
        let mut threads = Vec::new();
        let i = inner.clone();
        let capture = capture.with_pool(Arc::new(pool));
        threads.push(
            std::thread::Builder::new()
                .name("twin-cameras".into())
                .spawn(move || camera_loop(&i, capture, nice))
                .map_err(|e| thread_error("camera", e))?,
        );
        if !faults.timed().is_empty() {
            let i = inner.clone();
            let timed = faults.timed().to_vec();
            threads.push(
                std::thread::Builder::new()
                    .name("twin-faults".into())
                    .spawn(move || {
                        for f in timed {
                            if !i.stopper.sleep_until(i.epoch + f.at) {
                                return;
                            }
                            i.apply(f.fault);
                        }
                    })
                    .map_err(|e| thread_error("fault", e))?,
            );
        }
        Ok(TwinHandle {
            inner,
            threads,
            ptu_thread: Some(ptu_thread),
        })
    }
}

fn thread_error(what: &str, e: std::io::Error) -> TwinError {
    TwinError::Option {
        field: "render_threads",
        value: what.to_owned(),
        reason: format!("cannot start the {what} thread: {e}"),
    }
}

/// The unit's start pose in whole positions, checked against its limits.
fn unit_start_positions(model: &FlirModel, start: [f64; 2]) -> Result<[f64; 2], TwinError> {
    let mut out = [0.0; 2];
    for (i, axis) in [&model.pan, &model.tilt].into_iter().enumerate() {
        let rad = axis.resolution_arcsec * std::f64::consts::PI / 648_000.0;
        let p = (start[i] / rad).round();
        if !(p.is_finite() && p >= axis.min as f64 && p <= axis.max as f64) {
            return Err(TwinError::Option {
                field: "unit_start",
                value: format!("[{}, {}]", start[0], start[1]),
                reason: format!(
                    "{} {} rad is outside the {}'s range [{}, {}] rad",
                    ["pan", "tilt"][i],
                    start[i],
                    model.name,
                    axis.min as f64 * rad,
                    axis.max as f64 * rad
                ),
            });
        }
        out[i] = p;
    }
    Ok(out)
}

/// Refuse an address that resolves to nothing or (unless allowed) beyond loopback.
pub(crate) fn check_address(
    what: &'static str,
    addr: &str,
    allow: bool,
) -> Result<SocketAddr, TwinError> {
    let err = |reason: String| TwinError::Address {
        what,
        addr: addr.to_owned(),
        reason,
    };
    let addrs = sightline_ptu::server::serving_addresses(addr, allow).map_err(|m| {
        // The twin's option that allows it is `allow_non_loopback`.
        if m.contains("not a loopback address") {
            err(format!("{m} (allow_non_loopback)"))
        } else {
            err(m)
        }
    })?;
    Ok(addrs[0])
}

/// Lower the calling thread's scheduling priority (Linux: nice is per thread).
fn renice(nice: i32) {
    #[cfg(target_os = "linux")]
    // SAFETY: a plain syscall on the calling thread (who = 0); failure only leaves the priority.
    unsafe {
        let _ = libc::setpriority(libc::PRIO_PROCESS, 0, nice);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = nice;
}

fn camera_loop(inner: &Inner, mut capture: Capture, nice: i32) {
    renice(nice);
    let fps = inner.fps;
    let mut n: u64 = 0; // the next deadline: epoch + n / fps
    let mut index: u64 = 0; // pairs rendered
    loop {
        let due = inner.epoch + Duration::from_secs_f64(n as f64 / fps);
        if !inner.stopper.sleep_until(due) {
            return;
        }
        // Frames not rendered in time are skipped, never queued: a camera runs at its rate.
        let behind = (Instant::now().saturating_duration_since(due).as_secs_f64() * fps) as u64;
        if behind > 0 {
            lock(&inner.counters).skipped += behind;
        }
        n += 1 + behind;
        if lock(&inner.cameras).is_none() {
            continue; // down: nothing to render for
        }
        let now = inner.sample_unit();
        let (captured, unit_theta, unit_rates) = (now.at, now.theta, now.rates);
        let t = captured
            .saturating_duration_since(inner.epoch)
            .as_secs_f64();
        match capture.capture(unit_theta, t, index) {
            Ok(pair) => {
                if inner.want_views.load(Ordering::Relaxed) {
                    let (l, r) = capture.images();
                    let views = Views {
                        index,
                        left: Arc::new(l.clone()),
                        right: Arc::new(r.clone()),
                    };
                    *lock(&inner.views) = Some(views);
                }
                // The side-by-side part only for a connected client (it doubles the encoding).
                let sbs_wanted = lock(&inner.cameras)
                    .as_ref()
                    .is_some_and(|c| c.sbs.stats().clients > 0);
                let sbs_jpeg = match sbs_wanted.then(|| capture.side_by_side_jpeg()) {
                    Some(Ok(j)) => Some(j),
                    Some(Err(e)) => {
                        let mut k = lock(&inner.counters);
                        k.errors += 1;
                        k.last_error = Some(e.to_string());
                        None
                    }
                    None => None,
                };
                let render_ms = pair.render.as_secs_f64() * 1e3;
                let encode_ms = pair.encode.as_secs_f64() * 1e3;
                {
                    let mut k = lock(&inner.counters);
                    k.render.add(pair.render);
                    k.encode.add(pair.encode);
                }
                // The record is written under the log's lock taken before publishing, so a
                // client holding a frame always finds its record ([`TwinHandle::frame`] waits).
                let mut log = lock(&inner.frames);
                let published = lock(&inner.cameras).as_ref().map(|c| {
                    let seq = c.right.publish_jpeg(pair.right_jpeg, captured);
                    c.left.publish_jpeg(pair.left_jpeg, captured);
                    let sbs_seq = sbs_jpeg.map(|j| c.sbs.publish_jpeg(j, captured));
                    let stamp = captured.saturating_duration_since(c.server.epoch());
                    (c.session, seq, sbs_seq, stamp.as_secs_f64())
                });
                if let Some((session, seq, sbs_seq, stamp_s)) = published {
                    if log.len() == FRAME_LOG {
                        log.pop_front();
                    }
                    log.push_back(FrameRecord {
                        index,
                        session,
                        seq,
                        captured,
                        t,
                        stamp_s,
                        unit_theta,
                        unit_rates,
                        chain_theta: pair.chain_theta,
                        target: [pair.target.x, pair.target.y, pair.target.z],
                        visible: pair.visible,
                        render_ms,
                        encode_ms,
                        sbs_seq,
                    });
                    drop(log);
                    lock(&inner.counters).frames += 1;
                }
            }
            Err(e) => {
                let mut k = lock(&inner.counters);
                k.errors += 1;
                k.last_error = Some(e.to_string());
            }
        }
        index += 1;
    }
}

/// A running twin. Dropping it stops everything (as [`TwinHandle::stop`]).
///
/// Fault hooks (each also a timed item of the fault spec, see [`TwinFaults`]):
/// [`cameras_down`](Self::cameras_down) / [`cameras_up`](Self::cameras_up),
/// [`drop_camera_clients`](Self::drop_camera_clients),
/// [`drop_ptu_connection`](Self::drop_ptu_connection), [`ptu_down`](Self::ptu_down) /
/// [`ptu_up`](Self::ptu_up). Inspection: [`unit`](Self::unit) (positions, actual speeds,
/// velocity mode), [`with_unit`](Self::with_unit) (the emulator itself),
/// [`frames`](Self::frames) (the ground truth of every served pair), [`stats`](Self::stats).
pub struct TwinHandle {
    pub(crate) inner: Arc<Inner>,
    threads: Vec<JoinHandle<()>>,
    ptu_thread: Option<JoinHandle<Result<ServeStats, PtuError>>>,
}

impl TwinHandle {
    /// The PTU's address.
    pub fn ptu_addr(&self) -> SocketAddr {
        self.inner.ptu_addr
    }

    /// The PTU as a device string for `sightline_ptu::open::open` (`tcp://HOST:PORT`).
    pub fn ptu_device(&self) -> String {
        format!("tcp://{}", self.inner.ptu_addr)
    }

    /// The cameras' address.
    pub fn http_addr(&self) -> SocketAddr {
        self.inner.http_addr
    }

    /// `http://HOST:PORT` + `path`.
    pub fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.inner.http_addr)
    }

    /// The left stream's URL.
    pub fn left_url(&self) -> String {
        self.url(LEFT_PATH)
    }

    /// The right stream's URL.
    pub fn right_url(&self) -> String {
        self.url(RIGHT_PATH)
    }

    /// The side-by-side stream's URL ([`SBS_PATH`]; `sbs:` + this is one stereo source).
    pub fn sbs_url(&self) -> String {
        self.url(SBS_PATH)
    }

    /// The calibration file's URL.
    pub fn calib_url(&self) -> String {
        self.url(CALIB_PATH)
    }

    /// Time zero of the target path, the unit's clock and the first camera session's
    /// `X-Timestamp`.
    pub fn epoch(&self) -> Instant {
        self.inner.epoch
    }

    /// The scene.
    pub fn scene(&self) -> &TwinScene {
        &self.inner.scene
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.inner.chain
    }

    /// The mount.
    pub fn mount(&self) -> &Mount {
        &self.inner.mount
    }

    /// The emulated model.
    pub fn model(&self) -> &FlirModel {
        &self.inner.model
    }

    /// Frames per second of both cameras (asked for; [`TwinStats::fps`] is the rate reached).
    pub fn fps(&self) -> f64 {
        self.inner.fps
    }

    /// The emulated unit now: angles, actual speeds, velocity mode, connection.
    pub fn unit(&self) -> UnitSnapshot {
        let UnitNow {
            at,
            theta: unit_theta,
            rates: unit_rates,
            velocity_mode,
            commands,
            held,
        } = self.inner.sample_unit();
        let a = self.inner.mount.axes();
        UnitSnapshot {
            t: at.saturating_duration_since(self.inner.epoch).as_secs_f64(),
            unit_theta,
            unit_rates,
            chain_theta: [a[0].to_chain(unit_theta[0]), a[1].to_chain(unit_theta[1])],
            chain_rates: [
                a[0].rate_to_chain(unit_rates[0]),
                a[1].rate_to_chain(unit_rates[1]),
            ],
            velocity_mode,
            held,
            commands,
            connected: self.inner.ptu.is_connected(),
            connections: self.inner.ptu.connections(),
        }
    }

    /// Run `f` on the emulator itself (advanced to now), e.g. to read positions in the unit's
    /// counts or to place it. Hold it briefly: the PTU's server waits meanwhile.
    pub fn with_unit<R>(&self, f: impl FnOnce(&mut FlirEmu) -> R) -> R {
        let mut u = self.inner.unit.lock();
        u.advance(self.inner.unit.elapsed());
        f(&mut u)
    }

    /// The target's centre at `t` s after the start (base frame, m).
    pub fn target_at(&self, t: f64) -> Vector3<f64> {
        self.inner.scene.target_at(t)
    }

    /// The records of the last [`FRAME_LOG`] served pairs, oldest first.
    pub fn frames(&self) -> Vec<FrameRecord> {
        lock(&self.inner.frames).iter().copied().collect()
    }

    /// The record of the pair with `X-Sequence` `seq` in the current camera session.
    pub fn frame(&self, seq: u64) -> Option<FrameRecord> {
        let session = self.inner.sessions.load(Ordering::SeqCst).saturating_sub(1);
        lock(&self.inner.frames)
            .iter()
            .rev()
            .find(|r| r.session == session && r.seq == seq)
            .copied()
    }

    /// Counters so far.
    pub fn stats(&self) -> TwinStats {
        // One lock at a time (see `Inner`'s lock order): the camera thread takes the frame
        // log and then the cameras while it publishes.
        let (left, right, up) = match lock(&self.inner.cameras).as_ref() {
            Some(c) => (c.left.stats(), c.right.stats(), true),
            None => (StreamStats::default(), StreamStats::default(), false),
        };
        let session = self.inner.sessions.load(Ordering::SeqCst).saturating_sub(1);
        let fps = {
            let log = lock(&self.inner.frames);
            let recent: Vec<&FrameRecord> = log
                .iter()
                .rev()
                .take_while(|r| r.session == session)
                .take(100)
                .collect();
            match (recent.last(), recent.first()) {
                (Some(first), Some(last)) if recent.len() > 1 && last.t > first.t => {
                    (recent.len() - 1) as f64 / (last.t - first.t)
                }
                _ => 0.0,
            }
        };
        let k = lock(&self.inner.counters);
        TwinStats {
            elapsed_s: self.inner.epoch.elapsed().as_secs_f64(),
            frames: k.frames,
            skipped: k.skipped,
            errors: k.errors,
            last_error: k.last_error.clone(),
            fps,
            render: k.render,
            encode: k.encode,
            camera_sessions: self.inner.sessions.load(Ordering::SeqCst),
            cameras_up: up,
            left,
            right,
            ptu_connections: self.inner.ptu.connections(),
            ptu_connected: self.inner.ptu.is_connected(),
            faults: k.faults.clone(),
        }
    }

    /// Whether the cameras are being served.
    pub fn cameras_are_up(&self) -> bool {
        lock(&self.inner.cameras).is_some()
    }

    /// Kill both camera streams: every client is dropped and new connections are refused
    /// (the listener is closed); nothing is rendered until [`TwinHandle::cameras_up`].
    pub fn cameras_down(&self) {
        self.inner.apply(RigFault::CamerasDown);
    }

    /// Serve the cameras again on the same address (a new session: `X-Sequence` from 0 and
    /// `X-Timestamp` from the new server's start, as a restarted camera). No-op when up.
    pub fn cameras_up(&self) -> Result<(), TwinError> {
        self.inner.cameras_up()?;
        self.inner.apply(RigFault::CamerasUp);
        Ok(())
    }

    /// Drop every camera client once (they may reconnect at once).
    pub fn drop_camera_clients(&self) {
        self.inner.apply(RigFault::CamerasDrop);
    }

    /// Close the PTU's connection (the host sees the link drop; the unit keeps its pose,
    /// speeds and modes, and a unit in velocity mode keeps moving; reconnecting works).
    pub fn drop_ptu_connection(&self) {
        self.inner.apply(RigFault::PtuDrop);
    }

    /// Close the PTU's connection and refuse new ones (an unplugged cable).
    pub fn ptu_down(&self) {
        self.inner.apply(RigFault::PtuDown);
    }

    /// Accept PTU connections again.
    pub fn ptu_up(&self) {
        self.inner.apply(RigFault::PtuUp);
    }

    /// Stop the unit and hold it stopped, as an emergency stop on the unit itself would: both
    /// axes halt as the host's `H` command halts them (decelerating to rest), and while held
    /// the unit answers every command as usual but stays at rest. The host's line is not
    /// touched (no reply is sent). This is what a console's halt does
    /// ([`TwinHandle::serve_console`]).
    pub fn halt_unit(&self) {
        self.inner.hold_unit(true);
    }

    /// Release [`TwinHandle::halt_unit`]: the unit obeys the host's next motion command.
    pub fn resume_unit(&self) {
        self.inner.hold_unit(false);
    }

    /// Stop everything and wait for the threads; returns the final counters.
    pub fn stop(mut self) -> TwinStats {
        self.shutdown();
        self.stats()
    }

    fn shutdown(&mut self) {
        self.inner.stopper.stop();
        self.inner.ptu.stop();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        if let Some(t) = self.ptu_thread.take() {
            let _ = t.join();
        }
        self.inner.cameras_down();
    }
}

impl Drop for TwinHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}
