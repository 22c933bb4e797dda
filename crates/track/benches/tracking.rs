//! Per-step cost of the vision-in-the-loop pipeline on 2 × 640×480 images, with rendering timed
//! separately. Run: `cargo bench -p sightline-track --bench tracking`.

use divan::Bencher;
use image::RgbImage;
use sightline_scene::CameraPose;
use sightline_sim::StepMode;
use sightline_track::{Acquired, FrameSource, LostPolicy, ReferenceTracker, TrackScene};

fn main() {
    divan::main();
}

fn demo() -> (TrackScene, CameraPose) {
    let scene = TrackScene::demo().unwrap();
    let fwd = scene.chain.forward(&scene.resolved.theta0).unwrap();
    let pose = CameraPose {
        center: fwd.camera_center,
        base_from_camera: fwd.base_from_camera.to_rotation_matrix(),
    };
    (scene, pose)
}

fn pair(scene: &TrackScene, pose: &CameraPose) -> (RgbImage, RgbImage) {
    let mut src = scene.source();
    match src.acquire(0, pose).unwrap() {
        Acquired::Pair { left, right, .. } => (left.clone(), right.clone()),
        Acquired::Unreadable(m) => panic!("{m}"),
    }
}

/// One whole step excluding rendering: segment both images, triangulate, rotate V_s to the
/// base frame, reference policy, then the closed loop's step (FK + J⁺ + DISMC + plant).
#[divan::bench]
fn step_excluding_render(b: Bencher) {
    let (scene, pose) = demo();
    let (l, r) = pair(&scene, &pose);
    let mut loc = scene.localizer().unwrap();
    let mut cl = scene.closed_loop(0).unwrap();
    let mut refs = ReferenceTracker::new(LostPolicy::Hold, 0);
    b.bench_local(|| {
        let m = loc.measure(&l, &r);
        let rot = cl.forward().base_from_camera.to_rotation_matrix();
        let meas = m.direction_camera.map(|d| rot * d);
        let d = refs.update(meas, cl.forward().a);
        cl.step(d.a_d, StepMode::Track).unwrap().k
    });
}

/// Both segmentations alone (HSV LUT threshold + components + ball selection, 2 images).
#[divan::bench]
fn segment_and_triangulate(b: Bencher) {
    let (scene, pose) = demo();
    let (l, r) = pair(&scene, &pose);
    let mut loc = scene.localizer().unwrap();
    b.bench_local(|| loc.measure(&l, &r).direction_camera);
}

/// Rendering one stereo pair of the demo scene (shading, blur σ = 0.6 px, noise σ = 2).
#[divan::bench]
fn render_pair_demo(b: Bencher) {
    let (scene, pose) = demo();
    let mut src = scene.source();
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        matches!(src.acquire(k, &pose).unwrap(), Acquired::Pair { .. })
    });
}

/// Rendering one stereo pair without sensor effects (shading only).
#[divan::bench]
fn render_pair_shading_only(b: Bencher) {
    let (scene, pose) = demo();
    let mut src = scene.source();
    src.renderer.sensor.noise_sigma = 0.0;
    src.renderer.sensor.blur_sigma_px = 0.0;
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        matches!(src.acquire(k, &pose).unwrap(), Acquired::Pair { .. })
    });
}

/// The localiser on the demo scene's 640×480 pair (2 images: segment, select, triangulate),
/// whole frames: the figure beside the locked one (issue 11: ≤ 150 µs per pair when locked).
#[divan::bench]
fn localizer_pair_640x480_full_frame(b: Bencher) {
    let (scene, pose) = demo();
    let (l, r) = pair(&scene, &pose);
    let mut loc = scene.localizer().unwrap();
    b.bench_local(|| loc.measure(divan::black_box(&l), &r).direction_camera);
}

/// The same, locked: after one measurement each image is segmented in the default
/// [`sightline_track::SearchWindow`] around its last blob (the ball found there every time).
#[divan::bench]
fn localizer_pair_640x480_locked(b: Bencher) {
    let (scene, pose) = demo();
    let (l, r) = pair(&scene, &pose);
    let mut loc = scene
        .localizer()
        .unwrap()
        .with_window(Some(sightline_track::SearchWindow::default()));
    loc.measure(&l, &r);
    b.bench_local(|| loc.measure(divan::black_box(&l), &r).direction_camera);
}
