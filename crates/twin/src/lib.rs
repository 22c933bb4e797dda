//! # sightline-twin: the rig without hardware
//!
//! A digital twin of a camera head, served over loopback sockets with the same protocols as
//! the real rig, so that the live loop (`sightline track --live`) runs against it unchanged:
//!
//! - an emulated **FLIR PTU** (the `FlirEmu` of `sightline-ptu`, a D46 by default) on a TCP
//!   address (`127.0.0.1:4000`), on wall-clock time, **one persistent unit**: its pose, speeds
//!   and modes survive a client's reconnect, as a real unit's do;
//! - two **MJPEG streams** `/left.mjpg` and `/right.mjpg` on an HTTP address
//!   (`127.0.0.1:8080`), rendered by the scene renderer **from the unit's pose at each capture
//!   instant** (through the [`Mount`](sightline_head::Mount) and the chain's forward
//!   kinematics), the scene's target moving on its path in wall time since the start, at
//!   `fps` (10 by default); each part carries `X-Timestamp` (the capture instant) and
//!   `X-Sequence`; `/calib.yml` serves the rig (OpenCV YAML);
//! - **fault hooks** and timed faults: camera streams killed (clients dropped, connections
//!   refused) and restored, the PTU's connection dropped or refused, and the unit's own
//!   protocol faults; **inspection** of the unit (angles, actual speeds, velocity mode) and of
//!   every served frame's ground truth ([`FrameRecord`]).
//!
//! Loopback addresses only, unless [`TwinOptions::allow_non_loopback`]. Rendering and encoding
//! run on their own threads at a lower priority ([`CAMERA_NICE`]); the PTU's thread never
//! waits for them (they share only a short lock on the unit to read its pose).
//!
//! ```
//! use sightline_head::{Head, JointState, Mounted};
//! use sightline_ptu::open::open;
//! use sightline_twin::{Twin, TwinOptions};
//!
//! let twin = Twin::start(TwinOptions::demo().unwrap().on_free_ports()).unwrap();
//! // The real FLIR driver, over TCP, seen through the twin's mount in the chain's angles.
//! let unit = open(&twin.ptu_device(), &Default::default()).unwrap();
//! let mut head = Mounted::new(unit, twin.mount().clone()).unwrap();
//! let mut s = JointState::default();
//! head.read_state(&mut s).unwrap();
//! // The unit's zero is the chain's (π/2, π/2): looking horizontally along +e1.
//! assert!((s.theta[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//! assert!((s.theta[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//! drop(head);
//! let stats = twin.stop();
//! assert_eq!(stats.ptu_connections, 1);
//! ```

mod capture;
mod console;
mod error;
pub mod faults;
mod twin;
mod world;

pub use capture::{Capture, CapturedPair};
pub use console::TwinConsole;
pub use error::TwinError;
pub use faults::{RigFault, TimedFault, TwinFaults};
pub use twin::{
    AppliedFault, CALIB_PATH, CAMERA_NICE, DEFAULT_FPS, DEFAULT_HTTP_ADDR, DEFAULT_JPEG_QUALITY,
    DEFAULT_PTU_ADDR, FRAME_LOG, FrameRecord, LEFT_PATH, RIGHT_PATH, SBS_PATH, Timing, Twin,
    TwinHandle, TwinOptions, TwinStats, UnitSnapshot,
};
pub use world::{DEMO_RIG_YML, DEMO_TOML, TwinScene, WorldRenderer};
