//! The live console (`sightline-console`, issue 13) wired into a [`LiveSession`]: a
//! [`sightline_console::Sample`] per sample, the images with their detections while a page
//! watches them, and the console's commands applied between samples.
//!
//! What each command does (taken at the start of the next sample, on the control thread; all
//! O(1) there, none blocks it):
//!
//! | command | effect |
//! |---|---|
//! | halt | at once, on the console's thread: the head is **held** (every further command becomes a halt of the head, checked under the head's lock, so a command computed before the halt cannot move it after) and halted through the same `Head::halt` as Ctrl-C's end of run. The loop goes on sampling, measuring and publishing with `u = 0` (`StepMode::Stop`: integral state frozen); the run does not end. While held, a lost target does not count against `max_lost`. |
//! | resume | the hold is released; tracking continues from the next sample (from the frozen state) |
//! | controller | the configured controller `index` is built anew (with its current gain) and swapped in at the next sample |
//! | gain | the controller is rebuilt with `LoopLaw::with_gain` (the console has checked the gain against the stable set at T) and swapped in if it runs |
//! | range | the localiser is built on a short-lived thread ([`crate::LiveControls`]) and swapped in at the sample after it is ready |
//!
//! **Switching is bumpless enough to be safe, not perfectly bumpless**: a controller swapped in
//! starts from its initial state (DISMC's integral `z` and its estimate's memory at zero; the
//! PID's error history at zero) and is told the command applied last (`Controller::applied`):
//! the laws that remember their last command (PID, Xu–Abidi, in velocity form) continue from
//! it; the positional DISMC law computes its command from the current error at once. Every
//! command then goes through the session's usual bounds (speed, position limits, the ramp
//! cap computed for the configured controller at start). The same holds for a gain change.

use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, Weak};

use sightline_console::{
    CameraView, Command, Console, ConsoleConfig, ControllerInfo, HaltHook, Joints, Overlay,
    Publisher, Sample, TargetState,
};
use sightline_control::{ControlError, Controller, ControllerKind, Diagnostics, StepInput};
use sightline_head::Head;
use sightline_sim::{ControllerSpec, TraceRow, build_controller};

use crate::error::RigError;
use crate::guard::{Shared, lock};
use crate::law::loop_law;
use crate::session::LiveSession;

/// Where and with what a [`LiveSession`] serves its console ([`LiveSession::serve_console`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ConsoleOptions {
    /// `HOST:PORT` to listen on (port 0: any free port).
    pub addr: String,
    /// Allow an address that is not loopback (the page then says who can reach it).
    pub allow_remote: bool,
    /// Controllers the console may switch to, besides the session's own
    /// (`LiveOptions::controller`, always the first); named by their label (`dismc`, `pid`).
    pub alternatives: Vec<ControllerSpec>,
    /// The page's title.
    pub title: String,
}

impl ConsoleOptions {
    /// Serve on `addr`, loopback only, with no alternative controller.
    ///
    /// ```
    /// let o = sightline_rig::ConsoleOptions::new("127.0.0.1:0");
    /// assert!(!o.allow_remote && o.alternatives.is_empty());
    /// ```
    pub fn new(addr: &str) -> ConsoleOptions {
        ConsoleOptions {
            addr: addr.to_owned(),
            allow_remote: false,
            alternatives: Vec::new(),
            title: "sightline track --live".into(),
        }
    }
}

/// `addr` as a socket address, refused when it is not loopback unless `allow_remote`.
///
/// ```
/// use sightline_rig::console_address;
/// assert!(console_address("127.0.0.1:0", false).is_ok());
/// assert!(console_address("192.0.2.1:8080", false).is_err());
/// assert!(console_address("192.0.2.1:8080", true).is_ok());
/// assert!(console_address("nonsense", false).is_err());
/// ```
pub fn console_address(addr: &str, allow_remote: bool) -> Result<SocketAddr, RigError> {
    let bad = |reason: String| RigError::InvalidOption {
        field: "console address",
        value: format!("{addr:?}"),
        reason,
    };
    let addrs: Vec<SocketAddr> = addr
        .to_socket_addrs()
        .map_err(|e| bad(format!("not a HOST:PORT address: {e}")))?
        .collect();
    let Some(first) = addrs.first() else {
        return Err(bad("resolves to no address".into()));
    };
    if !allow_remote && !addrs.iter().all(|a| a.ip().is_loopback()) {
        return Err(bad(format!(
            "{} is not a loopback address; serving the console beyond this machine must be \
             asked for (allow_remote)",
            first.ip()
        )));
    }
    Ok(*first)
}

/// The configured controller `spec` with its scalar gain (`sightline_control::LoopLaw::gain`)
/// set to `gain`: DISMC's `G`, a factor on all three PID gains (relative to `spec`'s), SMC's
/// `q`; the same law as `loop_law(spec).with_gain(gain)`.
///
/// ```
/// use sightline_sim::ControllerSpec;
/// let s = sightline_rig::with_scalar_gain(&ControllerSpec::paper_dismc(), -0.3);
/// assert_eq!(sightline_rig::loop_law(&s), sightline_rig::loop_law(&ControllerSpec::paper_dismc()).with_gain(-0.3));
/// ```
pub fn with_scalar_gain(spec: &ControllerSpec, gain: f64) -> ControllerSpec {
    let mut s = spec.clone();
    match &mut s {
        ControllerSpec::Dismc(d) | ControllerSpec::XuAbidi(d) | ControllerSpec::DismcTangent(d) => {
            d.g = gain
        }
        ControllerSpec::Pid(p) => {
            p.kp *= gain;
            p.ki *= gain;
            p.kd *= gain;
        }
        ControllerSpec::Smc(m) => m.q = gain,
    }
    s
}

/// The controller the loop driver runs when a console is served: the running law, replaced
/// between samples by one the console asked for (see the module docs for what carries over).
pub(crate) struct Switchable {
    inner: Box<dyn Controller>,
    next: Arc<Mutex<Option<Box<dyn Controller>>>>,
    last_u: Vec<f64>,
}

impl Switchable {
    pub(crate) fn new(inner: Box<dyn Controller>) -> (Switchable, ControllerSlot) {
        let next = Arc::new(Mutex::new(None));
        (
            Switchable {
                inner,
                next: next.clone(),
                last_u: Vec::new(),
            },
            ControllerSlot(next),
        )
    }
}

/// Where the control thread puts the controller to run from the next step on.
#[derive(Clone)]
pub(crate) struct ControllerSlot(Arc<Mutex<Option<Box<dyn Controller>>>>);

impl Controller for Switchable {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }
    fn step(&mut self, input: &StepInput<'_>, u: &mut [f64]) -> Result<(), ControlError> {
        if let Some(mut next) = lock(&self.next).take() {
            if self.last_u.len() == u.len() {
                next.applied(&self.last_u);
            }
            self.inner = next;
        }
        let r = self.inner.step(input, u);
        if r.is_ok() {
            self.last_u.clear();
            self.last_u.extend_from_slice(u);
        }
        r
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn diagnostics(&self) -> Diagnostics {
        self.inner.diagnostics()
    }
    fn applied(&mut self, u: &[f64]) {
        self.last_u.clear();
        self.last_u.extend_from_slice(u);
        self.inner.applied(u);
    }
}

/// The console as the running session sees it (owned by the reference source, on the control
/// thread).
pub(crate) struct LiveConsole {
    publisher: Publisher,
    specs: Vec<ControllerSpec>,
    gains: Vec<f64>,
    running: usize,
    slot: Option<ControllerSlot>,
    axes: [Option<[f64; 2]>; 2],
    drops: u64,
}

/// The console's state that the session hands from [`LiveSession::serve_console`] to its run.
pub(crate) struct ConsoleLink {
    pub(crate) publisher: Publisher,
    pub(crate) specs: Vec<ControllerSpec>,
}

impl LiveConsole {
    pub(crate) fn new(link: ConsoleLink, rig: &sightline_camera::StereoRig) -> LiveConsole {
        let gains = link
            .specs
            .iter()
            .map(|s| loop_law(s).gain())
            .collect::<Vec<_>>();
        LiveConsole {
            publisher: link.publisher,
            specs: link.specs,
            gains,
            running: 0,
            slot: None,
            axes: [
                Some([rig.left.cx, rig.left.cy]),
                Some([rig.right.cx, rig.right.cy]),
            ],
            drops: 0,
        }
    }

    pub(crate) fn set_slot(&mut self, slot: ControllerSlot) {
        self.slot = Some(slot);
    }

    /// Take the console's commands; one line per applied command for the log.
    pub(crate) fn poll(
        &mut self,
        k: usize,
        sample_time: f64,
        controls: Option<&Arc<crate::LiveControls>>,
        log: &mut dyn FnMut(String, bool),
    ) {
        while let Some(cmd) = self.publisher.poll() {
            match cmd {
                Command::Halt => log(
                    format!("sample {k}: halted from the console (the head is held still)"),
                    false,
                ),
                Command::Resume => log(format!("sample {k}: resumed from the console"), false),
                Command::SetController { index, name } if self.swap(index, sample_time, log) => {
                    self.running = index;
                    log(
                        format!("sample {k}: controller switched to {name} (state restarted)"),
                        false,
                    );
                }
                Command::SetGain { index, gain, .. } => {
                    if index >= self.gains.len() {
                        continue;
                    }
                    let old = self.gains[index];
                    self.gains[index] = gain;
                    if index == self.running && !self.swap(index, sample_time, log) {
                        self.gains[index] = old;
                        continue;
                    }
                    log(
                        format!(
                            "sample {k}: gain of {} set to {gain} (was {old})",
                            self.specs[index].label()
                        ),
                        false,
                    );
                }
                Command::SetRange(spec) => match controls {
                    // A localiser fills a colour table: built off the control thread.
                    Some(c) => {
                        let c = c.clone();
                        let spawned = std::thread::Builder::new()
                            .name("console-range".into())
                            .spawn(move || {
                                let _ = c.set_range(spec);
                            });
                        if let Err(e) = spawned {
                            log(format!("sample {k}: colour range not applied: {e}"), true);
                        }
                    }
                    None => log(
                        format!("sample {k}: colour range not applied: no controls"),
                        true,
                    ),
                },
                _ => {}
            }
        }
    }

    /// Build controller `index` with its current gain and put it in the slot.
    fn swap(&mut self, index: usize, t: f64, log: &mut dyn FnMut(String, bool)) -> bool {
        let (Some(spec), Some(slot)) = (self.specs.get(index), &self.slot) else {
            return false;
        };
        match build_controller(&with_scalar_gain(spec, self.gains[index]), t) {
            Ok(c) => {
                *lock(&slot.0) = Some(c);
                true
            }
            Err(e) => {
                log(
                    format!("console: {} not switched in: {e}", spec.label()),
                    true,
                );
                false
            }
        }
    }

    /// Publish sample `row` (the pair goes with [`LiveConsole::publish_images`], if the
    /// console wants images). `frame_drops`: the camera frames the pairing dropped so far
    /// (unpaired: over the skew, superseded, overflow), when the caller read them at this sample
    /// (about once a second).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn publish_sample(
        &mut self,
        row: &TraceRow,
        mode_code: u8,
        lost_frames: usize,
        halted: bool,
        deadlines: sightline_console::Deadlines,
        latency_s: f64,
        frame_drops: Option<u64>,
    ) {
        if let Some(d) = frame_drops {
            self.drops = d;
        }
        let v = |x: nalgebra::Vector3<f64>| [x.x, x.y, x.z];
        let s = Sample {
            k: row.k as u64,
            t: row.t,
            theta: Joints::from_slice(&row.theta),
            u: Joints::from_slice(row.u.as_deref().unwrap_or(&[])),
            a: v(row.a),
            a_d: v(row.a_d),
            error_deg: row.angle_error_deg,
            target: target_state(mode_code),
            lost_frames: lost_frames.min(u32::MAX as usize) as u32,
            controller: self.running,
            gain: self.gains.get(self.running).copied().unwrap_or(f64::NAN),
            s: row.s.map(v),
            z: row.z.map(v),
            halted,
            deadlines,
            frame_drops: self.drops,
            latency_s: latency_s.is_finite().then_some(latency_s),
        };
        self.publisher.publish(&s);
    }

    /// Hand the pair of sample `k` with its detections to the console, if it wants images.
    pub(crate) fn publish_images(
        &mut self,
        k: usize,
        left: &image::RgbImage,
        right: &image::RgbImage,
        m: &sightline_track::Measurement,
    ) {
        if self.publisher.wants_frames() {
            // Copied only while a page watches the images (at most `Limits::max_fps` a second).
            let view =
                |img: &image::RgbImage, blob: Option<&sightline_vision::Blob>, axis| CameraView {
                    image: Arc::new(img.clone()),
                    overlay: Overlay {
                        blob: blob.map(Into::into),
                        search_window: None,
                        optical_axis: axis,
                    },
                };
            let left = view(left, m.left.as_ref(), self.axes[0]);
            let right = view(right, m.right.as_ref(), self.axes[1]);
            self.publisher.publish_frames(k as u64, left, right);
        }
    }
}

/// The console's target state of a `ref_mode` code; the latency check (5: head held still)
/// shows as `stop`.
fn target_state(code: u8) -> TargetState {
    match code {
        0 => TargetState::Track,
        1 => TargetState::Hold,
        2 => TargetState::Predict,
        4 => TargetState::NoTarget,
        _ => TargetState::Stop,
    }
}

/// The hold of a console's halt: set, then the head halted under its lock; resume clears it.
/// Holds the session weakly, so that the head is still returned by the run.
fn halt_hook<H: Head + Send + 'static>(shared: &Arc<Shared<H>>) -> HaltHook {
    let (a, b): (Weak<Shared<H>>, Weak<Shared<H>>) =
        (Arc::downgrade(shared), Arc::downgrade(shared));
    HaltHook::callbacks(
        move || {
            if let Some(s) = a.upgrade() {
                s.held.store(true, Ordering::SeqCst);
                let _ = lock(&s.head).halt();
            }
        },
        move || {
            if let Some(s) = b.upgrade() {
                s.held.store(false, Ordering::SeqCst);
            }
        },
    )
}

/// What a console is started for: the running controller, T, the joints, the colour.
pub(crate) struct ConsoleSetup<'a> {
    pub(crate) first: &'a ControllerSpec,
    pub(crate) sample_time: f64,
    pub(crate) joints: usize,
    pub(crate) color: &'a sightline_vision::ColorSpec,
}

/// Start the console on `opts.addr` (checked: loopback unless `allow_remote`) with `first`
/// and `opts.alternatives` as its controllers; returns them in the console's order.
pub(crate) fn start_console(
    setup: ConsoleSetup<'_>,
    opts: &ConsoleOptions,
    hook: HaltHook,
) -> Result<(Console, Publisher, Vec<ControllerSpec>), RigError> {
    let addr = console_address(&opts.addr, opts.allow_remote)?;
    let mut specs = vec![setup.first.clone()];
    specs.extend(opts.alternatives.iter().cloned());
    let infos = specs
        .iter()
        .map(|s| ControllerInfo {
            name: s.label(),
            law: loop_law(s),
        })
        .collect();
    let mut cfg = ConsoleConfig::new(setup.sample_time, setup.joints, infos, setup.color.clone());
    cfg.addr = addr;
    cfg.title = opts.title.clone();
    let (console, publisher) = Console::start(cfg, hook).map_err(|e| RigError::InvalidOption {
        field: "console",
        value: format!("{:?}", opts.addr),
        reason: e.to_string(),
    })?;
    Ok((console, publisher, specs))
}

impl<H: Head + Send + 'static> LiveSession<H> {
    /// Serve the live console (`sightline-console`) for this session on `opts.addr`: the
    /// page, `/api/*`, `/left.mjpg`, `/right.mjpg`. Its halt holds the head still (module
    /// docs), resume releases it; its controller, gain and colour commands are applied between
    /// samples. Returns the session (to run) and the console (drop it after the run to stop
    /// serving).
    ///
    /// Refused: a non-loopback address without `allow_remote`, an address that cannot be
    /// bound, two controllers with the same label, more joints than a console sample carries.
    pub fn serve_console(
        mut self,
        opts: &ConsoleOptions,
    ) -> Result<(LiveSession<H>, Console), RigError> {
        let setup = ConsoleSetup {
            first: &self.opts.controller,
            sample_time: self.opts.sample_time,
            joints: self.opts.chain.dof(),
            color: &self.opts.color,
        };
        let (console, publisher, specs) = start_console(setup, opts, halt_hook(&self.shared))?;
        if self.controls.is_none() {
            self.controls = Some(Arc::new(crate::LiveControls::new()));
        }
        self.console = Some(ConsoleLink { publisher, specs });
        Ok((self, console))
    }
}
