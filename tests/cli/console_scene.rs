//! `sightline track --scene … --realtime --serve` end to end (issue 13): the demo scene
//! (`data/scenes/demo.toml`, DISMC, T = 0.22 s, 60 steps on the wall clock) with the console on
//! 127.0.0.1:0. The test reads `console: URL` from stdout, GETs `/api/state` (samples arrive),
//! POSTs `/api/halt` (the samples say held and command u = 0), POSTs `/api/resume` (tracking
//! again), and the run ends by itself with status 0 and its outputs written; the trace keeps
//! the held samples' zero commands. Also the refusals: `--serve` without `--realtime`, and a
//! non-loopback address without `--allow-remote`.
//!
//! Expected values: the endpoints and JSON of docs/console.md; the hold semantics of
//! `sightline_rig::SceneConsole` (held: `StepMode::Stop`, u = 0 exactly, the run goes on).
//! Bounded: 60 steps, every wait has a deadline, the child is killed if a check fails.

use std::time::{Duration, Instant};

use super::{Running, TempDir, api_state, http, run_text, sightline};

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scenes/demo.toml");

/// The latest sample of `/api/state` (null before the first).
fn sample(host: &str) -> serde_json::Value {
    api_state(host)["sample"].clone()
}

/// Polls `/api/state` until `cond` holds for its sample (60 s at most); returns that sample.
fn until(host: &str, what: &str, cond: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let s = sample(host);
        if !s.is_null() && cond(&s) {
            return s;
        }
        assert!(Instant::now() < end, "timed out waiting for {what}: {s}");
        std::thread::sleep(Duration::from_millis(40));
    }
}

fn k(s: &serde_json::Value) -> u64 {
    s["k"].as_u64().unwrap()
}

#[test]
fn scene_realtime_serve_publishes_samples_and_halt_holds_u_at_zero() {
    let tmp = TempDir::new("scene-serve");
    let out = tmp.path().join("out");
    let mut child = Running::spawn(
        sightline()
            .args(["track", "--scene", DEMO, "--controller", "dismc"])
            .args(["--steps", "60", "--realtime", "--serve", "127.0.0.1:0"])
            .args(["--out", out.to_str().unwrap()]),
    );
    let host = child.console_host();

    // Samples arrive, with the scene's controller and a measured processing time.
    let first = until(&host, "a sample", |s| k(s) >= 2);
    assert_eq!(first["controller"], "dismc");
    assert_eq!(first["halted"], false);
    assert!(first["latency_ms"].as_f64().unwrap() > 0.0, "{first}");
    assert_eq!(first["frame_drops"], 0);

    let (status, body) = http(&host, "POST", "/api/halt");
    assert_eq!(status, 200, "{body}");
    // Held samples command exactly zero (StepMode::Stop), and the run goes on.
    let held = until(&host, "a held sample", |s| s["halted"] == true);
    let u = held["u_rad_s"].as_array().unwrap();
    assert!(
        u.len() == 2 && u.iter().all(|u| u.as_f64() == Some(0.0)),
        "{held}"
    );
    let later = until(&host, "a second held sample", |s| k(s) > k(&held));
    assert_eq!(later["halted"], true, "{later}");

    let (status, body) = http(&host, "POST", "/api/resume");
    assert_eq!(status, 200, "{body}");
    let resumed = until(&host, "tracking again", |s| {
        k(s) > k(&later) && s["halted"] == false
    });
    assert!(k(&resumed) < 60, "{resumed}");

    // The run ends by itself (60 steps) and writes its outputs.
    let (status, err) = child.finish(Duration::from_secs(120));
    assert!(status.success(), "{err}");
    assert!(err.contains("halted from the console"), "{err}");
    assert!(err.contains("resumed from the console"), "{err}");
    let csv = std::fs::read_to_string(out.join("trace_dismc.csv")).unwrap();
    assert_eq!(csv.lines().count() - 1, 61, "k = 0..=60");
    // The held samples are in the trace with u = 0 (columns u_1, u_2 of the standard header).
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (u1, u2) = (col("u_1"), col("u_2"));
    let zero_rows = csv
        .lines()
        .skip(1)
        .filter(|l| {
            let c: Vec<&str> = l.split(',').collect();
            c[u1].parse::<f64>() == Ok(0.0) && c[u2].parse::<f64>() == Ok(0.0)
        })
        .count();
    assert!(zero_rows >= 2, "{zero_rows} rows with u = 0");
    assert!(out.join("report.html").is_file());
}

#[test]
fn scene_serve_is_refused_without_realtime_or_on_a_remote_address() {
    // The messages of src/cmd/track.rs and sightline_rig::console_address.
    let tmp = TempDir::new("scene-serve-refused");
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let (code, _, err) = run_text(&[
        "track",
        "--scene",
        DEMO,
        "--serve",
        "127.0.0.1:0",
        "--out",
        o,
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("--serve on a scene needs --realtime"), "{err}");
    let (code, _, err) = run_text(&[
        "track",
        "--scene",
        DEMO,
        "--realtime",
        "--serve",
        "192.0.2.1:0",
        "--out",
        o,
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("not a loopback address"), "{err}");
    assert!(!out.exists(), "nothing written");
}
