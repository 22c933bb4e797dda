//! # sightline-ptu: real pan-tilt units, and emulators good enough to test without them
//!
//! Drivers for the two kinds of head our users own, both implementing the head seam
//! [`sightline_head::Head`]:
//! - [`flir::FlirPtu`]: FLIR / Directed Perception PTUs (D46, D48E, E-series, PTU-5), the
//!   ASCII protocol over RS-232 or TCP;
//! - [`dxl::DynamixelHead`]: two ROBOTIS X-series servos (Protocol 2.0, through `dynamixel2`).
//!
//! Each has a protocol-accurate emulator ([`flir::FlirEmu`], [`dxl::DxlBus`]): a pure state
//! machine (bytes in, bytes out, a clock passed in) with trapezoidal motion, the exact reply
//! and error texts, and fault injection ([`fault`]). The emulators run in memory on virtual
//! time ([`transport::MemLink`], [`emulated`]), behind a paced serial line ([`emu::Line`]), or
//! on the wall clock over loopback TCP or a pseudo-terminal ([`server`]), so that other
//! drivers (ROS flir_ptu, ViSP, DynamixelSDK) can be pointed at them too.
//!
//! ## Conventions
//! - Joint 0 = pan, joint 1 = tilt; radians and rad/s at every public API; unit counts only
//!   inside the drivers and emulators.
//! - Every error a head reports is a [`sightline_head::HeadError`] whose one-line message starts
//!   with the device string (`tcp://127.0.0.1:4000`, `/dev/ttyUSB0`, `emu:flir`).
//! - Nothing is sent for a command that is refused (limits, speed bounds, non-finite input);
//!   a unit that was moving is halted.
//!
//! ```
//! use sightline_head::{Head, JointState};
//! use sightline_ptu::open::{open, OpenOptions};
//!
//! // An emulated FLIR D46 on simulated time: the real driver, the real bytes, no hardware.
//! let mut head = open("emu:flir", &OpenOptions::default()).unwrap();
//! let mut s = JointState::default();
//! head.apply_and_read(&[0.2, -0.1], 0.5, &mut s).unwrap();
//! // 0.2 rad/s is 802 positions/s at 185.1428 arc-s/position; the unit accelerates at
//! // 2000 positions/s² first, so after 0.5 s pan is a little short of 0.1 rad.
//! assert!(s.theta[0] > 0.08 && s.theta[0] < 0.1, "{}", s.theta[0]);
//! assert!(s.theta[1] < 0.0);
//! head.halt().unwrap();
//! ```

pub mod dxl;
pub mod emu;
pub mod emulated;

mod error;
pub mod fault;
pub mod flir;
pub mod motion;
pub mod open;
pub mod report;
pub mod server;

pub mod transport;

pub use error::{PtuError, TransportError};
