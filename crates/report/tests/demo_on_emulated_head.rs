//! The demo scene (`sightline demo`, `data/scenes/demo.toml`) on emulated pan-tilt units
//! against the ideal plant: the same rendered scene, stereo pairs, segmentation and
//! triangulation, with the loop run on the ideal integrator and through the real drivers and
//! the emulators' bytes (`head = "emu:flir"` / `"emu:dynamixel"` in the scene, run by
//! `sightline_track::TrackSession` as `sightline track --scene` does), then judged as the demo
//! judges itself: the true pointing error, the localisation error and the paper's claims table
//! of its report (`paper_claims`, metrics against the measured reference).
//!
//! The units sit on the FLIR mount with the tilt zero 10° above level, as in
//! `paper_on_emulated_head.rs` (the demo's path is the paper's, which looks up past a D46's
//! +31.06° stop on a level mount).
//!
//! Expected values: the demo's own claims (issue 6 acceptance, `crates/track/tests/
//! acceptance.rs`: localisation median < 0.2°, worst < 0.5°, no lost sample; DISMC's true
//! pointing error below 2° after 5 s); the verdicts of the ideal plant (computed here, all
//! "holds"); the two claims counting Δu sign changes differ for the causes docs/hardware.md
//! gives for the paper's experiment and that this test checks (the D46's 1.8 rad/s² ramp, the
//! Dynamixel's 2π/4096 position and 0.024 rad/s Goal Velocity steps); final errors within two
//! counts of the unit's position of the ideal plant's.
//!
//! Run with `-- --nocapture` to print the figures side by side (docs/hardware.md quotes them).

use sightline_report::paper::{Run, Verdict, paper_claims};
use sightline_track::{Pacing, SceneOverrides, TrackRun, TrackScene, TrackSession};

/// The demo scene on `head` (none: the ideal plant), as a scene file would say it.
fn runs(head: Option<&str>) -> Vec<TrackRun> {
    let mut scene = TrackScene::demo().unwrap();
    scene.spec.run.head = head.map(str::to_owned);
    if head.is_some() {
        scene.spec.run.mount = Some(
            serde_json::from_str(
                r#"{"axis": [{"sign": 1, "offset_deg": 90}, {"sign": -1, "offset_deg": 80}]}"#,
            )
            .unwrap(),
        );
    }
    let session =
        TrackSession::from_scene(scene.rebuild().unwrap(), &SceneOverrides::default()).unwrap();
    assert_eq!(session.head.as_deref(), head);
    session.run(Pacing::Simulated, &mut |_| {}).unwrap().runs
}

/// The figures of one run the docs table shows.
struct Figures {
    final_deg: f64,
    rms_deg: f64,
    worst_after_5s_deg: f64,
    run: Run,
}

fn figures(t: &TrackRun) -> Figures {
    // The true pointing error (against the rendered target), as the demo reports it.
    let e = t.pointing_error(true).unwrap();
    Figures {
        final_deg: e.last().unwrap().1,
        rms_deg: (e.iter().map(|x| x.1 * x.1).sum::<f64>() / e.len() as f64).sqrt(),
        worst_after_5s_deg: e
            .iter()
            .filter(|(t, _)| *t >= 5.0)
            .map(|x| x.1)
            .fold(0.0, f64::max),
        run: Run::new(t.trace.clone()),
    }
}

fn print_table(plants: &[(&str, Vec<Figures>)]) {
    type Cell = fn(&Figures) -> String;
    let rows: [(&str, Cell); 10] = [
        ("final error (°)", |f| format!("{:.3}", f.final_deg)),
        ("RMS error (°)", |f| format!("{:.3}", f.rms_deg)),
        ("worst error after 5 s (°)", |f| {
            format!("{:.3}", f.worst_after_5s_deg)
        }),
        ("ts5 (s)", |f| format!("{:?}", f.run.metrics.ts5_s)),
        ("overshoot (%)", |f| {
            format!("{:.2}", f.run.metrics.overshoot_pct)
        }),
        ("max |u| (rad/s)", |f| {
            format!("{:.4}", f.run.metrics.max_abs_u)
        }),
        ("tv_u (rad/s)", |f| format!("{:.3}", f.run.metrics.tv_u)),
        ("Δu sign changes", |f| {
            f.run.metrics.du_sign_changes.to_string()
        }),
        ("peak ratio", |f| format!("{}", f.run.metrics.peak_ratio)),
        ("max |Δθ| vs ideal (rad)", |_| String::new()),
    ];
    let mut head = String::from("| metric |");
    for (p, fs) in plants {
        for f in fs {
            head.push_str(&format!(" {p} {} |", f.run.trace.label));
        }
    }
    println!("{head}");
    for (name, cell) in &rows[..9] {
        let mut line = format!("| {name} |");
        for (_, fs) in plants {
            for f in fs {
                line.push_str(&format!(" {} |", cell(f)));
            }
        }
        println!("{line}");
    }
    let mut line = format!("| {} |", rows[9].0);
    for (_, fs) in plants {
        for (i, f) in fs.iter().enumerate() {
            let d = max_dtheta(&plants[0].1[i].run, &f.run);
            line.push_str(&format!(" {d:.2e} |"));
        }
    }
    println!("{line}");
}

fn max_dtheta(a: &Run, b: &Run) -> f64 {
    a.trace
        .rows
        .iter()
        .zip(&b.trace.rows)
        .flat_map(|(x, y)| x.theta.iter().zip(&y.theta).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

fn verdicts(f: &[Figures]) -> Vec<(&'static str, Verdict)> {
    paper_claims(&f[0].run, &f[1].run, None)
        .into_iter()
        .map(|c| (c.claim, c.verdict))
        .collect()
}

#[test]
fn demo_scene_verdicts_on_an_emulated_d46_and_dynamixel_head_against_the_ideal_plant() {
    let all: Vec<(&str, Vec<TrackRun>)> = [
        ("ideal", None),
        ("D46", Some("emu:flir")),
        ("Dynamixel", Some("emu:dynamixel")),
    ]
    .into_iter()
    .map(|(name, head)| (name, runs(head)))
    .collect();
    let figs: Vec<(&str, Vec<Figures>)> = all
        .iter()
        .map(|(n, r)| (*n, r.iter().map(figures).collect()))
        .collect();
    print_table(&figs);
    let v: Vec<Vec<(&str, Verdict)>> = figs.iter().map(|(_, f)| verdicts(f)).collect();
    println!("verdicts (ideal, D46, Dynamixel): {v:?}");

    // The demo's own claims hold on every plant: the ball is measured in every frame (median
    // < 0.2°, worst < 0.5°) and DISMC points within 2° of it after 5 s.
    for ((name, runs), (_, f)) in all.iter().zip(&figs) {
        assert_eq!(runs[0].trace.label, "dismc");
        assert_eq!(runs[1].trace.label, "pid");
        for r in runs {
            let s = &r.summary;
            assert_eq!(s.lost_samples, 0, "{name} {}", r.trace.label);
            assert!(s.loc_error_median_deg.unwrap() < 0.2, "{name}: {s:?}");
            assert!(s.loc_error_max_deg.unwrap() < 0.5, "{name}: {s:?}");
            assert!(!s.diverged);
        }
        assert!(
            f[0].worst_after_5s_deg < 2.0,
            "{name}: {}",
            f[0].worst_after_5s_deg
        );
    }

    // The claims table: all hold on the ideal plant; on both units the claims on error,
    // settling, overshoot and command size keep their verdict.
    let verdict = |p: usize, claim: &str| v[p].iter().find(|c| c.0 == claim).unwrap().1;
    assert!(v[0].iter().all(|(_, x)| *x == Verdict::Holds), "{:?}", v[0]);
    for claim in [
        "smoother convergence",
        "lower overshoot",
        "shorter settling time",
        "lower control magnitude",
    ] {
        assert_eq!(verdict(1, claim), Verdict::Holds, "D46: {claim}");
        assert_eq!(verdict(2, claim), Verdict::Holds, "Dynamixel: {claim}");
    }
    // The claims counting Δu sign changes are decided by the unit, as in the paper's
    // experiment: the D46's ramp filters the PID's alternating commands (fewer sign changes
    // than on the ideal plant; its first command held to one sample of ramp, 0.39 rad/s)
    // while DISMC dithers by a position (more): "less oscillatory" mixed, "no chattering"
    // holds, the peak ratios stay 1.
    let sc = |p: usize, c: usize| figs[p].1[c].run.metrics.du_sign_changes;
    assert_eq!(verdict(1, "less oscillatory"), Verdict::Mixed);
    assert_eq!(verdict(1, "no chattering"), Verdict::Holds);
    assert!(sc(1, 1) < sc(0, 1), "{} vs {}", sc(1, 1), sc(0, 1));
    assert!(sc(1, 0) > sc(0, 0), "{} vs {}", sc(1, 0), sc(0, 0));
    let u_max = |p: usize, c: usize| figs[p].1[c].run.metrics.max_abs_u;
    assert!(u_max(1, 1) < 0.4 && u_max(0, 1) > 0.9);
    // The Dynamixel's quantisation makes both laws dither at the end (at least twice the
    // ideal plant's sign changes): "less oscillatory" mixed, "no chattering" does not hold.
    assert_eq!(verdict(2, "less oscillatory"), Verdict::Mixed);
    assert_eq!(verdict(2, "no chattering"), Verdict::DoesNotHold);
    for c in 0..2 {
        assert!(
            sc(2, c) >= 2 * sc(0, c),
            "{c}: {} vs {}",
            sc(2, c),
            sc(0, c)
        );
    }

    // The final pointing errors agree with the ideal plant's within two counts of the unit's
    // position (185.1428 arc-s D46, 360°/4096 Dynamixel).
    for (p, count_deg) in [(1, 185.1428 / 3600.0), (2, 360.0 / 4096.0)] {
        for c in 0..2 {
            let (u, i) = (figs[p].1[c].final_deg, figs[0].1[c].final_deg);
            assert!((u - i).abs() < 2.0 * count_deg, "{p} {c}: {u} vs {i}");
        }
    }
}
