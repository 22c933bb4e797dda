//! The arguments of `sightline ptu`.

use std::path::PathBuf;

use clap::Subcommand;

use crate::cmd::ptu_emu::ProtocolArg;

/// `sightline ptu --device DEV [...] COMMAND [--json]`.
#[derive(clap::Args)]
pub struct Args {
    /// The unit: tcp://HOST:PORT (FLIR over Ethernet; port 4000 by default), a serial device
    /// path (/dev/ttyUSB0, a pty link), or emu:flir / emu:dynamixel (an in-process emulator on
    /// simulated time).
    #[arg(long, value_name = "DEV")]
    pub(super) device: String,
    /// Protocol of a serial device [default: flir].
    #[arg(long, value_enum)]
    pub(super) protocol: Option<ProtocolArg>,
    /// Baud rate of a serial device [default: 9600 FLIR, 57600 Dynamixel].
    #[arg(long, value_name = "N")]
    pub(super) baud: Option<u32>,
    /// Dynamixel head file (servo IDs, signs, zero offsets) [default: ID 1 pan, ID 2 tilt].
    #[arg(long, value_name = "HEAD.toml")]
    pub(super) head: Option<PathBuf>,
    /// Model of an emulated unit: d46, e46 (emu:flir); xm430-w350, xm430-w210 (emu:dynamixel).
    #[arg(long)]
    pub(super) model: Option<String>,
    /// Faults injected into an emulated unit, e.g. `drop@19,late@25=1.5` (docs/hardware.md).
    #[arg(long, value_name = "SPEC")]
    pub(super) faults: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long, global = true)]
    pub(super) json: bool,
    #[command(subcommand)]
    pub(super) command: PtuCommand,
}

#[derive(Subcommand)]
pub(super) enum PtuCommand {
    /// What the unit is: protocol, model, firmware; per axis position, limits, resolution and
    /// speed bounds (rad, rad/s).
    Info,
    /// Move to a position (position mode); refused outside the unit's limits. With --wait,
    /// Ctrl-C halts the unit and exits non-zero.
    #[command(allow_negative_numbers = true)]
    Goto {
        /// Pan target (rad).
        #[arg(long, value_name = "RAD")]
        pan: f64,
        /// Tilt target (rad).
        #[arg(long, value_name = "RAD")]
        tilt: f64,
        /// Speed (rad/s) [default: the unit's current speed].
        #[arg(long, value_name = "RAD_S")]
        speed: Option<f64>,
        /// Return only when the move is done.
        #[arg(long)]
        wait: bool,
    },
    /// Velocity mode at constant rates, then halt (also on Ctrl-C and on any error).
    #[command(allow_negative_numbers = true)]
    Jog {
        /// Pan rate (rad/s).
        #[arg(long, value_name = "R")]
        pan_rate: f64,
        /// Tilt rate (rad/s).
        #[arg(long, value_name = "R")]
        tilt_rate: f64,
        /// How long (s).
        #[arg(long = "for", value_name = "SECONDS")]
        seconds: f64,
        /// Samples per second: the rates are re-sent and the state read back each sample.
        #[arg(long, value_name = "HZ", default_value_t = 20.0)]
        rate: f64,
    },
    /// Stop both axes now.
    Halt,
    /// Move to 0 rad on both axes and wait (Ctrl-C halts the unit and exits non-zero).
    Home,
    /// Read the joint state at a rate: CSV `t_s,pan_rad,tilt_rad,pan_rate_rad_s,tilt_rate_rad_s`
    /// on stdout (a rate the unit does not report is empty), or one JSON object; Ctrl-C ends it
    /// and halts the unit (a move started by `goto` without --wait stops too).
    Watch {
        /// Samples per second.
        #[arg(long, value_name = "HZ")]
        rate: f64,
        /// How long (s).
        #[arg(long = "for", value_name = "SECONDS")]
        seconds: f64,
    },
}
