//! Issue 14's check in the live loop: the session measures its latency over the first samples
//! (head held still) and refuses to track when the configured law is not stable at it.
//!
//! A camera at 5 fps sampled at T = 0.25 s: the newest frame is up to 200 ms (0.8 T) old when
//! it is used. Expected values (docs/latency.md, `sightline_control::latency`): with the pose
//! at the frame's capture time and a fresh joint reading the latency does not enter the loop
//! (DISMC at G = −0.5 stays at ρ ≈ 0.92, stable); with the paper's single pose read at
//! processing time the loop tolerates only about 0.28 T of image age, so the check refuses
//! (the frame-age cycle 0, 50, 100, 150 ms of the two rates puts the 90th percentile at
//! ≥ 150 ms = 0.6 T).

mod common;

use common::*;
use sightline_live::PairingOptions;
use sightline_rig::{LatencyCheck, LiveSession, PoseMode, RigError, Verdict};

fn session(
    pose: PoseMode,
    insist: bool,
    flir: &Flir,
) -> LiveSession<Box<dyn sightline_ptu::open::PtuHead>> {
    let head = flir.open();
    let dir = tempdir("latency");
    let (l, r) = jpeg_folders(&dir, demo_pair(), 1);
    let (lu, ru) = dir_uris(&l, &r, 5.0);
    let mut o = options(0.25, 4.0);
    o.pose = pose;
    o.latency_check = Some(LatencyCheck { samples: 8, insist });
    LiveSession::open(head, &lu, Some(&ru), &calib(), PairingOptions::default(), o).unwrap()
}

#[test]
fn the_papers_single_pose_is_refused_at_the_measured_latency_the_capture_pose_is_not() {
    let _serial = serial();
    let flir = Flir::serve("");

    let (run, head) = session(PoseMode::Processing, false, &flir).run(None, &mut |_| {});
    let e = run.error.as_ref().expect("refused");
    let msg = e.to_string();
    assert!(
        matches!(e, RigError::LatencyRefused { samples: 8, .. }),
        "{msg}"
    );
    assert!(
        msg.contains("spectral radius") && msg.contains("delay margin") && msg.contains("newer"),
        "{msg}"
    );
    assert!(!msg.contains('\n'));
    let c = run.summary.latency_check.as_ref().unwrap();
    assert_eq!(c.verdict, Verdict::Refused);
    assert!(c.spectral_radius.unwrap() > 1.0);
    assert!(c.latency_ms.unwrap() >= 0.28 * 250.0, "{c:?}");
    // Refused before tracking: the head never moved (every command of the check is zero).
    assert!(
        run.trace
            .rows
            .iter()
            .all(|r| r.u.as_ref().is_none_or(|u| u.iter().all(|x| *x == 0.0)))
    );
    assert_eq!(run.trace.rows.len(), 8);
    assert!(is_still(&mut head.unwrap()));
    let refused_tau = c.latency_ms.unwrap();

    let (run, _) = session(PoseMode::Capture, false, &flir).run(None, &mut |_| {});
    assert!(run.error.is_none(), "{:?}", run.error);
    let c = run.summary.latency_check.as_ref().unwrap();
    assert_eq!(c.verdict, Verdict::Stable, "{c:?}");
    assert!(c.spectral_radius.unwrap() < 1.0);
    assert!(
        c.misalignment_ms.unwrap().abs() < 1e-9,
        "pose interpolated at the exposure"
    );
    assert!(run.summary.tracking_samples > 0);
    eprintln!(
        "refused (pose = processing) at τ = {refused_tau:.1} ms; accepted (pose = capture) at \
         τ = {:.1} ms, ρ = {:.4}, delay margin {:.1} ms",
        c.latency_ms.unwrap(),
        c.spectral_radius.unwrap(),
        c.delay_margin_ms.unwrap()
    );
}

#[test]
fn insisting_runs_on_with_a_stated_warning() {
    let _serial = serial();
    let flir = Flir::serve("");
    let mut warnings = Vec::new();
    let (run, _) = session(PoseMode::Processing, true, &flir).run(None, &mut |ev| {
        if let sightline_rig::LiveEvent::Warning(w) = ev {
            warnings.push(w.to_string());
        }
    });
    assert!(run.error.is_none(), "{:?}", run.error);
    let c = run.summary.latency_check.as_ref().unwrap();
    assert_eq!(c.verdict, Verdict::Insisted);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("UNSTABLE: tracking anyway"),
        "{}",
        warnings[0]
    );
    assert_eq!(run.summary.warnings, warnings);
    assert!(run.summary.tracking_samples > 0);
}
