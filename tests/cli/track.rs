//! End-to-end tests of `sightline demo` and `sightline track` (issue 6): the binary runs into a
//! fresh temporary directory and its files and messages are checked.
//!
//! Expected values come from the issue text (file names, the trace header of the scenario
//! issue with the extra columns after it, "a clear message naming the file", "a single
//! unreadable frame is a lost-target frame, reported, not fatal", "nothing half-written") and
//! from the scene's own ground truth (the rendered target's true direction).

use std::path::Path;
use std::process::Command;

use crate::{TempDir, run, sightline};

use sightline_scene::CameraPose;
use sightline_track::{Acquired, EXTRA_COLUMNS, FrameSource, TrackScene};

const HEADER: &str = "k,t,theta_1,theta_2,a_x,a_y,a_z,ad_x,ad_y,ad_z,e_x,e_y,e_z,u_1,u_2";
const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/rig/opencv_samples_stereo.yml"
);
const OCCLUDED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/crates/track/tests/fixtures/occluded.toml"
);
const RANGE: &str = "0,120,60:20,255,255";

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Renders `n` pairs of the demo scene with the head held at θ0 into `dir/left`, `dir/right`.
fn write_sequence(dir: &Path, n: usize) {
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
            left.save(dir.join(format!("left/{k:02}.png"))).unwrap();
            right.save(dir.join(format!("right/{k:02}.png"))).unwrap();
        }
    }
}

#[test]
fn demo_writes_traces_metrics_figures_montage_and_report() {
    let tmp = TempDir::new("demo");
    let out = tmp.0.join("demo");
    let o = run(&["demo", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("dismc") && stdout.contains("pid"),
        "{stdout}"
    );
    assert!(stdout.contains("final err [deg]"), "{stdout}");
    for f in [
        "trace_dismc.csv",
        "trace_pid.csv",
        "metrics.json",
        "tracking.json",
        "montage.png",
        "report.html",
        "fig3_orientation.svg",
        "fig3_orientation.png",
        "fig4_errors_controls.svg",
        "fig4_errors_controls.png",
        "fig_localisation.svg",
        "fig_pointing_error.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out.join("trace_dismc.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with(HEADER), "{header}");
    assert!(header.ends_with(&EXTRA_COLUMNS.join(",")), "{header}");
    assert_eq!(csv.lines().count(), 1 + 46);
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(m["dismc"]["tv_u"].is_number() && m["pid"]["overshoot_pct"].is_number());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tracking.json")).unwrap()).unwrap();
    // acceptance thresholds of issue 6 on the demo, via the CLI
    let d = &s[0];
    assert_eq!(d["label"], "dismc");
    assert!(d["tracking"]["loc_error_median_deg"].as_f64().unwrap() < 0.2);
    assert!(d["tracking"]["loc_error_max_deg"].as_f64().unwrap() < 0.5);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,") && html.contains("<svg"));
}

#[test]
fn track_scene_json_summary_shows_the_occlusion() {
    // The fixture hides the target in frames 10..=14 with the predict policy: 5 lost samples.
    let tmp = TempDir::new("scene");
    let o = run(&[
        "track",
        "--scene",
        OCCLUDED,
        "--steps",
        "20",
        "--json",
        "--out",
        tmp.0.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s[0]["tracking"]["lost_samples"], 5);
    assert_eq!(s[0]["tracking"]["frames"], 21);
    let csv = std::fs::read_to_string(tmp.0.join("trace_dismc.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 21);
}

#[test]
fn track_lost_policy_override_is_visible_in_the_trace() {
    // --lost stop: ref_mode 3 and u = 0 while hidden (frames 10..=14).
    let tmp = TempDir::new("stop");
    let o = run(&[
        "track",
        "--scene",
        OCCLUDED,
        "--steps",
        "16",
        "--lost",
        "stop",
        "--out",
        tmp.0.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let csv = std::fs::read_to_string(tmp.0.join("trace_dismc.csv")).unwrap();
    let mut lines = csv.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let ix = |n: &str| h.iter().position(|c| *c == n).unwrap();
    for (k, l) in lines.enumerate() {
        let c: Vec<&str> = l.split(',').collect();
        if (10..=14).contains(&k) {
            let num = |n: &str| c[ix(n)].parse::<f64>().unwrap();
            assert_eq!(num("ref_mode"), 3.0, "k = {k}");
            assert_eq!((num("u_1"), num("u_2")), (0.0, 0.0), "k = {k}");
        }
    }
}

#[test]
fn track_image_sequence_runs_and_reports_an_unreadable_frame() {
    let tmp = TempDir::new("seq");
    write_sequence(&tmp.0, 8);
    std::fs::write(tmp.0.join("left/03.png"), b"garbage").unwrap();
    let out = tmp.0.join("out");
    let o = run(&[
        "track",
        "--left-dir",
        tmp.0.join("left").to_str().unwrap(),
        "--right-dir",
        tmp.0.join("right").to_str().unwrap(),
        "--calib",
        RIG,
        "--range",
        RANGE,
        "--sample-time",
        "0.22",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("frame 3 unreadable") && stdout.contains("03.png"),
        "{stdout}"
    );
    for f in [
        "trace_dismc.csv",
        "trace_pid.csv",
        "report.html",
        "metrics.json",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out.join("trace_dismc.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8);
}

#[test]
fn sequence_count_mismatch_fails_naming_both_folders_and_writes_nothing() {
    let tmp = TempDir::new("mismatch");
    write_sequence(&tmp.0, 3);
    std::fs::remove_file(tmp.0.join("right/02.png")).unwrap();
    let out = tmp.0.join("out");
    let o = run(&[
        "track",
        "--left-dir",
        tmp.0.join("left").to_str().unwrap(),
        "--right-dir",
        tmp.0.join("right").to_str().unwrap(),
        "--calib",
        RIG,
        "--range",
        RANGE,
        "--sample-time",
        "0.22",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("left") && err.contains("right") && err.contains("3") && err.contains("2"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn missing_folder_bad_rig_and_bad_scene_key_fail_with_one_line_naming_the_culprit() {
    let tmp = TempDir::new("bad");
    let out = tmp.0.join("out");
    let o = run(&[
        "track",
        "--left-dir",
        tmp.0.join("nope").to_str().unwrap(),
        "--right-dir",
        tmp.0.to_str().unwrap(),
        "--calib",
        RIG,
        "--range",
        RANGE,
        "--sample-time",
        "0.22",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("nope"), "{}", text(&o.stderr));

    let bad_rig = tmp.0.join("broken_rig.yml");
    std::fs::write(&bad_rig, "%YAML:1.0\n---\nfoo: 1\n").unwrap();
    let scene = std::fs::read_to_string(OCCLUDED).unwrap().replace(
        "../../../../data/rig/opencv_samples_stereo.yml",
        "broken_rig.yml",
    );
    let scene_path = tmp.0.join("scene.toml");
    std::fs::write(&scene_path, &scene).unwrap();
    let o = run(&[
        "track",
        "--scene",
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("broken_rig.yml") && err.trim().lines().count() == 1,
        "{err}"
    );

    std::fs::write(
        &scene_path,
        scene.replace("steps = 30", "steps = 30\nspeed = 2"),
    )
    .unwrap();
    let o = run(&[
        "track",
        "--scene",
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(err.contains("scene.toml") && err.contains("speed"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!out.exists());
}

#[test]
fn held_head_scene_and_its_saved_frames_give_the_same_run() {
    // The offline mode on synthetic data: `--scene --capture-theta θ0` renders every frame from
    // the held head; replaying the saved PNGs (lossless) as a sequence captured at θ0 must give
    // the same references and the same closed loop (to rounding, 1e-12).
    let tmp = TempDir::new("held");
    let frames = tmp.0.join("frames");
    let t0 = "1.5707963267948966,1.0471975511965976";
    let o = run(&[
        "track",
        "--scene",
        OCCLUDED,
        "--steps",
        "6",
        "--capture-theta",
        t0,
        "--controller",
        "dismc",
        "--save-frames",
        frames.to_str().unwrap(),
        "--out",
        tmp.0.join("a").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("saved 7 stereo pairs"));
    let o = run(&[
        "track",
        "--left-dir",
        frames.join("left").to_str().unwrap(),
        "--right-dir",
        frames.join("right").to_str().unwrap(),
        "--calib",
        RIG,
        "--range",
        RANGE,
        "--sample-time",
        "0.22",
        "--controller",
        "dismc",
        "--lost",
        "predict",
        "--out",
        tmp.0.join("b").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let read = |d: &str| -> Vec<Vec<String>> {
        std::fs::read_to_string(tmp.0.join(d).join("trace_dismc.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let (a, b) = (read("a"), read("b"));
    assert_eq!(a.len(), 8);
    assert_eq!(a.len(), b.len());
    // columns 2..=14: theta, a, ad, e, u
    for (ra, rb) in a.iter().zip(&b).skip(1) {
        for c in 2..15 {
            let (x, y) = (&ra[c], &rb[c]);
            if x.is_empty() || y.is_empty() {
                assert_eq!(x, y);
                continue;
            }
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((x - y).abs() < 1e-12, "column {c}: {x} vs {y}");
        }
    }
}

#[test]
fn sequence_negative_numbers_reach_our_checks_and_a_too_long_delay_is_refused() {
    // Expected (issue 6, "Bad input"; docs/tracking.md): negative numbers are parsed as values,
    // not as flags, so `--capture-theta -0.3,1.0` runs and `--sample-time -0.22` gets our
    // one-line range message; a delay of ≥ the number of pairs would never deliver a
    // measurement, so it is refused up front naming `--delay`.
    let tmp = TempDir::new("neg");
    write_sequence(&tmp.0, 4);
    let (l, r) = (tmp.0.join("left"), tmp.0.join("right"));
    let out = tmp.0.join("out");
    let base = |extra: &[&str]| {
        let mut v = vec![
            "track",
            "--left-dir",
            l.to_str().unwrap(),
            "--right-dir",
            r.to_str().unwrap(),
            "--calib",
            RIG,
            "--range",
            RANGE,
            "--out",
            out.to_str().unwrap(),
        ];
        v.extend_from_slice(extra);
        run(&v)
    };
    let o = base(&["--sample-time", "-0.22"]);
    let err = text(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("--sample-time") && err.contains("-0.22"),
        "{err}"
    );
    let o = base(&["--sample-time", "0.22", "--delay", "4"]);
    let err = text(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("--delay 4") && err.contains("(4)"), "{err}");
    assert!(!out.exists(), "nothing written on bad input");
    let o = base(&[
        "--sample-time",
        "0.22",
        "--capture-theta",
        "-0.3,1.0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The images were rendered at θ0 = (π/2, π/3) but declared captured at pan −0.3 rad: the
    // measured references (and so the pointing errors) are far from zero, never NaN.
    let e = v[0]["rms_pointing_error_deg"].as_f64().unwrap();
    assert!(e.is_finite() && e > 1.0, "{e}");
    let md = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(md.contains("-0.3"), "capture pose recorded in the report");
}

#[test]
fn sequence_delay_of_pairs_minus_one_reports_only_the_measured_row() {
    // Expected: with delay D = pairs − 1 only the last row has a measured reference (frame 0);
    // rows before it are "no target yet" (ref_mode 4) whose error is unknown, so the pointing
    // error summary comes from that single row: final = RMS = its angle_error_deg (> 0, the
    // sequence's first frame is 7.1° off the initial axis, docs/tracking.md), not 0.
    let tmp = TempDir::new("delay");
    write_sequence(&tmp.0, 4);
    let out = tmp.0.join("out");
    let o = run(&[
        "track",
        "--left-dir",
        tmp.0.join("left").to_str().unwrap(),
        "--right-dir",
        tmp.0.join("right").to_str().unwrap(),
        "--calib",
        RIG,
        "--range",
        RANGE,
        "--sample-time",
        "0.22",
        "--delay",
        "3",
        "--controller",
        "dismc",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let fin = v[0]["final_pointing_error_deg"].as_f64().unwrap();
    let rms = v[0]["rms_pointing_error_deg"].as_f64().unwrap();
    assert!(fin > 5.0 && fin < 9.0, "{fin}");
    assert!((fin - rms).abs() < 1e-12, "{fin} vs {rms}");
}

#[cfg(unix)]
#[test]
fn realtime_ctrl_c_writes_the_trace_so_far_with_the_timing_stats() {
    // Expected (issue 6, "Real-time runner"): SIGINT stops the wall-clock run cleanly; the
    // trace so far, tracking.json with `interrupted: true` and the stats keys
    // `missed_deadlines`, `max_lateness_ms`, `jitter_p99_ms` are written. No timing assertion.
    let tmp = TempDir::new("sigint");
    let out = tmp.0.join("out");
    let mut child = sightline()
        .args([
            "track",
            "--scene",
            OCCLUDED,
            "--controller",
            "dismc",
            "--steps",
            "400",
            "--realtime",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the binary says its Ctrl-C handler is installed (a slow machine may take a
    // while to load the scene), then let a few steps run before the signal.
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut stderr, &mut line).unwrap();
    assert!(line.starts_with("realtime: period 220.0 ms"), "{line}");
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    assert!(o.status.success(), "{rest}");
    assert!(
        text(&o.stdout).contains("interrupted"),
        "{}",
        text(&o.stdout)
    );
    let csv = std::fs::read_to_string(out.join("trace_dismc.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    // 400 steps at 0.22 s would take 88 s: far fewer rows were written, at least the first.
    assert!((1..100).contains(&rows), "{rows}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tracking.json")).unwrap()).unwrap();
    let t = &v[0]["tracking"];
    assert_eq!(t["interrupted"], serde_json::Value::Bool(true));
    for key in ["missed_deadlines", "max_lateness_ms", "jitter_p99_ms"] {
        assert!(t["realtime"][key].is_number(), "{key}: {t}");
    }
}

/// The demo scene (`data/scenes/demo.toml`) on `head`, the unit on a bracket tilted 10° up
/// (the mount of crates/report/tests/demo_on_emulated_head.rs), as a user would write it.
fn demo_on_head(dir: &Path, head: &str) -> std::path::PathBuf {
    let demo = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/scenes/demo.toml"
    ))
    .unwrap()
    .replace("../rig/opencv_samples_stereo.yml", RIG)
    .replace("delay = 0\n", &format!("delay = 0\nhead = \"{head}\"\n"));
    let scene = format!(
        "{demo}\n[[mount.axis]]\nsign = 1\noffset_deg = 90\n[[mount.axis]]\nsign = -1\n\
         offset_deg = 80\n"
    );
    let name: String = head
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let path = dir.join(format!("demo_{name}.toml"));
    std::fs::write(&path, scene).unwrap();
    path
}

#[test]
fn track_scene_on_an_emulated_head_runs_through_the_unit_and_refuses_what_it_cannot_honour() {
    // Expected: the "closed loop on an emulated head" (the loop runs through the driver
    // and the emulator's bytes, so every joint angle is a whole count of the unit: a D46
    // position is 185.1428 arc-s, an X-series pulse 2π/4096, on the mount θ₁ = π/2 + pan,
    // θ₂ = 80° − tilt), and the refusals of `sightline_sim::on_head::check_head`.
    use std::f64::consts::PI;
    let tmp = TempDir::new("head");
    for (head, count) in [
        ("emu:flir", 185.1428 * PI / 648_000.0),
        ("emu:dynamixel", 2.0 * PI / 4096.0),
    ] {
        let scene = demo_on_head(&tmp.0, head);
        let out = tmp.0.join(head.replace(':', "_"));
        let o = run(&[
            "track",
            "--scene",
            scene.to_str().unwrap(),
            "--steps",
            "12",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{head}: {}", text(&o.stderr));
        let stdout = text(&o.stdout);
        assert!(
            stdout.contains(&format!("12 steps at T = 0.22 s on {head}, simulated")),
            "{stdout}"
        );
        for label in ["dismc", "pid"] {
            let csv = std::fs::read_to_string(out.join(format!("trace_{label}.csv"))).unwrap();
            let rows: Vec<Vec<f64>> = csv
                .lines()
                .skip(1)
                .map(|l| l.split(',').take(4).map(|x| x.parse().unwrap()).collect())
                .collect();
            assert_eq!(rows.len(), 13);
            let mut moved = false;
            for r in &rows {
                let pan = (r[2] - PI / 2.0) / count;
                let tilt = (80f64.to_radians() - r[3]) / count;
                for c in [pan, tilt] {
                    assert!((c - c.round()).abs() < 1e-6, "{head} {label}: {c} counts");
                }
                moved |= r[2] != rows[0][2];
            }
            assert!(moved, "{head} {label}: the head never moved");
        }
    }

    // A real unit, and a key a unit cannot honour: one line naming the key, nothing written.
    let scene = demo_on_head(&tmp.0, "tcp://127.0.0.1:4000");
    let out = tmp.0.join("refused");
    let o = run(&[
        "track",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = text(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("head") && err.contains("a real unit is driven live"),
        "{err}"
    );
    let s = std::fs::read_to_string(demo_on_head(&tmp.0, "emu:flir"))
        .unwrap()
        .replace("disturbance = \"none\"", "disturbance = \"paper\"");
    std::fs::write(&scene, s).unwrap();
    let o = run(&[
        "track",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = text(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("cannot honour a simulated disturbance"),
        "{err}"
    );
    assert!(!out.exists());
}
