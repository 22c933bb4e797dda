//! The safety rules of the live loop, end to end on an emulated FLIR D46 over loopback TCP
//! (wall clock) and MJPEG cameras on 127.0.0.1: whatever stops a run (a camera that stops
//! sending, a camera server killed, the PTU connection dropped, a stalled loop, Ctrl-C, a
//! target lost past the limit), the head is halted, the error is one line naming what failed,
//! and the trace so far is kept and written.
//!
//! Expected values come from the rules themselves (issue 11 "Safety": stale = older than 2T;
//! the options' `max_lost`; the watchdog's bound) and the emulator's fault grammar
//! (docs/hardware.md: `disconnect@N` cuts the link when command N arrives).

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::*;
use sightline_live::PairingOptions;
use sightline_rig::{LiveEvent, LiveSession, RigError};

/// A camera that stops sending: the first sample whose newest pair is older than 2T stops the
/// run with `StaleFrame`; the head is still; the rows so far are written.
#[test]
fn a_camera_that_stops_sending_is_a_stale_frame() {
    let _serial = serial();
    let flir = Flir::serve("");
    let head = flir.open();
    // 60 frames at 20 fps: 3 s of video, then silence (the server stays up).
    let cams = Cameras::serve(demo_pair(), 20.0, Some(60));
    let (l, r) = cams.uris(10);
    let t = 0.1;
    let session = LiveSession::open(
        head,
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        options(t, 10.0),
    )
    .unwrap();
    let (run, head) = session.run(None, &mut |_| {});
    let e = run.error.as_ref().expect("stopped");
    assert!(
        matches!(e, RigError::StaleFrame { limit_ms, .. } if (*limit_ms - 200.0).abs() < 1e-9),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        !msg.contains('\n') && msg.contains("limit 2T = 200.0 ms"),
        "{msg}"
    );
    assert!(run.summary.halt.halted);
    assert!(is_still(&mut head.unwrap()));
    let dir = tempdir("stale-out");
    let (rows, json) = written(&run, &dir);
    assert_eq!(rows, run.trace.rows.len());
    assert!(rows >= 5, "{rows} rows before the camera went quiet");
    assert_eq!(json["outcome"], "stopped");
    assert_eq!(json["error"], msg.as_str());
}

/// The camera server killed mid-run: the clients lose their streams (they would reconnect
/// with backoff), the loop finds no pair younger than 2T and stops, naming the dropped stream.
#[test]
fn a_camera_server_killed_mid_run_stops_the_loop_and_says_why() {
    let _serial = serial();
    let flir = Flir::serve("");
    let mut cams = Some(Cameras::serve(demo_pair(), 20.0, None));
    let (l, r) = cams.as_ref().unwrap().uris(10);
    let session = LiveSession::open(
        flir.open(),
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        options(0.1, 10.0),
    )
    .unwrap();
    let mut killed_at = None;
    let (run, head) = session.run(None, &mut |ev| {
        if let LiveEvent::Sample(s) = ev
            && s.k == 8
            && let Some(mut c) = cams.take()
        {
            c.kill();
            killed_at = Some(s.k);
        }
    });
    assert_eq!(killed_at, Some(8));
    let e = run.error.as_ref().expect("stopped");
    let msg = e.to_string();
    assert!(matches!(e, RigError::StaleFrame { .. }), "{msg}");
    // The client is still reconnecting (with backoff) when the loop gives up: the message
    // names the sources.
    assert!(
        msg.contains("/left.mjpg") && msg.contains("/right.mjpg"),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "{msg}");
    assert!(run.trace.rows.len() >= 9, "rows up to the kill are kept");
    assert!(run.summary.halt.halted);
    assert!(is_still(&mut head.unwrap()));
    let (rows, _) = written(&run, &tempdir("killed-out"));
    assert_eq!(rows, run.trace.rows.len());
}

/// The PTU cuts the TCP connection mid-run: the run stops with the driver's one-line
/// `connection lost`, the trace so far is kept, and the session halts the head over a new
/// connection (the reconnect hook).
#[test]
fn the_ptu_connection_dropped_mid_run_is_a_one_line_error_and_a_halt_over_a_new_link() {
    let _serial = serial();
    // Start-up is 18 commands; each sample sends about 10 more: the link goes at sample ~10.
    let flir = Flir::serve("disconnect@120");
    let cams = Cameras::serve(demo_pair(), 20.0, None);
    let (l, r) = cams.uris(10);
    let device = flir.device();
    let session = LiveSession::open(
        flir.open(),
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        options(0.1, 10.0),
    )
    .unwrap()
    .with_reconnect(Box::new(move || {
        sightline_ptu::open::open(&device, &Default::default())
            .map(|h| Box::new(h) as Box<dyn sightline_head::Head + Send>)
            .map_err(|e| sightline_head::HeadError::Device {
                head: "reconnect".into(),
                message: e.to_string(),
                source: None,
            })
    }));
    let (run, _) = session.run(None, &mut |_| {});
    let e = run.error.as_ref().expect("stopped");
    let msg = e.to_string();
    assert!(e.is_head_link_lost(), "{msg}");
    assert!(msg.starts_with(&flir.device()), "{msg}");
    assert!(
        msg.contains("connection lost") && !msg.contains('\n'),
        "{msg}"
    );
    assert_eq!(run.summary.halt.via, "reconnect", "{:?}", run.summary.halt);
    assert!(run.summary.halt.halted);
    assert!(run.trace.rows.len() >= 3, "{} rows", run.trace.rows.len());
    let (rows, json) = written(&run, &tempdir("ptu-out"));
    assert_eq!(rows, run.trace.rows.len());
    assert_eq!(json["halt"]["via"], "reconnect");
}

/// A stalled loop (here a consumer of the events that blocks for 4T inside sample 5): the
/// watchdog thread halts the head while the loop is stuck, and the run stops with `Stalled`.
#[test]
fn the_watchdog_halts_the_head_when_a_sample_overruns() {
    let _serial = serial();
    let flir = Flir::serve("");
    let cams = Cameras::serve(demo_pair(), 20.0, None);
    let (l, r) = cams.uris(10);
    let t = 0.1;
    let session = LiveSession::open(
        flir.open(),
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        options(t, 10.0),
    )
    .unwrap();
    let (run, head) = session.run(None, &mut |ev| {
        if let LiveEvent::Sample(s) = ev
            && s.k == 5
        {
            std::thread::sleep(Duration::from_secs_f64(4.0 * t));
        }
    });
    let e = run.error.as_ref().expect("stopped");
    assert!(
        matches!(e, RigError::Stalled { k: 5, bound_ms, .. } if (*bound_ms - 100.0).abs() < 1e-9),
        "{e}"
    );
    let trip = run.summary.watchdog.expect("the watchdog fired");
    assert_eq!(trip.k, 5);
    assert!(trip.halted, "the watchdog's own halt went through");
    // It fired at the bound past the deadline, before the consumer came back (4T > 2T).
    assert!(trip.overrun_ms >= 100.0);
    assert!(is_still(&mut head.unwrap()));
    assert_eq!(run.trace.rows.len(), 6, "rows 0..=5 are kept");
}

/// Ctrl-C (the stop flag): the run ends at the next sample, halted, no error, every row and a
/// final row (k, θ, no command) kept.
#[test]
fn the_stop_flag_ends_the_run_cleanly() {
    let _serial = serial();
    let flir = Flir::serve("");
    let cams = Cameras::serve(demo_pair(), 20.0, None);
    let (l, r) = cams.uris(10);
    let session = LiveSession::open(
        flir.open(),
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        options(0.1, 30.0),
    )
    .unwrap();
    let stop = AtomicBool::new(false);
    let (run, head) = session.run(Some(&stop), &mut |ev| {
        if let LiveEvent::Sample(s) = ev
            && s.k == 6
        {
            stop.store(true, Ordering::SeqCst);
        }
    });
    assert!(run.error.is_none(), "{:?}", run.error);
    assert_eq!(run.summary.outcome, "interrupted");
    assert_eq!(run.trace.rows.len(), 8, "k = 0..=6 and the final row");
    assert!(run.trace.rows.last().unwrap().u.is_none());
    assert!(run.summary.halt.halted);
    assert!(is_still(&mut head.unwrap()));
}

/// No target in view: after the latency check (3 samples), the target counts as lost; past
/// `max_lost` = 0.5 s the run stops. Lost samples k = 3.. ; 0.6 s > 0.5 s at k = 8 (6 samples).
#[test]
fn a_target_lost_past_the_limit_stops_the_run() {
    let _serial = serial();
    let flir = Flir::serve("");
    let cams = Cameras::serve(empty_pair(), 20.0, None);
    let (l, r) = cams.uris(10);
    let mut o = options(0.1, 10.0);
    o.max_lost = 0.5;
    let session = LiveSession::open(
        flir.open(),
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        o,
    )
    .unwrap();
    let (run, head) = session.run(None, &mut |_| {});
    let e = run.error.as_ref().expect("stopped");
    assert!(
        matches!(
            e,
            RigError::TargetLost {
                k: 8,
                lost_samples: 6,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "sample 8: the target has been lost for 0.60 s (6 samples, policy hold; limit 0.5 s)"
    );
    assert!(is_still(&mut head.unwrap()));
    // Nothing ever moved: no target, no command.
    assert!(
        run.trace
            .rows
            .iter()
            .all(|r| r.u.as_ref().is_none_or(|u| u.iter().all(|x| *x == 0.0)))
    );
}
