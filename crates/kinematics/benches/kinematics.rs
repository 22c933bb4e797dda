//! Kinematics benchmarks (divan). Run: `cargo bench -p sightline-kinematics --bench kinematics`.
//!
//! - `ptu_step`: the paper's PTU, A + J_A + J⁺ + σ_min with the fixed-size fast path
//!   (`ptu::evaluate`, no allocation). Target ≤ 40 ns. numpy reference:
//!   `scripts/ptu_step_numpy.py`.
//! - `ptu_chain_step`: the same through the generic `Chain::forward_into` + `pseudo_inverse`.
//! - `panda_forward_into`: the Panda's 7 joints (`panda_link0` → `panda_link8`): A, J_A, O_c,
//!   ∂O_c/∂θ, camera rotor with `forward_into` (no allocation). Target ≤ 250 ns.
//! - `panda_k_crate`: the `k` crate 0.32 on the same chain: set joints, end transform and its
//!   Jacobian, then J_A columns `ω_i × A` (what `panda_forward_into` delivers).

use divan::black_box;
use nalgebra::Vector3;
use sightline_kinematics::{Chain, Forward, PinvMethod, pseudo_inverse, ptu};

const PANDA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/panda.urdf");
const PANDA_THETA: [f64; 7] = [0.3, -0.4, 0.2, -1.8, 0.1, 1.5, 0.7];

fn main() {
    divan::main();
}

#[divan::bench]
fn ptu_step(b: divan::Bencher) {
    b.with_inputs(|| (1.2f64, 0.7f64))
        .bench_local_refs(|(t1, t2)| ptu::evaluate(black_box(*t1), black_box(*t2)));
}

#[divan::bench]
fn ptu_chain_step(b: divan::Bencher) {
    let chain = Chain::ptu();
    let mut out = Forward::zeros(2);
    let theta = [1.2, 0.7];
    b.bench_local(|| {
        chain.forward_into(black_box(&theta), &mut out).unwrap();
        pseudo_inverse(&out.jacobian, PinvMethod::Auto)
    });
}

#[divan::bench]
fn panda_forward_into(b: divan::Bencher) {
    let chain = Chain::from_urdf_file(PANDA.as_ref(), "panda_link0", "panda_link8", Vector3::z())
        .expect("panda.urdf loads");
    let mut out = Forward::zeros(chain.dof());
    b.bench_local(|| {
        chain
            .forward_into(black_box(&PANDA_THETA), &mut out)
            .unwrap();
        black_box(&out.jacobian);
    });
}

#[divan::bench]
fn panda_k_crate(b: divan::Bencher) {
    let robot = k::Chain::<f64>::from_urdf_file(PANDA).expect("k loads panda.urdf");
    let end = robot.find_link("panda_link8").expect("panda_link8").clone();
    let arm = k::SerialChain::from_end(&end);
    b.bench_local(|| {
        arm.set_joint_positions_unchecked(black_box(&PANDA_THETA));
        let t = arm.end_transform();
        let a = t.rotation * k::nalgebra::Vector3::z();
        let j6 = k::jacobian(&arm);
        let mut ja = [[0.0f64; 3]; 7];
        for (i, col) in ja.iter_mut().enumerate() {
            let w = k::nalgebra::Vector3::new(j6[(3, i)], j6[(4, i)], j6[(5, i)]);
            let c = w.cross(&a);
            *col = [c.x, c.y, c.z];
        }
        black_box(ja)
    });
}
