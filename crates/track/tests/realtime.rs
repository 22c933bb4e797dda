//! The real-time runner. Timing is a property of an idle machine, so the deadline check is
//! `#[ignore]`d; run it with
//! `cargo test --release -p sightline-track --test realtime -- --ignored`.

use std::sync::atomic::{AtomicBool, Ordering};

use sightline_track::{Clock, SimulatedClock, TrackScene, WallClock, run_tracking};

fn scene(steps: usize, t: f64) -> TrackScene {
    let mut s = TrackScene::demo().unwrap();
    s.spec.run.steps = steps;
    s.spec.run.sample_time = t;
    s
}

#[test]
fn wall_clock_counts_steps_and_a_stop_flag_ends_the_run_with_the_trace_so_far() {
    // No timing assertion: only the bookkeeping. The stop flag is set by the observer at
    // frame 3, so frames 0..=3 are processed, rows 0..=3 recorded plus the final row.
    let s = scene(20, 0.01);
    let stop = AtomicBool::new(false);
    let mut clock = WallClock::new(0.01);
    let mut src = s.source();
    let mut loc = s.localizer().unwrap();
    let run = run_tracking(
        s.closed_loop(0).unwrap(),
        &mut src,
        &mut loc,
        &s.options(),
        &mut clock,
        Some(&stop),
        &mut |ev| {
            if ev.k == 3 {
                stop.store(true, Ordering::SeqCst);
            }
        },
    )
    .unwrap();
    assert!(run.summary.interrupted);
    assert_eq!(run.summary.frames, 4);
    // rows k = 0..=3 from steps, then the final row k = 4 (u empty)
    assert_eq!(run.trace.rows.len(), 5);
    assert!(run.trace.rows.last().unwrap().u.is_none());
    let st = run.summary.realtime.unwrap();
    assert_eq!(st.steps, 4);
    assert!(st.max_lateness_ms >= 0.0 && st.jitter_p99_ms >= 0.0);
    assert!(SimulatedClock.stats().is_none());
}

#[test]
#[ignore = "timing property: needs an idle machine and a release build"]
fn realtime_at_50_ms_for_100_steps_misses_no_deadline() {
    // Expected (issue 6 acceptance): no missed deadline at T = 0.05 s over 100 steps.
    let s = scene(100, 0.05);
    let mut clock = WallClock::new(0.05);
    let mut src = s.source();
    let mut loc = s.localizer().unwrap();
    let run = run_tracking(
        s.closed_loop(0).unwrap(),
        &mut src,
        &mut loc,
        &s.options(),
        &mut clock,
        None,
        &mut |_| {},
    )
    .unwrap();
    let st = run.summary.realtime.unwrap();
    eprintln!("{st:?}");
    assert_eq!(st.steps, 101);
    assert_eq!(st.missed_deadlines, 0, "{st:?}");
}
