//! Issue 13's browser test against a **twin-driven run**: the digital twin in-process on
//! 127.0.0.1 (its emulated FLIR D46 over loopback TCP, its MJPEG cameras), a live session with
//! the console on 127.0.0.1:0, the page in Debian's headless Chromium. Skips, saying so, when no
//! Chromium is installed (`.ci/run` installs it).
//!
//! Expected values: the acceptance list: both images update, the plots receive
//! samples, clicking **halt** makes the emulated unit report zero speed (read from the twin's
//! emulator) and the loop publish `u = 0` while held, resume moves it again, clicking the ball
//! sets a range the loop then finds the ball with; plus the page's documented refusal of an
//! out-of-bound gain and the loop's own report of the controller and gain it runs.
//! Scene: tests/data/twin_console.toml (the ball swings 10° every 20 s, so the head keeps
//! moving).

mod common;
#[path = "../../console/tests/support/mod.rs"]
mod support;

use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use common::{color, serial};
use sightline_browser::{Chromium, find_chromium};
use sightline_head::Mounted;
use sightline_live::{PairingOptions, SourceUri};
use sightline_ptu::open::{OpenOptions, open};
use sightline_rig::{
    ConsoleOptions, LatencyCheck, LiveEvent, LiveOptions, LiveSession, load_calibration,
};
use sightline_sim::ControllerSpec;
use sightline_twin::{Twin, TwinHandle, TwinOptions, TwinScene};
use support::page_checks::{self, HeadProbe};

struct TwinProbe<'a> {
    twin: &'a TwinHandle,
    console: SocketAddr,
    /// Held samples seen, each checked to command `u = 0`.
    held_samples: AtomicUsize,
}

impl HeadProbe for TwinProbe<'_> {
    /// The emulated unit's actual speed, as its emulator reports it.
    fn speed(&self) -> f64 {
        let r = self.twin.unit().unit_rates;
        r[0].hypot(r[1])
    }
    /// The loop's own report: the latest sample says the head is held; then it commands zero.
    fn halt_flag(&self) -> bool {
        let state = support::get(self.console, "/api/state").json();
        let s = &state["sample"];
        let held = s["halted"] == serde_json::Value::Bool(true);
        if held {
            let u = s["u_rad_s"].as_array().unwrap();
            assert!(
                u.iter().all(|v| v.as_f64() == Some(0.0)),
                "held but commanding: {s}"
            );
            self.held_samples.fetch_add(1, Ordering::SeqCst);
        }
        held
    }
}

/// What the observer saw: the range the loop applied last and the fresh pairs it found the
/// ball in since.
#[derive(Default)]
struct Seen {
    range: Mutex<Option<String>>,
    found_since_range: AtomicUsize,
}

#[test]
fn the_console_shows_a_twin_run_and_its_halt_stops_the_emulated_unit() {
    let Some(bin) = find_chromium() else {
        eprintln!(
            "SKIPPED: no Chromium found (set SIGHTLINE_CHROMIUM, or `apt-get install chromium`)"
        );
        return;
    };
    let _serial = serial();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/twin_console.toml");
    let twin = Twin::start(TwinOptions::new(TwinScene::from_file(&scene).unwrap()).on_free_ports())
        .unwrap();
    let (rig, _) = load_calibration(&twin.calib_url()).unwrap();
    // Chromium first: its start-up competes for the two cores with the loop otherwise.
    let artefacts = Path::new(env!("CARGO_TARGET_TMPDIR")).join("console-twin");
    let chrome = Chromium::launch(&bin, &artefacts, (1280, 900)).unwrap();
    let mut page = chrome.page().unwrap();
    // T = 0.3 s with the twin's 10 fps cameras: a pair may be up to 600 ms old (2T) before it
    // is stale, room for a debug build and a browser on two shared cores.
    let mut o = LiveOptions::new(0.3, color());
    // Bounded: at most 4 minutes even if the browser never connects (stopped when done).
    o.duration = Some(240.0);
    o.controller = ControllerSpec::paper_dismc();
    // A debug build sharing two cores with Chromium starting up: a sample may overrun by more
    // than the default bound (T) without anything being wrong with the loop.
    o.watchdog = Some(2.0);
    o.latency_check = Some(LatencyCheck {
        insist: true,
        ..LatencyCheck::default()
    });
    let uri = |u: String| SourceUri::parse(&format!("{u}#timeout_ms=1000&reconnect=3")).unwrap();
    let unit = open(&twin.ptu_device(), &OpenOptions::default()).unwrap();
    let head = Mounted::new(unit, twin.mount().clone()).unwrap();
    let session = LiveSession::open_rig(
        head,
        &uri(twin.left_url()),
        Some(&uri(twin.right_url())),
        rig,
        PairingOptions::default(),
        o,
    )
    .unwrap();
    let mut c = ConsoleOptions::new("127.0.0.1:0");
    c.alternatives = vec![ControllerSpec::paper_pid()];
    c.title = "twin-driven live run (browser test)".into();
    let (session, console) = session.serve_console(&c).unwrap();
    let addr = console.local_addr();
    let base = console.url();

    let stop = Arc::new(AtomicBool::new(false));
    let seen = Arc::new(Seen::default());
    let run = {
        let (stop, seen) = (stop.clone(), seen.clone());
        std::thread::spawn(move || {
            let out = session.run(Some(&stop), &mut |ev| match ev {
                LiveEvent::Info(m) => {
                    eprintln!("{ev}");
                    if let Some((_, r)) = m.split_once("colour range set to ") {
                        *seen.range.lock().unwrap() = Some(r.to_string());
                        seen.found_since_range.store(0, Ordering::SeqCst);
                    }
                }
                LiveEvent::Sample(s) => {
                    if s.fresh && s.mode == "track" {
                        seen.found_since_range.fetch_add(1, Ordering::SeqCst);
                    }
                }
                other => eprintln!("{other}"),
            });
            if let Some(e) = &out.0.error {
                eprintln!("the run stopped: {e}");
            }
            out
        })
    };

    page_checks::images_and_plots_update(&mut page, &base);
    page_checks::gain_field_and_controller_switch(&mut page, addr);
    let learned = page_checks::click_the_ball_sets_a_range_that_finds_it(
        &mut page,
        addr,
        common::RANGE,
        &|shown: &str| {
            seen.range.lock().unwrap().as_deref() == Some(shown)
                && seen.found_since_range.load(Ordering::SeqCst) >= 10
        },
    );
    let probe = TwinProbe {
        twin: &twin,
        console: addr,
        held_samples: AtomicUsize::new(0),
    };
    page_checks::halt_stops_the_head_and_resume_restarts_it(&mut page, &probe);
    assert!(probe.held_samples.load(Ordering::SeqCst) >= 1);

    page_checks::final_picture(&mut page, &artefacts, &learned);
    let state = support::get(addr, "/api/state").json();
    let sample = &state["sample"];
    // Issue 14's console line: the measured latency against the running gain's margin.
    assert!(
        sample["latency_ms"].as_f64().is_some_and(|l| l > 0.0),
        "{sample}"
    );
    assert!(sample["latency_within_margin"].is_boolean(), "{sample}");
    let stats = console.stats();
    eprintln!("console stats: {stats:?}");
    assert!(
        stats.frames_sent >= 4 && stats.samples_lost == 0,
        "{stats:?}"
    );
    drop(page);
    drop(chrome);

    stop.store(true, Ordering::SeqCst);
    let (run, head) = run.join().unwrap();
    assert!(run.error.is_none(), "{:?}", run.error);
    assert!(run.summary.halt.halted && head.is_some());
    drop(console);
}
