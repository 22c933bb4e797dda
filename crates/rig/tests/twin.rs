//! Issue 11 end to end against the digital twin (`sightline-twin`): the real FLIR driver over
//! loopback TCP to the twin's emulated D46 (seen through the twin's mount on the paper's PTU
//! chain), the cameras its MJPEG streams rendered from the unit's pose at each capture instant,
//! the calibration fetched from its `/calib.yml`.
//!
//! Scene (tests/data/twin_slow.toml): the demo's ball 2.5 m away, 5° off the unit's zero pose,
//! drifting at 0.3°/s; 320×240 images at 10 fps. Expected values: the acceptance
//! criteria (pointing error under 1° within a few seconds at T = 0.1 s; camera killed and PTU
//! dropped mid-run: the head halted, one line, the trace so far written; a recorded run
//! replayed offline gives the same detections), the twin's ground truth for the true pointing
//! error (`FrameRecord`: the pose each pair was rendered from and the target's centre).

mod common;

use std::path::Path;

use common::{color, serial, tempdir, written};
use sightline_head::{Head, Mounted};
use sightline_live::{PairingOptions, SourceUri};
use sightline_ptu::open::{OpenOptions, PtuHead, open};
use sightline_rig::{
    LiveEvent, LiveOptions, LiveRun, LiveSession, Recording, live_columns, load_calibration, replay,
};
use sightline_track::Localizer;
use sightline_twin::{Twin, TwinHandle, TwinOptions, TwinScene};

fn twin() -> TwinHandle {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/twin_slow.toml");
    let scene = TwinScene::from_file(&file).unwrap();
    let mut o = TwinOptions::new(scene).on_free_ports();
    // The cameras at the priority of everything else on the machine: at the default nice 10
    // a load average of 16 on 2 cores (other builds) starved them until frames were over 2T
    // old (a stale-frame stop at k = 2, 244 ms > 200 ms). The stale rule is unchanged.
    o.camera_nice = 0;
    Twin::start(o).unwrap()
}

fn head(twin: &TwinHandle) -> Mounted<Box<dyn PtuHead>> {
    let unit = open(&twin.ptu_device(), &OpenOptions::default()).unwrap();
    Mounted::new(unit, twin.mount().clone()).unwrap()
}

fn uri(url: String, reconnect: u32) -> SourceUri {
    SourceUri::parse(&format!("{url}#timeout_ms=1000&reconnect={reconnect}")).unwrap()
}

/// A session on the twin: T = 0.1 s, DISMC (the paper's G = −0.5), pose at capture.
fn session(
    twin: &TwinHandle,
    controller: &str,
    duration: f64,
    reconnect: u32,
    record: Option<&Path>,
) -> LiveSession<Mounted<Box<dyn PtuHead>>> {
    let (rig, _) = load_calibration(&twin.calib_url()).unwrap();
    let mut o = LiveOptions::new(0.1, color());
    o.duration = Some(duration);
    o.controller = sightline_sim::ControllerSpec::from_kind_name(controller).unwrap();
    o.record = record.map(Path::to_path_buf);
    let device = twin.ptu_device();
    LiveSession::open_rig(
        head(twin),
        &uri(twin.left_url(), reconnect),
        Some(&uri(twin.right_url(), reconnect)),
        rig,
        PairingOptions::default(),
        o,
    )
    .unwrap()
    .with_reconnect(Box::new(move || {
        open(&device, &OpenOptions::default())
            .map(|h| Box::new(h) as Box<dyn Head + Send>)
            .map_err(|e| sightline_head::HeadError::Device {
                head: device.clone(),
                message: e.to_string(),
                source: None,
            })
    }))
}

/// The unit reports zero actual speed on both axes (polled at most 2 s: a D46 ramps down at
/// 1.8 rad/s², so from the test's speeds it stops within 0.1 s).
fn unit_still(twin: &TwinHandle) -> bool {
    let end = std::time::Instant::now() + std::time::Duration::from_secs(2);
    while std::time::Instant::now() < end {
        if twin.unit().unit_rates == [0.0, 0.0] {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    false
}

/// True pointing error (deg) of every frame the twin served from `t0` on: the angle between
/// the optical axis of the pose it was rendered from and the direction from the camera centre
/// to the target's centre.
fn true_errors(twin: &TwinHandle, t0: f64) -> Vec<f64> {
    let chain = twin.chain();
    twin.frames()
        .iter()
        .filter(|f| f.t >= t0 && f.visible)
        .map(|f| {
            let fw = chain.forward(&f.chain_theta).unwrap();
            let v = nalgebra::Vector3::from(f.target) - fw.camera_center;
            fw.a.angle(&v).to_degrees()
        })
        .collect()
}

fn col(run: &LiveRun, name: &str) -> usize {
    run.trace
        .extra_columns
        .iter()
        .position(|c| c == name)
        .unwrap()
}

#[test]
fn live_tracking_on_the_twin_brings_the_pointing_error_under_a_degree_and_replays() {
    let _serial = serial();
    let twin = twin();
    let dir = tempdir("twin-track");
    let rec = dir.join("rec");
    let (run, head) = session(&twin, "pid", 10.0, 3, Some(&rec)).run(None, &mut |ev| {
        if !matches!(ev, LiveEvent::Sample(s) if s.k % 5 != 0) {
            eprintln!("{ev}");
        }
    });
    assert!(run.error.is_none(), "{:?}", run.error);
    assert!(
        run.summary.halt.halted && unit_still(&twin),
        "the unit is still afterwards"
    );
    drop(head);
    let s = &run.summary;
    // 100 samples: the check's 10, then 90 tracking samples (DISMC at G = −0.5, T = 0.1 s
    // contracts the error by ρ ≈ 0.966 a sample: 5° → under 1° within about 5 s).
    assert!(s.tracking_samples >= 80, "{s:?}");
    // Against the measured reference (what the loop sees) and against the twin's truth.
    let p = &s.pointing;
    let why = format!(
        "{p:?}; {:?}; {:?}; latency {:?}; twin {:?}",
        s.frames,
        s.realtime,
        s.latency.latency_ms,
        twin.stats().fps
    );
    assert!(p.final_deg.unwrap() < 1.0, "{why}");
    let tail: Vec<f64> = run.trace.rows[run.trace.rows.len() - 20..]
        .iter()
        .map(|r| r.angle_error_deg)
        .collect();
    assert!(tail.iter().all(|e| *e < 1.0), "last 2 s: {tail:?}; {why}");
    let t_end = twin.unit().t;
    let truth = true_errors(&twin, t_end - 2.0);
    // It started 5° off: the first frames (the twin keeps the last FRAME_LOG of them).
    let start = true_errors(&twin, 0.0);
    assert!(
        start.first().is_some_and(|e| *e > 4.0),
        "starts off: {start:?}"
    );
    assert!(
        !truth.is_empty() && truth.iter().all(|e| *e < 1.0),
        "{truth:?}"
    );
    // Every command within the unit's bounds (D46 manual: 2902 positions/s of 185.1428″).
    let vmax = 2902.0 * 185.1428_f64.to_radians() / 3600.0;
    assert!(
        run.trace
            .rows
            .iter()
            .filter_map(|r| r.u.as_ref())
            .all(|u| u.iter().all(|x| x.abs() <= vmax))
    );
    let (rows, json) = written(&run, &dir.join("out"));
    assert_eq!(rows, run.trace.rows.len());
    assert_eq!(json["outcome"], "completed");

    // The recording replayed offline: the same blobs and base-frame directions, bit for bit.
    let recording = Recording::open(&rec).unwrap();
    assert!(recording.header().complete);
    let mut loc = Localizer::new(
        recording.rig().unwrap(),
        color(),
        sightline_vision::SelectPolicy::Largest,
        20,
    )
    .unwrap();
    let again = replay(&recording, &mut loc, twin.chain()).unwrap();
    let fresh = col(&run, "fresh");
    let used: Vec<_> = run
        .trace
        .rows
        .iter()
        .filter(|r| r.extra[fresh] == Some(1.0))
        .collect();
    assert_eq!(again.len(), used.len());
    assert_eq!(run.trace.extra_columns, live_columns(2));
    let (cx, mx) = (col(&run, "cx_left"), col(&run, "meas_x"));
    let mut measured = 0;
    for (a, row) in again.iter().zip(&used) {
        assert_eq!(a.k, row.k);
        let e = &row.extra;
        match (a.measurement.left, a.measurement.right) {
            (Some(l), Some(r)) => {
                assert_eq!(
                    [e[cx], e[cx + 1], e[cx + 2], e[cx + 3]],
                    [
                        Some(l.centroid[0]),
                        Some(l.centroid[1]),
                        Some(r.centroid[0]),
                        Some(r.centroid[1])
                    ],
                    "k {}",
                    a.k
                );
            }
            _ => assert_eq!(e[cx], None, "k {}", a.k),
        }
        if let Some(d) = a.direction_base {
            assert_eq!(
                [e[mx], e[mx + 1], e[mx + 2]],
                [Some(d.x), Some(d.y), Some(d.z)]
            );
            measured += 1;
        }
    }
    assert!(measured >= 40, "{measured} measured pairs");
    eprintln!(
        "twin: {} samples ({} tracking), pointing final {:.3}° median {:.3}° (truth over the last \
         2 s: max {:.3}°), latency τ p50 {:.1} ms p95 {:.1} ms, frame age p50 {:.1} ms, \
         processing p50 {:.2} ms, command p50 {:.2} ms, delay margin {:?} ms, ρ {:?}, missed \
         deadlines {:?}, twin {:.1} fps, {} pairs replayed",
        s.samples,
        s.tracking_samples,
        p.final_deg.unwrap(),
        p.median_deg.unwrap(),
        truth.iter().copied().fold(0.0, f64::max),
        s.latency.latency_ms.p50,
        s.latency.latency_ms.p95,
        s.latency.frame_age_ms.p50,
        s.latency.processing_ms.p50,
        s.latency.command_ms.p50,
        s.latency_check.as_ref().and_then(|c| c.delay_margin_ms),
        s.latency_check.as_ref().and_then(|c| c.spectral_radius),
        s.realtime.map(|r| r.missed_deadlines),
        twin.stats().fps,
        again.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Run until the observer's fault at sample `at` stops it; the run, the outcome JSON and rows
/// written.
fn fault_run(twin: &TwinHandle, at: usize, fault: impl Fn(&TwinHandle)) -> LiveRun {
    let mut done = false;
    let (run, _) = session(twin, "dismc", 20.0, 0, None).run(None, &mut |ev| {
        if let LiveEvent::Sample(s) = ev
            && s.k == at
            && !done
        {
            done = true;
            fault(twin);
        }
    });
    run
}

#[test]
fn the_camera_stream_killed_mid_run_halts_the_head_and_keeps_the_trace() {
    let _serial = serial();
    let twin = twin();
    let run = fault_run(&twin, 25, |t| t.cameras_down());
    let e = run.error.as_ref().expect("stopped");
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    // A stale frame naming the sources, or the stream's own error naming its URL.
    assert!(msg.contains(&twin.http_addr().to_string()), "{msg}");
    assert!(
        run.summary.halt.halted && unit_still(&twin),
        "{:?}",
        run.summary.halt
    );
    assert!(
        run.trace.rows.len() >= 25,
        "{} rows: {msg}",
        run.trace.rows.len()
    );
    let dir = tempdir("twin-cameras");
    let (rows, json) = written(&run, &dir);
    assert_eq!(rows, run.trace.rows.len());
    assert_eq!(json["outcome"], "stopped");
    assert_eq!(json["error"], msg.as_str());
    eprintln!("cameras killed at k = 25: stopped after {rows} rows: {msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_ptu_connection_dropped_mid_run_halts_the_unit_over_a_new_one() {
    let _serial = serial();
    let twin = twin();
    // By sample 25 the head is tracking (the check took 10): the unit is moving.
    let run = fault_run(&twin, 25, |t| t.drop_ptu_connection());
    let e = run.error.as_ref().expect("stopped");
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    assert!(e.is_head_link_lost(), "{msg}");
    assert!(msg.contains(&twin.ptu_addr().to_string()), "{msg}");
    // The unit keeps turning when its host goes away; the session halted it over a new link.
    assert_eq!(run.summary.halt.via, "reconnect", "{:?}", run.summary.halt);
    assert!(unit_still(&twin), "{:?}", twin.unit());
    let dir = tempdir("twin-ptu");
    let (rows, json) = written(&run, &dir);
    assert!(rows >= 25, "{rows} rows");
    assert_eq!(json["outcome"], "stopped");
    eprintln!("PTU dropped at k = 25: stopped after {rows} rows: {msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_calibration_is_the_twins_rig() {
    // Expected: /calib.yml is the rig the twin renders through (its own test), here read with
    // the session's loader.
    let twin = twin();
    let (rig, text) = load_calibration(&twin.calib_url()).unwrap();
    assert_eq!(&rig, twin.scene().rig());
    assert!(text.unwrap().contains("160"));
}
