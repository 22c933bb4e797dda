//! Targets of the simulation side: the scenario TOML, its CSV readers and the one points CSV
//! reader of target paths (`sightline-sim`), the scene TOML (`sightline-scene`) and the track
//! scene file (`sightline-track`).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use sightline_scene::SceneSpec;
use sightline_sim::{Disturbance, DisturbanceSpec, Reference, ReferenceSpec, Scenario, TargetPath};

use crate::{check_error, check_one_line, text};

/// The folder the scenario and track-scene targets resolve relative paths against: the
/// repository's `data/scenes/` (so `../rig/opencv_samples_stereo.yml` is a real rig).
fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/scenes")
}

/// Scenario files ([`Scenario::from_toml_str`], relative paths against `data/scenes/`).
///
/// Properties: errors are one line; an accepted scenario has a finite positive sample time,
/// 1.. steps and at least one controller, and its spec written back
/// ([`Scenario::to_toml_string`]) loads again to the same spec.
pub fn scenario_toml(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let base = scenes_dir();
    let sc = match Scenario::from_toml_str(t, &base) {
        Ok(sc) => sc,
        // Not every message names the file yet (`scenario key …`): one line is checked.
        Err(e) => return check_one_line(&e),
    };
    let run = &sc.spec.run;
    assert!(run.sample_time.is_finite() && run.sample_time > 0.0);
    assert!(run.steps > 0 && !run.controller.is_empty());
    let written = sc.to_toml_string();
    let back = Scenario::from_toml_str(&written, &base)
        .unwrap_or_else(|e| panic!("written scenario does not load: {e}\n{written}"));
    assert_eq!(back.spec, sc.spec, "scenario round trip:\n{written}");
}

/// A scratch folder of this process for the CSV targets (the sim readers read files).
fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("sightline-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("scratch folder");
        d
    })
}

/// The CSV readers of `sightline-sim`: the first input byte picks the reader (0 reference
/// directions `k,ad_x,ad_y,ad_z`, 1 reference points `t,x,y,z`, 2 disturbance
/// `k,g_x,g_y,g_z`), the rest is the file, written to a scratch folder and loaded as a scenario
/// would.
///
/// Properties: errors are one line naming the file; accepted values are finite; directions
/// have unit length; point times increase strictly.
pub fn sim_csv(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let name = ["directions.csv", "points.csv", "disturbance.csv"][usize::from(mode % 3)];
    let path = scratch().join(name);
    if std::fs::write(&path, rest).is_err() {
        return;
    }
    let file = path.display().to_string();
    match mode % 3 {
        0 => match Reference::load(&ReferenceSpec::Directions(path.clone()), scratch()) {
            Ok(Reference::Directions(v)) => {
                for d in v {
                    assert!(d.iter().all(|x| x.is_finite()), "direction {d:?}");
                    assert!((d.norm() - 1.0).abs() < 1e-9, "direction {d:?} not unit");
                }
            }
            Ok(other) => panic!("directions CSV loaded as {other:?}"),
            Err(e) => check_error(&e, &file),
        },
        1 => match Reference::load(&ReferenceSpec::Points(path.clone()), scratch()) {
            Ok(Reference::Target(p)) => check_points(&p),
            Ok(other) => panic!("points CSV loaded as {other:?}"),
            Err(e) => check_error(&e, &file),
        },
        _ => match Disturbance::load(&DisturbanceSpec::Csv(path.clone()), scratch()) {
            Ok(Disturbance::Samples(v)) => {
                for g in v {
                    assert!(g.iter().all(|x| x.is_finite()), "gamma {g:?}");
                }
            }
            Ok(other) => panic!("disturbance CSV loaded as {other:?}"),
            Err(e) => check_error(&e, &file),
        },
    }
}

/// Scene files of the renderer ([`SceneSpec::from_toml`]).
///
/// Properties: errors are one line naming the file; an accepted spec written back as TOML
/// parses again to the same spec.
pub fn scene_toml(data: &[u8]) {
    const FILE: &str = "scene.toml";
    let Some(t) = text(data) else { return };
    let spec = match SceneSpec::from_toml(t, Path::new(FILE)) {
        Ok(s) => s,
        Err(e) => return check_error(&e, FILE),
    };
    let written = toml::to_string(&spec).expect("a scene spec serialises");
    let back = SceneSpec::from_toml(&written, Path::new(FILE))
        .unwrap_or_else(|e| panic!("written scene does not load: {e}\n{written}"));
    assert_eq!(back, spec, "scene round trip:\n{written}");
}

/// The points CSV of target paths ([`TargetPath::parse_csv`], the reader behind the
/// scenario's `reference.points` and the scene's `path = { csv = … }`).
///
/// Properties: errors are one line naming the file; see `check_points`.
pub fn points_csv(data: &[u8]) {
    const FILE: &str = "path.csv";
    let Some(t) = text(data) else { return };
    match TargetPath::parse_csv(t, FILE) {
        Ok(p) => check_points(&p),
        Err(e) => check_error(&e, FILE),
    }
}

/// An accepted points path: at least one sample, finite, times strictly increasing, and the
/// path gives finite points at, between and beyond them.
fn check_points(path: &TargetPath) {
    let TargetPath::Points(pts) = path else {
        panic!("a points CSV loaded as {path:?}");
    };
    assert!(!pts.is_empty());
    assert!(
        pts.windows(2).all(|w| w[1].0 > w[0].0),
        "times do not increase"
    );
    for &(t, p) in pts {
        assert!(
            t.is_finite() && p.iter().all(|x| x.is_finite()),
            "{t} {p:?}"
        );
    }
    let (t0, t1) = (pts[0].0, pts[pts.len() - 1].0);
    for t in [t0 - 1.0, t0, 0.5 * (t0 + t1), t1, t1 + 1.0] {
        let p = path.point(t);
        assert!(p.iter().all(|x| x.is_finite()), "point({t}) = {p:?}");
    }
}

/// Track scene files (`sightline_track::TrackScene::from_toml`, relative paths against
/// `data/scenes/`, where `../rig/` holds real rigs).
///
/// Properties: errors are one line naming the file; an accepted scene's spec, written back
/// ([`sightline_track::TrackScene::to_toml_string`]) and loaded again, is the same spec.
pub fn track_scene_toml(data: &[u8]) {
    const FILE: &str = "scene.toml";
    let Some(t) = text(data) else { return };
    let base = scenes_dir();
    let scene = match sightline_track::TrackScene::from_toml(t, &base, Path::new(FILE)) {
        Ok(s) => s,
        Err(e) => return check_one_line(&e),
    };
    let written = scene.to_toml_string();
    let back = sightline_track::TrackScene::from_toml(&written, &base, Path::new(FILE))
        .unwrap_or_else(|e| panic!("written scene does not load: {e}\n{written}"));
    assert_eq!(back.spec, scene.spec, "track scene round trip:\n{written}");
}
