//! Test vocabulary: an emulated FLIR D46 served over loopback TCP on the wall clock, a chain
//! whose zero looks horizontally (the FLIR's own zero), static stereo frames rendered from the
//! demo scene, image folders and MJPEG streams on 127.0.0.1.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;
use nalgebra::Vector3;
use sightline_head::{Head, JointLimits, JointState};
use sightline_kinematics::{CameraHome, Chain, RevoluteJoint};
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, Framing};
use sightline_ptu::open::{OpenOptions, PtuHead, open};
use sightline_ptu::server::{ServeOptions, TcpServer};
use sightline_scene::CameraPose;
use sightline_track::{Acquired, FrameSource, TrackScene};
use sightline_vision::ColorSpec;

/// The demo scene's colour range (orange ball).
pub const RANGE: &str = "0,120,60:20,255,255";

/// The calibration of the demo's rig (640×480).
pub fn calib() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/rig/opencv_samples_stereo.yml")
}

pub fn color() -> ColorSpec {
    ColorSpec::parse(&[RANGE], false).unwrap()
}

/// Held by every wall-clock test of a binary: they run one at a time, so that the cameras,
/// the emulator and the loop of one test do not compete for the two cores with another's.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A fresh folder under the system temp dir.
pub fn tempdir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "sightline-rig-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A FLIR D46 emulator on 127.0.0.1 (a fresh unit per connection), on the wall clock.
pub struct Flir {
    pub addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Flir {
    pub fn serve(faults: &str) -> Flir {
        let server = TcpServer::bind("127.0.0.1:0", false).unwrap();
        let addr = server.local_addr();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let spec = FaultSpec::parse(faults).unwrap();
        let thread = std::thread::spawn(move || {
            let _ = server.run(
                || FlirEmu::with(FlirModel::d46(), Framing::Tcp, &spec),
                &s,
                &ServeOptions::default(),
            );
        });
        Flir {
            addr,
            stop,
            thread: Some(thread),
        }
    }

    pub fn device(&self) -> String {
        format!("tcp://{}", self.addr)
    }

    /// Our FLIR driver over TCP, reading the actual speeds (`PD TD`) with every state.
    pub fn open(&self) -> Box<dyn PtuHead> {
        let opts = OpenOptions {
            flir: FlirConfig {
                measure_speed: true,
                ..FlirConfig::default()
            },
            ..OpenOptions::default()
        };
        open(&self.device(), &opts).unwrap()
    }
}

impl Drop for Flir {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Poll (at most 3 s) until the head reports zero speed on every joint twice in a row, 50 ms
/// apart, at the same angles: halted.
pub fn is_still(head: &mut dyn Head) -> bool {
    let end = Instant::now() + Duration::from_secs(3);
    let mut s = JointState::default();
    let mut prev: Option<Vec<f64>> = None;
    while Instant::now() < end {
        if head.read_state(&mut s).is_err() {
            return false;
        }
        let still = s
            .theta_dot
            .as_ref()
            .is_some_and(|d| d.iter().all(|v| *v == 0.0));
        if still && prev.as_ref() == Some(&s.theta) {
            return true;
        }
        prev = still.then(|| s.theta.clone());
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// A pan-tilt chain whose zero looks along +e1 (horizontal), pan about e3 (counter-clockwise
/// seen from above), tilt positive upwards, as a FLIR unit counts its axes; the camera frame
/// at zero has image x = −e2 (right), image y = −e3 (down). Limits wide (the unit's own apply).
pub fn horizontal_chain() -> Chain {
    let free = JointLimits {
        lower: -10.0,
        upper: 10.0,
        max_velocity: f64::INFINITY,
    };
    Chain::new(
        vec![
            RevoluteJoint {
                name: "pan".into(),
                axis: Vector3::z(),
                point: Vector3::zeros(),
                limits: free,
            },
            RevoluteJoint {
                name: "tilt".into(),
                axis: -Vector3::y(),
                point: Vector3::zeros(),
                limits: free,
            },
        ],
        CameraHome {
            optical_axis: Vector3::x(),
            image_x: -Vector3::y(),
            center: Vector3::zeros(),
        },
    )
    .unwrap()
}

/// The demo scene's stereo pair at t = 0 seen from the paper's θ0 (the ball about 7° off the
/// optical axis), rendered once.
pub fn demo_pair() -> &'static (RgbImage, RgbImage) {
    static PAIR: OnceLock<(RgbImage, RgbImage)> = OnceLock::new();
    PAIR.get_or_init(|| {
        let scene = TrackScene::demo().unwrap();
        let mut src = scene.source();
        let f = Chain::ptu()
            .forward(&[std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3])
            .unwrap();
        let pose = CameraPose {
            center: f.camera_center,
            base_from_camera: f.base_from_camera.to_rotation_matrix(),
        };
        match src.acquire(0, &pose).unwrap() {
            Acquired::Pair { left, right, .. } => (left.clone(), right.clone()),
            Acquired::Unreadable(m) => panic!("{m}"),
        }
    })
}

/// The same view with the target hidden (background only).
pub fn empty_pair() -> &'static (RgbImage, RgbImage) {
    static PAIR: OnceLock<(RgbImage, RgbImage)> = OnceLock::new();
    PAIR.get_or_init(|| {
        let scene = TrackScene::demo().unwrap();
        let mut src = scene.source();
        src.occlusions = vec![(0, u64::MAX)];
        let f = Chain::ptu()
            .forward(&[std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3])
            .unwrap();
        let pose = CameraPose {
            center: f.camera_center,
            base_from_camera: f.base_from_camera.to_rotation_matrix(),
        };
        match src.acquire(0, &pose).unwrap() {
            Acquired::Pair { left, right, .. } => (left.clone(), right.clone()),
            Acquired::Unreadable(m) => panic!("{m}"),
        }
    })
}

pub fn jpeg(img: &RgbImage) -> Vec<u8> {
    sightline_live::encode_jpeg(img, 90).unwrap()
}

/// `left/` and `right/` folders under `dir`, each with `copies` copies of the image as JPEG.
pub fn jpeg_folders(dir: &Path, pair: &(RgbImage, RgbImage), copies: usize) -> (PathBuf, PathBuf) {
    let (l, r) = (dir.join("left"), dir.join("right"));
    std::fs::create_dir_all(&l).unwrap();
    std::fs::create_dir_all(&r).unwrap();
    let (jl, jr) = (jpeg(&pair.0), jpeg(&pair.1));
    for i in 0..copies {
        std::fs::write(l.join(format!("{i:03}.jpg")), &jl).unwrap();
        std::fs::write(r.join(format!("{i:03}.jpg")), &jr).unwrap();
    }
    (l, r)
}

/// `dir:` URIs of two folders looped at `fps`.
pub fn dir_uris(
    l: &Path,
    r: &Path,
    fps: f64,
) -> (sightline_live::SourceUri, sightline_live::SourceUri) {
    let p = |d: &Path| {
        sightline_live::SourceUri::parse(&format!("dir:{}?fps={fps}&loop=1", d.display())).unwrap()
    };
    (p(l), p(r))
}

/// Events as lines, for assertions and failure messages.
#[derive(Default)]
pub struct Log {
    pub lines: Vec<String>,
}

/// Two MJPEG streams `/left.mjpg` and `/right.mjpg` on 127.0.0.1 showing a fixed pair at
/// `fps` (both parts of frame n stamped with the same capture instant), optionally only the
/// first `limit` frames (then the server stays up but publishes nothing).
pub struct Cameras {
    server: Option<sightline_live::MjpegServer>,
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Cameras {
    pub fn serve(pair: &(RgbImage, RgbImage), fps: f64, limit: Option<u64>) -> Cameras {
        let server = sightline_live::MjpegServer::bind("127.0.0.1:0").unwrap();
        let addr = server.local_addr();
        let (lp, rp) = (server.stream("/left.mjpg"), server.stream("/right.mjpg"));
        let (jl, jr): (Arc<[u8]>, Arc<[u8]>) = (jpeg(&pair.0).into(), jpeg(&pair.1).into());
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::spawn(move || {
            let start = Instant::now();
            let period = Duration::from_secs_f64(1.0 / fps);
            let mut n = 0u32;
            while !s.load(Ordering::Relaxed) && limit.is_none_or(|l| u64::from(n) < l) {
                let due = start + period * n;
                let now = Instant::now();
                if due > now {
                    std::thread::sleep(due - now);
                }
                lp.publish_jpeg(jl.clone(), due);
                rp.publish_jpeg(jr.clone(), due);
                n += 1;
            }
        });
        Cameras {
            server: Some(server),
            addr,
            stop,
            thread: Some(thread),
        }
    }

    /// The two URIs, with a 1 s read timeout and `reconnect` attempts.
    pub fn uris(&self, reconnect: u32) -> (sightline_live::SourceUri, sightline_live::SourceUri) {
        let u = |p: &str| {
            sightline_live::SourceUri::parse(&format!(
                "http://{}/{p}.mjpg#timeout_ms=1000&reconnect={reconnect}",
                self.addr
            ))
            .unwrap()
        };
        (u("left"), u("right"))
    }

    /// Stop publishing and take the server down (every connection closed, nothing listens).
    pub fn kill(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.server = None;
    }
}

impl Drop for Cameras {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Options for the safety tests: the horizontal chain, the demo's vision settings, a 3-sample
/// latency check.
pub fn options(t: f64, duration: f64) -> sightline_rig::LiveOptions {
    let mut o = sightline_rig::LiveOptions::new(t, color());
    o.chain = horizontal_chain();
    o.duration = Some(duration);
    o.select = sightline_vision::SelectPolicy::Ball;
    o.min_area = 4;
    // The check runs (its numbers are reported) but never refuses: on a loaded 2-core machine
    // the measured latency of these loopback rigs can exceed the gain's delay margin, and the
    // tests using these options are about something else (crates/rig/tests/latency.rs tests
    // the refusal itself with its own options).
    o.latency_check = Some(sightline_rig::LatencyCheck {
        samples: 3,
        insist: true,
    });
    o
}

/// The trace CSV's data rows and `live.json` after writing the run's outputs into `dir`.
pub fn written(run: &sightline_rig::LiveRun, dir: &Path) -> (usize, serde_json::Value) {
    let files = run.write(dir).unwrap();
    assert!(files.iter().any(|f| f.ends_with("live.json")));
    let csv = std::fs::read_to_string(dir.join(format!("trace_{}.csv", run.trace.label))).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("live.json")).unwrap()).unwrap();
    (csv.lines().count() - 1, json)
}
