//! End-to-end tests of `sightline ptu` and `sightline ptu-emu`: the binary serves an emulated
//! unit on loopback TCP (127.0.0.1, port 0) or on a pseudo-terminal symlink, and the binary
//! drives it over the real socket / real termios. Bounded: every server runs with `--for 60`
//! and is stopped with SIGINT as soon as the test is done; every command is short.
//!
//! Expected values: the D46 figures the emulator models from the D46 manual (185.1428 arc-s per
//! position, pan −3090..3090, tilt −907..604, PU 2902 positions/s; docs/hardware.md), the
//! X-series control table (4096 pulses per turn, 2048 = 0 rad), the "Bad input" section
//! (one line naming the device, non-zero exit, the unit halted if it was moving), and the error
//! texts documented in docs/hardware.md and on `sightline_head::HeadError`.

use std::f64::consts::PI;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, ChildStdout, Command, ExitStatus, Output, Stdio};

use serde_json::Value;

use crate::{BIN, stderr, stdout};
/// One D46 position (rad): 185.1428 arc-seconds.
const RES: f64 = 185.1428 * PI / 648_000.0;
/// One X-series pulse (rad).
const PULSE: f64 = 2.0 * PI / 4096.0;

/// A `sightline ptu-emu` child, stopped with SIGINT (Ctrl-C) when dropped.
struct Emu {
    child: Option<Child>,
    /// Kept open: the server's stdout is a pipe.
    _stdout: BufReader<ChildStdout>,
    /// The line saying where it listens.
    line: String,
}

impl Emu {
    fn start(args: &[&str]) -> Emu {
        let mut child = Command::new(BIN)
            .arg("ptu-emu")
            .args(args)
            .args(["--for", "60"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run sightline ptu-emu");
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        assert!(line.starts_with("ptu-emu: "), "no announcement: {line:?}");
        Emu {
            child: Some(child),
            _stdout: stdout,
            line,
        }
    }

    /// `tcp://127.0.0.1:PORT` from "... listening on tcp://127.0.0.1:PORT (...)".
    fn tcp_device(&self) -> String {
        let at = self.line.find("tcp://").expect("a tcp address");
        self.line[at..]
            .split_whitespace()
            .next()
            .unwrap()
            .to_owned()
    }

    /// Ctrl-C, then the exit status and stderr.
    fn stop(mut self) -> (ExitStatus, String) {
        let child = self.child.take().unwrap();
        interrupt(&child);
        let out = child.wait_with_output().unwrap();
        (
            out.status,
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }
}

impl Drop for Emu {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            interrupt(&c);
            let _ = c.wait();
        }
    }
}

fn interrupt(child: &Child) {
    // SAFETY: kill(2) on the pid of a child we spawned and have not reaped.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
}

fn ptu(device: &str, args: &[&str]) -> Output {
    crate::sightline()
        .args(["ptu", "--device", device])
        .args(args)
        .output()
        .expect("run sightline ptu")
}

/// Succeeded, and printed one JSON object.
fn json(o: &Output) -> Value {
    assert!(o.status.success(), "failed: {}", stderr(o));
    serde_json::from_str(stdout(o).trim()).unwrap_or_else(|e| panic!("{e}: {}", stdout(o)))
}

/// Failed with exit code 1 and exactly one line on stderr, nothing on stdout; the line.
fn one_line_error(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(1), "stderr: {}", stderr(o));
    let e = stderr(o);
    assert_eq!(e.lines().count(), 1, "not one line: {e:?}");
    assert!(stdout(o).is_empty(), "stdout: {}", stdout(o));
    e.trim_end().to_owned()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-cli-ptu-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Pan of every sample of a `watch --json`.
fn pans(report: &Value) -> Vec<f64> {
    report["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| f(&s["pan_rad"]))
        .collect()
}

#[test]
fn tcp_info_goto_jog_watch_halt_against_ptu_emu() {
    let emu = Emu::start(&["--protocol", "flir", "--tcp", "127.0.0.1:0"]);
    assert!(
        emu.line.contains("flir D46 listening on tcp://127.0.0.1:"),
        "{}",
        emu.line
    );
    let dev = emu.tcp_device();

    let info = json(&ptu(&dev, &["info", "--json"]));
    assert_eq!(info["device"], dev.as_str());
    assert_eq!(info["protocol"], "flir");
    let pan = &info["joints"][0];
    assert_eq!(pan["name"], "pan");
    assert!((f(&pan["resolution"]) - RES).abs() < 1e-15);
    assert!((f(&pan["limits"]["upper"]) - 3090.0 * RES).abs() < 1e-12);
    assert!((f(&pan["limits"]["max_velocity"]) - 2902.0 * RES).abs() < 1e-12);
    let tilt = &info["joints"][1];
    assert!((f(&tilt["limits"]["lower"]) + 907.0 * RES).abs() < 1e-12);
    assert!((f(&tilt["limits"]["upper"]) - 604.0 * RES).abs() < 1e-12);

    // A waited goto ends on the target rounded to whole positions.
    let g = json(&ptu(
        &dev,
        &[
            "goto", "--pan", "0.5", "--tilt", "-0.2", "--speed", "1", "--wait", "--json",
        ],
    ));
    assert_eq!(g["command"], "goto");
    assert_eq!(g["waited"], true);
    assert!((f(&g["state"]["pan_rad"]) - (0.5 / RES).round() * RES).abs() < 1e-12);
    assert!((f(&g["state"]["tilt_rad"]) - (-0.2 / RES).round() * RES).abs() < 1e-12);

    // 0.5 s at 20 Hz: 10 samples; 0.2 rad/s after a 2000 pos/s² ramp moves less than 0.1 rad,
    // from where the goto left the unit (it keeps its state between connections).
    let j = json(&ptu(
        &dev,
        &[
            "jog",
            "--pan-rate",
            "0.2",
            "--tilt-rate",
            "0",
            "--for",
            "0.5",
            "--json",
        ],
    ));
    assert_eq!(j["samples"].as_array().unwrap().len(), 10);
    assert_eq!(j["interrupted"], false);
    let last = f(&j["samples"][9]["pan_rad"]);
    assert!(last > 0.5 && last < 0.6, "{last}");

    // The unit kept its state between connections: halted after the jog, beyond the goto.
    let w = ptu(&dev, &["watch", "--rate", "20", "--for", "0.25"]);
    assert!(w.status.success(), "{}", stderr(&w));
    let text = stdout(&w);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "t_s,pan_rad,tilt_rad,pan_rate_rad_s,tilt_rate_rad_s"
    );
    assert_eq!(lines.len(), 1 + 5, "{text}");
    let first: Vec<&str> = lines[1].split(',').collect();
    let pan: f64 = first[1].parse().unwrap();
    assert!(pan > 0.5 && pan < 0.6, "{pan}");
    for row in &lines[1..] {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), 5, "{row}");
        assert_eq!((fields[1], fields[2]), (first[1], first[2]), "{row}");
    }

    let h = json(&ptu(&dev, &["halt", "--json"]));
    assert_eq!(h["command"], "halt");
    assert!(h["state"]["t_s"].is_number());

    let (status, err) = emu.stop();
    assert!(status.success(), "{err}");
    assert!(err.contains("served 5 connection(s)"), "{err}");
}

#[test]
fn pty_unit_keeps_its_state_and_refusals_and_ctrl_c_halt_it() {
    let dir = temp_dir("pty");
    let link = dir.join("ptu");
    let emu = Emu::start(&["--protocol", "flir", "--pty", link.to_str().unwrap()]);
    assert!(
        emu.line.contains("(9600 baud; Ctrl-C stops)"),
        "{}",
        emu.line
    );
    let dev = link.to_str().unwrap();
    assert_eq!(json(&ptu(dev, &["info", "--json"]))["protocol"], "flir");

    // Start a slow move (10 s to its target), then ask for one outside the limits: refused,
    // and the moving unit halted (issue 10, "Bad input").
    let g = ptu(
        dev,
        &["goto", "--pan", "1", "--tilt", "0", "--speed", "0.1"],
    );
    assert!(g.status.success(), "{}", stderr(&g));
    let e = one_line_error(&ptu(dev, &["goto", "--pan", "3", "--tilt", "0"]));
    assert!(
        e.starts_with(&format!(
            "error: {dev}: joint 0 position 3 rad is outside the limits [-2.7735"
        )),
        "{e}"
    );
    // The pty unit kept its state between the commands: it moved, then stopped.
    let w = json(&ptu(
        dev,
        &["watch", "--rate", "10", "--for", "0.3", "--json"],
    ));
    let p = pans(&w);
    assert_eq!(p.len(), 3);
    assert!(p[0] > 0.0 && p[0] < 1.0, "{p:?}");
    assert!(p.iter().all(|&x| x == p[0]), "still moving: {p:?}");

    // A jog for 30 s, interrupted by Ctrl-C once it has begun: it halts and reports.
    let mut jog = Command::new(BIN)
        .args(["ptu", "--device", dev, "jog", "--pan-rate", "-0.1"])
        .args(["--tilt-rate", "0.05", "--for", "30", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(jog.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    assert_eq!(line.trim_end(), format!("{dev}: jogging; Ctrl-C halts"));
    interrupt(&jog);
    let out = jog.wait_with_output().unwrap();
    let j = json(&out);
    assert_eq!(j["interrupted"], true);
    assert!(j["samples"].as_array().unwrap().len() < 600);
    let w = json(&ptu(
        dev,
        &["watch", "--rate", "10", "--for", "0.2", "--json"],
    ));
    let after = pans(&w);
    assert!(
        after.iter().all(|&x| x == after[0]),
        "not halted: {after:?}"
    );

    let (status, err) = emu.stop();
    assert!(status.success(), "{err}");
    assert!(!link.exists(), "the symlink outlived the server");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dynamixel_head_over_a_pty_with_a_head_file() {
    let dir = temp_dir("dxl");
    let link = dir.join("dxl");
    let head = dir.join("head.toml");
    std::fs::write(&head, "[pan]\nid = 3\n\n[tilt]\nid = 4\nsign = -1\n").unwrap();
    let (l, h) = (link.to_str().unwrap(), head.to_str().unwrap());
    let emu = Emu::start(&["--protocol", "dynamixel", "--pty", l, "--head", h]);
    assert!(
        emu.line.contains("XM430-W350 ×2 (IDs 3, 4)"),
        "{}",
        emu.line
    );
    assert!(emu.line.contains("(57600 baud"), "{}", emu.line);

    let args = |rest: &[&'static str]| {
        let mut v = vec!["--protocol", "dynamixel", "--head", h];
        v.extend_from_slice(rest);
        v
    };
    let info = json(&ptu(l, &args(&["info", "--json"])));
    assert_eq!(info["protocol"], "dynamixel");
    assert_eq!(info["model"], "ID 3 model 1020, ID 4 model 1020");
    assert!((f(&info["joints"][0]["resolution"]) - PULSE).abs() < 1e-15);

    let g = json(&ptu(
        l,
        &args(&[
            "goto", "--pan", "0.5", "--tilt", "-0.25", "--wait", "--json",
        ]),
    ));
    assert!((f(&g["state"]["pan_rad"]) - 0.5).abs() <= PULSE, "{g}");
    assert!((f(&g["state"]["tilt_rad"]) + 0.25).abs() <= PULSE, "{g}");

    // Without the head file the driver looks for IDs 1 and 2: one line naming the device.
    let e = one_line_error(&ptu(l, &["--protocol", "dynamixel", "info"]));
    assert!(e.starts_with(&format!("error: {l}: ")), "{e}");

    let (status, err) = emu.stop();
    assert!(status.success(), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_one_line_naming_the_device_and_a_nonzero_exit() {
    let e = one_line_error(&ptu("udp://10.0.0.1", &["info"]));
    assert_eq!(
        e,
        "error: udp://10.0.0.1: unknown device scheme `udp` (expected tcp://HOST:PORT, a serial \
         device path, emu:flir or emu:dynamixel)"
    );
    let e = one_line_error(&ptu("/dev/ttyNOPE0", &["info"]));
    assert_eq!(
        e,
        "error: /dev/ttyNOPE0: cannot open: No such file or directory (os error 2)"
    );
    // A TCP port nobody listens on (bound, then closed again).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dev = format!("tcp://127.0.0.1:{port}");
    let e = one_line_error(&ptu(&dev, &["info"]));
    assert_eq!(
        e,
        format!("error: {dev}: cannot open: Connection refused (os error 111)")
    );

    let dir = temp_dir("bad");
    let head = dir.join("head.toml");
    std::fs::write(&head, "[pan]\nid = 1\nzero = 2048\ngain = 3\n").unwrap();
    let h = head.to_str().unwrap();
    let e = one_line_error(&ptu("emu:dynamixel", &["--head", h, "info"]));
    assert!(
        e.starts_with(&format!(
            "error: emu:dynamixel: {h}: line 4: unknown field `gain`"
        )),
        "{e}"
    );
    std::fs::write(&head, "[pan]\nid = 1\n[tilt]\nid = 1\n").unwrap();
    let e = one_line_error(&ptu("emu:dynamixel", &["--head", h, "info"]));
    assert_eq!(
        e,
        format!("error: emu:dynamixel: {h}: pan.id and tilt.id are both 1")
    );
    std::fs::remove_dir_all(&dir).unwrap();

    // Limits and speed bounds of the emulated D46 (−907..604 positions tilt, PU 2902).
    let e = one_line_error(&ptu("emu:flir", &["goto", "--pan", "0", "--tilt", "0.6"]));
    assert!(
        e.starts_with("error: emu:flir: joint 1 position 0.6 rad is outside the limits [-0.8141"),
        "{e}"
    );
    let e = one_line_error(&ptu(
        "emu:flir",
        &["jog", "--pan-rate", "3", "--tilt-rate", "0", "--for", "1"],
    ));
    assert!(
        e.starts_with("error: emu:flir: joint 0 rate 3 rad/s exceeds the speed bound 2.6048"),
        "{e}"
    );
    let e = one_line_error(&ptu("emu:flir", &["watch", "--rate", "0", "--for", "1"]));
    assert_eq!(
        e,
        "error: emu:flir: --rate 0 Hz is not a positive sample rate"
    );
    let e = one_line_error(&ptu("emu:flir", &["--model", "d99", "info"]));
    assert_eq!(
        e,
        "error: emu:flir: unknown FLIR model `d99` (expected d46, e46)"
    );

    // Serving beyond this machine must be asked for.
    let o = Command::new(BIN)
        .args([
            "ptu-emu",
            "--protocol",
            "flir",
            "--tcp",
            "192.0.2.1:0",
            "--for",
            "1",
        ])
        .output()
        .unwrap();
    let e = one_line_error(&o);
    assert_eq!(
        e,
        "error: 192.0.2.1:0: 192.0.2.1 is not a loopback address; serving beyond this machine must \
         be asked for (--allow-remote)"
    );
}

/// Run `sightline ptu --device DEV ARGS`, wait for its "begun" line on stderr (the Ctrl-C
/// handler is in place then), send SIGINT; the output and that line.
fn interrupted(dev: &str, args: &[&str]) -> (Output, String) {
    let mut child = Command::new(BIN)
        .args(["ptu", "--device", dev])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    interrupt(&child);
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut stdout).unwrap();
    let out = Output {
        status,
        stdout: stdout.into_bytes(),
        stderr: rest.into_bytes(),
    };
    (out, line.trim_end().to_owned())
}

/// The unit is at rest: `watch` over 0.3 s reads one position throughout; that position.
fn at_rest(dev: &str) -> (f64, f64) {
    let w = json(&ptu(
        dev,
        &["watch", "--rate", "10", "--for", "0.3", "--json"],
    ));
    let s = w["samples"].as_array().unwrap();
    assert_eq!(s.len(), 3);
    let at = |s: &Value| (f(&s["pan_rad"]), f(&s["tilt_rad"]));
    assert!(s.iter().all(|x| at(x) == at(&s[0])), "still moving: {s:?}");
    at(&s[0])
}

#[test]
fn ctrl_c_during_a_waited_goto_home_and_watch_halts_the_unit_over_tcp() {
    // Expected: the "safe stop" (Ctrl-C halts the unit before the command exits), the
    // one-line error rule (device first, exit 1), and the D46 limits (pan ±3090 positions).
    let emu = Emu::start(&["--protocol", "flir", "--tcp", "127.0.0.1:0"]);
    let dev = emu.tcp_device();

    // 1 rad at 0.1 rad/s takes 10 s; SIGINT as soon as the move has begun.
    let (out, begun) = interrupted(
        &dev,
        &[
            "goto", "--pan", "1", "--tilt", "0", "--speed", "0.1", "--wait",
        ],
    );
    assert_eq!(begun, format!("{dev}: moving; Ctrl-C halts"));
    let e = one_line_error(&out);
    let prefix =
        format!("error: {dev}: interrupted (Ctrl-C) before the target: the unit halted at pan ");
    assert!(e.starts_with(&prefix), "{e}");
    let said: f64 = e[prefix.len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // The emulator (the unit keeps its state between connections) agrees: at rest, short of
    // the target, where the command said it halted (printed to 1e-6 rad).
    let (pan, tilt) = at_rest(&dev);
    assert!((0.0..1.0 - RES).contains(&pan), "{pan}");
    assert!((pan - said).abs() <= 1e-6, "{pan} vs {said}");
    assert_eq!(tilt, 0.0);

    // `home` waits too: interrupted on its way back, halted short of 0.
    let g = ptu(
        &dev,
        &[
            "goto", "--pan", "2", "--tilt", "0", "--speed", "2.5", "--wait",
        ],
    );
    assert!(g.status.success(), "{}", stderr(&g));
    let (out, begun) = interrupted(&dev, &["home"]);
    assert_eq!(begun, format!("{dev}: homing; Ctrl-C halts"));
    assert!(one_line_error(&out).starts_with(&prefix));
    let (pan, _) = at_rest(&dev);
    assert!(pan.abs() >= RES, "reached home before the interrupt: {pan}");

    // A slow goto without --wait, then a watch interrupted by Ctrl-C: the watch halts it.
    let g = ptu(
        &dev,
        &["goto", "--pan", "-1", "--tilt", "0", "--speed", "0.1"],
    );
    assert!(g.status.success(), "{}", stderr(&g));
    let (out, begun) = interrupted(&dev, &["watch", "--rate", "10", "--for", "30", "--json"]);
    assert_eq!(begun, format!("{dev}: watching; Ctrl-C stops and halts"));
    let w = json(&out);
    assert_eq!(w["interrupted"], true);
    let (pan, _) = at_rest(&dev);
    assert!(
        pan > -1.0 + RES,
        "reached the target before the interrupt: {pan}"
    );

    let (status, err) = emu.stop();
    assert!(status.success(), "{err}");
}
