//! The console's HTTP API over real loopback sockets: state JSON, validation of every POST,
//! server-sent events, MJPEG, limits. Each test says where its expected values come from.

mod support;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use image::RgbImage;
use serde_json::Value;
use sightline_console::{
    BlobMark, CameraView, Command, Console, ConsoleConfig, Deadlines, HaltHook, Joints, Overlay,
    Publisher, Sample, TargetState,
};
use sightline_control::{DismcParams, LoopLaw};
use sightline_vision::{ColorSpec, HueScale, rgb_to_hsv};
use support::{StreamReader, config, get, post_json, request, wait_for};

const T: f64 = 0.1;
const SECS: Duration = Duration::from_secs(20);

fn start(cfg: ConsoleConfig) -> (Console, Publisher, Arc<AtomicBool>) {
    let flag = Arc::new(AtomicBool::new(false));
    let (c, p) = Console::start(cfg, HaltHook::flag(flag.clone())).unwrap();
    (c, p, flag)
}

fn sample(k: u64) -> Sample {
    Sample {
        k,
        t: k as f64 * T,
        theta: Joints::from_slice(&[0.1, -0.2]),
        u: Joints::from_slice(&[0.01, 0.02]),
        a: [0.0, 0.0, 1.0],
        a_d: [0.0, 0.01, 1.0],
        error_deg: 0.5,
        target: TargetState::Track,
        controller: 0,
        gain: -0.5,
        s: Some([1e-3, 2e-3, 0.0]),
        z: Some([-1e-3, 0.0, 0.0]),
        deadlines: Deadlines {
            missed: 2,
            lateness_s: 0.001,
            max_lateness_s: 0.004,
            work_s: 0.012,
            max_work_s: 0.02,
        },
        frame_drops: 3,
        latency_s: Some(0.040),
        ..Sample::default()
    }
}

/// A 160×120 grey image with an orange square [100, 140) × [60, 100).
fn picture() -> RgbImage {
    RgbImage::from_fn(160, 120, |x, y| {
        if (100..140).contains(&x) && (60..100).contains(&y) {
            image::Rgb([230, 80, 30])
        } else {
            image::Rgb([128, 128, 128])
        }
    })
}

fn views(img: RgbImage, overlay: Overlay) -> (CameraView, CameraView) {
    let img = Arc::new(img);
    let v = CameraView {
        image: img,
        overlay,
    };
    (v.clone(), v)
}

fn drain(p: &mut Publisher) -> Vec<Command> {
    std::iter::from_fn(|| p.poll()).collect()
}

#[test]
fn state_json_has_the_documented_fields_units_and_never_nan() {
    // Expected: the fields of docs/console.md with the sample's values converted to the
    // units in their names; Theorem 1's bound 2/(T−2) at T = 0.1; the delay margin of the
    // paper's G = −0.5 at T = 0.1 s, 0.6661 T = 66.6 ms (docs/latency.md).
    let (console, mut p, _) = start(config(T));
    let addr = console.local_addr();
    let empty = get(addr, "/api/state");
    assert_eq!(empty.status, 200);
    assert_eq!(empty.header("content-type"), Some("application/json"));
    assert_eq!(empty.json()["sample"], Value::Null, "no sample yet");
    let mut s = sample(7);
    s.a_d = [f64::NAN, 0.0, 1.0];
    s.latency_s = Some(f64::INFINITY);
    s.deadlines.work_s = f64::NAN;
    p.publish(&s);
    let r = get(addr, "/api/state");
    let text = String::from_utf8(r.body.clone()).unwrap();
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    let v = r.json();
    let j = &v["sample"];
    assert_eq!(j["seq"], 0);
    assert_eq!(j["k"], 7);
    assert!((j["t_s"].as_f64().unwrap() - 0.7).abs() < 1e-12);
    assert_eq!(j["sample_time_s"], 0.1);
    assert_eq!(j["theta_rad"], serde_json::json!([0.1, -0.2]));
    assert_eq!(j["u_rad_s"], serde_json::json!([0.01, 0.02]));
    assert_eq!(j["a"], serde_json::json!([0.0, 0.0, 1.0]));
    assert_eq!(j["a_d"], serde_json::json!([null, 0.0, 1.0]), "NaN is null");
    assert_eq!(j["error_deg"], 0.5);
    assert_eq!(
        (j["lost"].clone(), j["target"].clone()),
        (Value::Bool(false), "track".into())
    );
    assert_eq!(j["controller"], "dismc");
    assert_eq!(j["gain"], -0.5);
    let b = j["gain_bound"].as_array().unwrap();
    assert!((b[0].as_f64().unwrap() - 2.0 / (T - 2.0)).abs() < 1e-15 && b[1] == 0.0);
    assert_eq!(j["gain_bound_exact"], true);
    assert_eq!(j["s"], serde_json::json!([1e-3, 2e-3, 0.0]));
    assert_eq!(j["z"], serde_json::json!([-1e-3, 0.0, 0.0]));
    assert_eq!(j["halted"], false);
    let d = &j["deadlines"];
    assert_eq!(d["missed"], 2);
    assert!((d["lateness_ms"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((d["max_lateness_ms"].as_f64().unwrap() - 4.0).abs() < 1e-12);
    assert_eq!(d["work_ms"], Value::Null, "NaN is null");
    assert!((d["max_work_ms"].as_f64().unwrap() - 20.0).abs() < 1e-12);
    assert_eq!(j["frame_drops"], 3);
    assert_eq!(j["latency_ms"], Value::Null, "inf is null");
    let margin = j["delay_margin_ms"].as_f64().unwrap();
    assert!((margin - 66.61).abs() < 0.05, "{margin}");
    assert_eq!(j["latency_within_margin"], Value::Null);
    // With a finite latency the comparison is made: 40 ms < 66.6 ms.
    p.publish(&sample(8));
    let j = get(addr, "/api/state").json()["sample"].clone();
    assert!((j["latency_ms"].as_f64().unwrap() - 40.0).abs() < 1e-9);
    assert_eq!(j["latency_within_margin"], true);
    let c = &v["console"];
    assert_eq!(c["loopback"], true);
    assert_eq!(c["listen"], addr.to_string());
    assert_eq!(c["range"], support::DEMO_RANGE);
    assert_eq!(c["controllers"][0]["name"], "dismc");
    assert_eq!(c["controllers"][0]["gain_name"], "g");
    assert_eq!(c["controllers"][1]["name"], "pid");
    assert_eq!(c["controllers"][1]["gain_name"], "pid gain factor");
    assert_eq!(c["controllers"][1]["gain"], 1.0);
    assert_eq!(c["cameras"]["left"], Value::Null, "no images yet");
    assert_eq!(c["stats"]["samples"], 1);
}

#[test]
fn halt_runs_the_hook_at_once_and_queues_the_command_resume_undoes_it() {
    // Expected: HaltHook::flag semantics (halt sets, resume clears), the command queue order.
    let (console, mut p, flag) = start(config(T));
    let addr = console.local_addr();
    // Bad body: refused, nothing applied.
    let r = post_json(addr, "/api/halt", r#"{"now": true}"#);
    assert_eq!(r.status, 400);
    assert_eq!(r.error(), "/api/halt: unknown key `now` (expected no keys)");
    assert!(!flag.load(Ordering::SeqCst) && drain(&mut p).is_empty());
    // curl -X POST (no body, no content type) halts.
    let r = request(addr, "POST", "/api/halt", &[], b"");
    assert_eq!(
        (r.status, r.json()["halted"].clone()),
        (200, Value::Bool(true))
    );
    assert!(
        flag.load(Ordering::SeqCst),
        "the hook ran before the loop polled"
    );
    assert_eq!(drain(&mut p), [Command::Halt]);
    let r = post_json(addr, "/api/resume", "{}");
    assert_eq!(r.status, 200);
    assert!(!flag.load(Ordering::SeqCst));
    assert_eq!(drain(&mut p), [Command::Resume]);
}

#[test]
fn controller_switch_accepts_only_configured_names() {
    // Expected: the configured list of support::config (dismc, pid) and the message format of
    // ApiError::BadField.
    let (console, mut p, _) = start(config(T));
    let addr = console.local_addr();
    let r = post_json(addr, "/api/controller", r#"{"name": "pid"}"#);
    assert_eq!(r.status, 200, "{}", r.error());
    assert_eq!(
        drain(&mut p),
        [Command::SetController {
            index: 1,
            name: "pid".into()
        }]
    );
    let cases = [
        (
            r#"{"name": "smc"}"#,
            "/api/controller: `name` = \"smc\": not a configured controller (configured: dismc, pid)",
        ),
        (
            r#"{}"#,
            "/api/controller: missing `name` (the name of a configured controller)",
        ),
        (
            r#"{"name": 3}"#,
            "/api/controller: `name` = 3: must be a string",
        ),
        (
            r#"{"name": "pid", "x": 1}"#,
            "/api/controller: unknown key `x` (expected `name`)",
        ),
        (
            r#"["pid"]"#,
            "/api/controller: the body must be a JSON object, got [\"pid\"]",
        ),
    ];
    for (body, msg) in cases {
        let r = post_json(addr, "/api/controller", body);
        assert_eq!((r.status, r.error().as_str()), (400, msg), "{body}");
    }
    let r = post_json(addr, "/api/controller", "{\"name\": ");
    assert_eq!(r.status, 400);
    assert!(
        r.error()
            .starts_with("/api/controller: the body is not valid JSON"),
        "{}",
        r.error()
    );
    assert!(drain(&mut p).is_empty(), "nothing applied on bad input");
}

#[test]
fn gain_is_refused_outside_the_running_laws_stable_set() {
    // Expected: Theorem 1's open interval (2/(T−2), 0) = (−1.0526…, 0) at T = 0.1 for DISMC;
    // the paper's PID is stable at T = 0.1 (docs/latency.md: delay margin 1.39 T), a factor
    // of 100 on its gains (Kp T = 150) is not; G = −0.3's delay margin exceeds −0.5's
    // (docs/latency.md: margins grow as G → 0⁻).
    let (console, mut p, _) = start(config(T));
    let addr = console.local_addr();
    let lower = 2.0 / (T - 2.0);
    let r = post_json(addr, "/api/gain", r#"{"gain": -0.3}"#);
    assert_eq!(r.status, 200, "{}", r.error());
    let m = r.json()["delay_margin_ms"].as_f64().unwrap();
    assert!(m > 66.7, "{m}");
    match drain(&mut p).as_slice() {
        [
            Command::SetGain {
                index: 0,
                gain,
                law: LoopLaw::Dismc(d),
            },
        ] => {
            assert_eq!((*gain, d.g), (-0.3, -0.3));
            assert_eq!(DismcParams { g: -0.5, ..*d }, DismcParams::default());
        }
        other => panic!("{other:?}"),
    }
    let ok = format!(r#"{{"gain": {}}}"#, lower + 1e-9);
    assert_eq!(post_json(addr, "/api/gain", &ok).status, 200);
    for g in [lower, -2.0, 0.0, 0.1] {
        let r = post_json(addr, "/api/gain", &format!(r#"{{"gain": {g}}}"#));
        assert_eq!(r.status, 400, "{g}");
        let e = r.error();
        assert!(
            e.starts_with(&format!("/api/gain: `gain` = {}: outside the stable set (-1.052632, 0) of `dismc`'s g at T = 0.1 s (Theorem 1",
                g)),
            "{e}"
        );
    }
    let r = post_json(addr, "/api/gain", r#"{"gain": 1.0, "controller": "pid"}"#);
    assert_eq!(r.status, 200, "{}", r.error());
    let r = post_json(addr, "/api/gain", r#"{"gain": 100, "controller": "pid"}"#);
    assert_eq!(r.status, 400);
    assert!(
        r.error()
            .contains("of `pid`'s pid gain factor at T = 0.1 s (the nominal loop without latency)"),
        "{}",
        r.error()
    );
    for (body, msg) in [
        (
            r#"{"gain": "x"}"#,
            "/api/gain: `gain` = \"x\": must be a finite number",
        ),
        (r#"{}"#, "/api/gain: missing `gain` (a number)"),
        (
            r#"{"gain": -0.3, "controller": "lqr"}"#,
            "/api/gain: `controller` = \"lqr\": not a configured controller (configured: dismc, pid)",
        ),
    ] {
        let r = post_json(addr, "/api/gain", body);
        assert_eq!((r.status, r.error().as_str()), (400, msg), "{body}");
    }
    let r = post_json(addr, "/api/gain", r#"{"gain": 1e400}"#);
    assert_eq!(
        r.status, 400,
        "an out-of-range number is not JSON serde accepts"
    );
    let applied = drain(&mut p);
    assert_eq!(applied.len(), 2, "only the two good requests: {applied:?}");
}

#[test]
fn clicking_learns_the_range_of_the_patch_and_bad_clicks_change_nothing() {
    // Expected: learn_range's documented rule on a constant patch: [v − margin, v + margin]
    // per channel (clamped; hue circular), margins (5, 30, 30), with v = rgb_to_hsv of the
    // patch colour (bit-exact with OpenCV's COLOR_RGB2HSV).
    let mut cfg = config(T);
    cfg.limits.pick_wait = Duration::from_millis(300);
    let (console, mut p, _) = start(cfg);
    let addr = console.local_addr();
    // No image published: the click waits for one (bounded) and says so.
    let r = post_json(addr, "/api/range", r#"{"side": "left", "x": 10, "y": 10}"#);
    assert_eq!(r.status, 503);
    assert_eq!(
        r.error(),
        "/api/range: no left camera frame within 300 ms (is the loop publishing images?)"
    );
    let (l, rt) = views(picture(), Overlay::default());
    p.publish_frames(0, l, rt);
    let [h, s, v] = rgb_to_hsv(230, 80, 30, HueScale::Half);
    let expect = format!(
        "{},{},{}:{},{},{}",
        h - 5,
        s.saturating_sub(30),
        v.saturating_sub(30),
        h + 5,
        s.saturating_add(30),
        v.saturating_add(30)
    );
    let r = post_json(
        addr,
        "/api/range",
        r#"{"side": "right", "x": 120.4, "y": 79.6}"#,
    );
    assert_eq!(r.status, 200, "{}", r.error());
    assert_eq!(r.json()["range"], expect.as_str());
    assert_eq!(r.json()["frame_k"], 0);
    match drain(&mut p).as_slice() {
        [Command::SetRange(spec)] => {
            assert_eq!(spec.ranges.len(), 1);
            assert_eq!(spec.ranges[0].to_string(), expect);
            assert!(spec.contains_rgb([230, 80, 30]) && !spec.contains_rgb([128, 128, 128]));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        get(addr, "/api/state").json()["console"]["range"],
        expect.as_str()
    );
    // The image corner: a clipped 5×5 grey patch; grey (128,128,128) has H 0, S 0, V 128, so
    // the hue wraps: 175..5.
    let r = post_json(addr, "/api/range", r#"{"side": "left", "x": -0.5, "y": 0}"#);
    assert_eq!(r.json()["range"], "175,0,98:5,30,158");
    drain(&mut p);
    for (body, msg) in [
        (
            r#"{"side": "left", "x": 159.5, "y": 3}"#,
            "/api/range: `x` = 159.5: the click is outside the left image (160x120 px: -0.5 <= x < 159.5)",
        ),
        (
            r#"{"side": "right", "x": 3, "y": -0.51}"#,
            "/api/range: `y` = -0.51: the click is outside the right image (160x120 px: -0.5 <= y < 119.5)",
        ),
        (
            r#"{"side": "middle", "x": 3, "y": 3}"#,
            "/api/range: `side` = \"middle\": must be \"left\" or \"right\"",
        ),
        (
            r#"{"side": "left", "y": 3}"#,
            "/api/range: missing `x` (the clicked column in pixels)",
        ),
        (
            r#"{"x": 3, "y": 3}"#,
            "/api/range: missing `side` (\"left\" or \"right\" with `x`, `y`, or `range`)",
        ),
        (
            r#"{"range": "1,2:3,4,5"}"#,
            "/api/range: `range` = \"1,2:3,4,5\": bad colour range \"1,2:3,4,5\": low: expected 3 comma-separated values, got 2",
        ),
        (
            r#"{"range": 5}"#,
            "/api/range: `range` = 5: must be a string \"H,S,V:H,S,V\" or a list",
        ),
        (r#"{"range": []}"#, ""),
    ] {
        let r = post_json(addr, "/api/range", body);
        assert_eq!(r.status, 400, "{body}");
        if !msg.is_empty() {
            assert_eq!(r.error(), msg, "{body}");
        }
    }
    assert!(drain(&mut p).is_empty(), "nothing applied on bad input");
    assert_eq!(
        get(addr, "/api/state").json()["console"]["range"],
        "175,0,98:5,30,158"
    );
    // Typed ranges, a union of two (reds), like --range.
    let r = post_json(
        addr,
        "/api/range",
        r#"{"range": ["0,100,100:10,255,255", "170,100,100:179,255,255"]}"#,
    );
    assert_eq!(r.status, 200, "{}", r.error());
    assert_eq!(
        r.json()["range"],
        "0,100,100:10,255,255 170,100,100:179,255,255"
    );
    assert_eq!(
        drain(&mut p),
        [Command::SetRange(
            ColorSpec::parse(&["0,100,100:10,255,255", "170,100,100:179,255,255"], false).unwrap()
        )]
    );
}

#[test]
fn posts_from_other_origins_or_not_json_are_refused() {
    // Expected: the console's documented CSRF rule (an Origin must be the page's own) and
    // 415 for a body that is not declared JSON.
    let (console, mut p, flag) = start(config(T));
    let addr = console.local_addr();
    let evil = [
        ("Origin", "http://evil.example"),
        ("Content-Type", "application/json"),
    ];
    for path in ["/api/halt", "/api/resume", "/api/gain"] {
        let r = request(addr, "POST", path, &evil, br#"{"gain": -0.3}"#);
        assert_eq!(r.status, 403, "{path}");
        assert!(
            r.error()
                .contains("cross-origin request from `http://evil.example` refused"),
            "{}",
            r.error()
        );
    }
    assert!(
        !flag.load(Ordering::SeqCst),
        "a cross-origin halt does not run the hook"
    );
    let own = format!("http://{addr}");
    let r = request(
        addr,
        "POST",
        "/api/gain",
        &[
            ("Origin", own.as_str()),
            ("Content-Type", "application/json"),
        ],
        br#"{"gain": -0.3}"#,
    );
    assert_eq!(r.status, 200, "the page's own origin is accepted");
    let r = request(
        addr,
        "POST",
        "/api/gain",
        &[("Content-Type", "text/plain")],
        br#"{"gain": -0.3}"#,
    );
    assert_eq!(r.status, 415);
    assert_eq!(
        r.error(),
        "/api/gain: the body must be sent with `Content-Type: application/json` (got `text/plain`)"
    );
    assert_eq!(drain(&mut p).len(), 1);
    // DNS rebinding: a foreign name for a loopback console is refused, for GETs too.
    let r = request(
        addr,
        "GET",
        "/api/state",
        &[("Host", "evil.example:8080")],
        b"",
    );
    assert_eq!(r.status, 403);
    assert_eq!(
        r.error(),
        format!(
            "Host `evil.example:8080` refused: this console listens on loopback only; use http://{addr}/"
        )
    );
    for host in ["localhost:1", "127.0.0.2", "[::1]:8080"] {
        let r = request(addr, "GET", "/api/state", &[("Host", host)], b"");
        assert_eq!(r.status, 200, "{host}");
    }
}

#[test]
fn unknown_paths_wrong_methods_and_oversized_requests() {
    // Expected: RFC 9110 statuses (404, 405 with Allow, 413) and the page's self-containment
    // (no external URL in it).
    let (console, _p, _) = start(config(T));
    let addr = console.local_addr();
    let page = get(addr, "/");
    assert_eq!(page.status, 200);
    assert_eq!(
        page.header("content-type"),
        Some("text/html; charset=utf-8")
    );
    let html = String::from_utf8(page.body).unwrap();
    assert!(html.contains("id=\"halt\"") && html.contains("new EventSource(\"/api/stream\")"));
    assert!(
        !html.contains("/*CONSOLE_") && !html.contains("http://") && !html.contains("https://"),
        "self-contained"
    );
    let r = get(addr, "/nope");
    assert_eq!(r.status, 404);
    assert!(
        r.error()
            .starts_with("no such path `/nope`; served: /, /api/state"),
        "{}",
        r.error()
    );
    let r = get(addr, "/api/halt");
    assert_eq!((r.status, r.header("allow")), (405, Some("POST")));
    assert_eq!(r.error(), "GET /api/halt is not served; use POST");
    let r = request(addr, "DELETE", "/api/state", &[], b"");
    assert_eq!((r.status, r.header("allow")), (405, Some("GET")));
    let big = vec![b' '; 5000];
    let r = request(
        addr,
        "POST",
        "/api/gain",
        &[("Content-Type", "application/json")],
        &big,
    );
    assert_eq!(r.status, 413);
    assert_eq!(
        r.error(),
        "body of 5000 bytes exceeds the limit of 4096 bytes"
    );
}

#[test]
fn a_loop_that_does_not_poll_fills_the_queue_and_a_finished_loop_is_reported() {
    // Expected: the bounded queue of 32 commands (hub::COMMAND_QUEUE), then 503.
    let (console, p, flag) = start(config(T));
    let addr = console.local_addr();
    for i in 0..32 {
        assert_eq!(
            post_json(addr, "/api/controller", r#"{"name": "pid"}"#).status,
            200,
            "{i}"
        );
    }
    let r = post_json(addr, "/api/controller", r#"{"name": "pid"}"#);
    assert_eq!(r.status, 503);
    assert_eq!(
        r.error(),
        "/api/controller: the loop has 32 commands it has not taken yet; nothing was queued"
    );
    // Halt still runs its hook when the queue is full.
    let r = request(addr, "POST", "/api/halt", &[], b"");
    assert_eq!(
        (r.status, r.json()["queued"].clone()),
        (200, Value::Bool(false))
    );
    assert!(flag.load(Ordering::SeqCst));
    drop(p);
    let r = post_json(addr, "/api/gain", r#"{"gain": -0.3}"#);
    assert_eq!(r.status, 503);
    assert_eq!(
        r.error(),
        "/api/gain: the loop is no longer running; nothing was queued"
    );
}

#[test]
fn the_stream_sends_one_event_per_sample_resumes_and_reports_gaps() {
    // Expected: WHATWG EventSource framing (id/data lines, blank line), ids = publish order,
    // Last-Event-ID resumption, and a gap of (oldest kept − requested) samples with a history
    // of 8.
    let mut cfg = config(T);
    cfg.limits.history = 8;
    let (console, mut p, _) = start(cfg);
    let addr = console.local_addr();
    let mut sse = StreamReader::open(addr, "/api/stream", &[]);
    assert_eq!(sse.status, 200);
    assert_eq!(sse.header("content-type"), Some("text/event-stream"));
    wait_for("the stream client", SECS, || {
        console.stats().stream_clients == 1
    });
    for k in 0..5 {
        p.publish(&sample(k));
    }
    let mut last = Value::Null;
    for k in 0..5u64 {
        let ev = sse.next_event(SECS);
        assert_eq!(ev[0], ("id".to_string(), k.to_string()));
        assert_eq!(ev.len(), 2, "id and one data line: {ev:?}");
        last = serde_json::from_str(&ev[1].1).unwrap();
        assert_eq!(
            (last["seq"].as_u64(), last["k"].as_u64()),
            (Some(k), Some(k))
        );
    }
    // The stream's event is /api/state's sample, key for key.
    assert_eq!(get(addr, "/api/state").json()["sample"], last);
    p.publish(&sample(5));
    assert_eq!(sse.next_event(SECS)[0].1, "5");
    // Reconnect after id 2: samples 3, 4, 5 again.
    let mut again = StreamReader::open(addr, "/api/stream", &[("Last-Event-ID", "2")]);
    for k in 3..6u64 {
        assert_eq!(again.next_event(SECS)[0].1, k.to_string());
    }
    // 14 samples published, 8 kept (6..=13): resuming after 0 misses 1..=5.
    for k in 6..14 {
        p.publish(&sample(k));
    }
    let mut late = StreamReader::open(addr, "/api/stream", &[("Last-Event-ID", "0")]);
    let gap = late.next_event(SECS);
    assert_eq!(gap[0], ("event".to_string(), "gap".to_string()));
    assert_eq!(gap[1].1, r#"{"missed":5}"#);
    assert_eq!(late.next_event(SECS)[0].1, "6");
}

#[test]
fn mjpeg_parts_are_jpegs_with_the_overlays_and_are_made_only_while_watched() {
    // Expected: multipart/x-mixed-replace framing (RFC 2046 §5.1: delimiter, part headers,
    // body, CRLF); the decoded JPEG (image crate's decoder) has the image's size, the
    // background's grey away from overlays and the ring's green at the blob's equivalent
    // radius √(area/π) + 2 px.
    let (console, mut p, _) = start(config(T));
    let addr = console.local_addr();
    // Nobody watches: no images are asked for, and none is drawn even if the loop sends one.
    assert!(!p.wants_frames());
    let (l, r) = views(picture(), Overlay::default());
    p.publish_frames(0, l, r);
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        console.stats().frames_rendered,
        0,
        "nothing drawn without a client"
    );
    let mut mj = StreamReader::open(addr, "/left.mjpg", &[]);
    assert_eq!(mj.status, 200);
    assert_eq!(
        mj.header("content-type"),
        Some("multipart/x-mixed-replace; boundary=sightlineframe")
    );
    wait_for("the console to ask for images", SECS, || p.wants_frames());
    let grey = RgbImage::from_pixel(160, 120, image::Rgb([100, 100, 100]));
    let overlay = Overlay {
        blob: Some(BlobMark {
            centroid: [80.0, 60.0],
            bbox: [70, 50, 21, 21],
            area: 314, // r = 10 → ring at ≈ 12 px
        }),
        search_window: None,
        optical_axis: None,
    };
    for k in 1..=3u64 {
        wait_for("the next request for images", SECS, || p.wants_frames());
        let (l, r) = views(grey.clone(), overlay);
        p.publish_frames(k, l, r);
        let (headers, jpeg) = mj.next_part(SECS);
        assert_eq!(
            headers[0],
            ("content-type".to_string(), "image/jpeg".to_string())
        );
        let img = image::load_from_memory(&jpeg).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (160, 120));
        let far = img.get_pixel(10, 10).0;
        assert!(
            far.iter().all(|&c| c.abs_diff(100) <= 6),
            "background {far:?}"
        );
        let ring = img.get_pixel(92, 60).0;
        assert!(
            ring[1] > ring[0] + 60 && ring[1] > ring[2] + 60,
            "green ring {ring:?}"
        );
    }
    // The server counts a part as sent after writing it, so the client may read the third part
    // before the count moves (seen once: frames_sent 2 right after the third part arrived).
    wait_for("the third part counted as sent", SECS, || {
        console.stats().frames_sent >= 3
    });
    let st = console.stats();
    assert!(
        st.frames_rendered >= 3 && st.frames_sent >= 3 && st.mjpeg_clients == 1,
        "{st:?}"
    );
    // The left image of the latest pair is in the state, with its overlay.
    let cam = &get(addr, "/api/state").json()["console"]["cameras"]["left"];
    assert_eq!(
        (cam["k"].as_u64(), cam["width"].as_u64()),
        (Some(3), Some(160))
    );
    assert_eq!(cam["overlay"]["blob"]["area"], 314);
    drop(mj);
    wait_for("the MJPEG client to go", SECS, || {
        console.stats().mjpeg_clients == 0
    });
    wait_for("the console to stop asking for images", SECS, || {
        !p.wants_frames()
    });
}

#[test]
fn connections_beyond_the_limit_are_refused_with_503() {
    // Expected: Limits::max_clients = 2 → the third simultaneous connection is refused.
    let mut cfg = config(T);
    cfg.limits.max_clients = 2;
    let (console, _p, _) = start(cfg);
    let addr = console.local_addr();
    let _a = StreamReader::open(addr, "/api/stream", &[]);
    let _b = StreamReader::open(addr, "/left.mjpg", &[]);
    wait_for("two clients", SECS, || console.stats().connections == 2);
    let r = get(addr, "/api/state");
    assert_eq!(r.status, 503);
    assert_eq!(
        r.error(),
        "too many clients: 2 connections are open (the limit)"
    );
    assert_eq!(console.stats().rejected, 1);
}

#[test]
fn a_stalled_stream_client_costs_no_sample_to_anyone() {
    // Expected: with a client that never reads, every publish returns, and a reading client
    // still receives all 3000 samples in order (ids 0..2999), none lost.
    let mut cfg = config(T);
    cfg.limits.io_timeout = Duration::from_secs(1);
    let (console, mut p, _) = start(cfg);
    let addr = console.local_addr();
    let _stalled = StreamReader::open(addr, "/api/stream", &[]);
    let mut reader = StreamReader::open(addr, "/api/stream", &[]);
    wait_for("two stream clients", SECS, || {
        console.stats().stream_clients == 2
    });
    let n = 3000u64;
    let consumer = std::thread::spawn(move || {
        let mut ids = Vec::new();
        let deadline = std::time::Instant::now() + Duration::from_secs(60);
        while ids.len() < n as usize {
            assert!(
                std::time::Instant::now() < deadline,
                "only {} of {n} samples arrived in 60 s",
                ids.len()
            );
            let ev = reader.next_event(SECS);
            if ev[0].0 == "id" {
                ids.push(ev[0].1.parse::<u64>().unwrap());
            }
        }
        ids
    });
    for k in 0..n {
        p.publish(&sample(k));
        if k % 100 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    // The last samples may wait in the pending buffer (the reader held the ring at that
    // publish): the end of a run delivers them. This once hung the test when it did not.
    p.flush();
    let ids = consumer.join().unwrap();
    assert_eq!(ids, (0..n).collect::<Vec<_>>());
    let st = console.stats();
    assert_eq!((st.samples, st.samples_lost), (n, 0), "{st:?}");
}

#[test]
fn bad_configurations_are_refused_naming_the_field() {
    // Expected: ConsoleConfig::validate's documented domains.
    let mut cfg = config(T);
    cfg.sample_time = f64::NAN;
    let e = Console::start(cfg, HaltHook::callback(|| {}))
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "console: `sample_time` = NaN: must be finite and > 0 (s)"
    );
    let mut cfg = config(T);
    cfg.joints = 9;
    let e = Console::start(cfg, HaltHook::callback(|| {}))
        .unwrap_err()
        .to_string();
    assert_eq!(e, "console: `joints` = 9: must be in 1..=8");
    let mut cfg = config(T);
    cfg.controllers[1].name = "dismc".into();
    let e = Console::start(cfg, HaltHook::callback(|| {}))
        .unwrap_err()
        .to_string();
    assert_eq!(e, "console: `controllers.name` = \"dismc\": is given twice");
    let mut cfg = config(T);
    cfg.limits.jpeg_quality = 0;
    let e = Console::start(cfg, HaltHook::callback(|| {}))
        .unwrap_err()
        .to_string();
    assert_eq!(e, "console: `limits.jpeg_quality` = 0: must be in 1..=100");
    // A port in use.
    let (c, _p, _) = start(config(T));
    let mut cfg = config(T);
    cfg.addr = c.local_addr();
    let e = Console::start(cfg, HaltHook::callback(|| {}))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&format!("console: cannot listen on {}: ", c.local_addr())),
        "{e}"
    );
}
