//! `sightline track --live` end to end (issue 11): the binary against cameras and a head served
//! on 127.0.0.1 by this test (an `MjpegServer` of `sightline-live`, the FLIR D46 emulator of
//! `sightline-ptu` over TCP). Expected values: the issue's bad-input list ("a clear one-line
//! error, a non-zero exit where it stops"), the messages of `sightline-live` and
//! `sightline-rig` (docs/live.md, docs/live-loop.md), and the frame-period rule (a period of
//! at least 2T makes every frame stale).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::JoinHandle;

use image::{Rgb, RgbImage};
use sightline_live::{MjpegServer, Producer};
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirEmu, FlirModel, Framing};
use sightline_ptu::server::{ServeOptions, TcpServer};

use crate::BIN;
const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/rig/opencv_samples_stereo.yml"
);
const RANGE: &str = "0,120,60:20,255,255";

fn tempdir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "sightline-cli-live-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A FLIR D46 emulator on 127.0.0.1 (a fresh unit per connection, wall clock).
struct Flir {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Flir {
    fn serve() -> Flir {
        let server = TcpServer::bind("127.0.0.1:0", false).unwrap();
        let addr = server.local_addr();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::spawn(move || {
            let spec = FaultSpec::default();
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

    fn device(&self) -> String {
        format!("tcp://{}", self.addr)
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

/// `/left.mjpg` and `/right.mjpg` showing a grey `w×h` image at `fps`.
struct Streams {
    server: MjpegServer,
    _producers: Vec<Producer>,
}

impl Streams {
    fn serve(w: u32, h: u32, fps: f64) -> Streams {
        Streams::serve_sizes([(w, h), (w, h)], fps)
    }

    /// The left stream `sizes[0]`, the right one `sizes[1]`.
    fn serve_sizes(sizes: [(u32, u32); 2], fps: f64) -> Streams {
        let server = MjpegServer::bind("127.0.0.1:0").unwrap();
        let producers = ["/left.mjpg", "/right.mjpg"]
            .iter()
            .zip(sizes)
            .map(|(p, (w, h))| {
                server.stream(p).spawn_producer(fps, 80, move |_, _| {
                    Some(RgbImage::from_pixel(w, h, Rgb([90, 90, 90])))
                })
            })
            .collect();
        Streams {
            server,
            _producers: producers,
        }
    }

    fn url(&self, path: &str) -> String {
        format!(
            "http://{}{path}#timeout_ms=1000&reconnect=0",
            self.server.local_addr()
        )
    }
}

fn live(head: &str, left: &str, right: Option<&str>, t: &str, out: &Path) -> Output {
    let mut c = Command::new(BIN);
    c.args(["track", "--live", "--head", head, "--left", left]);
    if let Some(r) = right {
        c.args(["--right", r]);
    }
    c.args(["--calib", RIG, "--range", RANGE, "--sample-time", t])
        .args(["--duration", "3", "--out"])
        .arg(out);
    c.output().unwrap()
}

/// A failed run: exit code 1 and exactly one line on stderr after the start-up notice, the
/// `error:` line, returned.
fn one_line_error(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "stderr: {err}");
    lines[0].to_owned()
}

#[test]
fn bad_sources_are_one_line_errors_with_a_non_zero_exit() {
    let flir = Flir::serve();
    let out = tempdir("bad");
    // An unknown scheme: refused before anything opens.
    let o = live(&flir.device(), "rtsp://cam/1", Some("dir:x"), "0.1", &out);
    let e = one_line_error(&o);
    assert!(
        e.contains("--left \"rtsp://cam/1\"") && e.contains("unknown source scheme"),
        "{e}"
    );
    // Two sources where one side-by-side source carries both.
    let o = live(&flir.device(), "sbs:dir:x", Some("dir:y"), "0.1", &out);
    let e = one_line_error(&o);
    assert!(
        e.contains("side by side") && e.contains("no --right"),
        "{e}"
    );
    // An unreachable URL (nothing listens on port 1).
    let url = "http://127.0.0.1:1/left.mjpg#timeout_ms=500&reconnect=0";
    let o = live(&flir.device(), url, Some(url), "0.1", &out);
    let e = one_line_error(&o);
    assert!(e.contains("http://127.0.0.1:1/left.mjpg"), "{e}");
    // A server that answers, but not with MJPEG.
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    server.add_file("/page.html", "text/html", b"<html></html>".to_vec());
    let page = format!("http://{}/page.html", server.local_addr());
    let o = live(&flir.device(), &page, Some(&page), "0.1", &out);
    let e = one_line_error(&o);
    assert!(
        e.contains("not an MJPEG stream") && e.contains("text/html"),
        "{e}"
    );
    // An unreachable head.
    let o = live("tcp://127.0.0.1:1", &page, Some(&page), "0.1", &out);
    let e = one_line_error(&o);
    assert!(e.contains("127.0.0.1:1"), "{e}");
    // An in-process emulator runs on simulated time: refused, naming the device (a unit on
    // the wall clock is `sightline twin`'s or `sightline ptu-emu`'s).
    let cams = Streams::serve(64, 48, 10.0);
    let (l, r) = (cams.url("/left.mjpg"), cams.url("/right.mjpg"));
    let o = live("emu:flir", &l, Some(&r), "0.1", &out);
    let e = one_line_error(&o);
    assert!(
        e.contains("emu:flir: the head runs on simulated time"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written before the run started");
}

#[test]
fn frames_of_the_wrong_size_stop_the_run_naming_the_sizes() {
    let flir = Flir::serve();
    let cams = Streams::serve(320, 240, 20.0);
    let out = tempdir("size");
    let (l, r) = (cams.url("/left.mjpg"), cams.url("/right.mjpg"));
    let o = live(&flir.device(), &l, Some(&r), "0.1", &out);
    let e = one_line_error(&o);
    // The calibration's images are 640×480 (data/rig/opencv_samples_stereo.yml).
    assert!(e.contains("320") && e.contains("640"), "{e}");
    // The outputs of the (empty) run are still written.
    assert!(out.join("live.json").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn left_and_right_of_different_sizes_stop_the_run_naming_both() {
    let flir = Flir::serve();
    let cams = Streams::serve_sizes([(640, 480), (320, 240)], 20.0);
    let out = tempdir("lr-size");
    let (l, r) = (cams.url("/left.mjpg"), cams.url("/right.mjpg"));
    let o = live(&flir.device(), &l, Some(&r), "0.1", &out);
    let e = one_line_error(&o);
    // sightline_live::StereoPair::check_size's message.
    assert!(
        e.contains("the left frame is 640x480 but the right is 320x240"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Issue 11: "a sample time shorter than the frame period: … a stated warning where running on
/// is safe". 7 fps = 142.9 ms per frame: over T = 100 ms (5 % slack), under 2T.
#[test]
fn a_sample_time_shorter_than_the_frame_period_is_a_warning() {
    let flir = Flir::serve();
    let cams = Streams::serve(640, 480, 7.0);
    let out = tempdir("period-warn");
    let (l, r) = (cams.url("/left.mjpg"), cams.url("/right.mjpg"));
    let o = live(&flir.device(), &l, Some(&r), "0.1", &out);
    let err = String::from_utf8_lossy(&o.stderr);
    let warn: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("is shorter than the frame period"))
        .collect();
    assert!(
        !warn.is_empty() && warn[0].starts_with("warning: sample time 0.1 s"),
        "{err}"
    );
    // The run went on past the start-up (the grey frames show no target, so it ends on the
    // lost-target rule or the duration, whichever first, with its outputs written).
    assert!(out.join("live.json").is_file(), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_frame_period_of_two_sample_times_or_more_is_refused() {
    let flir = Flir::serve();
    // 4 fps = 250 ms per frame ≥ 2T = 200 ms: every frame would be stale when used.
    let cams = Streams::serve(640, 480, 4.0);
    let out = tempdir("period");
    let (l, r) = (cams.url("/left.mjpg"), cams.url("/right.mjpg"));
    let o = live(&flir.device(), &l, Some(&r), "0.1", &out);
    let e = one_line_error(&o);
    assert!(
        e.contains("frame period")
            && e.contains("2T = 200.0 ms")
            && e.contains("sample time above"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// `/left.mjpg` and `/right.mjpg` cycling through the OpenCV sample's chessboard pairs (their
/// JPEG bytes unchanged, both parts of a pair stamped with one capture instant) at `fps`.
fn chessboard_streams(fps: f64) -> (MjpegServer, JoinHandle<()>, Arc<AtomicBool>) {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/opencv-stereo-chessboard");
    let mut pairs = Vec::new();
    for i in 1..=14 {
        let (l, r) = (
            data.join(format!("left{i:02}.jpg")),
            data.join(format!("right{i:02}.jpg")),
        );
        if let (Ok(l), Ok(r)) = (std::fs::read(l), std::fs::read(r)) {
            pairs.push((Arc::<[u8]>::from(l), Arc::<[u8]>::from(r)));
        }
    }
    assert_eq!(pairs.len(), 13);
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let (lp, rp) = (server.stream("/left.mjpg"), server.stream("/right.mjpg"));
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let thread = std::thread::spawn(move || {
        let start = std::time::Instant::now();
        let period = std::time::Duration::from_secs_f64(1.0 / fps);
        // Bounded: at most 600 frames (a few minutes at the test's rate).
        for n in 0..600u32 {
            if s.load(Ordering::Relaxed) {
                break;
            }
            let due = start + period * n;
            if let Some(d) = due.checked_duration_since(std::time::Instant::now()) {
                std::thread::sleep(d);
            }
            let (l, r) = &pairs[n as usize % pairs.len()];
            lp.publish_jpeg(l.clone(), due);
            rp.publish_jpeg(r.clone(), due);
        }
    });
    (server, thread, stop)
}

#[test]
fn calibrate_live_keeps_moved_boards_and_calibrates_exactly_as_from_the_saved_files() {
    let (server, thread, stop) = chessboard_streams(4.0);
    let dir = tempdir("calib");
    std::fs::create_dir_all(&dir).unwrap();
    let url = |p: &str| format!("http://{}{p}#timeout_ms=2000", server.local_addr());
    let out = dir.join("stereo.yml");
    let o = Command::new(BIN)
        .args([
            "calibrate",
            "--live",
            "--left",
            &url("/left.mjpg"),
            "--right",
        ])
        .arg(url("/right.mjpg"))
        .args([
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--pairs",
            "6",
            "--timeout",
            "60",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    stop.store(true, Ordering::Relaxed);
    thread.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // Progress: six "kept pair n/6" lines, in order.
    let kept: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("kept pair "))
        .collect();
    assert_eq!(kept.len(), 6, "{err}");
    assert!(kept[5].starts_with("kept pair 6/6"), "{err}");
    // The kept images are the camera's JPEG bytes unchanged: each is one of the sample's files.
    let pairs = dir.join("stereo_pairs");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/opencv-stereo-chessboard");
    let originals: Vec<Vec<u8>> = std::fs::read_dir(&data)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension().is_some_and(|x| x == "jpg")).then(|| std::fs::read(p).unwrap())
        })
        .collect();
    for n in 1..=6 {
        for side in ["left", "right"] {
            let b = std::fs::read(pairs.join(format!("{side}_{n:02}.jpg"))).unwrap();
            assert!(
                originals.contains(&b),
                "{side}_{n:02}.jpg is not a sample file"
            );
        }
    }
    // Calibrating the saved files with the file mode gives the same file, byte for byte.
    let again = dir.join("files.yml");
    let o = Command::new(BIN)
        .args(["calibrate", "--board", "9x6", "--square", "0.025", "--left"])
        .arg(pairs.join("left_*.jpg"))
        .arg("--right")
        .arg(pairs.join("right_*.jpg"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(&again).unwrap()
    );
    // A second collection into the same place is refused: nothing is overwritten.
    let folder = format!("dir:{}", data.display());
    let o = Command::new(BIN)
        .args(["calibrate", "--live", "--left", &folder, "--right", &folder])
        .args(["--board", "9x6", "--square", "0.025", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let e = one_line_error(&o);
    assert!(
        e.contains("stereo_pairs") && e.contains("is not empty"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The data rows of a trace CSV as maps from column name to cell.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

/// The twin of the live-loop tests (crates/rig/tests/data/twin_slow.toml: 160×120 at 10 fps).
fn slow_twin() -> sightline_twin::TwinHandle {
    use sightline_twin::{Twin, TwinOptions, TwinScene};
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/rig/tests/data/twin_slow.toml");
    let mut o = TwinOptions::new(TwinScene::from_file(&scene).unwrap()).on_free_ports();
    // The cameras at the priority of the other processes (builds) on a loaded test machine;
    // at the default nice 10 they get about a tenth of a nice-0 process's CPU share.
    o.camera_nice = 0;
    Twin::start(o).unwrap()
}

/// The sample time of the end-to-end runs through the binary: 0.2 s. At 0.1 s a loaded
/// 2-core machine once delivered a frame 203.9 ms old (> 2T, a stale frame: the run stopped, as
/// the product rule says it must); 2T = 400 ms leaves a margin of four frame periods of the
/// twin's 10 fps cameras. The rule itself is unchanged and tested on its own
/// (crates/rig/tests/safety.rs, stale frame), and the T = 0.1 s tracking figure is
/// crates/rig/tests/twin.rs's.
const T_E2E: &str = "0.2";

/// `sightline track --live` on `twin` with the cameras `cams` (`--left`, `--right` …), the
/// PID, largest-blob selection, `--record`, for `duration` seconds at [`T_E2E`].
fn track_twin(
    twin: &sightline_twin::TwinHandle,
    head: &[&str],
    cams: &[&str],
    duration: &str,
    out: &Path,
) -> Output {
    Command::new(BIN)
        .args(["track", "--live", "--head"])
        .args(head)
        .args(cams)
        .args(["--calib", &twin.calib_url(), "--range", RANGE])
        .args(["--sample-time", T_E2E, "--duration", duration])
        .args(["--controller", "pid", "--select", "largest", "--record"])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// Replays `out/recording` with `sightline track --left-dir REC/left --right-dir REC/right`
/// into `replay` and checks that every pair the live run used gives the same blobs and the
/// same base-frame directions, digit for digit (docs/live-loop.md, "Replay"); returns the
/// number of pairs compared.
fn replay_gives_the_same_detections(out: &Path, replay: &Path) -> usize {
    let rec = out.join("recording");
    let o = Command::new(BIN)
        .args(["track", "--left-dir"])
        .arg(rec.join("left"))
        .arg("--right-dir")
        .arg(rec.join("right"))
        .arg("--calib")
        .arg(rec.join("calib.yml"))
        .args(["--range", RANGE, "--sample-time", T_E2E])
        .args(["--controller", "pid", "--select", "largest", "--out"])
        .arg(replay)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let used: Vec<_> = csv_rows(&out.join("trace_pid.csv"))
        .into_iter()
        .filter(|r| r["fresh"] == "1.0")
        .collect();
    let again = csv_rows(&replay.join("trace_pid.csv"));
    assert_eq!(again.len(), used.len());
    for (live, re) in used.iter().zip(&again) {
        for c in [
            "cx_left", "cy_left", "cx_right", "cy_right", "meas_x", "meas_y", "meas_z",
        ] {
            assert_eq!(live[c], re[c], "column {c}, live k {}", live["k"]);
        }
    }
    // Not a vacuous equality: the target was seen in the replayed pairs.
    let seen = again.iter().filter(|r| r["valid"] == "1.0").count();
    assert!(
        seen * 10 >= again.len() * 8,
        "{seen} of {} seen",
        again.len()
    );
    used.len()
}

#[test]
fn track_live_on_the_twin_tracks_writes_everything_and_replays_to_the_same_detections() {
    let twin = slow_twin();
    let dir = tempdir("twin");
    let out = dir.join("live");
    let src = |u: String| format!("{u}#timeout_ms=1000&reconnect=3");
    let (l, r) = (src(twin.left_url()), src(twin.right_url()));
    let o = track_twin(
        &twin,
        &[&twin.ptu_device()],
        &["--left", &l, "--right", &r],
        "9",
        &out,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{err}");
    // The summary table on stdout, the files in --out (docs/live-loop.md, "Outputs").
    assert!(
        stdout.contains("outcome") && stdout.contains("completed"),
        "{stdout}"
    );
    for f in [
        "trace_pid.csv",
        "live.json",
        "metrics.json",
        "report.html",
        "fig_latency.svg",
        "fig_pointing_error.png",
        "recording/recording.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing; stderr: {err}");
    }
    let live: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("live.json")).unwrap()).unwrap();
    let final_deg = live["pointing"]["final_deg"].as_f64().unwrap();
    assert!(final_deg < 1.0, "{}", live["pointing"]);
    assert_eq!(live["halt"]["halted"], true);
    assert_eq!(twin.unit().unit_rates, [0.0, 0.0], "the unit is still");

    // Replay the recording offline through the sequence mode: 9 s at 0.2 s = 45 samples,
    // each with a new pair from the 10 fps cameras but for a few.
    let n = replay_gives_the_same_detections(&out, &dir.join("replay"));
    assert!(n >= 35, "{n} pairs used");
    drop(twin.stop());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 11: "`--right` omitted for an `sbs:` source", and every live run replayable offline:
/// the twin's side-by-side stream (`/sbs.mjpg`, both images in one JPEG), recorded, replayed by
/// the same `track --left-dir REC/left --right-dir REC/right` as a two-camera recording.
#[test]
fn track_live_on_the_twins_side_by_side_stream_records_and_replays_to_the_same_detections() {
    let twin = slow_twin();
    let dir = tempdir("sbs");
    let out = dir.join("live");
    let sbs = format!("sbs:{}#timeout_ms=1000&reconnect=3", twin.sbs_url());
    let o = track_twin(&twin, &[&twin.ptu_device()], &["--left", &sbs], "6", &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let live: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("live.json")).unwrap()).unwrap();
    assert_eq!(live["outcome"], "completed", "{err}");
    assert_eq!(live["halt"]["halted"], true);
    assert_eq!(twin.unit().unit_rates, [0.0, 0.0], "the unit is still");
    // The twin served the pairs through the side-by-side stream.
    let served = twin.frames().iter().filter(|f| f.sbs_seq.is_some()).count();
    assert!(served >= 30, "{served} side-by-side parts served");
    // One JPEG per pair, as the camera sent it (twice the calibrated width): the right file is
    // the same bytes as the left one, `frames.csv` says which half is which.
    let rec = out.join("recording");
    let frames = std::fs::read_to_string(rec.join("frames.csv")).unwrap();
    let first = frames.lines().nth(1).unwrap();
    assert!(first.contains(",left-half,right-half,"), "{first}");
    let name = first.split(',').nth(1).unwrap();
    let left = std::fs::read(rec.join(name)).unwrap();
    let right = std::fs::read(rec.join(name.replace("left/", "right/"))).unwrap();
    assert_eq!(left, right);
    let jpeg = image::load_from_memory(&left).unwrap();
    assert_eq!((jpeg.width(), jpeg.height()), (320, 120));

    let n = replay_gives_the_same_detections(&out, &dir.join("replay"));
    assert!(n >= 20, "{n} pairs used");
    drop(twin.stop());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 11: `--head DEV` "as in `sightline ptu`": a Dynamixel head (two XM430 servos, IDs from
/// a head file) on a pseudo-terminal, served by this test with `sightline-ptu`'s emulator at
/// 57600 baud; the cameras are the twin's (they do not see this head move, so the error does
/// not close; the point is the wiring: the live loop commands the servos within their bounds
/// and halts them at the end). Expected values: the X-series control table (4096 pulses per
/// turn), docs/live-loop.md's outputs and halt rule.
#[test]
fn track_live_drives_a_dynamixel_head_over_a_pty() {
    use sightline_ptu::dxl::{DxlBus, DxlModel};
    use sightline_ptu::server::PtyServer;
    let twin = slow_twin();
    let dir = tempdir("dxl");
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("dxl");
    let head_file = dir.join("head.toml");
    std::fs::write(&head_file, "[pan]\nid = 3\n\n[tilt]\nid = 4\nsign = -1\n").unwrap();
    let pty = PtyServer::create(&link).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let server = std::thread::spawn(move || {
        let bus = DxlBus::with_faults(DxlModel::xm430_w350(), &[3, 4], &FaultSpec::default());
        let opts = ServeOptions {
            baud: 57_600,
            ..ServeOptions::default()
        };
        pty.run(bus, &s, &opts)
    });
    let out = dir.join("live");
    let src = |u: String| format!("{u}#timeout_ms=1000&reconnect=3");
    let (l, r) = (src(twin.left_url()), src(twin.right_url()));
    let (link_s, head_s) = (link.to_str().unwrap(), head_file.to_str().unwrap());
    let head = [link_s, "--protocol", "dynamixel", "--head-file", head_s];
    let o = track_twin(&twin, &head, &["--left", &l, "--right", &r], "4", &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let live: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("live.json")).unwrap()).unwrap();
    assert_eq!(live["outcome"], "completed", "{err}");
    assert_eq!(live["halt"]["halted"], true);
    assert_eq!(live["head"]["protocol"], "dynamixel", "{}", live["head"]);
    // The loop commanded the servos: the pan moved.
    let rows = csv_rows(&out.join("trace_pid.csv"));
    let pans: Vec<f64> = rows.iter().map(|r| r["theta_1"].parse().unwrap()).collect();
    let moved = pans.iter().fold(0.0f64, |m, p| m.max((p - pans[0]).abs()));
    assert!(
        moved > 10.0 * 2.0 * std::f64::consts::PI / 4096.0,
        "pan moved {moved} rad"
    );
    // Halted: the servos report no motion afterwards (read over the same pty).
    let mut dxl = sightline_ptu::open::open(
        link_s,
        &sightline_ptu::open::OpenOptions {
            protocol: Some(sightline_ptu::open::Protocol::Dynamixel),
            head_file: Some(head_file.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    let mut state = sightline_head::JointState::default();
    sightline_head::Head::read_state(&mut *dxl, &mut state).unwrap();
    assert_eq!(
        state.theta_dot.as_deref(),
        Some(&[0.0, 0.0][..]),
        "{state:?}"
    );
    drop(dxl);
    stop.store(true, Ordering::Relaxed);
    server.join().unwrap().unwrap();
    drop(twin.stop());
    let _ = std::fs::remove_dir_all(&dir);
}
