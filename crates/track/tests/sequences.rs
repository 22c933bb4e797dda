//! The paper's offline mode (image folders) and bad input.

use std::path::{Path, PathBuf};

use sightline_scene::CameraPose;
use sightline_sim::ControllerSpec;
use sightline_track::{
    Acquired, EXTRA_COLUMNS, FrameSource, SequenceInputs, SequenceScenario, SimulatedClock,
    TrackError, TrackScene, run_tracking,
};
use sightline_vision::ColorSpec;

/// The offline mode's inputs: folders, the demo rig, the demo's orange range, T = 0.22 s.
fn inputs<'a>(left: &'a Path, right: &'a Path, calib: &'a Path) -> SequenceInputs<'a> {
    SequenceInputs {
        left_dir: left,
        right_dir: right,
        calib,
        ranges: ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap(),
        sample_time: 0.22,
        theta0: None,
        capture_theta: None,
        controllers: vec![ControllerSpec::paper_dismc()],
    }
}

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/rig/opencv_samples_stereo.yml"
);
const FIX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");

fn col(name: &str) -> usize {
    EXTRA_COLUMNS.iter().position(|c| *c == name).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-track-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Renders `n` pairs of the demo scene with the head held at θ0 into `dir/left`, `dir/right`.
fn write_sequence(dir: &Path, n: usize) -> TrackScene {
    let scene = TrackScene::demo().unwrap();
    let fwd = scene.chain.forward(&scene.resolved.theta0).unwrap();
    let pose = CameraPose {
        center: fwd.camera_center,
        base_from_camera: fwd.base_from_camera.to_rotation_matrix(),
    };
    let mut src = scene.source();
    std::fs::create_dir_all(dir.join("left")).unwrap();
    std::fs::create_dir_all(dir.join("right")).unwrap();
    for k in 0..n {
        if let Acquired::Pair { left, right, .. } = src.acquire(k, &pose).unwrap() {
            left.save(dir.join(format!("left/frame_{k:03}.png")))
                .unwrap();
            right
                .save(dir.join(format!("right/frame_{k:03}.png")))
                .unwrap();
        }
    }
    scene
}

fn sequence(dir: &Path) -> SequenceScenario {
    let (l, r) = (dir.join("left"), dir.join("right"));
    SequenceScenario::new(inputs(&l, &r, Path::new(RIG))).unwrap()
}

#[test]
fn offline_sequence_reference_matches_the_rendered_truth_and_survives_a_bad_frame() {
    // Truth: the demo path at t = kT seen from the camera centre at θ0 (the head held still
    // while "capturing"). Frame 5's right image is replaced by bytes that are not a PNG: it must
    // be reported as unreadable, counted as a lost frame (hold), and the run must go on.
    let dir = tmp("offline");
    let scene = write_sequence(&dir, 12);
    std::fs::write(dir.join("right/frame_005.png"), b"definitely not a png").unwrap();
    let seq = sequence(&dir);
    assert_eq!(seq.pairs, 12);
    let mut src = seq.source().unwrap();
    let mut loc = seq.localizer().unwrap();
    let run = run_tracking(
        seq.closed_loop(0).unwrap(),
        &mut src,
        &mut loc,
        &seq.options(),
        &mut SimulatedClock,
        None,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(run.trace.rows.len(), 12);
    assert_eq!(run.summary.unreadable.len(), 1);
    assert_eq!(run.summary.unreadable[0].0, 5);
    assert!(run.summary.unreadable[0].1.contains("frame_005.png"));
    let c = scene
        .chain
        .forward(&scene.resolved.theta0)
        .unwrap()
        .camera_center;
    for row in &run.trace.rows {
        if row.k == 5 {
            assert_eq!(row.extra[col("readable")], Some(0.0));
            assert_eq!(row.extra[col("ref_mode")], Some(1.0));
            continue;
        }
        let m = nalgebra::Vector3::new(
            row.extra[col("meas_x")].unwrap(),
            row.extra[col("meas_y")].unwrap(),
            row.extra[col("meas_z")].unwrap(),
        );
        let p = scene.path.point(row.t) - c;
        let err = m.angle(&p).to_degrees();
        assert!(err < 0.2, "k = {}: {err}°", row.k);
        assert!(row.a.iter().chain(row.a_d.iter()).all(|v| v.is_finite()));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn left_right_count_mismatch_names_both_folders() {
    // Expected (issue 6, bad input): a count mismatch is an error naming both folders and counts.
    let dir = tmp("mismatch");
    write_sequence(&dir, 3);
    std::fs::remove_file(dir.join("right/frame_002.png")).unwrap();
    let (l, r) = (dir.join("left"), dir.join("right"));
    let mut i = inputs(&l, &r, Path::new(RIG));
    i.controllers = vec![ControllerSpec::paper_pid()];
    let e = SequenceScenario::new(i).unwrap_err();
    assert!(matches!(
        e,
        TrackError::CountMismatch {
            n_left: 3,
            n_right: 2,
            ..
        }
    ));
    let msg = e.to_string();
    assert!(
        msg.contains("left") && msg.contains("right") && msg.contains('3') && msg.contains('2'),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_folder_and_empty_folder_are_errors_naming_the_folder() {
    // Expected (issue 6, bad input): a missing or empty folder is an error naming it.
    let dir = tmp("missing");
    let e = sightline_track::DirSource::new(&dir.join("nope"), &dir, None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("nope"), "{e}");
    let e = sightline_track::DirSource::new(&dir, &dir, None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no images"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn invalid_rig_file_is_named() {
    // A stereo file without the right camera (M2): the camera crate names the missing key, we
    // name the file.
    let dir = tmp("rig");
    let bad = dir.join("bad_rig.yml");
    std::fs::write(
        &bad,
        "%YAML:1.0\n---\nM1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n",
    )
    .unwrap();
    let text = std::fs::read_to_string(Path::new(FIX).join("occluded.toml"))
        .unwrap()
        .replace(
            "../../../../data/rig/opencv_samples_stereo.yml",
            "bad_rig.yml",
        );
    let e = TrackScene::from_toml(&text, &dir, &dir.join("scene.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad_rig.yml"), "{e}");
    let mut i = inputs(&dir, &dir, &bad);
    i.controllers = vec![];
    let e = SequenceScenario::new(i).unwrap_err().to_string();
    assert!(e.contains("bad_rig.yml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scene_file_errors_name_the_key() {
    // Expected: unknown keys and invalid values name the file and key; an out-of-bound DISMC
    // gain reports Theorem 1's interval 2/(T−2) < G < 0 (sightline-control).
    let text = std::fs::read_to_string(Path::new(FIX).join("occluded.toml")).unwrap();
    let p = Path::new(FIX).join("x.toml");
    let e = TrackScene::from_toml(&format!("{text}\n[extra]\nfoo = 1\n"), Path::new(FIX), &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.toml") && e.contains("extra"), "{e}");
    let e = TrackScene::from_toml(&text.replace("steps = 30", "steps = 0"), Path::new(FIX), &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("steps"), "{e}");
    let e = TrackScene::from_toml(
        &text.replace("0,120,60:20,255,255", "0,120:20,255,255"),
        Path::new(FIX),
        &p,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("vision.ranges"), "{e}");
    let e = TrackScene::from_toml(&text.replace("g = -0.5", "g = -3.0"), Path::new(FIX), &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("2/(T-2)"), "{e}");
}
