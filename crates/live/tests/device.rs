//! Opt-in checks against a real camera (never run in CI): `SIGHTLINE_CAMERA=URI cargo test -p
//! sightline-live --test device -- --ignored` (add `--features v4l2` for `v4l2:` URIs), e.g.
//! `SIGHTLINE_CAMERA=v4l2:/dev/video0?width=640&height=480&fps=30` or an IP camera's
//! `http://…` stream. Expected values: a camera's own invariants (stamps and sequence numbers
//! increase, frames keep their size).

use sightline_live::{SourceUri, StampSource, open_camera};

#[test]
#[ignore = "needs a camera: set SIGHTLINE_CAMERA to its URI"]
fn a_real_camera_delivers_increasing_stamps_and_numbers() {
    let Ok(uri) = std::env::var("SIGHTLINE_CAMERA") else {
        panic!("SIGHTLINE_CAMERA is not set");
    };
    let uri = SourceUri::parse(&uri).unwrap();
    let mut cam = open_camera(&uri).unwrap();
    let first = cam.next_frame().unwrap().expect("a frame");
    let mut last = first.clone();
    for _ in 0..60 {
        let f = cam.next_frame().unwrap().expect("a frame");
        assert!(f.captured > last.captured, "capture stamps increase");
        assert!(f.seq > last.seq, "sequence numbers increase");
        assert_eq!(f.size(), first.size());
        last = f;
    }
    if matches!(uri, SourceUri::V4l2(_)) {
        assert_eq!(last.stamp, StampSource::Driver, "V4L2 gives driver stamps");
    }
    let s = cam.stats();
    eprintln!(
        "{uri}: {}x{}, {} frames, {} skipped, stamps {}, {:.1} fps by stamps",
        first.size().0,
        first.size().1,
        s.frames,
        s.skipped,
        last.stamp,
        60.0 / (last.captured - first.captured).as_secs_f64()
    );
}
