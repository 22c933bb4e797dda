//! The live console (`sightline-console`, issue 13) on a running twin: the emulated unit's
//! state and both camera images with the optical axis, and a halt that stops the unit.
//!
//! The twin runs no controller, so what the console shows is the rig itself: θ and the
//! **actual** joint rates of the unit (through the mount, in the chain's angles and rates), the
//! optical axis `A(θ)`, the true direction to the target `A_d` (from the chain's camera centre
//! to the scene's target at that instant: ground truth, not a detection) and the angle between
//! them, the images as served with each camera's optical axis (its principal point) marked.
//! The console's halt holds the emulated unit stopped ([`TwinHandle::halt_unit`]: the halt the
//! host's `H` command does, kept while held, so a tracker driving the unit cannot move it);
//! resume releases it. The console's controller, gain and colour commands have nothing to act
//! on in the twin: they are accepted by the console and dropped here.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use sightline_console::{
    CameraView, Command, Console, ConsoleConfig, ConsoleStats, ControllerInfo, HaltHook, Joints,
    Overlay, Publisher, Sample, TargetState,
};
use sightline_control::{DismcParams, LoopLaw};
use sightline_kinematics::Forward;
use sightline_vision::ColorSpec;

use crate::error::TwinError;
use crate::twin::{Inner, Stopper, TwinHandle, check_address, lock};

/// The colour range the console shows (the demo ball's, `data/scenes/demo.toml`); the twin
/// segments nothing, a click on the ball only shows the learned range.
const DEMO_RANGE: &str = "0,120,60:20,255,255";

/// A console serving a twin; dropping it stops the console (the twin runs on).
pub struct TwinConsole {
    console: Option<Console>,
    stopper: Arc<Stopper>,
    thread: Option<JoinHandle<()>>,
}

impl TwinConsole {
    /// The page's address, `http://HOST:PORT/`.
    pub fn url(&self) -> String {
        self.console.as_ref().map_or_else(String::new, Console::url)
    }

    /// The address listened on (with the actual port when `:0` was asked for).
    pub fn local_addr(&self) -> Option<std::net::SocketAddr> {
        self.console.as_ref().map(Console::local_addr)
    }

    /// The console's counters.
    pub fn stats(&self) -> ConsoleStats {
        self.console
            .as_ref()
            .map(Console::stats)
            .unwrap_or_default()
    }
}

impl Drop for TwinConsole {
    fn drop(&mut self) {
        self.stopper.stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.console.take();
    }
}

impl TwinHandle {
    /// Serve the live console on `addr` (loopback unless `allow_non_loopback`; port 0 = any
    /// free port), publishing the unit's state at the cameras' rate and the served images
    /// while a page watches. Its halt button holds the unit stopped, resume releases it.
    ///
    /// ```
    /// use sightline_twin::{Twin, TwinOptions};
    /// let twin = Twin::start(TwinOptions::demo().unwrap().on_free_ports()).unwrap();
    /// let console = twin.serve_console("127.0.0.1:0", false).unwrap();
    /// assert!(console.url().starts_with("http://127.0.0.1:"));
    /// assert!(twin.serve_console("192.0.2.1:0", false).is_err()); // refused before any bind
    /// ```
    pub fn serve_console(
        &self,
        addr: &str,
        allow_non_loopback: bool,
    ) -> Result<TwinConsole, TwinError> {
        let addr = check_address("console", addr, allow_non_loopback)?;
        let period = 1.0 / self.inner.fps;
        let law = LoopLaw::Dismc(DismcParams::default());
        let controllers = vec![ControllerInfo {
            name: "none (twin)".into(),
            law,
        }];
        let range = ColorSpec::parse(&[DEMO_RANGE], false).map_err(|e| console_error(&e))?;
        let mut cfg = ConsoleConfig::new(period, 2, controllers, range);
        cfg.addr = addr;
        cfg.title = format!("sightline twin: {}", self.inner.scene.name());
        let (halt, resume) = (self.inner.clone(), self.inner.clone());
        let hook = HaltHook::callbacks(
            move || halt.hold_unit(true),
            move || resume.hold_unit(false),
        );
        let (console, publisher) = Console::start(cfg, hook).map_err(|e| console_error(&e))?;
        let stopper = Arc::new(Stopper::default());
        let (inner, stop) = (self.inner.clone(), stopper.clone());
        let thread = std::thread::Builder::new()
            .name("twin-console".into())
            .spawn(move || publish_loop(&inner, &stop, publisher))
            .map_err(|e| TwinError::Console {
                message: format!("cannot start the console's thread: {e}"),
            })?;
        Ok(TwinConsole {
            console: Some(console),
            stopper,
            thread: Some(thread),
        })
    }
}

fn console_error(e: &dyn std::fmt::Display) -> TwinError {
    TwinError::Console {
        message: e.to_string(),
    }
}

/// One sample per camera period: the unit's state, the optical axis against the true target
/// direction; the latest pair of images while the console wants them.
fn publish_loop(inner: &Inner, stop: &Stopper, mut publisher: Publisher) {
    let mut fwd = Forward::zeros(2);
    let rig = inner.scene.rig();
    let axis = |c: &sightline_camera::CameraModel| Overlay {
        optical_axis: Some([c.cx, c.cy]),
        ..Overlay::default()
    };
    let (left_axis, right_axis) = (axis(&rig.left), axis(&rig.right));
    let mut last_views = None;
    let start = Instant::now();
    for k in 0u64.. {
        if !stop.sleep_until(start + Duration::from_secs_f64(k as f64 / inner.fps)) {
            break;
        }
        // Halt and resume act through the hook at once; the rest has nothing to act on.
        while let Some(Command::Halt | Command::Resume | _) = publisher.poll() {}
        let now = inner.sample_unit();
        let m = inner.mount.axes();
        let theta = [m[0].to_chain(now.theta[0]), m[1].to_chain(now.theta[1])];
        let rates = [
            m[0].rate_to_chain(now.rates[0]),
            m[1].rate_to_chain(now.rates[1]),
        ];
        let t = now.at.saturating_duration_since(inner.epoch).as_secs_f64();
        let mut s = Sample {
            k,
            t,
            theta: Joints::from_slice(&theta),
            u: Joints::from_slice(&rates),
            halted: now.held,
            gain: DismcParams::default().g,
            ..Sample::default()
        };
        if inner.chain.forward_into(&theta, &mut fwd).is_ok() {
            let to_target = inner.scene.target_at(t) - fwd.camera_center;
            let (a, a_d) = (fwd.a, to_target.normalize());
            s.a = [a.x, a.y, a.z];
            s.a_d = [a_d.x, a_d.y, a_d.z];
            s.error_deg = Sample::pointing_error_deg(s.a, s.a_d);
            // Ground truth: the target is there to be seen unless the scene occludes it.
            s.target = if inner.scene.visible(t, k) {
                TargetState::Track
            } else {
                TargetState::NoTarget
            };
        } else {
            s.target = TargetState::NoTarget;
        }
        publisher.publish(&s);
        let wants = publisher.wants_frames();
        inner.want_views.store(wants, Ordering::Relaxed);
        if wants {
            let views = lock(&inner.views).clone();
            if let Some(v) = views.filter(|v| Some(v.index) != last_views) {
                last_views = Some(v.index);
                publisher.publish_frames(
                    k,
                    CameraView {
                        image: v.left,
                        overlay: left_axis,
                    },
                    CameraView {
                        image: v.right,
                        overlay: right_axis,
                    },
                );
            }
        }
    }
    inner.want_views.store(false, Ordering::Relaxed);
}
