//! Drivers against emulators served on the wall clock: over a pseudo-terminal (real termios,
//! a symlink path, 9600-baud pacing) and over loopback TCP (127.0.0.1:0 only). Bounded: every
//! server stops at a flag, every wait has a deadline of seconds. Expected values: the D46
//! manual (limits, resolution) and the emulators' protocol texts (notes §1.4).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use sightline_head::{Head, HeadError, JointState};
use sightline_ptu::PtuError;
use sightline_ptu::dxl::DxlBus;
use sightline_ptu::emu::Emulator;
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, Framing};
use sightline_ptu::open::{OpenOptions, Protocol, open};
use sightline_ptu::server::{PtyServer, ServeOptions, ServeStats, TcpServer};

const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;

struct Served {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<ServeStats, PtuError>>>,
}

impl Served {
    fn finish(mut self) -> ServeStats {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap().unwrap()
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn link_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("sightline-ptu-{}-{name}", std::process::id()))
}

fn serve_pty<E: Emulator + 'static>(name: &str, emu: E, baud: u32) -> (Served, PathBuf) {
    let link = link_path(name);
    let server = PtyServer::create(&link).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let opts = ServeOptions {
        baud,
        ..ServeOptions::default()
    };
    let thread = std::thread::spawn(move || server.run(emu, &s, &opts));
    (
        Served {
            stop,
            thread: Some(thread),
        },
        link,
    )
}

fn serve_tcp(faults: &'static str) -> (Served, String) {
    let server = TcpServer::bind("127.0.0.1:0", false).unwrap();
    let addr = server.local_addr();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let thread = std::thread::spawn(move || {
        server.run(
            || {
                FlirEmu::with(
                    FlirModel::d46(),
                    Framing::Tcp,
                    &FaultSpec::parse(faults).unwrap(),
                )
            },
            &s,
            &ServeOptions::default(),
        )
    });
    (
        Served {
            stop,
            thread: Some(thread),
        },
        format!("tcp://{addr}"),
    )
}

fn quick() -> OpenOptions {
    OpenOptions {
        flir: FlirConfig {
            reply_timeout: Duration::from_millis(400),
            quiet: Duration::from_millis(60),
            ..FlirConfig::default()
        },
        ..OpenOptions::default()
    }
}

#[test]
fn flir_over_a_pty_at_9600_baud() {
    let (served, link) = serve_pty("flir", FlirEmu::new(FlirModel::d46()), 9600);
    let mut head = open(link.to_str().unwrap(), &quick()).unwrap();
    let info = head.unit_info().unwrap();
    assert_eq!(info.protocol, "flir");
    assert!((info.joints[1].limits.upper - 604.0 * D46_RAD).abs() < 1e-12);
    head.goto(&[0.05, 0.02], None, true).unwrap();
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    // 0.05 rad → 55.7 → 56 positions; 0.02 → 22.3 → 22.
    assert!((s.theta[0] - 56.0 * D46_RAD).abs() < 1e-12, "{:?}", s.theta);
    assert!((s.theta[1] - 22.0 * D46_RAD).abs() < 1e-12);
    head.apply_and_read(&[0.1, 0.0], 0.1, &mut s).unwrap();
    head.halt().unwrap();
    drop(head);
    let stats = served.finish();
    assert!(stats.bytes_in > 60 && stats.bytes_out > 100, "{stats:?}");
    assert!(!link.exists(), "the server removes its symlink");
}

#[test]
fn flir_over_a_pty_recovers_from_a_dropped_reply() {
    let emu = FlirEmu::with(
        FlirModel::d46(),
        Framing::Serial,
        &FaultSpec::parse("drop@19, marker@21").unwrap(),
    );
    let (_served, link) = serve_pty("flir-drop", emu, 0);
    let mut head = open(link.to_str().unwrap(), &quick()).unwrap();
    let mut s = JointState::default();
    let e = head.read_state(&mut s).unwrap_err();
    assert!(matches!(e, HeadError::Timeout { .. }), "{e}");
    assert!(e.to_string().starts_with(link.to_str().unwrap()));
    head.read_state(&mut s).unwrap();
    assert_eq!(s.theta, [0.0, 0.0]);
}

#[test]
fn flir_over_loopback_tcp_with_banner_and_late_reply() {
    // A TCP unit: banner at connect, LF before every reply; the reply to the first `pp`
    // (command 19) comes 1 s late: a timeout, a re-sync, then correct values.
    let (_served, dev) = serve_tcp("late@19=1");
    let mut head = open(&dev, &quick()).unwrap();
    let mut s = JointState::default();
    assert!(matches!(
        head.read_state(&mut s),
        Err(HeadError::Timeout { .. })
    ));
    head.goto(&[-0.1, 0.1], None, true).unwrap();
    head.read_state(&mut s).unwrap();
    // −0.1 rad → −111.4 → −111 positions; 0.1 → 111.
    assert!(
        (s.theta[0] + 111.0 * D46_RAD).abs() < 1e-12,
        "{:?}",
        s.theta
    );
    assert!((s.theta[1] - 111.0 * D46_RAD).abs() < 1e-12);
}

#[test]
fn flir_over_tcp_disconnect_is_reported_as_lost() {
    let (_served, dev) = serve_tcp("disconnect@19");
    let mut head = open(&dev, &quick()).unwrap();
    let mut s = JointState::default();
    let e = head.read_state(&mut s).unwrap_err();
    assert!(matches!(e, HeadError::Disconnected { .. }), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("{dev}: connection lost")),
        "{e}"
    );
}

#[test]
fn dynamixel_over_a_pty_at_57600_baud() {
    let (_served, link) = serve_pty("dxl", DxlBus::pan_tilt(), 57_600);
    let opts = OpenOptions {
        protocol: Some(Protocol::Dynamixel),
        ..OpenOptions::default()
    };
    let mut head = open(link.to_str().unwrap(), &opts).unwrap();
    let info = head.unit_info().unwrap();
    assert_eq!(
        info.model.as_deref(),
        Some("ID 1 model 1020, ID 2 model 1020")
    );
    head.goto(&[0.25, -0.25], Some(2.0), true).unwrap();
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    // 0.25 rad = 162.97 → 163 counts.
    let r = std::f64::consts::TAU / 4096.0;
    assert!((s.theta[0] - 163.0 * r).abs() < 1e-12, "{:?}", s.theta);
    assert!((s.theta[1] + 163.0 * r).abs() < 1e-12);
    head.apply_and_read(&[0.2, 0.0], 0.05, &mut s).unwrap();
    head.halt().unwrap();
}

#[test]
fn bad_devices_are_one_line_errors_naming_them() {
    // A refused connection on loopback: bind a port, close it, connect.
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let dev = format!("tcp://127.0.0.1:{port}");
    let e = open(&dev, &quick()).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{dev}: cannot open: ")), "{e}");
    assert!(!e.contains('\n'));
    let e = open("/dev/ttyNOPE0", &OpenOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "/dev/ttyNOPE0: cannot open: No such file or directory (os error 2)"
    );
    let e = open("emu:gimbal", &OpenOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "emu:gimbal: unknown emulator `gimbal` (expected emu:flir or emu:dynamixel)"
    );
    let opts = OpenOptions {
        faults: FaultSpec::parse("drop@3").unwrap(),
        ..OpenOptions::default()
    };
    assert!(open("/dev/ttyUSB0", &opts).is_err());
    let opts = OpenOptions {
        faults: FaultSpec::parse("bad-crc@3").unwrap(),
        ..OpenOptions::default()
    };
    let e = open("emu:flir", &opts).unwrap_err().to_string();
    assert!(e.starts_with("emu:flir: fault BadCrc"), "{e}");
    let opts = OpenOptions {
        head_file: Some(link_path("missing.toml")),
        ..OpenOptions::default()
    };
    let e = open("emu:dynamixel", &opts).unwrap_err().to_string();
    assert!(
        e.ends_with("missing.toml: cannot read: No such file or directory (os error 2)"),
        "{e}"
    );
}

#[test]
fn a_pty_link_never_replaces_a_regular_file() {
    let p = link_path("user-file");
    std::fs::write(&p, "precious").unwrap();
    let e = PtyServer::create(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("exists and is not a symlink; not replacing it"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "precious");
    std::fs::remove_file(&p).unwrap();
}

/// A real FLIR unit: `SIGHTLINE_PTU=/dev/ttyUSB0` or `tcp://192.168.1.110:4000`. Reads the
/// unit's figures and position, commands nothing.
#[test]
#[ignore = "needs a FLIR PTU: set SIGHTLINE_PTU"]
fn real_flir_unit_answers_info() {
    let dev = std::env::var("SIGHTLINE_PTU").expect("SIGHTLINE_PTU");
    let mut head = open(&dev, &OpenOptions::default()).unwrap();
    let info = head.unit_info().unwrap();
    assert_eq!(info.protocol, "flir");
    for j in &info.joints {
        assert!(
            j.resolution > 0.0 && j.limits.lower < j.limits.upper,
            "{j:?}"
        );
        assert!(j.limits.contains(j.position), "{j:?}");
    }
}

/// A real Dynamixel head: `SIGHTLINE_DXL=/dev/ttyUSB0` (57 600 baud, IDs 1 and 2).
#[test]
#[ignore = "needs a Dynamixel head: set SIGHTLINE_DXL"]
fn real_dynamixel_head_answers_info() {
    let dev = std::env::var("SIGHTLINE_DXL").expect("SIGHTLINE_DXL");
    let opts = OpenOptions {
        protocol: Some(Protocol::Dynamixel),
        ..OpenOptions::default()
    };
    let mut head = open(&dev, &opts).unwrap();
    let info = head.unit_info().unwrap();
    assert_eq!(info.joints.len(), 2);
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    assert!(s.theta.iter().all(|t| t.is_finite()));
}
