//! `LiveControls`: a colour range handed to a running session is used from the next sample.
//! Expected values: the demo's ball is orange (`0,120,60:20,255,255`, the demo scene's range);
//! a blue range (`100,120,60:130,255,255`) finds nothing in the same images (checked here with
//! the same localiser).

mod common;

use std::sync::Arc;

use common::*;
use sightline_live::PairingOptions;
use sightline_rig::{LiveControls, LiveEvent, LiveSession};
use sightline_track::Localizer;
use sightline_vision::{ColorSpec, SelectPolicy};

#[test]
fn a_range_set_through_the_controls_is_used_from_the_next_sample() {
    let _serial = serial();
    let blue = ColorSpec::parse(&["100,120,60:130,255,255"], false).unwrap();
    let rig = sightline_camera::StereoRig::from_file(&calib()).unwrap();
    let (l, r) = demo_pair();
    let mut loc = Localizer::new(rig, blue.clone(), SelectPolicy::Ball, 4).unwrap();
    assert!(
        loc.measure(l, r).direction_camera.is_none(),
        "blue finds nothing"
    );

    let flir = Flir::serve("");
    let dir = tempdir("controls");
    let (lf, rf) = jpeg_folders(&dir, demo_pair(), 1);
    let (lu, ru) = dir_uris(&lf, &rf, 20.0);
    let mut o = options(0.1, 1.0);
    o.color = blue;
    let controls = Arc::new(LiveControls::new());
    let session = LiveSession::open(
        flir.open(),
        &lu,
        Some(&ru),
        &calib(),
        PairingOptions::default(),
        o,
    )
    .unwrap()
    .with_controls(controls.clone());
    // Handed over before the run: taken at sample 0.
    controls.set_range(color()).unwrap();
    let mut lines = Vec::new();
    let (run, _) = session.run(None, &mut |ev| {
        if let LiveEvent::Info(m) = ev {
            lines.push(m.to_string());
        }
    });
    assert!(run.error.is_none(), "{:?}", run.error);
    assert!(
        lines
            .iter()
            .any(|l| l == &format!("sample 0: colour range set to {RANGE}")),
        "{lines:?}"
    );
    assert_eq!(
        run.summary.frames.measured_pairs,
        run.summary.frames.fresh_pairs
    );
    assert!(run.summary.frames.measured_pairs > 0);
    assert!(!controls.has_pending(), "taken by the session");
    let _ = std::fs::remove_dir_all(&dir);
}
