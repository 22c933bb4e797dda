//! The browser checks of issue 13, written against what any run serving the console shows:
//! the page, `/api/state`, and a probe of the head. The synthetic loop implements the probe
//! here; a twin-driven run implements it with the emulated PTU's reported speed.

use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use serde_json::Value;
use sightline_browser::Page;

use super::get;

/// What the checks need to know about the head being driven.
pub trait HeadProbe {
    /// The head's current speed |θ̇| (rad/s) as the head reports it.
    fn speed(&self) -> f64;
    /// Whether the halt path (the flag Ctrl-C also sets) has been taken.
    fn halt_flag(&self) -> bool;
}

/// How long any one check may wait (2 shared cores, a debug build, a browser).
pub const WAIT: Duration = Duration::from_secs(60);

/// A JS helper: a hash of an `<img>`'s current pixels (drawn onto a canvas), `null` until the
/// image has a frame.
const IMG_HASH: &str = "window.__imgHash = (id) => { const i = document.getElementById(id); \
    if (!i || !i.naturalWidth) return null; const c = document.createElement('canvas'); \
    c.width = i.naturalWidth; c.height = i.naturalHeight; const x = c.getContext('2d'); \
    x.drawImage(i, 0, 0); const d = x.getImageData(0, 0, c.width, c.height).data; \
    let h = 7; for (let k = 0; k < d.length; k += 3) h = (Math.imul(h, 31) + d[k]) | 0; return h; }; \
    window.__linePixels = (id) => { const c = document.getElementById(id); \
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0; \
    for (let k = 0; k < d.length; k += 4) if (d[k + 2] > 200 && d[k] < 140) n++; return n; }; true";

/// Load the page and check that both images update and the plots receive samples.
pub fn images_and_plots_update(page: &mut Page, base: &str) {
    page.navigate(base).unwrap();
    page.eval(IMG_HASH).unwrap();
    for side in ["left", "right"] {
        let first = page
            .wait_until(
                &format!("__imgHash('{side}')"),
                WAIT,
                &format!("a first {side} frame"),
            )
            .unwrap();
        // A later frame differs: the ball and the backdrop move (pixel hash of the decoded image).
        page.wait_until(
            &format!(
                "(() => {{ const h = __imgHash('{side}'); return h !== null && h !== {first}; }})()"
            ),
            WAIT,
            &format!("the {side} image to change"),
        )
        .unwrap();
    }
    let n0 = page
        .wait_until(
            "window.sightline.samples >= 10 && window.sightline.samples",
            WAIT,
            "10 samples",
        )
        .unwrap()
        .as_f64()
        .unwrap();
    page.wait_until(
        &format!("window.sightline.samples > {n0} && window.sightline.drawn > 0"),
        WAIT,
        "more samples and a plot redraw",
    )
    .unwrap();
    // The error plot has drawn its series (pixels of its line colour #4fc3f7 over the dark
    // background), the rates plot too, and the numbers panel shows a sample.
    page.wait_until(
        "__linePixels('plot-error') > 40",
        WAIT,
        "the error plot's line",
    )
    .unwrap();
    page.wait_until(
        "__linePixels('plot-rates') > 40",
        WAIT,
        "the rate plot's line",
    )
    .unwrap();
    let k = page
        .eval("document.getElementById('n-k').textContent")
        .unwrap();
    assert_ne!(k, Value::from("–"), "the numbers panel shows the sample");
}

/// Click the ball in the left image (where `/api/state` says the tracker sees it) and check
/// that the learned range is shown and used, and still finds the ball (`still_found` reports
/// whether the loop finds the ball with the range it was given).
pub fn click_the_ball_sets_a_range_that_finds_it(
    page: &mut Page,
    addr: SocketAddr,
    initial_range: &str,
    still_found: &dyn Fn(&str) -> bool,
) -> String {
    let state = get(addr, "/api/state").json();
    let cam = &state["console"]["cameras"]["left"];
    let c = &cam["overlay"]["blob"]["centroid"];
    let (cx, cy) = (
        c[0].as_f64().expect("a blob in the left image"),
        c[1].as_f64().unwrap(),
    );
    let (w, h) = (
        cam["width"].as_f64().unwrap(),
        cam["height"].as_f64().unwrap(),
    );
    let before = page.eval("window.sightline.messages.length").unwrap();
    let [l, t, rw, rh] = page.element_rect("#left").unwrap();
    // Pixel centres at integers: pixel x covers [x − 0.5, x + 0.5).
    let (px, py) = (l + (cx + 0.5) * rw / w, t + (cy + 0.5) * rh / h);
    page.click_at(px, py).unwrap();
    let shown = page
        .wait_until(
            "window.sightline.lastRange",
            WAIT,
            "the learned range to be shown",
        )
        .unwrap();
    let shown = shown.as_str().unwrap().to_string();
    assert_ne!(
        shown, initial_range,
        "a range learned from the ball, not the initial one"
    );
    let text = page
        .eval("document.getElementById('range').textContent")
        .unwrap();
    assert_eq!(text, Value::from(shown.as_str()));
    assert!(
        page.eval(&format!(
            "window.sightline.messages.slice({before}).every(m => !m.bad)"
        ))
        .unwrap()
            == Value::Bool(true),
        "no error message: {:?}",
        page.eval("window.sightline.messages").unwrap()
    );
    super::wait_for("the loop to find the ball with the new range", WAIT, || {
        still_found(&shown)
    });
    assert_eq!(
        get(addr, "/api/state").json()["console"]["range"],
        Value::from(shown.as_str())
    );
    shown
}

/// Click halt: the halt flag is set at once and the head's speed goes to zero; the page shows
/// `HALTED`. Then resume: the head moves again.
pub fn halt_stops_the_head_and_resume_restarts_it(page: &mut Page, head: &dyn HeadProbe) {
    super::wait_for("the head to move before the halt", WAIT, || {
        head.speed() > 0.0
    });
    page.click_element("#halt").unwrap();
    super::wait_for("the halt flag", WAIT, || head.halt_flag());
    super::wait_for("the head's speed to be zero", WAIT, || head.speed() == 0.0);
    page.wait_until(
        "document.getElementById('status').textContent === 'HALTED'",
        WAIT,
        "the page to show HALTED",
    )
    .unwrap();
    // Stays stopped over several samples.
    more_samples(page, 5);
    assert_eq!(head.speed(), 0.0, "the head stays stopped while halted");
    page.click_element("#resume").unwrap();
    super::wait_for("the halt flag to clear", WAIT, || !head.halt_flag());
    super::wait_for("the head to move again", WAIT, || head.speed() > 0.0);
    page.wait_until(
        "document.getElementById('status').textContent !== 'HALTED'",
        WAIT,
        "the page to leave HALTED",
    )
    .unwrap();
}

/// The gain field refuses a value outside the shown bound without sending it, and sends one
/// inside; the controller switch sends the selected controller.
pub fn gain_field_and_controller_switch(page: &mut Page, addr: SocketAddr) {
    let before = get(addr, "/api/state").json()["console"]["stats"]["commands"]
        .as_u64()
        .unwrap();
    page.eval("document.getElementById('gain').value = '-5'; true")
        .unwrap();
    page.click_element("#set-gain").unwrap();
    page.wait_until(
        "(() => { const m = window.sightline.messages; return m.length && m[m.length - 1].bad \
         && m[m.length - 1].text.startsWith('refused'); })()",
        WAIT,
        "the page to refuse an out-of-bound gain",
    )
    .unwrap();
    let after = get(addr, "/api/state").json()["console"]["stats"]["commands"]
        .as_u64()
        .unwrap();
    assert_eq!(after, before, "a refused gain is not sent");
    page.eval("document.getElementById('gain').value = '-0.3'; true")
        .unwrap();
    page.click_element("#set-gain").unwrap();
    page.wait_until(
        "window.sightline.last && window.sightline.last.gain === -0.3",
        WAIT,
        "the loop to run with g = -0.3",
    )
    .unwrap();
    page.eval("document.getElementById('controller').value = 'pid'; true")
        .unwrap();
    page.click_element("#switch").unwrap();
    page.wait_until(
        "window.sightline.last && window.sightline.last.controller === 'pid'",
        WAIT,
        "the loop to run pid",
    )
    .unwrap();
    page.eval("document.getElementById('controller').value = 'dismc'; true")
        .unwrap();
    page.click_element("#switch").unwrap();
    page.wait_until(
        "window.sightline.last && window.sightline.last.controller === 'dismc'",
        WAIT,
        "the loop to run dismc again",
    )
    .unwrap();
}

/// Wait until the page has received `count` more samples than it has now.
fn more_samples(page: &mut Page, count: usize) {
    let n = page
        .eval("window.sightline.samples")
        .unwrap()
        .as_f64()
        .unwrap();
    page.wait_until(
        &format!("window.sightline.samples > {n} + {count}"),
        WAIT,
        &format!("{count} more samples"),
    )
    .unwrap();
}

/// Save a screenshot of the page to `path` (PNG) and return its size in bytes.
pub fn screenshot(page: &mut Page, path: &Path) -> usize {
    let png = page.screenshot_png().unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, &png).unwrap();
    png.len()
}

/// After the checks: let the plots fill again (40 more samples), save the picture as
/// `artefacts/console.png` (printed with the range the click learned), and check that the page
/// raised no JavaScript exception.
pub fn final_picture(page: &mut Page, artefacts: &Path, learned: &str) {
    more_samples(page, 40);
    let shot = artefacts.join("console.png");
    let bytes = screenshot(page, &shot);
    eprintln!(
        "screenshot: {} ({bytes} bytes); learned range {learned}",
        shot.display()
    );
    assert!(
        page.exceptions().is_empty(),
        "JavaScript exceptions: {:?}",
        page.exceptions()
    );
}
