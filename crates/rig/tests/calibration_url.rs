//! The stereo calibration fetched from an `http://` URL, as the digital twin serves
//! `/calib.yml`, over a loopback `MjpegServer`. Expected values: the same rig as reading the
//! file directly (same bytes, same parser); HTTP statuses as the server sends them.

use std::path::Path;

use sightline_camera::StereoRig;
use sightline_live::MjpegServer;
use sightline_rig::{RigError, load_calibration};

fn calib_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/rig/opencv_samples_stereo.yml")
}

#[test]
fn a_served_calibration_reads_as_the_file_and_bad_answers_are_one_line_errors() {
    let text = std::fs::read(calib_path()).unwrap();
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    server.add_file("/calib.yml", "text/yaml", text.clone());
    server.add_file("/junk.yml", "text/yaml", b"%YAML:1.0\nM1: 3\n".to_vec());
    server.add_file("/bin.yml", "text/yaml", vec![0xff, 0xfe, 0x00]);
    let base = format!("http://{}", server.local_addr());

    let (rig, fetched) = load_calibration(&format!("{base}/calib.yml")).unwrap();
    let from_file = StereoRig::from_file(&calib_path()).unwrap();
    assert_eq!(rig, from_file);
    assert_eq!(fetched.unwrap().as_bytes(), &text[..]);

    // A path the server does not have: its 404, named.
    let e = load_calibration(&format!("{base}/nope.yml")).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, RigError::CalibrationFetch { .. }), "{msg}");
    assert!(msg.contains("/nope.yml") && msg.contains("404"), "{msg}");
    // YAML without the rig's keys: the reader's error, naming the URL.
    let msg = load_calibration(&format!("{base}/junk.yml"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with(&format!("calibration {base}/junk.yml: ")),
        "{msg}"
    );
    // Not text.
    let msg = load_calibration(&format!("{base}/bin.yml"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("not UTF-8"), "{msg}");
    assert!(!msg.contains('\n'));
    // An MJPEG stream is not a calibration either: refused by its type (it never ends).
    let _stream = server.stream("/left.mjpg");
    let msg = load_calibration(&format!("{base}/left.mjpg"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("multipart/x-mixed-replace") && msg.contains("not a calibration"),
        "{msg}"
    );
}
