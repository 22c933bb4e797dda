//! # sightline-console: watch, tune and stop a running tracker from a browser
//!
//! A library with a small seam to whatever loop runs it (the live rig, a real-time scene run,
//! the digital twin): the loop publishes one [`Sample`] per step and, when asked, the two
//! camera images with their detection ([`CameraView`]); it polls one [`Command`] per step.
//! A std-only HTTP/1.1 server (no framework, no async runtime) serves a self-contained page
//! and a small JSON API on top of that:
//!
//! | endpoint | what |
//! |---|---|
//! | `GET /` | the page: HTML + CSS + our own JavaScript, embedded in the binary, canvas plots |
//! | `GET /api/state` | `{"sample": …, "console": …}`: the latest sample and the console's setup |
//! | `GET /api/stream` | server-sent events, one per sample (the same JSON as `sample`) |
//! | `GET /left.mjpg`, `/right.mjpg` | `multipart/x-mixed-replace` JPEGs with the overlays |
//! | `POST /api/halt`, `/api/resume` | stop the head (through the [`HaltHook`], at once), resume |
//! | `POST /api/controller` | `{"name": "pid"}`: switch among the configured controllers |
//! | `POST /api/gain` | `{"gain": -0.3}`: inside the running law's stable set (Theorem 1) |
//! | `POST /api/range` | `{"side": "left", "x": …, "y": …}` (learn from a click) or `{"range": "H,S,V:H,S,V"}` |
//!
//! Every POST is validated here, like the CLI validates its flags: a refused request is
//! answered with an HTTP error status and `{"error": "<one line naming the field and value>"}`,
//! and nothing is applied.
//!
//! ## The seam
//! ```
//! use std::sync::{Arc, atomic::{AtomicBool, Ordering}};
//! use sightline_console::{Command, Console, ConsoleConfig, ControllerInfo, HaltHook, Joints, Sample};
//! use sightline_control::{DismcParams, LoopLaw};
//! use sightline_vision::ColorSpec;
//!
//! let controllers = vec![ControllerInfo { name: "dismc".into(), law: LoopLaw::Dismc(DismcParams::default()) }];
//! let range = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
//! let mut cfg = ConsoleConfig::new(0.1, 2, controllers, range);
//! cfg.addr = "127.0.0.1:0".parse().unwrap();
//! let halted = Arc::new(AtomicBool::new(false)); // the loop's Ctrl-C / safe-stop flag
//! let (console, mut publisher) = Console::start(cfg, HaltHook::flag(halted.clone())).unwrap();
//! println!("console on {}", console.url());
//! for k in 0..3u64 {
//!     // ... acquire, segment, control, command the head ...
//!     while let Some(cmd) = publisher.poll() {
//!         match cmd {
//!             Command::Halt | Command::Resume => {}          // `halted` is already set/cleared
//!             Command::SetGain { law, .. } => { let _ = law; } // rebuild the controller
//!             _ => {}
//!         }
//!     }
//!     publisher.publish(&Sample {
//!         k,
//!         t: k as f64 * 0.1,
//!         theta: Joints::from_slice(&[0.1, 0.2]),
//!         gain: -0.5,
//!         halted: halted.load(Ordering::SeqCst),
//!         ..Sample::default()
//!     });
//!     if publisher.wants_frames() {
//!         // publisher.publish_frames(k, left_view, right_view);
//!     }
//! }
//! ```
//!
//! ## What it costs the loop
//! [`Publisher::publish`] copies a fixed-size sample into a ring under a `try_lock` and wakes
//! the stream clients only if there are any; [`Publisher::wants_frames`] is one atomic load
//! (false while nobody watches, so the loop does not even build the views);
//! [`Publisher::publish_frames`] swaps an `Arc`; [`Publisher::poll`] is a `try_recv`. JSON,
//! overlays and JPEG encoding happen on the server's threads. A stalled browser drops JPEGs,
//! never samples: each stream client reads the ring at its own pace (a `gap` event if it
//! falls more than [`Limits::history`] samples behind). `cargo bench -p sightline-console`
//! measures `publish` with and without a connected client (docs/console.md).
//!
//! ## Security
//! Loopback by default ([`ConsoleConfig::addr`]); the page says so when it is not. POSTs
//! carrying an `Origin` other than the page's own are refused (another web page open in the
//! same browser cannot steer the head), bodies must be JSON, sizes and times are bounded
//! ([`server::MAX_HEAD`], [`server::MAX_BODY`], [`Limits`]).

mod command;
mod config;
mod error;
mod hub;
mod os;
mod overlay;
mod sample;
pub mod server;
pub mod wire;

pub use command::{Command, Side};
pub use config::{ConsoleConfig, ControllerInfo, DEFAULT_PORT, HaltHook, Limits};
pub use error::{ApiError, ConsoleError};
pub use hub::{ConsoleStats, Publisher};
pub use overlay::{BlobMark, CameraView, Overlay};
pub use sample::{Deadlines, Joints, MAX_JOINTS, Sample, TargetState};
pub use server::Console;
