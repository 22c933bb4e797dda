//! Dynamixel X-series heads (Protocol 2.0): the driver [`DynamixelHead`] (on `dynamixel2`),
//! the head file [`DxlHeadFile`], and the bus emulator [`DxlBus`].

mod driver;
mod emu;
mod headfile;
pub mod packet;
pub mod table;

pub use driver::{DxlConfig, DxlServoInfo, DxlWireStats, DynamixelHead};
pub use emu::{DxlBus, DxlModel};
pub use headfile::{DxlHeadFile, DxlJoint};
