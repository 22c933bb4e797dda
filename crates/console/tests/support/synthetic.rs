//! A synthetic loop that drives the console exactly as a live tracker would: it draws a stereo
//! pair of a shaded orange ball over a textured backdrop seen from a fake pan-tilt head,
//! segments both images with `sightline_vision` and the colour currently in use, steers the
//! head towards the ball, publishes one sample per step and the images when asked, and polls
//! the console's commands once per step. Its head's speed is zero while halted.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::RgbImage;
use sightline_console::{
    BlobMark, CameraView, Command, Console, ConsoleConfig, Deadlines, HaltHook, Joints, Overlay,
    Sample, TargetState,
};
use sightline_vision::{ColorSpec, Segmenter, SelectPolicy};

/// Default image size of the synthetic cameras.
pub const SIZE: (u32, u32) = (320, 240);
/// Focal length (px per rad of head angle).
const F: f64 = 250.0;
/// Ball radius (px).
const BALL_R: f64 = 16.0;
/// Left/right disparity (px).
const DISPARITY: f64 = 12.0;
/// The ball's colour (the demo scene's orange).
pub const BALL: [u8; 3] = [230, 80, 30];

/// What the test can read from the loop while it runs.
#[derive(Default)]
pub struct Shared {
    /// |u| actually applied by the fake head at the last step (f64 bits), rad/s.
    pub head_speed: AtomicU64,
    /// Steps run.
    pub steps: AtomicU64,
    /// Whether the loop is halted (console halt or the halt flag).
    pub halted: AtomicBool,
    /// The running controller index.
    pub controller: AtomicUsize,
    /// The gain in use (f64 bits).
    pub gain: AtomicU64,
    /// The colour in use after the last `SetRange`, if any.
    pub range: Mutex<Option<ColorSpec>>,
    /// Consecutive steps with the ball found in both images since the last `SetRange`.
    pub found_since_range: AtomicU64,
    /// Commands received, as debug text.
    pub commands: Mutex<Vec<String>>,
    /// Deadline statistics since the start (or the last reset), the sum of work times (s) and
    /// the number of steps they cover.
    pub deadlines: Mutex<(Deadlines, f64, u64)>,
    /// Set to restart the deadline statistics at the next step.
    pub reset: AtomicBool,
}

impl Shared {
    pub fn head_speed(&self) -> f64 {
        f64::from_bits(self.head_speed.load(Ordering::SeqCst))
    }
}

/// A running synthetic loop with its console.
pub struct SyntheticRig {
    pub console: Console,
    pub halt_flag: Arc<AtomicBool>,
    pub shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SyntheticRig {
    /// Whether the loop has run all its steps (or was stopped).
    pub fn finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// Start the console with `cfg` and the loop at sample time `cfg.sample_time` (wall clock),
    /// for at most `max_steps` steps, with 320×240 images.
    pub fn start(cfg: ConsoleConfig, max_steps: u64) -> SyntheticRig {
        SyntheticRig::start_sized(cfg, max_steps, SIZE)
    }

    /// [`SyntheticRig::start`] with images of `size` (w, h).
    pub fn start_sized(cfg: ConsoleConfig, max_steps: u64, size: (u32, u32)) -> SyntheticRig {
        let halt_flag = Arc::new(AtomicBool::new(false));
        let (console, publisher) =
            Console::start(cfg.clone(), HaltHook::flag(halt_flag.clone())).unwrap();
        let shared = Arc::new(Shared::default());
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (shared, stop, flag) = (shared.clone(), stop.clone(), halt_flag.clone());
            std::thread::Builder::new()
                .name("synthetic-loop".into())
                .spawn(move || run(cfg, publisher, &shared, &stop, &flag, max_steps, size))
                .unwrap()
        };
        SyntheticRig {
            console,
            halt_flag,
            shared,
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for SyntheticRig {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The target's direction as head angles (rad) at time t: a slow Lissajous.
fn target(t: f64) -> [f64; 2] {
    [0.22 * (0.7 * t).sin(), 0.12 * (1.1 * t + 0.5).sin()]
}

/// A pan-tilt direction: pan about y (image x), tilt about x (image y); (0, 0) = +z.
fn direction([pan, tilt]: [f64; 2]) -> [f64; 3] {
    [pan.sin() * tilt.cos(), tilt.sin(), pan.cos() * tilt.cos()]
}

/// Draw one camera: a backdrop that moves with the head (a checkerboard fixed in the world),
/// and the shaded ball at the target's image position.
fn draw((w, h): (u32, u32), theta: [f64; 2], tgt: [f64; 2], shift: f64) -> (RgbImage, [f64; 2]) {
    let (cx0, cy0) = (w as f64 / 2.0 - 0.5, h as f64 / 2.0 - 0.5);
    let ball = [
        cx0 + F * (tgt[0] - theta[0]) + shift,
        cy0 + F * (tgt[1] - theta[1]),
    ];
    let (ox, oy) = (F * theta[0], F * theta[1]);
    let img = RgbImage::from_fn(w, h, |x, y| {
        let (wx, wy) = (x as f64 + ox, y as f64 + oy);
        let cell = ((wx / 24.0).floor() as i64 + (wy / 24.0).floor() as i64).rem_euclid(2);
        let base = if cell == 0 {
            [70u8, 80, 95]
        } else {
            [150, 155, 160]
        };
        let (dx, dy) = (x as f64 - ball[0], y as f64 - ball[1]);
        let r2 = dx * dx + dy * dy;
        if r2 <= BALL_R * BALL_R {
            // Lambert-like shading from the upper left: 70 %..100 % of the colour.
            let nz = (1.0 - r2 / (BALL_R * BALL_R)).sqrt();
            let lit =
                0.7 + 0.3 * (0.6 * nz - 0.3 * dx / BALL_R - 0.3 * dy / BALL_R).clamp(0.0, 1.0);
            image::Rgb(BALL.map(|c| (c as f64 * lit).round() as u8))
        } else {
            image::Rgb(base)
        }
    });
    (img, ball)
}

fn run(
    cfg: ConsoleConfig,
    mut publisher: sightline_console::Publisher,
    shared: &Shared,
    stop: &AtomicBool,
    halt_flag: &AtomicBool,
    max_steps: u64,
    size: (u32, u32),
) {
    let (w_px, h_px) = size;
    let t_s = cfg.sample_time;
    let period = Duration::from_secs_f64(t_s);
    let mut seg = Segmenter::new(cfg.range.clone());
    let mut theta = [0.0f64, 0.0];
    let mut z = [0.0f64; 3];
    let mut halted = false;
    let mut controller = 0usize;
    let mut gain = cfg.controllers[0].law.gain();
    let mut lost_frames = 0u32;
    let mut deadlines = Deadlines::default();
    let start = Instant::now();
    for k in 0..max_steps {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let deadline = start + period * k as u32;
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        }
        let woke = Instant::now();
        if shared.reset.swap(false, Ordering::SeqCst) {
            deadlines = Deadlines::default();
            *shared.deadlines.lock().unwrap() = (deadlines, 0.0, 0);
        }
        let lateness = woke.saturating_duration_since(deadline).as_secs_f64();
        deadlines.lateness_s = lateness;
        deadlines.max_lateness_s = deadlines.max_lateness_s.max(lateness);
        // Commands, once per sample.
        while let Some(cmd) = publisher.poll() {
            shared.commands.lock().unwrap().push(format!("{cmd:?}"));
            match cmd {
                Command::Halt => halted = true,
                Command::Resume => halted = false,
                Command::SetController { index, .. } => {
                    controller = index;
                    gain = cfg.controllers[index].law.gain();
                }
                Command::SetGain { index, gain: g, .. } if index == controller => gain = g,
                Command::SetRange(spec) => {
                    seg = Segmenter::new(spec.clone());
                    *shared.range.lock().unwrap() = Some(spec);
                    shared.found_since_range.store(0, Ordering::SeqCst);
                }
                _ => {}
            }
        }
        let stopped = halted || halt_flag.load(Ordering::SeqCst);
        let t = k as f64 * t_s;
        let tgt = target(t);
        let (left, _) = draw(size, theta, tgt, DISPARITY);
        let (right, _) = draw(size, theta, tgt, 0.0);
        let det_l = seg
            .detect_rgb(left.as_raw(), w_px, h_px, &SelectPolicy::Largest)
            .ok()
            .and_then(|d| d.selected);
        let det_r = seg
            .detect_rgb(right.as_raw(), w_px, h_px, &SelectPolicy::Largest)
            .ok()
            .and_then(|d| d.selected);
        let (cx0, cy0) = (w_px as f64 / 2.0 - 0.5, h_px as f64 / 2.0 - 0.5);
        // Measured target angles from the right (reference) camera.
        let measured = det_r.map(|b| {
            [
                theta[0] + (b.centroid[0] - cx0) / F,
                theta[1] + (b.centroid[1] - cy0) / F,
            ]
        });
        let found = det_l.is_some() && det_r.is_some();
        if found {
            shared.found_since_range.fetch_add(1, Ordering::SeqCst);
            lost_frames = 0;
        } else {
            shared.found_since_range.store(0, Ordering::SeqCst);
            lost_frames += 1;
        }
        // A DISMC-like velocity law on the angle error (e = θ − θ_d): u = (G/T)·e, |u| ≤ 1 rad/s.
        let e = measured.map_or([0.0; 2], |m| [theta[0] - m[0], theta[1] - m[1]]);
        let mut u = [gain / t_s * e[0], gain / t_s * e[1]];
        if controller == 1 {
            u = [-0.5 / t_s * e[0] * gain, -0.5 / t_s * e[1] * gain]; // PID factor: gain
        }
        for x in &mut u {
            *x = x.clamp(-1.0, 1.0);
        }
        if stopped || measured.is_none() {
            u = [0.0; 2];
        }
        let e3 = [e[0], e[1], 0.0];
        let s3 = [e3[0] + z[0], e3[1] + z[1], 0.0];
        if !stopped && measured.is_some() {
            for i in 0..3 {
                z[i] -= t_s * gain * e3[i];
            }
        }
        let a = direction(theta);
        let a_d = direction(measured.unwrap_or(theta));
        // Image to command: what the loop would measure as its latency.
        let latency = woke.elapsed().as_secs_f64();
        publisher.publish(&Sample {
            k,
            t,
            theta: Joints::from_slice(&theta),
            u: Joints::from_slice(&u),
            a,
            a_d,
            error_deg: Sample::pointing_error_deg(a, direction(tgt)),
            target: if measured.is_some() {
                TargetState::Track
            } else {
                TargetState::Hold
            },
            lost_frames,
            controller,
            gain,
            s: (controller == 0).then_some(s3),
            z: (controller == 0).then_some(z),
            halted: stopped,
            deadlines,
            frame_drops: 0,
            latency_s: Some(latency),
        });
        if publisher.wants_frames() {
            let view = |img: RgbImage, det: Option<sightline_vision::Blob>| {
                let blob = det.as_ref().map(BlobMark::from);
                CameraView {
                    image: Arc::new(img),
                    overlay: Overlay {
                        blob,
                        search_window: blob.map(|b| {
                            let [x, y, w, h] = b.bbox;
                            let (x0, y0) = (x.saturating_sub(20), y.saturating_sub(20));
                            [x0, y0, (w + 40).min(w_px - x0), (h + 40).min(h_px - y0)]
                        }),
                        optical_axis: Some([cx0, cy0]),
                    },
                }
            };
            publisher.publish_frames(k, view(left, det_l), view(right, det_r));
        }
        // The fake head: an integrator that applies u for one sample.
        theta[0] += u[0] * t_s;
        theta[1] += u[1] * t_s;
        shared
            .head_speed
            .store(u[0].hypot(u[1]).to_bits(), Ordering::SeqCst);
        shared.halted.store(stopped, Ordering::SeqCst);
        shared.controller.store(controller, Ordering::SeqCst);
        shared.gain.store(gain.to_bits(), Ordering::SeqCst);
        // The whole step, console calls included (reported with the next sample).
        let work = woke.elapsed().as_secs_f64();
        deadlines.work_s = work;
        deadlines.max_work_s = deadlines.max_work_s.max(work);
        if work > t_s {
            deadlines.missed += 1;
        }
        {
            let mut d = shared.deadlines.lock().unwrap();
            d.0 = deadlines;
            d.1 += work;
            d.2 += 1;
        }
        shared.steps.fetch_add(1, Ordering::SeqCst);
    }
}
