//! `sightline track --live --serve` end to end (issue 13): the binary against the digital twin
//! started in-process on 127.0.0.1 (its emulated FLIR D46 over TCP, its MJPEG cameras, its
//! `/calib.yml`), with the console on 127.0.0.1:0. The test reads the console's address from
//! the binary's stdout (`console: URL`), GETs `/api/state` and POSTs `/api/halt`; the emulated
//! unit then reports zero speed and the loop's samples say it is held and command zero.
//! Bounded: `--duration`, every wait has a deadline, the child is killed if a check fails.
//!
//! Expected values: the endpoints and JSON of docs/console.md, the halt semantics of
//! `sightline_rig`'s console module (held: u = 0, the run goes on), the twin's emulator state.
//! Scene: crates/rig/tests/data/twin_console.toml (the ball swings, so the head moves).

use std::path::Path;
use std::time::{Duration, Instant};

use sightline_twin::{Twin, TwinOptions, TwinScene};

use crate::{Running, api_state, http, sightline};
const RANGE: &str = "0,120,60:20,255,255";

fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let end = Instant::now() + Duration::from_secs(60);
    while !cond() {
        assert!(Instant::now() < end, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn track_live_serve_shows_the_state_and_its_halt_holds_the_twin_unit() {
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/rig/tests/data/twin_console.toml");
    let twin = Twin::start(TwinOptions::new(TwinScene::from_file(&scene).unwrap()).on_free_ports())
        .unwrap();
    let out = std::env::temp_dir().join(format!("sightline-cli-console-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut child = Running::spawn(
        sightline()
            .args(["track", "--live", "--head", &twin.ptu_device()])
            .args(["--left", &twin.left_url(), "--right", &twin.right_url()])
            .args(["--calib", &twin.calib_url(), "--range", RANGE])
            // T = 0.3 s and --insist: room for a debug build on two shared cores.
            .args(["--sample-time", "0.3", "--duration", "12", "--insist"])
            .args(["--controller", "dismc,pid", "--serve", "127.0.0.1:0"])
            .arg("--out")
            .arg(&out),
    );
    let addr = child.console_host();
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");

    // The state: the configured controllers, then samples once the loop runs.
    let s = api_state(&addr);
    let names: Vec<&str> = s["console"]["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["dismc", "pid"]);
    assert_eq!(s["console"]["loopback"], true);
    // Past the latency check's 10 samples, tracking.
    wait_for("a tracking sample", || {
        let s = api_state(&addr);
        s["sample"]["k"].as_u64().is_some_and(|k| k > 12)
    });
    let s = api_state(&addr);
    assert_eq!(s["sample"]["controller"], "dismc", "{s}");
    assert!(s["sample"]["latency_ms"].as_f64().is_some(), "{s}");

    let (code, body) = http(&addr, "POST", "/api/halt");
    assert_eq!(code, 200, "{body}");
    assert!(body.contains("\"halted\":true"), "{body}");
    // The unit stops (its own reported speed), and the loop's samples say held, u = 0.
    wait_for("the unit to report zero speed", || {
        twin.unit().unit_rates == [0.0, 0.0]
    });
    let k0 = api_state(&addr)["sample"]["k"].as_u64().unwrap();
    wait_for("two held samples", || {
        let s = api_state(&addr);
        s["sample"]["k"].as_u64().unwrap() >= k0 + 2
    });
    let s = api_state(&addr);
    assert_eq!(s["sample"]["halted"], true, "{s}");
    assert_eq!(s["sample"]["u_rad_s"], serde_json::json!([0.0, 0.0]), "{s}");
    assert_eq!(twin.unit().unit_rates, [0.0, 0.0]);
    let (code, body) = http(&addr, "POST", "/api/resume");
    assert_eq!(code, 200, "{body}");

    // The run ends by its duration, writes its outputs, exits 0.
    let (status, err) = child.finish(Duration::from_secs(60));
    assert!(status.success(), "{err}");
    assert!(err.contains("halted from the console"), "{err}");
    assert!(err.contains("resumed from the console"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("live.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"], "completed", "{summary}");
    let _ = std::fs::remove_dir_all(&out);
}
