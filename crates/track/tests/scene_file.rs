//! Scene TOML validation (issue 6, "Scene files in TOML" and "Bad input"): every section of
//! the format rejects an unknown key naming it, and out-of-range values name their key.
//!
//! Expected values: the issue text ("unknown keys rejected with a message naming the key";
//! the scene keys documented in docs/tracking.md) applied to the committed demo scene.

use std::path::Path;

use sightline_track::TrackScene;

const DEMO: &str = include_str!("../../../data/scenes/demo.toml");

fn scenes_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/scenes"))
}

fn load(text: &str) -> Result<TrackScene, String> {
    TrackScene::from_toml(text, scenes_dir(), Path::new("edited.toml")).map_err(|e| e.to_string())
}

/// The demo text with `bogus_key = 1` inserted right after the line starting with `after`.
fn with_unknown_key_after(after: &str) -> String {
    let mut out = String::new();
    let mut done = false;
    for line in DEMO.lines() {
        out.push_str(line);
        out.push('\n');
        if !done && line.starts_with(after) {
            out.push_str("bogus_key = 1\n");
            done = true;
        }
    }
    assert!(done, "demo.toml has no line starting with {after:?}");
    out
}

#[test]
fn the_demo_scene_file_loads() {
    // Expected: the committed file is valid (it is what `sightline demo` embeds).
    let s = load(DEMO).unwrap();
    assert_eq!((s.spec.run.steps, s.spec.run.delay), (45, 0));
}

#[test]
fn every_section_rejects_an_unknown_key_naming_it_and_the_file() {
    // One line in each table of the format: top level, [[controller]], [vision], [lost],
    // [scene], [scene.target], [scene.background], [scene.lighting], [scene.sensor].
    for after in [
        "delay = 0",
        "g = -0.5",
        "min_area = 4",
        "max_frames = 5",
        "rig = ",
        "radius = 0.05",
        "cell_deg = 4.0",
        "ambient = 0.45",
        "noise_sigma = 2.0",
    ] {
        let err = load(&with_unknown_key_after(after)).unwrap_err();
        assert!(
            err.contains("edited.toml") && err.contains("bogus_key"),
            "after {after:?}: {err}"
        );
    }
}

#[test]
fn a_delay_longer_than_the_run_is_refused_naming_the_key() {
    // Expected: step k uses frame k − delay and frames are k = 0..=steps, so delay ≤ steps is
    // the longest delay that still delivers a measurement (at the final row).
    let err = load(&DEMO.replace("delay = 0", "delay = 46")).unwrap_err();
    assert!(
        err.contains("edited.toml") && err.contains("`delay` = 46") && err.contains("45"),
        "{err}"
    );
    assert_eq!(
        load(&DEMO.replace("delay = 0", "delay = 45"))
            .unwrap()
            .spec
            .run
            .delay,
        45
    );
}

#[test]
fn out_of_range_values_name_their_key() {
    // Expected: each invalid value is reported with its dotted key (docs/tracking.md).
    for (from, to, key) in [
        ("radius = 0.05", "radius = -0.05", "target.radius"),
        ("distance = 6.0", "distance = nan", "background.distance"),
        (
            "noise_sigma = 2.0",
            "noise_sigma = -2.0",
            "sensor.noise_sigma",
        ),
        ("sample_time = 0.22", "sample_time = 0.0", "sample_time"),
        ("steps = 45", "steps = 0", "steps"),
    ] {
        let err = load(&DEMO.replace(from, to)).unwrap_err();
        assert!(err.contains(key), "{to}: {err}");
    }
}

#[test]
fn a_backdrop_in_front_of_the_target_is_refused_naming_the_key() {
    // Expected: the demo path stays within 2.104 m of the base origin (+ r = 0.05 m → 2.154 m,
    // the value the check prints, from the simulator's `lissajous-2m` preset sampled at
    // k·T, k = 0..=45); the renderer draws the ball over the backdrop, which is exact only while
    // the ball lies inside the backdrop sphere, so distance 0.5 m is refused and 2.2 m loads.
    let err = load(&DEMO.replace("distance = 6.0", "distance = 0.5")).unwrap_err();
    assert!(
        err.contains("edited.toml") && err.contains("`background.distance` = 0.5"),
        "{err}"
    );
    assert!(err.contains("2.154 m"), "{err}");
    assert!(load(&DEMO.replace("distance = 6.0", "distance = 2.2")).is_ok());
}

#[test]
fn fuzz_track_scene_toml_empty_file_error_is_one_line() {
    // Finding of the `track_scene_toml` fuzz target (fuzz/regressions/track_scene_toml/
    // empty_file): the `toml` crate's report of an empty file is five lines (position, source
    // excerpt, caret, message). Expected: one line naming the file, the position and the
    // missing key.
    let e = load("").unwrap_err();
    assert!(!e.contains('\n'), "{e:?}");
    assert!(e.contains("edited.toml"), "{e:?}");
    assert!(
        e.contains("TOML parse error at line 1, column 1: missing field"),
        "{e:?}"
    );
}
