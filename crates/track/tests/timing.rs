//! Image latency and pose/image misalignment in scene files (`latency`, `misalignment`): the
//! keys' checks, the timed frames against the delay line, and the rendered closed loop against
//! the misalignment tolerance that `sightline_control::latency` computes.

use std::path::Path;

use sightline_sim::control::{Timing, analyse, misalignment_tolerance};
use sightline_track::{EXTRA_COLUMNS, SimulatedClock, TrackRun, TrackScene, run_tracking};

const DEMO: &str = include_str!("../../../data/scenes/demo.toml");

fn scenes_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/scenes"))
}

fn load(text: &str) -> Result<TrackScene, String> {
    TrackScene::from_toml(text, scenes_dir(), Path::new("edited.toml")).map_err(|e| e.to_string())
}

/// The demo scene with `delay = 0` replaced by `timing` (top-level keys), `steps`, DISMC only,
/// and the target `path`.
fn scene(timing: &str, steps: usize, path: &str) -> TrackScene {
    let mut text = DEMO
        .replace("delay = 0", timing)
        .replace("steps = 45", &format!("steps = {steps}"))
        .replace("path = { preset = \"default\" }", path);
    let pid = text.find("[[controller]]\nkind = \"pid\"").unwrap();
    let vision = text.find("[vision]").unwrap();
    text.replace_range(pid..vision, "");
    load(&text).unwrap()
}

fn run(scene: &TrackScene) -> TrackRun {
    let cl = scene.closed_loop(0).unwrap();
    let mut src = scene.source();
    let mut loc = scene.localizer().unwrap();
    run_tracking(
        cl,
        &mut src,
        &mut loc,
        &scene.options(),
        &mut SimulatedClock,
        None,
        &mut |_| {},
    )
    .unwrap()
}

/// Bad values name the key, the value and the file.
#[test]
fn bad_timing_keys_are_refused_naming_key_and_value() {
    for (timing, key, value) in [
        ("misalignment = nan", "misalignment", "NaN"),
        ("latency = 0.3\nmisalignment = -0.5", "misalignment", "-0.5"),
        ("misalignment = -0.1", "misalignment", "-0.1"),
        ("latency = 46.5", "latency", "46.5"),
        ("latency = -1.0", "latency", "-1"),
        ("delay = 1\nlatency = 0.5", "latency", "0.5"),
    ] {
        let e = load(&DEMO.replace("delay = 0", timing)).unwrap_err();
        assert!(
            e.contains("edited.toml") && e.contains(key) && e.contains(value),
            "{timing}: {e}"
        );
    }
    let ok = load(&DEMO.replace("delay = 0", "latency = 0.3\nmisalignment = -0.3")).unwrap();
    assert_eq!((ok.spec.run.latency, ok.spec.misalignment), (0.3, -0.3));
    assert!(ok.to_toml_string().contains("misalignment = -0.3"));
    assert!(
        !TrackScene::demo()
            .unwrap()
            .to_toml_string()
            .contains("misalignment")
    );
}

/// Expected (TrackOptions::latency docs): a whole latency of 2 samples takes the pair of frame
/// k − 2, rendered from θ_{k−2} and turned with it: the references the delay line gives with
/// `delay = 2` (to rounding: the pose comes from the chain instead of the loop's fast path).
#[test]
fn a_whole_latency_is_the_delay_line() {
    let path = "path = { preset = \"default\" }";
    let a = run(&scene("delay = 2", 20, path));
    let b = run(&scene("latency = 2.0", 20, path));
    let mode = EXTRA_COLUMNS.iter().position(|c| *c == "ref_mode").unwrap();
    assert_eq!(a.trace.rows.len(), b.trace.rows.len());
    for (ra, rb) in a.trace.rows.iter().zip(&b.trace.rows) {
        assert!((ra.a_d - rb.a_d).norm() < 1e-9, "k = {}", ra.k);
        assert_eq!(ra.extra[mode], rb.extra[mode], "k = {}", ra.k);
    }
    // No image exists before the run: the first two steps have no measurement either way.
    assert_eq!(b.trace.rows[1].extra[mode], Some(4.0));
    assert_eq!(b.trace.rows[2].extra[mode], Some(0.0));
}

/// Expected: `misalignment_tolerance` of the paper's DISMC (G = −0.5, T = 0.22 s) at τ = 0
/// allows a pose 0.0806 T older than the image (docs/latency.md). The rendered closed loop
/// (stereo images, segmentation, triangulation, a target at rest) with half that misalignment
/// settles on the target, with twice that it does not: the pointing error grows back past 3°
/// (or the run diverges).
#[test]
fn the_rendered_loop_follows_the_misalignment_tolerance() {
    let law = sightline_sim::ControllerSpec::paper_dismc().loop_law();
    let tol = misalignment_tolerance(&law, 0.22, 0.0)
        .unwrap()
        .older_samples();
    assert!((tol - 0.0806).abs() < 5e-5, "{tol}");
    let rho = |d: f64| {
        analyse(&law, Timing::misaligned(0.0, d), 0.22)
            .unwrap()
            .spectral_radius
    };
    let (inside, outside) = (0.5 * tol, 2.0 * tol);
    assert!(rho(inside) < 1.0 && rho(outside) > 1.0);
    let at_rest = "path = { fixed = [1.732, 0.25, 1.0] }";
    let steps = 100;
    let err = EXTRA_COLUMNS
        .iter()
        .position(|c| *c == "true_error_deg")
        .unwrap();
    let errors = |d: f64| -> (Vec<f64>, bool) {
        let r = run(&scene(&format!("misalignment = {d}"), steps, at_rest));
        let e = r.trace.rows.iter().filter_map(|x| x.extra[err]).collect();
        (e, r.summary.diverged)
    };
    let (e, div) = errors(inside);
    let tail = e[e.len() - 20..].iter().copied().fold(0.0, f64::max);
    assert!(
        !div && tail < 0.2,
        "δ = {inside} T: last errors up to {tail}° (from {}°)",
        e[0]
    );
    let (e, div) = errors(outside);
    let late = e[e.len() / 2..].iter().copied().fold(0.0, f64::max);
    assert!(
        div || late > 3.0,
        "δ = {outside} T (ρ = {}): {late}°",
        rho(outside)
    );
}
