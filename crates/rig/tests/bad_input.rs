//! Bad input to the live session: a one-line error naming what is wrong (or a stated warning
//! where running on is safe), and the head halted. Expected messages are the library's own
//! (the rules of issue 11 "Bad input") and `sightline-live`'s size check.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use image::imageops::FilterType;
use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase};
use sightline_live::{PairingOptions, SourceUri};
use sightline_rig::{LiveSession, RigError};

/// A head that counts its halts (delegating everything to the real driver).
struct Counting<H> {
    inner: H,
    halts: Arc<AtomicUsize>,
}

impl<H: Head> Head for Counting<H> {
    fn info(&self) -> &HeadInfo {
        self.inner.info()
    }
    fn limits(&self) -> &[JointLimits] {
        self.inner.limits()
    }
    fn time_base(&self) -> TimeBase {
        self.inner.time_base()
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.inner.read_state(out)
    }
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        self.inner.apply_rates(rates, dt)
    }
    fn apply_and_read(
        &mut self,
        r: &[f64],
        dt: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        self.inner.apply_and_read(r, dt, out)
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        self.halts.fetch_add(1, Ordering::SeqCst);
        self.inner.halt()
    }
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        self.inner.max_acceleration()
    }
}

fn counting(
    flir: &Flir,
) -> (
    Counting<Box<dyn sightline_ptu::open::PtuHead>>,
    Arc<AtomicUsize>,
) {
    let halts = Arc::new(AtomicUsize::new(0));
    (
        Counting {
            inner: flir.open(),
            halts: halts.clone(),
        },
        halts,
    )
}

fn half(img: &image::RgbImage) -> image::RgbImage {
    image::imageops::resize(img, img.width() / 2, img.height() / 2, FilterType::Triangle)
}

fn run_folders(
    pair: &(image::RgbImage, image::RgbImage),
    fps: f64,
    t: f64,
    flir: &Flir,
) -> (sightline_rig::LiveRun, Arc<AtomicUsize>) {
    let dir = tempdir("bad");
    let (l, r) = jpeg_folders(&dir, pair, 1);
    let (lu, ru) = dir_uris(&l, &r, fps);
    let (head, halts) = counting(flir);
    let s = LiveSession::open(
        head,
        &lu,
        Some(&ru),
        &calib(),
        PairingOptions::default(),
        options(t, 1.0),
    )
    .unwrap();
    let (run, _) = s.run(None, &mut |_| {});
    (run, halts)
}

#[test]
fn frames_of_another_size_than_the_calibration_are_refused() {
    let _serial = serial();
    let flir = Flir::serve("");
    let small = (half(&demo_pair().0), half(&demo_pair().1));
    let (run, halts) = run_folders(&small, 20.0, 0.1, &flir);
    let e = run.error.expect("refused");
    assert_eq!(
        e.to_string(),
        "stereo pair 0/0: frames are 320x240, the calibration is for 640x480"
    );
    assert!(run.trace.rows.is_empty());
    assert!(run.summary.halt.halted && halts.load(Ordering::SeqCst) >= 1);
}

#[test]
fn left_and_right_of_different_sizes_are_refused() {
    let _serial = serial();
    let flir = Flir::serve("");
    let mixed = (demo_pair().0.clone(), half(&demo_pair().1));
    let (run, halts) = run_folders(&mixed, 20.0, 0.1, &flir);
    let e = run.error.expect("refused");
    assert_eq!(
        e.to_string(),
        "stereo pair 0/0: the left frame is 640x480 but the right is 320x240"
    );
    assert!(halts.load(Ordering::SeqCst) >= 1);
}

#[test]
fn a_sample_time_shorter_than_the_frame_period_is_a_warning_twice_that_an_error() {
    let _serial = serial();
    let flir = Flir::serve("");
    // 8 fps = 125 ms > T = 0.1 s: runs on, warned; samples without a new pair reuse one.
    let (run, _) = run_folders(demo_pair(), 8.0, 0.1, &flir);
    assert!(run.error.is_none(), "{:?}", run.error);
    // Exactly one frame-period warning (a latency warning may join it on a loaded machine:
    // the options insist, see common::options).
    let period: Vec<&String> = run
        .summary
        .warnings
        .iter()
        .filter(|w| !w.contains("UNSTABLE: tracking anyway"))
        .collect();
    assert_eq!(period.len(), 1, "{:?}", run.summary.warnings);
    assert!(
        period[0].starts_with(
            "sample time 0.1 s is shorter than the frame period 125.0 ms: samples without a \
             new pair reuse the previous one"
        ),
        "{}",
        period[0]
    );
    assert!(run.summary.frames.reused_samples > 0);
    // 4 fps = 250 ms ≥ 2T = 200 ms: every frame would be stale when used.
    let (run, halts) = run_folders(demo_pair(), 4.0, 0.1, &flir);
    let e = run.error.expect("refused");
    assert!(matches!(e, RigError::FramePeriod { .. }), "{e}");
    assert!(
        e.to_string().contains(
            "frame period 250.0 ms is at least 2T = 200.0 ms, so every frame would be older \
             than 2T when used; use a sample time above 0.125 s or a faster camera"
        ),
        "{e}"
    );
    assert!(halts.load(Ordering::SeqCst) >= 1);
}

#[test]
fn an_unreachable_camera_or_calibration_is_a_one_line_error_and_the_head_is_halted() {
    let _serial = serial();
    let flir = Flir::serve("");
    // Port 9 (discard) is closed on loopback: connection refused.
    let l = SourceUri::parse("http://127.0.0.1:9/left.mjpg").unwrap();
    let r = SourceUri::parse("http://127.0.0.1:9/right.mjpg").unwrap();
    let (head, halts) = counting(&flir);
    let e = LiveSession::open(
        head,
        &l,
        Some(&r),
        &calib(),
        PairingOptions::default(),
        options(0.1, 1.0),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("http://127.0.0.1:9/left.mjpg: cannot connect: 127.0.0.1:9: "),
        "{msg}"
    );
    assert!(!msg.contains('\n'));
    assert_eq!(halts.load(Ordering::SeqCst), 1);

    let (head, halts) = counting(&flir);
    let missing = std::path::Path::new("/nonexistent/stereo.yml");
    let e = LiveSession::open(
        head,
        &l,
        Some(&r),
        missing,
        PairingOptions::default(),
        options(0.1, 1.0),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("calibration /nonexistent/stereo.yml: "),
        "{e}"
    );
    assert_eq!(halts.load(Ordering::SeqCst), 1);
}

#[test]
fn a_head_on_simulated_time_and_bad_options_are_refused() {
    let dir = tempdir("sim-head");
    let (l, r) = jpeg_folders(&dir, demo_pair(), 1);
    let (lu, ru) = dir_uris(&l, &r, 20.0);
    let head = sightline_ptu::open::open("emu:flir", &Default::default()).unwrap();
    let e = LiveSession::open(
        head,
        &lu,
        Some(&ru),
        &calib(),
        PairingOptions::default(),
        options(0.1, 1.0),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "emu:flir: the head runs on simulated time; the live loop needs a head on the wall clock \
         (tcp://HOST:PORT, a serial device, or an emulator served over TCP)"
    );
    let head = sightline_ptu::open::open("emu:flir", &Default::default()).unwrap();
    let mut o = options(0.1, 1.0);
    o.max_lost = f64::NAN;
    let e = LiveSession::open(head, &lu, Some(&ru), &calib(), PairingOptions::default(), o)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "option `max_lost` = NaN: must be finite and >= 0 (seconds)"
    );
}

#[test]
fn a_recording_folder_is_never_overwritten() {
    let _serial = serial();
    let flir = Flir::serve("");
    let dir = tempdir("rec-twice");
    let (l, r) = jpeg_folders(&dir, demo_pair(), 1);
    let (lu, ru) = dir_uris(&l, &r, 20.0);
    let rec = dir.join("rec");
    std::fs::create_dir_all(&rec).unwrap();
    std::fs::write(rec.join("recording.json"), b"{\"keep\": true}").unwrap();
    let (head, halts) = counting(&flir);
    let mut o = options(0.1, 1.0);
    o.record = Some(rec.clone());
    let s =
        LiveSession::open(head, &lu, Some(&ru), &calib(), PairingOptions::default(), o).unwrap();
    let (run, _) = s.run(None, &mut |_| {});
    let e = run.error.expect("refused");
    assert!(
        e.to_string()
            .ends_with("already holds a recording (recording.json); choose another folder"),
        "{e}"
    );
    assert_eq!(
        std::fs::read(rec.join("recording.json")).unwrap(),
        b"{\"keep\": true}"
    );
    assert!(run.trace.rows.is_empty());
    assert!(halts.load(Ordering::SeqCst) >= 1);
}
