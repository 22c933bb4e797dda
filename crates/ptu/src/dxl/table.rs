//! The X-series control table (XM430/XH430 e-manual; XL430 assumed identical for these rows),
//! and unit conversions.

/// Model Number (2 bytes, read-only).
pub const MODEL_NUMBER: u16 = 0;
/// Firmware Version (1, read-only).
pub const FIRMWARE: u16 = 6;
/// ID (1, EEPROM).
pub const ID: u16 = 7;
/// Baud Rate (1, EEPROM): 0 9600, 1 57600, 2 115200, 3 1M, 4 2M, 5 3M, 6 4M, 7 4.5M.
pub const BAUD_RATE: u16 = 8;
/// Return Delay Time (1, EEPROM), 2 µs units.
pub const RETURN_DELAY: u16 = 9;
/// Drive Mode (1, EEPROM).
pub const DRIVE_MODE: u16 = 10;
/// Operating Mode (1, EEPROM): 0 current, 1 velocity, 3 position, 4 extended position,
/// 5 current-based position, 16 PWM.
pub const OPERATING_MODE: u16 = 11;
/// Homing Offset (4, EEPROM).
pub const HOMING_OFFSET: u16 = 20;
/// Moving Threshold (4, EEPROM), 0.229 rpm.
pub const MOVING_THRESHOLD: u16 = 24;
/// Velocity Limit (4, EEPROM), 0.229 rpm.
pub const VELOCITY_LIMIT: u16 = 44;
/// Max Position Limit (4, EEPROM).
pub const MAX_POSITION: u16 = 48;
/// Min Position Limit (4, EEPROM).
pub const MIN_POSITION: u16 = 52;
/// First RAM address: EEPROM (below) is writable only with torque off.
pub const RAM_START: u16 = 64;
/// Torque Enable (1).
pub const TORQUE_ENABLE: u16 = 64;
/// LED (1).
pub const LED: u16 = 65;
/// Status Return Level (1): 0 ping only, 1 ping + read, 2 all.
pub const STATUS_RETURN_LEVEL: u16 = 68;
/// Hardware Error Status (1, read-only).
pub const HARDWARE_ERROR: u16 = 70;
/// Goal Velocity (4), 0.229 rpm, signed.
pub const GOAL_VELOCITY: u16 = 104;
/// Profile Acceleration (4), 214.577 rev/min², 0 = infinite.
pub const PROFILE_ACCELERATION: u16 = 108;
/// Profile Velocity (4), 0.229 rpm, 0 = infinite.
pub const PROFILE_VELOCITY: u16 = 112;
/// Goal Position (4), pulses.
pub const GOAL_POSITION: u16 = 116;
/// Realtime Tick (2, read-only), ms.
pub const REALTIME_TICK: u16 = 120;
/// Moving (1, read-only).
pub const MOVING: u16 = 122;
/// Moving Status (1, read-only).
pub const MOVING_STATUS: u16 = 123;
/// Present PWM (2, read-only).
pub const PRESENT_PWM: u16 = 124;
/// Present Current (2, read-only).
pub const PRESENT_CURRENT: u16 = 126;
/// Present Velocity (4, read-only), 0.229 rpm, signed.
pub const PRESENT_VELOCITY: u16 = 128;
/// Present Position (4, read-only), pulses, signed.
pub const PRESENT_POSITION: u16 = 132;
/// Velocity Trajectory (4, read-only).
pub const VELOCITY_TRAJECTORY: u16 = 136;
/// Position Trajectory (4, read-only).
pub const POSITION_TRAJECTORY: u16 = 140;
/// Present Input Voltage (2, read-only), 0.1 V.
pub const PRESENT_VOLTAGE: u16 = 144;
/// Present Temperature (1, read-only), °C.
pub const PRESENT_TEMPERATURE: u16 = 146;
/// Size of the emulated table (indirect addresses are not emulated).
pub const TABLE_SIZE: usize = 147;

/// Velocity unit: 0.229 rev/min, in pulses/s (4096 pulses per revolution).
pub const PULSES_PER_S_PER_VELOCITY_UNIT: f64 = 0.229 * 4096.0 / 60.0;
/// Acceleration unit: 214.577 rev/min², in pulses/s².
pub const PULSES_PER_S2_PER_ACCEL_UNIT: f64 = 214.577 * 4096.0 / 3600.0;
/// Radians per pulse: 2π/4096.
pub const RAD_PER_PULSE: f64 = std::f64::consts::TAU / 4096.0;
/// Rad/s per velocity unit (0.229 rpm).
pub const RAD_S_PER_VELOCITY_UNIT: f64 = 0.229 * std::f64::consts::TAU / 60.0;

/// The first read-only address range starts here (Hardware Error Status and everything from
/// Realtime Tick on).
pub fn read_only(addr: u16) -> bool {
    matches!(addr, 0..=6 | HARDWARE_ERROR | 120..)
}

/// The baud rate of a Baud Rate register value.
pub fn baud_of(code: u8) -> Option<u32> {
    Some(match code {
        0 => 9600,
        1 => 57_600,
        2 => 115_200,
        3 => 1_000_000,
        4 => 2_000_000,
        5 => 3_000_000,
        6 => 4_000_000,
        7 => 4_500_000,
        _ => return None,
    })
}

/// What a Hardware Error Status byte means (X-series bits).
///
/// ```
/// use sightline_ptu::dxl::table::hardware_error_text;
/// assert_eq!(hardware_error_text(0x04), "overheating");
/// assert_eq!(hardware_error_text(0x24), "overheating, overload");
/// ```
pub fn hardware_error_text(bits: u8) -> String {
    let names = [
        (0x01, "input voltage"),
        (0x04, "overheating"),
        (0x08, "motor encoder"),
        (0x10, "electrical shock"),
        (0x20, "overload"),
    ];
    let v: Vec<&str> = names
        .iter()
        .filter(|(b, _)| bits & b != 0)
        .map(|(_, n)| *n)
        .collect();
    if v.is_empty() {
        format!("unknown bits 0x{bits:02X}")
    } else {
        v.join(", ")
    }
}

/// The text of a status error number (bits 0–6 of the error byte).
pub fn status_error_text(number: u8) -> &'static str {
    match number {
        1 => "result fail",
        2 => "instruction error",
        3 => "CRC error",
        4 => "data range error",
        5 => "data length error",
        6 => "data limit error",
        7 => "access error",
        _ => "unknown error",
    }
}
