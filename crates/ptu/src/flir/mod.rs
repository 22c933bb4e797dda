//! FLIR / Directed Perception pan-tilt units: the ASCII protocol (serial and TCP), the driver
//! [`FlirPtu`] and the emulator [`FlirEmu`].

mod driver;
mod emu;
mod model;
pub mod reply;

pub use driver::{Expect, FlirAxisInfo, FlirConfig, FlirEvent, FlirPtu, FlirUnitInfo, WireStats};
pub use emu::FlirEmu;
pub use model::{FlirAxisModel, FlirModel, Framing};
