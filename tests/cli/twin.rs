//! End-to-end tests of `sightline twin` (issue 11, docs/twin.md): the binary serves on free
//! loopback ports; the test reads where from its stdout, fetches `/calib.yml` and MJPEG parts,
//! drives the emulated PTU with crates/ptu's FLIR driver over TCP, and stops it with SIGINT
//! (the Ctrl-C path) or `--for`. Bounded: every wait has a deadline and a count; every child
//! is killed if a check fails (the guard's drop).
//!
//! Expected values come from: the demo rig file (`data/rig/opencv_samples_stereo.yml`, the rig
//! the twin serves), the D46's resolution (manual: 185.1428 arc-s per position), the FLIR
//! mount's closed form (docs/twin.md), and the messages the library documents.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use sightline_camera::{FileStorage, StereoRig};
use sightline_head::{Head, JointState};
use sightline_ptu::open::{OpenOptions, open};

use crate::BIN;
const FREE: [&str; 4] = ["--ptu-tcp", "127.0.0.1:0", "--http", "127.0.0.1:0"];
/// One D46 position (rad).
const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;

/// A running `sightline twin`, killed on drop if still running.
struct Running {
    child: Child,
    /// Stdout's lines up to `calib:`.
    lines: Vec<String>,
    /// The rest of stdout (the summary), read on a thread.
    rest: Option<std::thread::JoinHandle<String>>,
}

impl Running {
    /// Start it and read stdout until the `calib:` line (at most 20 lines).
    fn start(extra: &[&str]) -> Running {
        let mut child = Command::new(BIN)
            .arg("twin")
            .args(FREE)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut lines = Vec::new();
        for _ in 0..20 {
            let mut l = String::new();
            if out.read_line(&mut l).unwrap() == 0 {
                break;
            }
            lines.push(l.trim_end().to_owned());
            if l.starts_with("calib: ") {
                break;
            }
        }
        // The rest of stdout (the summary) is read at the end.
        let rest = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = out.read_to_string(&mut s);
            s
        });
        let r = Running {
            child,
            lines,
            rest: Some(rest),
        };
        assert!(
            r.value("calib").is_some(),
            "no `calib:` line on stdout: {:?}",
            r.lines
        );
        r
    }

    /// The value of the `NAME: value` line.
    fn value(&self, name: &str) -> Option<String> {
        let p = format!("{name}: ");
        self.lines
            .iter()
            .find_map(|l| l.strip_prefix(&p).map(str::to_owned))
    }

    fn http_addr(&self) -> String {
        let url = self.value("calib").unwrap();
        url.trim_start_matches("http://")
            .trim_end_matches("/calib.yml")
            .to_owned()
    }

    /// Wait (at most 20 s) for the process to end; its status, stdout after the start lines,
    /// stderr.
    fn wait(mut self) -> (std::process::ExitStatus, String, String) {
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < deadline, "sightline twin did not stop");
            std::thread::sleep(Duration::from_millis(20));
        };
        let out = self.rest.take().unwrap().join().unwrap();
        let mut err = String::new();
        self.child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        (status, out, err)
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `GET path` over HTTP/1.0: (status line, headers and body bytes after the head).
fn get(addr: &str, path: &str) -> (String, Vec<u8>) {
    let mut c = TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(c, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut buf = Vec::new();
    let mut chunk = [0u8; 16 << 10];
    // A stream never ends: read until the first complete JPEG part (bounded by 8 MiB).
    while buf.len() < 8 << 20 {
        let n = c.read(&mut chunk).unwrap();
        if n == 0 {
            break;
        }
        buf.extend_from_slice(&chunk[..n]);
        if path.ends_with(".mjpg") && first_jpeg(&buf).is_some() {
            break;
        }
    }
    let at = find(&buf, b"\r\n\r\n").expect("a response head") + 4;
    let status = String::from_utf8_lossy(&buf[..at])
        .lines()
        .next()
        .unwrap()
        .to_owned();
    (status, buf[at..].to_vec())
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The first whole JPEG (FF D8 … FF D9) in a multipart body, with the part's headers.
fn first_jpeg(body: &[u8]) -> Option<(String, &[u8])> {
    let soi = find(body, &[0xFF, 0xD8])?;
    let eoi = soi + find(&body[soi..], &[0xFF, 0xD9])? + 2;
    let head_end = find(&body[..soi], b"\r\n\r\n")?;
    let head = &body[..head_end];
    let start = head.windows(2).rposition(|w| w == b"--").unwrap_or(0);
    Some((
        String::from_utf8_lossy(&head[start..]).into_owned(),
        &body[soi..eoi],
    ))
}

#[test]
fn the_twin_serves_calibration_cameras_and_a_ptu_until_ctrl_c() {
    let twin = Running::start(&["--fps", "5"]);
    let head = &twin.lines[0];
    assert!(
        head.starts_with("twin: demo: orange ball") && head.ends_with("; D46; 5 fps"),
        "{head}"
    );
    let addr = twin.http_addr();
    assert!(
        addr.starts_with("127.0.0.1:") && !addr.ends_with(":0"),
        "{addr}"
    );

    // /calib.yml is the demo rig, exactly.
    let (status, body) = get(&addr, "/calib.yml");
    assert!(status.contains(" 200"), "{status}");
    let served = StereoRig::from_storage(
        &FileStorage::from_yaml_str(std::str::from_utf8(&body).unwrap()).unwrap(),
    )
    .unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let demo = StereoRig::from_file(&root.join("data/rig/opencv_samples_stereo.yml")).unwrap();
    assert_eq!(served, demo);

    // One MJPEG part of each stream: a 640×480 JPEG with the capture stamp and sequence.
    for side in ["left", "right"] {
        let (status, body) = get(&addr, &format!("/{side}.mjpg"));
        assert!(status.contains(" 200"), "{status}");
        let (headers, jpeg) = first_jpeg(&body).expect("a JPEG part");
        let h = headers.to_ascii_lowercase();
        assert!(h.contains("content-type: image/jpeg"), "{headers}");
        assert!(
            h.contains("x-timestamp: ") && h.contains("x-sequence: "),
            "{headers}"
        );
        let img = image::load_from_memory(jpeg).unwrap();
        assert_eq!((img.width(), img.height()), (640, 480));
    }

    // The PTU with crates/ptu's FLIR driver: its real start-up, a move, a reconnect.
    let device = twin.value("ptu").unwrap();
    assert!(device.starts_with("tcp://127.0.0.1:"), "{device}");
    let mut o = OpenOptions::default();
    o.flir.quiet = Duration::from_millis(50);
    let mut unit = open(&device, &o).unwrap();
    unit.goto(&[0.1, -0.05], None, true).unwrap();
    drop(unit);
    let mut unit = open(&device, &o).unwrap();
    let mut s = JointState::default();
    unit.read_state(&mut s).unwrap();
    // 0.1 rad = 111.4 → 111 positions; −0.05 rad = −55.7 → −56 (whole positions).
    assert!((s.theta[0] - 111.0 * D46_RAD).abs() < 1e-12, "{s:?}");
    assert!((s.theta[1] + 56.0 * D46_RAD).abs() < 1e-12, "{s:?}");
    drop(unit);

    // Ctrl-C: the summary, exit status 0.
    let pid = twin.child.id() as libc::pid_t;
    // SAFETY: a signal to our own child process.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let (status, out, err) = twin.wait();
    assert!(status.success(), "{status} {err}");
    assert!(out.contains("stopped after"), "{out}");
    assert!(out.contains("2 PTU connections"), "{out}");
}

#[test]
fn serve_starts_the_console_whose_halt_holds_the_unit() {
    let twin = Running::start(&["--serve", "127.0.0.1:0", "--for", "60"]);
    let url = twin.value("console").expect("a `console:` line");
    let addr = url
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_owned();
    let post = |path: &str| {
        let mut c = TcpStream::connect(&addr).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        write!(
            c,
            "POST {path} HTTP/1.0\r\nHost: {addr}\r\nContent-Length: 0\r\n\r\n"
        )
        .unwrap();
        let mut t = String::new();
        c.read_to_string(&mut t).unwrap();
        t
    };
    let device = twin.value("ptu").unwrap();
    let mut o = OpenOptions::default();
    o.flir.quiet = Duration::from_millis(50);
    let mut unit = open(&device, &o).unwrap();
    let reply = post("/api/halt");
    assert!(
        reply.starts_with("HTTP/1.1 200") && reply.contains("\"halted\":true"),
        "{reply}"
    );
    // Held: a velocity command is answered but the unit stays at rest (its measured speed,
    // read back by the driver, is zero; 0.2 rad/s would be 223 positions/s).
    unit.apply_rates(&[0.2, 0.0], 0.1).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mut s = JointState::default();
    unit.read_state(&mut s).unwrap();
    assert_eq!(s.theta[0], 0.0, "{s:?}");
    assert!(post("/api/resume").starts_with("HTTP/1.1 200"));
    // Released: the next motion command is obeyed. (A changed rate: the driver does not resend
    // an unchanged one, and the held unit's speed register reads 0 as after `H`.)
    unit.apply_rates(&[0.25, 0.0], 0.1).unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        unit.read_state(&mut s).unwrap();
        if s.theta[0] > 0.0 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the unit did not move after resume"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    unit.halt().unwrap();
}

#[test]
fn for_seconds_stops_it() {
    let twin = Running::start(&["--for", "0.5", "--model", "e46"]);
    assert!(twin.lines[0].contains("; E46; 10 fps"), "{:?}", twin.lines);
    let (status, out, _) = twin.wait();
    assert!(status.success());
    // It ended by itself (no signal sent), with its summary.
    assert!(out.starts_with("stopped after "), "{out}");
}

fn run(args: &[&str]) -> Output {
    crate::sightline().arg("twin").args(args).output().unwrap()
}

/// A refused start: non-zero exit, nothing on stdout, one line on stderr containing `want`.
fn refused(args: &[&str], want: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(
        o.stdout.is_empty(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.contains(want), "{args:?}: {err}");
}

#[test]
fn bad_inputs_are_one_line_errors_and_a_non_zero_exit() {
    // Loopback only unless asked (the library's message, with the flag to ask).
    refused(
        &["--ptu-tcp", "192.0.2.2:4000", "--http", "127.0.0.1:0"],
        "PTU address `192.0.2.2:4000`: 192.0.2.2 is not a loopback address",
    );
    refused(
        &["--ptu-tcp", "127.0.0.1:0", "--http", "192.0.2.1:0"],
        "(on the command line: --allow-remote)",
    );
    let mut a = FREE.to_vec();
    a.extend(["--fps", "0"]);
    refused(
        &a,
        "--fps: twin option `fps` = 0: must be a number of frames per second in (0, 120]",
    );
    let mut a = FREE.to_vec();
    a.extend(["--fps", "fast"]);
    refused(&a, "invalid value 'fast' for '--fps <N>'");
    let mut a = FREE.to_vec();
    a.extend(["--for", "0"]);
    refused(&a, "`--for` = 0: must be a number of seconds > 0");
    let mut a = FREE.to_vec();
    a.extend(["--model", "d48"]);
    refused(&a, "`--model` = `d48`: expected d46 or e46");
    let mut a = FREE.to_vec();
    a.extend(["--faults", "cameras-down@soon"]);
    refused(&a, "fault spec item `cameras-down@soon`");
    let mut a = FREE.to_vec();
    a.extend(["--serve", "192.0.2.1:0"]);
    refused(
        &a,
        "console address `192.0.2.1:0`: 192.0.2.1 is not a loopback address",
    );

    // Scene files: missing, and a typo (the file and key named).
    let mut a = FREE.to_vec();
    a.extend(["--scene", "/nonexistent/scene.toml"]);
    refused(&a, "/nonexistent/scene.toml: cannot read");
    let dir = std::env::temp_dir().join(format!("sightline-cli-twin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demo = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenes/demo.toml"),
    )
    .unwrap();
    assert!(demo.contains("radius"));
    let bad = dir.join("typo.toml");
    std::fs::write(&bad, demo.replacen("radius", "radus", 1)).unwrap();
    let mut a = FREE.to_vec();
    let bad_s = bad.to_str().unwrap().to_owned();
    a.extend(["--scene", &bad_s]);
    refused(&a, &format!("{}: ", bad.display()));
    let o = run(&a);
    assert!(String::from_utf8_lossy(&o.stderr).contains("radus"));
    let _ = std::fs::remove_dir_all(&dir);
}
