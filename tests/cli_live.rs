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

const BIN: &str = env!("CARGO_BIN_EXE_sightline");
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
        let server = MjpegServer::bind("127.0.0.1:0").unwrap();
        let producers = ["/left.mjpg", "/right.mjpg"]
            .iter()
            .map(|p| {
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

#[test]
fn track_live_on_the_twin_tracks_writes_everything_and_replays_to_the_same_detections() {
    use sightline_twin::{Twin, TwinOptions, TwinScene};
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/rig/tests/data/twin_slow.toml");
    let twin = Twin::start(TwinOptions::new(TwinScene::from_file(&scene).unwrap()).on_free_ports())
        .unwrap();
    let dir = tempdir("twin");
    let out = dir.join("live");
    let src = |u: String| format!("{u}#timeout_ms=1000&reconnect=3");
    let o = Command::new(BIN)
        .args(["track", "--live", "--head", &twin.ptu_device()])
        .args([
            "--left",
            &src(twin.left_url()),
            "--right",
            &src(twin.right_url()),
        ])
        .args([
            "--calib",
            &twin.calib_url(),
            "--range",
            RANGE,
            "--sample-time",
            "0.1",
        ])
        .args([
            "--duration",
            "9",
            "--controller",
            "pid",
            "--select",
            "largest",
            "--record",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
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

    // Replay the recording offline through the sequence mode.
    let rec = out.join("recording");
    let replay = dir.join("replay");
    let o = Command::new(BIN)
        .args(["track", "--left-dir"])
        .arg(rec.join("left"))
        .arg("--right-dir")
        .arg(rec.join("right"))
        .arg("--calib")
        .arg(rec.join("calib.yml"))
        .args([
            "--range",
            RANGE,
            "--sample-time",
            "0.1",
            "--controller",
            "pid",
        ])
        .args(["--select", "largest", "--out"])
        .arg(&replay)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let used: Vec<_> = csv_rows(&out.join("trace_pid.csv"))
        .into_iter()
        .filter(|r| r["fresh"] == "1.0")
        .collect();
    let again = csv_rows(&replay.join("trace_pid.csv"));
    assert!(used.len() >= 80, "{} pairs used", used.len());
    assert_eq!(again.len(), used.len());
    // The same blobs and the same base-frame directions (the recorded pose), digit for digit.
    for (live, re) in used.iter().zip(&again) {
        for c in [
            "cx_left", "cy_left", "cx_right", "cy_right", "meas_x", "meas_y", "meas_z",
        ] {
            assert_eq!(live[c], re[c], "column {c}, live k {}", live["k"]);
        }
    }
    drop(twin.stop());
    let _ = std::fs::remove_dir_all(&dir);
}
