//! The console in a real headless Chromium (Debian's `chromium`), against a synthetic loop that
//! publishes samples and images and polls commands like the live tracker. Skips, saying so,
//! when no Chromium is installed (`.ci/run` installs it).
//!
//! Expected values: the acceptance list (images update, plots receive samples, halt
//! stops the head, clicking the ball sets a range that still finds it), the page's documented
//! refusal of out-of-bound gains, and the loop's own report of what it applied.

mod support;

use std::sync::atomic::Ordering;

use sightline_browser::{Chromium, find_chromium};
use support::page_checks::{self, HeadProbe};
use support::synthetic::SyntheticRig;

impl HeadProbe for SyntheticRig {
    fn speed(&self) -> f64 {
        self.shared.head_speed()
    }
    fn halt_flag(&self) -> bool {
        self.halt_flag.load(Ordering::SeqCst)
    }
}

#[test]
fn the_page_shows_the_loop_and_its_controls_steer_it() {
    let Some(bin) = find_chromium() else {
        eprintln!(
            "SKIPPED: no Chromium found (set SIGHTLINE_CHROMIUM, or `apt-get install chromium`)"
        );
        return;
    };
    let artefacts = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("console-browser");
    let mut cfg = support::config(0.1);
    cfg.title = "synthetic loop (browser test)".into();
    // At most 3 minutes of samples: bounded even if the browser never connects.
    let rig = SyntheticRig::start(cfg, 1800);
    let addr = rig.console.local_addr();
    let base = rig.console.url();

    let chrome = Chromium::launch(&bin, &artefacts, (1280, 900)).unwrap();
    let mut page = chrome.page().unwrap();

    page_checks::images_and_plots_update(&mut page, &base);
    page_checks::gain_field_and_controller_switch(&mut page, addr);
    let shared = rig.shared.clone();
    let learned = page_checks::click_the_ball_sets_a_range_that_finds_it(
        &mut page,
        addr,
        support::DEMO_RANGE,
        &|shown: &str| {
            let applied = shared.range.lock().unwrap().clone();
            applied.is_some_and(|spec| {
                spec.ranges
                    .iter()
                    .map(|r| r.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
                    == shown
            }) && shared.found_since_range.load(Ordering::SeqCst) >= 10
        },
    );
    page_checks::halt_stops_the_head_and_resume_restarts_it(&mut page, &rig);

    page_checks::final_picture(&mut page, &artefacts, &learned);
    let stats = rig.console.stats();
    assert!(
        stats.frames_sent >= 4 && stats.samples_lost == 0,
        "{stats:?}"
    );
    eprintln!("console stats: {stats:?}");
    drop(page);
    drop(chrome);
}
