//! Acceptance tests of the vision-in-the-loop system (issue 6), on rendered scenes whose truth
//! is known exactly: the true target position comes from the scene's path, the true direction
//! is `normalize(p − O_c(θ_k))` with the camera centre from forward kinematics.

use std::path::Path;
use std::sync::OnceLock;

use sightline_track::{
    EXTRA_COLUMNS, LostPolicy, SimulatedClock, TrackRun, TrackScene, run_tracking,
};

const FIX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");

fn col(name: &str) -> usize {
    EXTRA_COLUMNS.iter().position(|c| *c == name).unwrap()
}

fn run(scene: &TrackScene, controller: usize) -> TrackRun {
    let cl = scene.closed_loop(controller).unwrap();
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

/// The default demo scene with DISMC (controller 0), run once for all tests of this file.
fn demo_dismc() -> &'static TrackRun {
    static RUN: OnceLock<TrackRun> = OnceLock::new();
    RUN.get_or_init(|| {
        let scene = TrackScene::demo().unwrap();
        assert_eq!(scene.spec.run.controller[0].kind().as_str(), "dismc");
        run(&scene, 0)
    })
}

fn assert_finite(run: &TrackRun) {
    for r in &run.trace.rows {
        let mut vals: Vec<f64> = r.theta.clone();
        vals.extend(r.a.iter().chain(r.a_d.iter()).chain(r.e.iter()));
        vals.extend(r.u.iter().flatten());
        vals.push(r.angle_error_deg);
        vals.extend(r.extra.iter().flatten());
        assert!(
            vals.iter().all(|v| v.is_finite()),
            "non-finite value at k = {}",
            r.k
        );
    }
    let csv = run.trace.to_csv_string();
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
}

#[test]
fn default_scene_measured_reference_is_within_0_2_deg_median_0_5_deg_worst() {
    // Truth: the scene's path point at t = kT seen from the right camera centre (FK).
    // Acceptance (issue 6): median ≤ 0.2°, worst ≤ 0.5°, target visible in every frame.
    let r = demo_dismc();
    let mut errs: Vec<f64> = r
        .trace
        .rows
        .iter()
        .map(|row| row.extra[col("loc_error_deg")].expect("target measured in every frame"))
        .collect();
    assert_eq!(errs.len(), 46);
    errs.sort_by(f64::total_cmp);
    let median = errs[errs.len() / 2];
    let worst = *errs.last().unwrap();
    assert!(median < 0.2, "median {median}°");
    assert!(worst < 0.5, "worst {worst}°");
    assert_eq!(r.summary.lost_samples, 0);
    assert_finite(r);
}

#[test]
fn default_scene_dismc_pointing_error_after_5_s_is_below_2_deg() {
    // The true pointing error acos(A(θ_k)·a_true) for every k with kT ≥ 5 s (issue 6).
    let r = demo_dismc();
    let late: Vec<f64> = r
        .trace
        .rows
        .iter()
        .filter(|row| row.t >= 5.0 - 1e-9)
        .map(|row| row.extra[col("true_error_deg")].unwrap())
        .collect();
    assert!(late.len() >= 20);
    let worst = late.iter().copied().fold(0.0, f64::max);
    assert!(worst < 2.0, "worst pointing error after 5 s: {worst}°");
    // and it really moved: the initial error is the preset's 7.1° (sim's path docs)
    let e0 = r.trace.rows[0].extra[col("true_error_deg")].unwrap();
    assert!((e0 - 7.1).abs() < 0.1, "{e0}");
}

#[test]
fn trace_has_the_standard_columns_then_the_extra_ones() {
    let r = demo_dismc();
    let h = r.trace.csv_header();
    assert_eq!(
        h[..15].join(","),
        "k,t,theta_1,theta_2,a_x,a_y,a_z,ad_x,ad_y,ad_z,e_x,e_y,e_z,u_1,u_2"
    );
    let tail: Vec<&str> = h[h.len() - EXTRA_COLUMNS.len()..]
        .iter()
        .map(String::as_str)
        .collect();
    assert_eq!(tail, EXTRA_COLUMNS);
    assert_eq!(r.trace.rows.len(), 46);
    assert!(r.trace.rows.last().unwrap().u.is_none());
    // the last row carries its extra cells too
    assert!(r.trace.rows[45].extra[col("loc_error_deg")].is_some());
}

fn occluded(policy: LostPolicy) -> TrackRun {
    let mut scene = TrackScene::from_file(&Path::new(FIX).join("occluded.toml")).unwrap();
    scene.spec.lost = policy;
    run(&scene, 0)
}

#[test]
fn occluded_five_frames_predict_policy_no_nan_and_resumes_within_3_frames() {
    // Frames 10..=14 hidden (fixture). Expected: modes 2 (predict) for k = 10..=14 with
    // lost_frames 1..=5, back to 0 (track) within 3 frames of k = 15, no NaN anywhere, and the
    // pointing error recovers below 2° by k = 18.
    let r = occluded(LostPolicy::Predict { max_frames: 5 });
    assert_finite(&r);
    let mode = |k: usize| r.trace.rows[k].extra[col("ref_mode")].unwrap();
    let lost = |k: usize| r.trace.rows[k].extra[col("lost_frames")].unwrap();
    for k in 0..10 {
        assert_eq!(mode(k), 0.0, "k = {k}");
    }
    for (i, k) in (10..=14).enumerate() {
        assert_eq!(mode(k), 2.0, "k = {k}");
        assert_eq!(lost(k), (i + 1) as f64);
        assert_eq!(r.trace.rows[k].extra[col("visible")], Some(0.0));
        assert_eq!(r.trace.rows[k].extra[col("found_right")], Some(0.0));
    }
    let back = (15..=17).find(|&k| mode(k) == 0.0);
    assert!(back.is_some(), "not tracking again within 3 frames");
    let e18 = r.trace.rows[18].extra[col("true_error_deg")].unwrap();
    assert!(e18 < 2.0, "{e18}");
    assert_eq!(r.summary.lost_samples, 5);
}

#[test]
fn occluded_hold_and_stop_policies_are_visible_in_the_trace() {
    // Hold: ref_mode 1 and A_d frozen at the frame-9 measurement. Stop: ref_mode 3 and u = 0.
    let h = occluded(LostPolicy::Hold);
    assert_finite(&h);
    let ad9 = h.trace.rows[9].a_d;
    for k in 10..=14 {
        assert_eq!(h.trace.rows[k].extra[col("ref_mode")], Some(1.0));
        assert!((h.trace.rows[k].a_d - ad9).norm() < 1e-15);
    }
    assert_eq!(h.trace.rows[15].extra[col("ref_mode")], Some(0.0));
    let s = occluded(LostPolicy::Stop);
    assert_finite(&s);
    for k in 10..=14 {
        assert_eq!(s.trace.rows[k].extra[col("ref_mode")], Some(3.0));
        assert_eq!(s.trace.rows[k].u.as_deref(), Some(&[0.0, 0.0][..]));
    }
    assert_eq!(s.trace.rows[15].extra[col("ref_mode")], Some(0.0));
}

#[test]
fn joint_limits_are_never_exceeded_when_the_target_goes_past_them() {
    // The target drops 40° below the horizon; the PTU tilt is limited to [−π/2, π/2]
    // (sightline_kinematics::ptu::TILT_LIMITS) and the controller is capped at 0.3 rad/s.
    let scene = TrackScene::from_file(&Path::new(FIX).join("limits.toml")).unwrap();
    let limits = scene.chain.limits().to_vec();
    let r = run(&scene, 0);
    assert_finite(&r);
    let mut saturated_tilt = false;
    for row in &r.trace.rows {
        for (j, th) in row.theta.iter().enumerate() {
            assert!(
                *th >= limits[j].lower && *th <= limits[j].upper,
                "k = {} joint {j}: {th}",
                row.k
            );
        }
        if let Some(u) = &row.u {
            for v in u {
                assert!(v.abs() <= 0.3 + 1e-12, "k = {}: u = {v}", row.k);
            }
        }
        saturated_tilt |= (row.theta[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-9;
    }
    // the scene really drives into the limit
    assert!(saturated_tilt, "tilt never reached its limit");
}

#[test]
fn commands_stay_bounded_through_the_tilt_singularity() {
    // The target passes through the zenith (A = e3, θ2 = 0, where J_A loses rank). Bounded:
    // every |u| within the PTU's 5 rad/s velocity limit (sightline_kinematics::ptu), no NaN.
    let scene = TrackScene::from_file(&Path::new(FIX).join("singularity.toml")).unwrap();
    let r = run(&scene, 0);
    assert_finite(&r);
    let vmax = scene.chain.limits()[0].max_velocity;
    let mut min_tilt = f64::INFINITY;
    for row in &r.trace.rows {
        for v in row.u.iter().flatten() {
            assert!(v.abs() <= vmax + 1e-12, "k = {}: u = {v}", row.k);
        }
        min_tilt = min_tilt.min(row.theta[1].abs());
    }
    // it really went near the singularity
    assert!(min_tilt < 0.1, "closest tilt {min_tilt}");
    // and kept tracking through it: the target never left the view, final error < 1°
    assert_eq!(r.summary.lost_samples, 0);
    let last = r.trace.rows.last().unwrap().extra[col("true_error_deg")].unwrap();
    assert!(last < 1.0, "{last}");
}

#[test]
fn photo_backdrop_scene_tracks_the_ball_through_its_occlusion() {
    // data/scenes/photo_backdrop.toml: a magenta ball over OpenCV's baboon photo (which has 4
    // pixels in the magenta range), hidden in frames 20..=24. Expected: 5 lost samples, the
    // measured direction within the 0.2° median / 0.5° worst of the truth.
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/scenes/photo_backdrop.toml"
    ));
    let mut scene = TrackScene::from_file(path).unwrap();
    scene.spec.run.steps = 30;
    let r = run(&scene, 0);
    assert_finite(&r);
    assert_eq!(r.summary.lost_samples, 5);
    assert!(r.summary.loc_error_median_deg.unwrap() < 0.2);
    assert!(r.summary.loc_error_max_deg.unwrap() < 0.5);
}
