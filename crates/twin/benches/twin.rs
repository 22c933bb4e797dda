//! Benchmarks of the twin's per-frame work (divan): what one served stereo pair costs.
//!
//! `cargo bench -p sightline-twin --bench twin`
//!
//! The demo scene (640×480, checker backdrop, shading, blur σ 0.6 px, noise σ 2) seen from
//! the paper's θ0 through the FLIR mount; JPEG through the `image` crate at the twin's default
//! quality 90; rayon's global pool (all cores), as the twin's own pool has.

use std::time::Duration;

use divan::{Bencher, black_box};
use image::RgbImage;
use sightline_head::Mount;
use sightline_kinematics::Chain;
use sightline_ptu::emu::Emulator;
use sightline_ptu::flir::{FlirEmu, FlirModel};
use sightline_twin::{Capture, DEFAULT_JPEG_QUALITY, TwinScene};

fn main() {
    divan::main();
}

/// The unit's angles at the paper's θ0 (pan 0, tilt 30° up).
const THETA0_UNIT: [f64; 2] = [0.0, std::f64::consts::FRAC_PI_6];

fn capture() -> Capture {
    let scene = TwinScene::demo().unwrap();
    Capture::new(
        &scene,
        &Chain::ptu(),
        &Mount::flir_ptu(),
        DEFAULT_JPEG_QUALITY,
    )
    .unwrap()
}

/// Everything one camera frame of the twin costs: pose → render both → encode both (in
/// parallel).
#[divan::bench(sample_count = 30)]
fn capture_pair(b: Bencher) {
    let mut cap = capture();
    let mut k = 0u64;
    b.bench_local(|| {
        k += 1;
        black_box(cap.capture(THETA0_UNIT, k as f64 * 0.1, k).unwrap())
    });
}

/// The rendering alone (both images).
#[divan::bench(sample_count = 30)]
fn render_pair(b: Bencher) {
    let mut cap = capture();
    let mut k = 0u64;
    b.bench_local(|| {
        k += 1;
        black_box(cap.render(THETA0_UNIT, k as f64 * 0.1, k).unwrap())
    });
}

fn rendered() -> (RgbImage, RgbImage) {
    let mut cap = capture();
    cap.capture(THETA0_UNIT, 0.0, 0).unwrap();
    let (l, r) = cap.images();
    (l.clone(), r.clone())
}

/// One 640×480 JPEG at quality 90.
#[divan::bench(sample_count = 30)]
fn encode_one(b: Bencher) {
    let (l, _) = rendered();
    b.bench_local(|| black_box(sightline_live::encode_jpeg(&l, DEFAULT_JPEG_QUALITY).unwrap()));
}

/// Both JPEGs, in parallel as the twin encodes them.
#[divan::bench(sample_count = 30)]
fn encode_pair_parallel(b: Bencher) {
    let (l, r) = rendered();
    b.bench_local(|| {
        black_box(rayon::join(
            || sightline_live::encode_jpeg(&l, DEFAULT_JPEG_QUALITY).unwrap(),
            || sightline_live::encode_jpeg(&r, DEFAULT_JPEG_QUALITY).unwrap(),
        ))
    });
}

/// What the camera thread asks of the emulated unit per frame (advance the clock by one
/// frame period of motion in velocity mode, read positions and speeds): the time it holds
/// the unit's lock, during which the PTU's server waits.
#[divan::bench]
fn sample_unit_pose(b: Bencher) {
    let mut emu = FlirEmu::new(FlirModel::d46());
    emu.receive(Duration::ZERO, b"cv ps500 ts-300 ");
    let mut t = Duration::ZERO;
    let mut sink = Vec::new();
    b.bench_local(|| {
        t += Duration::from_millis(100);
        emu.advance(t);
        let (p, v) = (emu.positions(), emu.speeds());
        // Sweep back and forth inside the limits (a command every 8 s of unit time).
        if p[0] > 2000.0 && v[0] > 0.0 {
            emu.receive(t, b"ps-500 ts300 ");
        } else if p[0] < -2000.0 && v[0] < 0.0 {
            emu.receive(t, b"ps500 ts-300 ");
        }
        sink.clear();
        emu.poll(t, &mut sink);
        black_box((p, v))
    });
}
