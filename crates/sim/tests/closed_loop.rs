//! The closed loop on the PTU: identities over whole runs, plants, limits, modes, robustness.

use nalgebra::Vector3;
use sightline_kinematics::{Chain, PinvMethod, pseudo_inverse};
use sightline_sim::*;
use std::path::Path;

const PAPER_T: f64 = 0.22;

fn theta0() -> Vec<f64> {
    vec![std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3]
}

fn scenario(extra: &str, controllers: &str) -> Scenario {
    let s = format!(
        "sample_time = 0.22\nsteps = 45\ntheta0 = [1.5707963267948966, 1.0471975511965976]\n{extra}\n{controllers}"
    );
    Scenario::from_toml_str(&s, Path::new(".")).unwrap()
}

/// Control-analysis note: under the e-reading DISMC is
/// u_k = J⁺[−((1−G)/T) e_k + G Σ_{j<k} e_j + e_0/T + d̂_k/T] (d̂_k = A_{d,k} − A_{d,k−1}), and
/// z_k = −e_0 − T G Σ_{j<k} e_j (eq. 13). Reconstructed from the paper run's trace with J⁺ from
/// the kinematics crate, to 1e-12 (the paper scenario has no joint limits, so no saturation).
#[test]
fn paper_run_dismc_equals_pi_feedforward_bias() {
    let traces = Scenario::paper().run().unwrap();
    let tr = &traces[0];
    assert_eq!(tr.kind, sightline_sim::control::ControllerKind::Dismc);
    let chain = Chain::ptu();
    let g = -0.5;
    let e0 = tr.rows[0].e;
    let mut sum = Vector3::zeros();
    for (k, row) in tr.rows.iter().enumerate() {
        let Some(u) = &row.u else { break };
        let f = chain.forward(&row.theta).unwrap();
        let p = pseudo_inverse(&f.jacobian, PinvMethod::Auto);
        let d_hat = if k == 0 {
            Vector3::zeros()
        } else {
            row.a_d - tr.rows[k - 1].a_d
        };
        let v = -row.e * ((1.0 - g) / PAPER_T) + sum * g + e0 / PAPER_T + d_hat / PAPER_T;
        let expect = &p * v;
        for j in 0..2 {
            assert!(
                (u[j] - expect[j]).abs() < 1e-12,
                "k={k} j={j}: {} vs {}",
                u[j],
                expect[j]
            );
        }
        let z = row.z.unwrap();
        assert!((z - (-e0 - sum * (PAPER_T * g))).norm() < 1e-12, "k={k}");
        assert!((row.s.unwrap() - (row.e + z)).norm() < 1e-15);
        sum += row.e;
    }
}

/// Physical plant: θ_{k+1} = θ_k + T (u_k + J_k⁺ γ_k) with the paper's γ_k, A = f(θ) exactly.
/// The paper scenario has `position_limits = false` and `velocity_limits = false` (the paper's
/// PTU has no limits): nothing is clamped, and the tilt passes the preset's π/2 limit at k = 1
/// (γ's tangent part moves it at (J⁺γ_0)_2 = 2.675 rad/s from π/3: 0.22 s × 2.675 = 0.5885 rad).
#[test]
fn physical_plant_integrates_joints() {
    let sc = Scenario::paper();
    assert!(!sc.spec.run.position_limits && !sc.spec.run.velocity_limits);
    let traces = sc.run().unwrap();
    let chain = Chain::ptu();
    for tr in &traces {
        for w in tr.rows.windows(2) {
            let (r0, r1) = (&w[0], &w[1]);
            let f = chain.forward(&r0.theta).unwrap();
            let p = pseudo_inverse(&f.jacobian, PinvMethod::Auto);
            let kt = r0.k as f64 * PAPER_T;
            let gamma = Vector3::new(
                0.5,
                0.2 + 0.3 * (std::f64::consts::PI * kt).sin(),
                -3.0 + 0.2 * kt.cos(),
            );
            let pg = &p * gamma;
            let u = r0.u.as_ref().unwrap();
            for j in 0..2 {
                let expect = r0.theta[j] + PAPER_T * (u[j] + pg[j]);
                assert!((r1.theta[j] - expect).abs() < 1e-12);
            }
            let a = chain.forward(&r1.theta).unwrap().a;
            assert!((r1.a - a).norm() < 1e-15 && (r1.e - (r1.a - r1.a_d)).norm() < 1e-15);
        }
        assert!(
            tr.rows[1].theta[1] > std::f64::consts::FRAC_PI_2 + 0.06,
            "{}: tilt at k = 1 is {}",
            tr.label,
            tr.rows[1].theta[1]
        );
    }
}

/// Control-analysis note: with the literal reading x₂ = A, J⁺A = 0 and z_0 = −e_0, the first
/// step moves the wrong way, e_1 ≈ 1.5 e_0 for G = −0.5 (first order in a small e_0; constant
/// reference, no disturbance).
#[test]
fn literal_reading_first_step_moves_wrong_way() {
    let a0 = Chain::ptu().forward(&theta0()).unwrap().a;
    // A reference 0.5° away from A0, in the pan direction.
    let ad = (a0 + Vector3::new(0.0, 0.0087, 0.0)).normalize();
    let r = format!("[reference]\nconstant = [{}, {}, {}]", ad.x, ad.y, ad.z);
    let sc = scenario(
        &r,
        "[[controller]]\nkind = \"dismc\"\nreading = \"literal-output\"\n[[controller]]\nkind = \"dismc\"\nname = \"e-reading\"",
    );
    let traces = sc.run().unwrap();
    let lit = &traces[0];
    let ratio = lit.rows[1].e.norm() / lit.rows[0].e.norm();
    assert!(
        (ratio - 1.5).abs() < 0.01,
        "literal reading: e1/e0 = {ratio}"
    );
    // The e-reading moves towards the target: e_1 = (1 + G) e_0 = 0.5 e_0 (first order).
    let er = &traces[1];
    let ratio = er.rows[1].e.norm() / er.rows[0].e.norm();
    assert!((ratio - 0.5).abs() < 0.01, "e-reading: e1/e0 = {ratio}");
}

/// Paper-literal plant: x₂ integrates T J u + T γ and leaves the unit sphere (the trace's `a`
/// is x₂), while θ integrates T u only.
#[test]
fn paper_literal_plant_is_the_euler_model() {
    let traces = Scenario::paper()
        .with_plant(PlantKind::PaperLiteral)
        .run()
        .unwrap();
    let tr = &traces[0];
    assert_eq!(tr.plant, PlantKind::PaperLiteral);
    let chain = Chain::ptu();
    let r0 = &tr.rows[0];
    let r1 = &tr.rows[1];
    let u = r0.u.as_ref().unwrap();
    let j = chain.forward(&r0.theta).unwrap().jacobian;
    let ju = &j * nalgebra::DVector::from_column_slice(u);
    let gamma0 = Vector3::new(0.5, 0.2, -3.0 + 0.2);
    let expect = r0.a + Vector3::new(ju[0], ju[1], ju[2]) * PAPER_T + gamma0 * PAPER_T;
    assert!((r1.a - expect).norm() < 1e-12);
    assert!((r1.theta[0] - (r0.theta[0] + PAPER_T * u[0])).abs() < 1e-15);
    assert!(tr.rows.iter().any(|r| (r.a.norm() - 1.0).abs() > 0.1));
}

fn assert_all_finite(tr: &Trace) {
    for r in &tr.rows {
        let vals = r
            .theta
            .iter()
            .chain(r.a.iter())
            .chain(r.a_d.iter())
            .chain(r.e.iter())
            .chain(r.u.iter().flatten())
            .chain(r.s.iter().flat_map(|v| v.iter()))
            .chain(r.z.iter().flat_map(|v| v.iter()))
            .chain(std::iter::once(&r.angle_error_deg));
        for v in vals {
            assert!(v.is_finite(), "{} k={}: {v}", tr.label, r.k);
        }
    }
    let csv = tr.to_csv_string();
    let lower = csv.to_lowercase();
    assert!(
        !lower.contains("nan") && !lower.contains("inf"),
        "{}",
        tr.label
    );
}

/// No NaN at the singularity: start at the singular home tilt θ2 = 0 (A = e3, J rank 1) with a
/// reference on the other side of e3, for every controller; the damped pseudo-inverse keeps
/// every output finite.
#[test]
fn no_nan_at_the_singularity() {
    let s = r#"
sample_time = 0.22
steps = 30
theta0 = [0.3, 0.0]
disturbance = "paper"
[reference]
constant = [0.05, -0.02, 1.0]
[[controller]]
kind = "dismc"
[[controller]]
kind = "pid"
[[controller]]
kind = "smc"
[[controller]]
kind = "xu-abidi"
[[controller]]
kind = "dismc-tangent"
"#;
    let sc = Scenario::from_toml_str(s, Path::new(".")).unwrap();
    for plant in [PlantKind::Physical, PlantKind::PaperLiteral] {
        for tr in sc.clone().with_plant(plant).run().unwrap() {
            assert_all_finite(&tr);
            let m = metrics(&tr);
            let j = serde_json::to_string(&m).unwrap();
            assert!(!j.contains("NaN") && !j.contains("inf"), "{j}");
        }
    }
    // A reference exactly at e3 with θ exactly singular.
    let s = s.replace(
        "constant = [0.05, -0.02, 1.0]",
        "constant = [0.0, 0.0, 1.0]",
    );
    let sc = Scenario::from_toml_str(&s, Path::new(".")).unwrap();
    for tr in sc.run().unwrap() {
        assert_all_finite(&tr);
    }
}

/// Divergence is detected, the run stops, and no NaN/inf reaches the trace or the metrics.
/// (With position limits on every joint the physical PTU cannot diverge, so the limits are
/// lifted here.)
#[test]
fn divergence_is_detected_and_clean() {
    let chain = Chain::ptu()
        .with_limits(vec![sightline_kinematics::JointLimits::unlimited(); 2])
        .unwrap();
    let spec = ControllerSpec::Dismc(DismcSpec {
        g: -50.0,
        allow_unproven_gains: true,
        ..DismcSpec::default()
    });
    let ctrl = build_controller(&spec, PAPER_T).unwrap();
    let sc = Scenario::paper();
    let mut lp =
        ClosedLoop::new(chain, PlantKind::Physical, ctrl, sc.loop_options("dismc")).unwrap();
    let mut k = 0;
    while !lp.is_diverged() && k < 1000 {
        let ad = TargetPath::DEFAULT.point(k as f64 * PAPER_T).normalize();
        lp.step(ad, StepMode::Track).unwrap();
        k += 1;
    }
    assert!(lp.is_diverged(), "G = -50 should diverge");
    assert!(matches!(
        lp.step(Vector3::z(), StepMode::Track),
        Err(SimError::Diverged { .. })
    ));
    let tr = &lp.finish(Vector3::z());
    assert!(tr.rows.last().unwrap().u.is_some());
    assert!(tr.diverged && tr.rows.len() == k);
    assert_all_finite(tr);
    // The trace CSV says so too: `diverged` is 1 on the last row only.
    let csv = tr.to_csv_string();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "diverged").unwrap();
    let flags: Vec<String> = lines
        .map(|l| l.split(',').nth(col).unwrap().to_owned())
        .collect();
    assert_eq!(flags.len(), k);
    assert!(flags[..k - 1].iter().all(|f| f == "0"));
    assert_eq!(flags[k - 1], "1");
    let m = metrics(tr);
    assert!(m.diverged);
    let json = serde_json::to_string(&m).unwrap();
    assert!(json.contains("\"diverged\":true"), "{json}");
    assert!(
        !json.contains("NaN") && !json.contains("null,\"ise\""),
        "{json}"
    );
}

/// Joint position limits: a target below the horizon needs tilt > π/2 (the PTU's limit); θ
/// never leaves the limits, and once the command is clamped DISMC's integral stops growing.
#[test]
fn position_limits_clamp_and_freeze_integral() {
    let sc = scenario(
        "[reference]\nconstant = [0.9, 0.0, -0.436]",
        "[[controller]]\nkind = \"dismc\"",
    );
    let tr = &sc.run().unwrap()[0];
    let lim = Chain::ptu().limits().to_vec();
    for r in &tr.rows {
        for (v, l) in r.theta.iter().zip(&lim) {
            assert!(*v >= l.lower && *v <= l.upper);
        }
    }
    let last = tr.rows.last().unwrap();
    assert!((last.theta[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    // After the tilt reached its limit, z is frozen (anti-windup sees the position limit).
    let zs: Vec<Vector3<f64>> = tr.rows[30..45].iter().map(|r| r.z.unwrap()).collect();
    for w in zs.windows(2) {
        assert_eq!(w[0], w[1]);
    }
}

/// `position_limits = false`: the same below-horizon target as above is reached (tilt past π/2,
/// final pointing error < 0.5°), and the velocity limit still acts (every |u| ≤ the PTU's
/// 5 rad/s, `ptu::TILT_LIMITS`) unless `velocity_limits = false` too. A θ0 outside the preset's
/// limits is accepted only with position limits off.
#[test]
fn position_limits_can_be_switched_off() {
    let reference = "[reference]\nconstant = [0.9, 0.0, -0.436]";
    let sc = scenario(
        &format!("position_limits = false\n{reference}"),
        "[[controller]]\nkind = \"dismc\"\ng = -1.0",
    );
    let tr = &sc.run().unwrap()[0];
    let last = tr.rows.last().unwrap();
    // Target at tilt = acos(−0.436) ≈ 1.9318 rad (closed form: A_z = cos θ2).
    let want_tilt = (-0.436f64 / (0.9f64.hypot(0.436))).acos();
    assert!(
        (last.theta[1] - want_tilt).abs() < 0.01,
        "tilt {}",
        last.theta[1]
    );
    assert!(last.angle_error_deg < 0.5, "{}", last.angle_error_deg);
    let vmax = sightline_kinematics::ptu::TILT_LIMITS.max_velocity;
    let m = metrics(tr);
    assert!(m.max_abs_u <= vmax + 1e-12, "{}", m.max_abs_u);
    // With the paper's γ and this distant target the PID asks for more than 5 rad/s: held to
    // the limit with velocity_limits = true, not with false (both asserted).
    let run = |vel: bool| {
        let sc = scenario(
            &format!(
                "position_limits = false\nvelocity_limits = {vel}\ndisturbance = \"paper\"\n{reference}"
            ),
            "[[controller]]\nkind = \"pid\"",
        );
        metrics(&sc.run().unwrap()[0]).max_abs_u
    };
    let (limited, free) = (run(true), run(false));
    assert!(limited <= vmax + 1e-12, "{limited}");
    assert!(free > vmax, "{free}");
    // θ0 outside the tilt limit: rejected with limits on, accepted with them off.
    let base = "sample_time = 0.22\nsteps = 5\ntheta0 = [0.0, 2.0]\n[reference]\nconstant = [0.0, 0.0, 1.0]\n[[controller]]\nkind = \"dismc\"";
    assert!(Scenario::from_toml_str(base, Path::new(".")).is_err());
    let free = format!("position_limits = false\n{base}");
    assert!(Scenario::from_toml_str(&free, Path::new(".")).is_ok());
}

/// Seeded noise is deterministic; different seeds differ; delay d means the controller acts on
/// y_{k−d} (so the first d commands only see y_0).
#[test]
fn noise_and_delay() {
    let base = "disturbance = \"paper\"\n[reference]\npreset = \"default\"";
    let ctl = "[[controller]]\nkind = \"dismc\"";
    let a = scenario(&format!("{base}\n[noise]\nsigma = 0.01\nseed = 7"), ctl)
        .run()
        .unwrap();
    let b = scenario(&format!("{base}\n[noise]\nsigma = 0.01\nseed = 7"), ctl)
        .run()
        .unwrap();
    let c = scenario(&format!("{base}\n[noise]\nsigma = 0.01\nseed = 8"), ctl)
        .run()
        .unwrap();
    assert_eq!(a[0].rows, b[0].rows);
    assert_ne!(a[0].rows, c[0].rows);
    let clean = scenario(base, ctl).run().unwrap();
    assert_ne!(a[0].rows, clean[0].rows);

    let delayed = scenario(&format!("delay = 2\n{base}"), ctl).run().unwrap();
    // With delay, u_0 equals the undelayed u_0 (both see y_0); u_1 is computed from y_0 too.
    let (u0d, u0) = (
        delayed[0].rows[0].u.clone().unwrap(),
        clean[0].rows[0].u.clone().unwrap(),
    );
    assert_eq!(u0d, u0);
    assert_ne!(delayed[0].rows[1].u, clean[0].rows[1].u);
    // The loop with a step-by-step reference built from the same chain reproduces the scenario.
    let sc = Scenario::paper();
    let ctrl = build_controller(&ControllerSpec::paper_dismc(), PAPER_T).unwrap();
    let mut lp = ClosedLoop::new(
        sc.chain().clone(),
        PlantKind::Physical,
        ctrl,
        sc.loop_options("dismc"),
    )
    .unwrap();
    for k in 0..45 {
        let ad = sc
            .reference()
            .direction(k, PAPER_T, &lp.forward().camera_center)
            .unwrap();
        lp.step(ad, StepMode::Track).unwrap();
    }
    let ad = sc
        .reference()
        .direction(45, PAPER_T, &lp.forward().camera_center)
        .unwrap();
    let tr = lp.finish(ad);
    assert_eq!(tr.rows, sc.run().unwrap()[0].rows);
}

/// StepMode::Stop applies u = 0 with a frozen integral; Hold freezes z but still acts; extra
/// columns land in the CSV.
#[test]
fn step_modes_and_extra_columns() {
    let sc = Scenario::paper();
    let ctrl = build_controller(&ControllerSpec::paper_dismc(), PAPER_T).unwrap();
    let mut opts = sc.loop_options("vis");
    opts.disturbance = Disturbance::None;
    let mut lp = ClosedLoop::new(sc.chain().clone(), PlantKind::Physical, ctrl, opts).unwrap();
    lp.set_extra_columns(vec!["blob_px".into(), "depth_m".into()]);
    let ad = TargetPath::DEFAULT.point(0.0).normalize();
    let z0 = lp.step(ad, StepMode::Track).unwrap().z.unwrap();
    lp.set_row_extra(vec![Some(12.0), None]).unwrap();
    let theta_before = lp.theta().to_vec();
    let r = lp.step(ad, StepMode::Stop).unwrap();
    assert_eq!(r.u.as_deref(), Some(&[0.0, 0.0][..]));
    let z1 = r.z.unwrap();
    assert_ne!(z0, z1); // z_1 = z_0 − T G e_0 (the Track step integrated)
    assert_eq!(lp.theta(), theta_before.as_slice()); // no disturbance, u = 0: the head stays
    let r = lp.step(ad, StepMode::Hold).unwrap();
    assert_eq!(r.z.unwrap(), z1); // Stop froze it
    assert!(r.u.as_ref().unwrap().iter().any(|u| u.abs() > 0.0));
    let r = lp.step(ad, StepMode::Track).unwrap();
    assert_eq!(r.z.unwrap(), z1); // Hold froze it
    assert!(lp.set_row_extra(vec![Some(1.0)]).is_err());
    let tr = lp.finish(ad);
    let csv = tr.to_csv_string();
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .ends_with(",angle_error_deg,diverged,blob_px,depth_m")
    );
    assert!(lines.next().unwrap().ends_with(",0,12.0,"));
    assert_eq!(tr.rows.len(), 5);
    assert!(tr.rows[4].u.is_none());
    assert!(csv.lines().last().unwrap().contains(",,")); // empty u on the last row
}

/// Points reference: A_d = normalise(p − O_c(θ)); the PTU's camera centre is the origin.
#[test]
fn points_reference_and_presets() {
    // Every preset name resolves; `default` is lissajous-2m; an unknown name lists the known.
    for name in PRESET_NAMES {
        let p = TargetPath::from_name(name).unwrap();
        assert!(p.point(1.3).iter().all(|v| v.is_finite()));
    }
    assert_eq!(
        TargetPath::from_name("default").unwrap(),
        TargetPath::DEFAULT
    );
    let err = TargetPath::from_name("nope").unwrap_err().to_string();
    assert!(err.contains("nope") && err.contains("circle-2m"), "{err}");
    let sc = Scenario::paper();
    let tr = &sc.run().unwrap()[0];
    for r in &tr.rows {
        let p = TargetPath::DEFAULT.point(r.t);
        assert!((r.a_d - p.normalize()).norm() < 1e-15);
    }
    // The default path's documented envelope (path.rs): 1.9–2.12 m away, ≥ 55° from the tilt
    // singularity A = e3, speed ≤ 0.26 m/s (central finite differences, h = 1 ms, over 40 s).
    let h = 1e-3;
    for i in 0..=4000 {
        let t = i as f64 * 0.01;
        let p = TargetPath::DEFAULT.point(t);
        assert!((1.9..2.12).contains(&p.norm()), "{p}");
        assert!(p.normalize().z.acos().to_degrees() >= 55.0, "t={t}");
        let v = (TargetPath::DEFAULT.point(t + h) - TargetPath::DEFAULT.point(t - h)) / (2.0 * h);
        assert!(v.norm() <= 0.26, "t={t}: {}", v.norm());
    }
}

/// The velocity-limit option clamps every command.
#[test]
fn velocity_limits_clamp_commands() {
    let sc = scenario(
        "disturbance = \"paper\"\n[reference]\npreset = \"default\"",
        "[[controller]]\nkind = \"pid\"\nmax_velocity = 1.0",
    );
    let tr = &sc.run().unwrap()[0];
    let m = metrics(tr);
    assert!(m.max_abs_u <= 1.0 + 1e-15 && m.max_abs_u > 0.99);
}

/// The PTU fast path (closed-form A, J, J⁺ from `sightline_kinematics::ptu`) and the generic
/// path (GA rotors + closed-form damped J⁺) give the same run; `forward()` on the fast path is
/// the full kinematics at θ_k.
#[test]
fn ptu_fast_path_matches_generic_chain() {
    use sightline_kinematics::{CameraHome, RevoluteJoint};
    let ptu = Chain::ptu();
    let joints: Vec<RevoluteJoint> = (0..2)
        .map(|i| RevoluteJoint {
            name: ptu.joint_names()[i].clone(),
            axis: ptu.home_axes()[i],
            point: ptu.home_points()[i],
            limits: ptu.limits()[i],
        })
        .collect();
    // Same optical axis and centre, image x along e2: same A and J, different camera frame, so
    // the loop cannot take the PTU fast path.
    let generic = Chain::new(
        joints,
        CameraHome {
            optical_axis: Vector3::z(),
            image_x: Vector3::y(),
            center: Vector3::zeros(),
        },
    )
    .unwrap();
    let sc = Scenario::paper();
    let run = |chain: Chain| {
        let ctrl = build_controller(&ControllerSpec::paper_dismc(), PAPER_T).unwrap();
        let mut lp =
            ClosedLoop::new(chain, PlantKind::Physical, ctrl, sc.loop_options("dismc")).unwrap();
        for k in 0..45 {
            let ad = sc
                .reference()
                .direction(k, PAPER_T, &lp.camera_center())
                .unwrap();
            lp.step(ad, StepMode::Track).unwrap();
            let f = lp.forward().clone();
            let exact = lp.chain().forward(lp.theta()).unwrap();
            assert!((f.a - exact.a).norm() < 1e-15 && (f.jacobian - exact.jacobian).norm() < 1e-15);
            assert_eq!(f.base_from_camera, exact.base_from_camera);
        }
        let ad = sc
            .reference()
            .direction(45, PAPER_T, &lp.camera_center())
            .unwrap();
        lp.finish(ad)
    };
    let (a, b) = (run(Chain::ptu()), run(generic));
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        for j in 0..2 {
            assert!((ra.theta[j] - rb.theta[j]).abs() < 1e-12, "k={}", ra.k);
        }
        assert!((ra.e - rb.e).norm() < 1e-12);
    }
}

/// Control-analysis note: the paper's PID numbers (15, 0.5, 1) are stable in the paper's gain
/// placement and unstable in the textbook placement (Kd/T = 4.5 on the second difference). On the
/// undisturbed regulation problem the paper placement converges, the textbook one does not.
#[test]
fn pid_textbook_placement_is_unstable_with_paper_numbers() {
    let grid = SweepGrid::paper_default();
    let run = |placement: &str| {
        let mut spec = grid.scenario.spec.clone();
        spec.run.velocity_limits = false;
        spec.run.controller = vec![ControllerSpec::Pid(PidSpec {
            name: None,
            kp: 15.0,
            ki: 0.5,
            kd: 1.0,
            placement: if placement == "paper" {
                sightline_sim::control::PidPlacement::Paper
            } else {
                sightline_sim::control::PidPlacement::Textbook
            },
            bumpless: false,
            max_velocity: None,
        })];
        let sc = Scenario::from_spec(spec, Path::new(".")).unwrap();
        metrics(&sc.run().unwrap()[0])
    };
    let paper = run("paper");
    let textbook = run("textbook");
    assert!(paper.rms_last_third < 0.01, "{paper:?}");
    assert!(
        textbook.rms_last_third > 0.1 || textbook.diverged,
        "{textbook:?}"
    );
}

/// Sweep points: the nominal spectral radius is < 1 exactly inside the stability interval, which
/// equals Theorem 1's for T ≤ 4/3 and is narrower above (control-analysis + Jury); CSV columns.
#[test]
fn sweep_points_and_csv() {
    let mut grid = SweepGrid::paper_default();
    grid.g = SweepGrid::linspace(-4.0, 0.5, 46);
    grid.sample_times = vec![0.22, 1.5];
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let pts = sweep(&grid, &|_| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    });
    assert_eq!(pts.len(), 92);
    assert_eq!(calls.into_inner(), 92);
    for p in &pts {
        assert_eq!(p.spectral_radius < 1.0, p.inside_stability_bounds, "{p:?}");
        if p.sample_time < 4.0 / 3.0 {
            assert_eq!(p.inside_theorem1, p.inside_stability_bounds);
        }
        // At T = 0.22 the PTU follows the linear analysis exactly; at T = 1.5 the head turns up
        // to ≈ 0.3 rad per sample and the nonlinear loop can still settle for slightly
        // unstable linear gains (G = −2.2, ρ = 1.049, does: see docs/control.md).
        if p.converged && p.sample_time == 0.22 {
            assert!(p.inside_stability_bounds, "{p:?}");
        }
    }
    // At T = 1.5: G = −3 is inside Theorem 1 (−4 < G < 0) but unstable.
    let p = pts
        .iter()
        .find(|p| p.sample_time == 1.5 && (p.g + 3.0).abs() < 1e-9)
        .unwrap();
    assert!(p.inside_theorem1 && !p.inside_stability_bounds && !p.converged);
    // At T = 1.5: G = −2.2 is linearly unstable (ρ = 1.049 from the per-axis matrix) but the PTU
    // on the regulation problem still settles (the nonlinear note in docs/control.md).
    let p = pts
        .iter()
        .find(|p| p.sample_time == 1.5 && (p.g + 2.2).abs() < 1e-9)
        .unwrap();
    assert!(!p.inside_stability_bounds && p.converged, "{p:?}");
    assert!((p.spectral_radius - 1.049).abs() < 5e-4, "{p:?}");
    let mut csv = Vec::new();
    write_sweep_csv(&pts, &mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert!(text.starts_with("g,sample_time,inside_theorem1,spectral_radius,converged,"));
    assert_eq!(text.lines().count(), 93);
    // Every number cell parses back to the point's value exactly (shortest round-trip form).
    for (line, p) in text.lines().skip(1).zip(&pts) {
        let c: Vec<&str> = line.split(',').collect();
        assert_eq!(c[0].parse::<f64>().unwrap(), p.g);
        assert_eq!(c[1].parse::<f64>().unwrap(), p.sample_time);
        assert_eq!(c[3].parse::<f64>().unwrap(), p.spectral_radius);
        assert_eq!(c[8].parse::<f64>().unwrap(), p.max_error);
    }
    // An extreme T is written with an exponent, not as hundreds of digits.
    let mut extreme = pts[0].clone();
    extreme.sample_time = 1e300;
    let mut csv = Vec::new();
    write_sweep_csv(&[extreme], &mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert!(text.lines().nth(1).unwrap().contains(",1e300,"), "{text}");
}

/// Radial windup of the paper's DISMC over long runs (the control-analysis note: the e-reading
/// integral also sums the radial part of e, which no joint velocity can remove). Paper γ,
/// constant reference 5.8° from A0, 20 000 samples (73 min at T = 0.22 s). Without joint limits
/// the paper's ‖z‖ keeps growing (0.65 at k = 1000, 0.98 at k = 10 000) until the loop diverges
/// (k ≈ 13 000); with the PTU preset's limits it cannot diverge but ends ≈ 17° off. The
/// tangent-projected variant keeps ‖z‖ ≤ 0.65 and keeps tracking. The values are this
/// simulation's (quoted in docs/control.md); the qualitative claim is the note's.
#[test]
fn long_run_radial_windup_paper_dismc_vs_tangent() {
    let run = |kind: &str, limits: bool| {
        let s = format!(
            "sample_time = 0.22\nsteps = 20000\ntheta0 = [1.5707963267948966, 1.0471975511965976]\ndisturbance = \"paper\"\nposition_limits = {limits}\nvelocity_limits = {limits}\n[reference]\nconstant = [0.8679, 0.1, 0.4865]\n[[controller]]\nkind = \"{kind}\"\n"
        );
        let sc = Scenario::from_toml_str(&s, Path::new(".")).unwrap();
        sc.run().unwrap().remove(0)
    };
    let paper = run("dismc", false);
    assert!(
        paper.diverged,
        "the paper's DISMC should wind up and diverge"
    );
    assert!(
        (12_000..14_000).contains(&paper.rows.len()),
        "{}",
        paper.rows.len()
    );
    assert_all_finite(&paper);
    let z = |tr: &Trace, k: usize| tr.rows[k].z.unwrap().norm();
    assert!((z(&paper, 1000) - 0.65).abs() < 0.01, "{}", z(&paper, 1000));
    assert!(
        (z(&paper, 10_000) - 0.98).abs() < 0.01,
        "{}",
        z(&paper, 10_000)
    );
    let limited = run("dismc", true);
    assert!(!limited.diverged && limited.rows.len() == 20_001);
    let end = limited.rows.last().unwrap().angle_error_deg;
    assert!((15.0..19.0).contains(&end), "{end}");
    let tangent = run("dismc-tangent", false);
    assert!(!tangent.diverged && tangent.rows.len() == 20_001);
    let zmax = tangent
        .rows
        .iter()
        .filter_map(|r| r.z)
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    assert!(zmax < 0.66, "tangent ‖z‖ max {zmax}");
    let worst_late = tangent.rows[1000..]
        .iter()
        .map(|r| r.angle_error_deg)
        .fold(0.0, f64::max);
    // γ leaves a residual of a few degrees (1.6–3.9° here), as in the 45-sample run.
    assert!(worst_late < 4.0, "tangent pointing error {worst_late}°");
}

/// A controller that records what the loop hands it (for the measurement semantics), then acts
/// as the paper's DISMC.
/// (e, y, A_d, J column-major) as handed to the controller at one step.
type Seen = (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vec<f64>);

struct Recorder {
    inner: Box<dyn sightline_control::Controller>,
    seen: std::sync::Arc<std::sync::Mutex<Vec<Seen>>>,
}

impl sightline_control::Controller for Recorder {
    fn kind(&self) -> sightline_control::ControllerKind {
        self.inner.kind()
    }
    fn step(
        &mut self,
        input: &sightline_control::StepInput<'_>,
        u: &mut [f64],
    ) -> Result<(), sightline_control::ControlError> {
        self.seen.lock().unwrap().push((
            input.e,
            input.y,
            input.a_d,
            input.jacobian.iter().copied().collect(),
        ));
        self.inner.step(input, u)
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn diagnostics(&self) -> sightline_control::Diagnostics {
        self.inner.diagnostics()
    }
}

/// Integer delay semantics (LoopOptions::delay docs): at step k the controller gets
/// y_{max(0, k−d)} — bit for bit the trace's true output at that sample — the current reference
/// A_{d,k}, e = y_{k−d} − A_{d,k}, and the current Jacobian J(θ_k) (closed form of the paper's
/// Section 4, J = [∂A/∂θ1, ∂A/∂θ2] with A = (s1 s2, −c1 s2, c2)).
#[test]
fn delay_means_the_controller_sees_y_k_minus_d() {
    let sc = Scenario::paper();
    for d in [0usize, 1, 3] {
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let ctrl = Recorder {
            inner: build_controller(&ControllerSpec::paper_dismc(), PAPER_T).unwrap(),
            seen: seen.clone(),
        };
        let mut opts = sc.loop_options("dismc");
        opts.delay = d;
        let mut lp = ClosedLoop::new(
            sc.chain().clone(),
            PlantKind::Physical,
            Box::new(ctrl),
            opts,
        )
        .unwrap();
        for k in 0..20 {
            let ad = sc
                .reference()
                .direction(k, PAPER_T, &lp.forward().camera_center)
                .unwrap();
            lp.step(ad, StepMode::Track).unwrap();
        }
        let tr = lp.finish(Vector3::new(0.0, 0.0, 1.0));
        let seen = seen.lock().unwrap();
        assert_eq!(seen.len(), 20);
        for (k, (e, y, ad, jac)) in seen.iter().enumerate() {
            let row = &tr.rows[k];
            assert_eq!(*y, tr.rows[k.saturating_sub(d)].a, "d={d} k={k}");
            assert_eq!(*ad, row.a_d, "d={d} k={k}");
            assert_eq!(*e, y - row.a_d, "d={d} k={k}");
            let (s1, c1) = row.theta[0].sin_cos();
            let (s2, c2) = row.theta[1].sin_cos();
            let j = [s2 * c1, s1 * s2, 0.0, s1 * c2, -c1 * c2, -s2];
            for (a, b) in jac.iter().zip(j) {
                assert!((a - b).abs() < 1e-15, "d={d} k={k}: J {a} vs {b}");
            }
        }
        if d > 0 {
            // The trace's e is the true error, not what the controller saw.
            assert_ne!(tr.rows[d + 1].e, seen[d + 1].0);
        }
    }
}

/// Measurement noise statistics: with the plant held still (StepMode::Stop, u = 0, no
/// disturbance) the controller's y − A(θ0) over 4000 samples has per-component mean ≈ 0 and
/// standard deviation ≈ σ = 1e-3 (Gaussian, Box–Muller). Bounds: the standard error of the mean
/// is σ/√4000 ≈ 1.6e-5 (bound 5 SE); of the std ≈ σ/√8000 ≈ 1.1 % (bound 6 %). The physical
/// plant renormalises the noisy y, which changes the tangent components by O(σ²) only; along A
/// itself the remaining noise is O(σ²), so only the two tangent axes are checked.
#[test]
fn noise_has_the_stated_sigma() {
    let sc = Scenario::paper();
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let ctrl = Recorder {
        inner: build_controller(&ControllerSpec::paper_dismc(), PAPER_T).unwrap(),
        seen: seen.clone(),
    };
    let mut opts = sc.loop_options("dismc");
    opts.disturbance = Disturbance::None;
    opts.noise = Some(NoiseOptions {
        sigma: 1e-3,
        seed: 42,
    });
    opts.record = false;
    let mut lp = ClosedLoop::new(
        sc.chain().clone(),
        PlantKind::Physical,
        Box::new(ctrl),
        opts,
    )
    .unwrap();
    let a0 = lp.output();
    let n = 4000;
    for _ in 0..n {
        lp.step(Vector3::new(0.8, 0.1, 0.59).normalize(), StepMode::Stop)
            .unwrap();
    }
    assert_eq!(lp.output(), a0, "the plant must not move under Stop");
    let seen = seen.lock().unwrap();
    // Tangent basis at A0 = (0.866, 0, 0.5): h = e2 and v = (0.5, 0, −0.866).
    let h = Vector3::y();
    let v = Vector3::new(0.5, 0.0, -(3f64.sqrt()) / 2.0);
    for axis in [h, v] {
        let xs: Vec<f64> = seen.iter().map(|s| (s.1 - a0).dot(&axis)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        assert!(mean.abs() < 5.0 * 1e-3 / (n as f64).sqrt(), "mean {mean}");
        assert!((sd / 1e-3 - 1.0).abs() < 0.06, "sd {sd}");
    }
}
