//! The Dynamixel head driver: instructions written through `dynamixel2` 0.9.1, statuses read
//! with our own [`StatusReader`] (`dynamixel2`'s reader panics on a status whose length field
//! is below 2, found by the `dxl_driver` fuzz target, and drops a stuffing byte after
//! `FF FF FF FD`).

use std::path::Path;
use std::time::{Duration, Instant};

use dynamixel2::Bus;
use serial2::SerialPort;
use sightline_head::{
    Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, check_move, check_rates,
};

use super::headfile::{DxlHeadFile, DxlJoint};
use super::packet::{Status, StatusReader};
use super::table::*;
use crate::emu::byte_time;
use crate::transport::open_serial;

const BROADCAST: u8 = 0xFE;
const PING: u8 = 0x01;
const READ: u8 = 0x02;
const WRITE: u8 = 0x03;
const REBOOT: u8 = 0x08;
const SYNC_READ: u8 = 0x82;
const SYNC_WRITE: u8 = 0x83;

/// Timeouts of the Dynamixel driver.
#[derive(Debug, Clone, PartialEq)]
pub struct DxlConfig {
    /// How long to wait for a status beyond its time on the wire and the Return Delay Time
    /// (DynamixelSDK and `dynamixel2` use 34 ms).
    pub reply_timeout: Duration,
    /// How long a goto with `wait` may take.
    pub motion_timeout: Duration,
    /// Polling period of `Moving` while waiting for a goto.
    pub poll_interval: Duration,
}

impl Default for DxlConfig {
    fn default() -> DxlConfig {
        DxlConfig {
            reply_timeout: Duration::from_millis(34),
            motion_timeout: Duration::from_secs(30),
            poll_interval: Duration::from_millis(20),
        }
    }
}

/// One servo as it reported itself at start-up.
#[derive(Debug, Clone, PartialEq)]
pub struct DxlServoInfo {
    /// Dynamixel ID.
    pub id: u8,
    /// Model Number (PING).
    pub model_number: u16,
    /// Firmware Version (PING).
    pub firmware: u8,
    /// Velocity Limit (0.229 rpm units).
    pub velocity_limit: u32,
    /// Min / Max Position Limit (counts).
    pub position_limits: (i32, i32),
    /// Operating Mode at start-up.
    pub operating_mode: u8,
    /// Return Delay Time (µs).
    pub return_delay_us: u32,
    /// Status Return Level.
    pub status_return_level: u8,
}

/// Bytes on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DxlWireStats {
    /// Instruction bytes written.
    pub bytes_out: u64,
    /// Status bytes read (counted from the packets parsed).
    pub bytes_in: u64,
    /// Instruction packets written.
    pub instructions: u64,
}

/// A pan-tilt head of two Dynamixel X-series servos over Protocol 2.0.
///
/// - Start-up: PING both IDs (model, firmware), read Operating Mode, Velocity Limit, Position
///   Limits, Return Delay Time, Status Return Level and Hardware Error Status; a servo already
///   in shutdown is a [`HeadError::Fault`].
/// - Rates: velocity mode (Operating Mode 1, written with torque off, then torque on), Goal
///   Velocity in 0.229 rpm units. [`Head::apply_and_read`] is one SYNC_WRITE of both goals
///   and one SYNC_READ of Present Velocity + Present Position (addresses 128–135) per step.
/// - Goto: position mode (3), Profile Velocity from the speed, SYNC_WRITE of Goal Position,
///   waiting on `Moving` when asked.
/// - A status with the alert bit set makes the driver read Hardware Error Status and report
///   a [`HeadError::Fault`] naming the joint and the fault.
/// - Joint angle `θ = sign·(count − zero)·2π/4096`; rates `sign·units·0.229·2π/60`.
pub struct DynamixelHead {
    bus: Bus<Vec<u8>, Vec<u8>>,
    /// The same port as the bus's, for reading statuses with our own reader.
    input: SerialPort,
    statuses: StatusReader,
    info: HeadInfo,
    joints: [DxlJoint; 2],
    servos: Vec<DxlServoInfo>,
    limits: Vec<JointLimits>,
    mode: Option<u8>,
    config: DxlConfig,
    epoch: Instant,
    byte_time: Duration,
    moving: bool,
    last_theta: Option<[f64; 2]>,
    pause: Box<dyn FnMut(Duration) + Send>,
    stats: DxlWireStats,
}

impl std::fmt::Debug for DynamixelHead {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynamixelHead")
            .field("info", &self.info)
            .field("servos", &self.servos)
            .field("mode", &self.mode)
            .finish_non_exhaustive()
    }
}

impl DynamixelHead {
    /// Open the serial device `path` at `baud` (X-series default 57 600) and start up.
    pub fn open(
        path: impl AsRef<Path>,
        baud: u32,
        head: DxlHeadFile,
        device: &str,
        config: DxlConfig,
    ) -> Result<DynamixelHead, HeadError> {
        let port = open_serial(path, baud).map_err(|e| HeadError::Device {
            head: device.to_owned(),
            message: format!("cannot open the serial port: {e}"),
            source: Some(Box::new(e)),
        })?;
        DynamixelHead::new(port, baud, head, device, config)
    }

    /// Start up on an open raw 8N1 port running at `baud` (e.g. one end of
    /// [`SerialPort::pair`]).
    pub fn new(
        port: SerialPort,
        baud: u32,
        head: DxlHeadFile,
        device: &str,
        config: DxlConfig,
    ) -> Result<DynamixelHead, HeadError> {
        let input = port.try_clone().map_err(|e| HeadError::Device {
            head: device.to_owned(),
            message: format!("serial port: {e}"),
            source: Some(Box::new(e)),
        })?;
        let bus =
            Bus::with_buffers(port, vec![0; 512], vec![0; 512]).map_err(|e| HeadError::Device {
                head: device.to_owned(),
                message: format!("serial port: {e}"),
                source: None,
            })?;
        let mut h = DynamixelHead {
            bus,
            input,
            statuses: StatusReader::default(),
            info: HeadInfo::new(device, "dynamixel"),
            joints: head.joints(),
            servos: Vec::new(),
            limits: Vec::new(),
            mode: None,
            config,
            epoch: Instant::now(),
            byte_time: byte_time(baud),
            moving: false,
            last_theta: None,
            pause: Box::new(std::thread::sleep),
            stats: DxlWireStats::default(),
        };
        h.start_up()?;
        Ok(h)
    }

    /// Replace how the driver waits while polling a goto (the emulated head on virtual time
    /// advances its clock instead of sleeping).
    pub fn set_pause(&mut self, pause: Box<dyn FnMut(Duration) + Send>) {
        self.pause = pause;
    }

    /// The servos as they reported themselves.
    pub fn servos(&self) -> &[DxlServoInfo] {
        &self.servos
    }

    /// Bytes on the bus so far.
    pub fn wire_stats(&self) -> DxlWireStats {
        self.stats
    }

    /// The wall-clock epoch of [`JointState::t`].
    pub fn epoch(&self) -> Instant {
        self.epoch
    }

    fn start_up(&mut self) -> Result<(), HeadError> {
        let mut models = Vec::new();
        let mut torque = [false; 2];
        for j in 0..2 {
            let id = self.joints[j].id;
            let r = self.transfer(id, PING, &[], Some(3), &format!("ping ID {id}"))?;
            models.push((u16::from_le_bytes([r[0], r[1]]), r[2]));
        }
        self.info.model = Some(
            models
                .iter()
                .zip(&self.joints)
                .map(|((m, _), j)| format!("ID {} model {m}", j.id))
                .collect::<Vec<_>>()
                .join(", "),
        );
        self.info.firmware = Some(
            models
                .iter()
                .map(|(_, f)| f.to_string())
                .collect::<Vec<_>>()
                .join(", "),
        );
        for j in 0..2 {
            let id = self.joints[j].id;
            // Torque Enable (64) .. Status Return Level (68) in one read.
            let ram = self.read(id, TORQUE_ENABLE, 5)?;
            let srl = ram[4];
            torque[j] = ram[0] != 0;
            if srl == 0 {
                return Err(self.device_error(format!(
                    "ID {id}: Status Return Level 0 answers pings only; set it to 1 or 2"
                )));
            }
            let rdt = self.read(id, RETURN_DELAY, 3)?;
            let lim = self.read(id, VELOCITY_LIMIT, 12)?;
            let hw = self.read(id, HARDWARE_ERROR, 1)?[0];
            if hw != 0 {
                return Err(self.fault(j, hw));
            }
            let word = |o: usize| u32::from_le_bytes([lim[o], lim[o + 1], lim[o + 2], lim[o + 3]]);
            let s = DxlServoInfo {
                id,
                model_number: models[j].0,
                firmware: models[j].1,
                velocity_limit: word(0),
                position_limits: (word(8) as i32, word(4) as i32),
                operating_mode: rdt[2],
                return_delay_us: 2 * u32::from(rdt[0]),
                status_return_level: srl,
            };
            // Goal Velocity (address 104) is a signed 4-byte value, so a Velocity Limit above
            // i32::MAX cannot bound it (fuzz finding `dxl_driver/velocity_limit_above_i32_max`:
            // 0xFF000000 wrapped to a negative bound and panicked in the command's clamp).
            if s.velocity_limit == 0
                || s.velocity_limit > i32::MAX as u32
                || s.position_limits.0 >= s.position_limits.1
            {
                return Err(self.device_error(format!(
                    "ID {id}: Velocity Limit {} or Position Limits {}..{} are not usable",
                    s.velocity_limit, s.position_limits.0, s.position_limits.1
                )));
            }
            self.servos.push(s);
        }
        // A mode counts as set only with torque on in both servos (otherwise nothing moves).
        if self.servos[0].operating_mode == self.servos[1].operating_mode && torque == [true; 2] {
            self.mode = Some(self.servos[0].operating_mode);
        }
        self.limits = (0..2).map(|j| self.joint_limits(j)).collect();
        // The head file's range must meet the servo's: otherwise lower > upper and no angle is
        // allowed (fuzz finding `dxl_driver/limits_do_not_intersect`).
        for (j, l) in self.limits.iter().enumerate() {
            if l.lower.is_nan() || l.upper.is_nan() || l.lower > l.upper {
                let s = &self.servos[j];
                let (a, b) = (
                    self.theta(j, s.position_limits.0),
                    self.theta(j, s.position_limits.1),
                );
                return Err(self.device_error(format!(
                    "ID {}: the head file's limits {}..{} rad do not meet the servo's Position \
                     Limits {}..{} ({:.4}..{:.4} rad)",
                    s.id,
                    fmt_limit(self.joints[j].lower),
                    fmt_limit(self.joints[j].upper),
                    s.position_limits.0,
                    s.position_limits.1,
                    a.min(b),
                    a.max(b)
                )));
            }
        }
        Ok(())
    }

    fn joint_limits(&self, j: usize) -> JointLimits {
        let s = &self.servos[j];
        let a = self.theta(j, s.position_limits.0);
        let b = self.theta(j, s.position_limits.1);
        let jt = &self.joints[j];
        JointLimits {
            lower: a.min(b).max(jt.lower.unwrap_or(f64::NEG_INFINITY)),
            upper: a.max(b).min(jt.upper.unwrap_or(f64::INFINITY)),
            max_velocity: f64::from(s.velocity_limit) * RAD_S_PER_VELOCITY_UNIT,
        }
    }

    fn theta(&self, j: usize, count: i32) -> f64 {
        let jt = &self.joints[j];
        f64::from(jt.sign) * (f64::from(count) - f64::from(jt.zero)) * RAD_PER_PULSE
    }

    /// Counts for `theta` (inside the joint's limits, so inside the servo's range).
    fn count(&self, j: usize, theta: f64) -> i32 {
        let jt = &self.joints[j];
        let c = f64::from(jt.zero) + f64::from(jt.sign) * (theta / RAD_PER_PULSE).round();
        c.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }

    fn velocity_units(&self, j: usize, rate: f64) -> i32 {
        // In 1..=i32::MAX: checked at open.
        let lim = self.servos[j].velocity_limit as i32;
        (i32::from(self.joints[j].sign) * (rate / RAD_S_PER_VELOCITY_UNIT).round() as i32)
            .clamp(-lim, lim)
    }

    fn device_error(&self, message: String) -> HeadError {
        HeadError::Device {
            head: self.info.device.clone(),
            message,
            source: None,
        }
    }

    fn fault(&self, joint: usize, bits: u8) -> HeadError {
        HeadError::Fault {
            head: self.info.device.clone(),
            joint,
            message: format!(
                "ID {} Hardware Error Status 0x{bits:02X} ({}); torque is off until the servo is rebooted",
                self.joints[joint].id,
                hardware_error_text(bits)
            ),
        }
    }

    fn joint_of(&self, id: u8) -> usize {
        usize::from(self.joints[1].id == id)
    }

    /// The next status packet from the bus, read until `deadline`: a timeout, a lost port, a
    /// packet that is no valid status, and a status with an error number (the instruction was
    /// refused) are errors; the alert bit is the caller's.
    fn next_status(
        &mut self,
        deadline: Instant,
        what: &str,
        timeout: Duration,
    ) -> Result<Status, HeadError> {
        let mut buf = [0u8; 512];
        // Bounded: each pass reads bytes, or waits until the deadline, which then ends it.
        let status = loop {
            if let Some(s) = self.statuses.next_status() {
                break s.map_err(|why| {
                    self.device_error(format!("{what}: invalid status packet: {why}"))
                })?;
            }
            let Some(left) = deadline.checked_duration_since(Instant::now()) else {
                return Err(HeadError::Timeout {
                    head: self.info.device.clone(),
                    command: what.to_owned(),
                    timeout_ms: timeout.as_millis() as u64,
                });
            };
            self.input
                .set_read_timeout(left.max(Duration::from_micros(100)))
                .ok();
            match self.input.read(&mut buf) {
                Ok(n) => self.statuses.push(&buf[..n]),
                Err(e) if crate::transport::timed_out(&e) => {}
                Err(e) => {
                    return Err(HeadError::Disconnected {
                        head: self.info.device.clone(),
                        message: format!("{what}: {e}"),
                    });
                }
            }
        };
        self.stats.bytes_in += 11 + status.params.len() as u64;
        if status.error_number() != 0 {
            return Err(HeadError::Refused {
                head: self.info.device.clone(),
                command: what.to_owned(),
                message: format!(
                    "status error {} ({})",
                    status.error_number(),
                    status_error_text(status.error_number())
                ),
            });
        }
        Ok(status)
    }

    fn write_packet(
        &mut self,
        id: u8,
        inst: u8,
        params: &[u8],
        what: &str,
    ) -> Result<(), HeadError> {
        // What was buffered answers an earlier instruction (the bus also discards the kernel's
        // input buffer).
        self.statuses.clear();
        let r = self
            .bus
            .write_instruction(id, inst, params.len(), |buf| buf.copy_from_slice(params));
        self.stats.bytes_out += 10 + params.len() as u64;
        self.stats.instructions += 1;
        r.map_err(|e| HeadError::Disconnected {
            head: self.info.device.clone(),
            message: format!("{what}: {e}"),
        })
    }

    /// The deadline for a status of `params` bytes from servo `joint`'s Return Delay Time.
    fn status_timeout(&self, params: usize) -> Duration {
        let rdt = self
            .servos
            .iter()
            .map(|s| s.return_delay_us)
            .max()
            .unwrap_or(500);
        self.byte_time * (11 + params) as u32
            + Duration::from_micros(u64::from(rdt))
            + self.config.reply_timeout
    }

    /// Read one status from `id`; returns its parameters (checked to be `expect` long) and
    /// its alert bit.
    fn read_status(
        &mut self,
        id: u8,
        expect: Option<usize>,
        what: &str,
    ) -> Result<(Vec<u8>, bool), HeadError> {
        self.read_status_from(&[id], expect, what)
            .map(|(_, data, alert)| (data, alert))
    }

    /// Read one status from one of `ids`: (its ID, parameters, alert bit).
    fn read_status_from(
        &mut self,
        ids: &[u8],
        expect: Option<usize>,
        what: &str,
    ) -> Result<(u8, Vec<u8>, bool), HeadError> {
        let timeout = self.status_timeout(expect.unwrap_or(4));
        let status = self.next_status(Instant::now() + timeout, what, timeout)?;
        let (pid, alert, data) = (status.id, status.alert(), status.params);
        if !ids.contains(&pid) {
            return Err(
                self.device_error(format!("{what}: status from ID {pid}, expected ID {ids:?}"))
            );
        }
        if let Some(n) = expect
            && data.len() != n
        {
            return Err(self.device_error(format!(
                "{what}: status with {} parameters, expected {n}",
                data.len()
            )));
        }
        Ok((pid, data, alert))
    }

    /// The fault of servo `id`, which just sent a status with the alert bit.
    fn alert_fault(&mut self, id: u8) -> HeadError {
        let j = self.joint_of(id);
        match self.read_hardware_error(id) {
            Ok(bits) => self.fault(j, bits),
            Err(e) => e,
        }
    }

    fn read_hardware_error(&mut self, id: u8) -> Result<u8, HeadError> {
        let what = format!("read Hardware Error Status of ID {id}");
        self.write_packet(id, READ, &[70, 0, 1, 0], &what)?;
        let timeout = self.status_timeout(1);
        let s = self.next_status(Instant::now() + timeout, &what, timeout)?;
        Ok(s.params.first().copied().unwrap_or(0))
    }

    fn transfer(
        &mut self,
        id: u8,
        inst: u8,
        params: &[u8],
        expect: Option<usize>,
        what: &str,
    ) -> Result<Vec<u8>, HeadError> {
        self.write_packet(id, inst, params, what)?;
        let (data, alert) = self.read_status(id, expect, what)?;
        if alert {
            return Err(self.alert_fault(id));
        }
        Ok(data)
    }

    fn read(&mut self, id: u8, addr: u16, len: u16) -> Result<Vec<u8>, HeadError> {
        let a = addr.to_le_bytes();
        let l = len.to_le_bytes();
        let what = format!("read {len} bytes at {addr} of ID {id}");
        self.transfer(
            id,
            READ,
            &[a[0], a[1], l[0], l[1]],
            Some(usize::from(len)),
            &what,
        )
    }

    /// WRITE with a status when the Status Return Level asks for one.
    fn write(&mut self, id: u8, addr: u16, data: &[u8]) -> Result<(), HeadError> {
        let mut p = addr.to_le_bytes().to_vec();
        p.extend_from_slice(data);
        let what = format!("write {data:?} at {addr} of ID {id}");
        let srl = self
            .servos
            .iter()
            .find(|s| s.id == id)
            .map_or(2, |s| s.status_return_level);
        if srl >= 2 {
            self.transfer(id, WRITE, &p, Some(0), &what).map(|_| ())
        } else {
            self.write_packet(id, WRITE, &p, &what)
        }
    }

    fn sync_write_i32(&mut self, addr: u16, values: [i32; 2]) -> Result<(), HeadError> {
        let mut p = Vec::with_capacity(14);
        p.extend_from_slice(&addr.to_le_bytes());
        p.extend_from_slice(&4u16.to_le_bytes());
        for (joint, value) in self.joints.iter().zip(values) {
            p.push(joint.id);
            p.extend_from_slice(&value.to_le_bytes());
        }
        self.write_packet(BROADCAST, SYNC_WRITE, &p, &format!("sync write at {addr}"))
    }

    /// One SYNC_READ of `len` bytes at `addr` from both servos; returns the data and the time
    /// the instruction had fully reached the servos (when they sampled).
    fn sync_read(&mut self, addr: u16, len: u16) -> Result<([Vec<u8>; 2], Instant), HeadError> {
        let a = addr.to_le_bytes();
        let l = len.to_le_bytes();
        let p = [a[0], a[1], l[0], l[1], self.joints[0].id, self.joints[1].id];
        let what = format!("sync read {len} bytes at {addr}");
        let sent = Instant::now();
        self.write_packet(BROADCAST, SYNC_READ, &p, &what)?;
        let sampled = sent + self.byte_time * (10 + p.len()) as u32;
        let ids = [self.joints[0].id, self.joints[1].id];
        let mut out: [Option<Vec<u8>>; 2] = [None, None];
        let mut first_err = None;
        let mut alerted = None;
        // Each status names its ID: a missing one is detected by the other's arriving, and
        // both are read even after an error so the next exchange starts clean.
        for _ in 0..2 {
            let expect_id = if out[0].is_none() { ids[0] } else { ids[1] };
            match self.read_status_from(&ids, Some(usize::from(len)), &what) {
                Ok((pid, d, alert)) => {
                    let j = usize::from(pid == ids[1] && pid != ids[0]);
                    if out[j].is_some() {
                        first_err.get_or_insert(
                            self.device_error(format!("{what}: a second status from ID {pid}")),
                        );
                        continue;
                    }
                    if pid != expect_id {
                        first_err.get_or_insert(HeadError::Timeout {
                            head: self.info.device.clone(),
                            command: format!("{what} (no status from ID {expect_id})"),
                            timeout_ms: self.status_timeout(usize::from(len)).as_millis() as u64,
                        });
                    }
                    out[j] = Some(d);
                    if alert && alerted.is_none() {
                        alerted = Some(pid);
                    }
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                    if matches!(first_err, Some(HeadError::Timeout { .. })) {
                        break;
                    }
                }
            }
        }
        if let Some(e) = first_err {
            return Err(e);
        }
        if let Some(id) = alerted {
            return Err(self.alert_fault(id));
        }
        let [Some(a), Some(b)] = out else {
            return Err(self.device_error(format!("{what}: statuses missing")));
        };
        let out = [a, b];
        Ok((out, sampled))
    }

    /// Put both servos in `mode` with torque on: EEPROM (Operating Mode) is writable only with
    /// torque off, so torque off, mode, torque on, for a servo not already there.
    fn ensure_mode(&mut self, mode: u8) -> Result<(), HeadError> {
        if self.mode == Some(mode) {
            return Ok(());
        }
        for j in 0..2 {
            let id = self.joints[j].id;
            self.write(id, TORQUE_ENABLE, &[0])?;
            self.write(id, OPERATING_MODE, &[mode])?;
            self.write(id, TORQUE_ENABLE, &[1])?;
            self.servos[j].operating_mode = mode;
        }
        self.mode = Some(mode);
        Ok(())
    }

    fn refuse(&mut self, e: HeadError) -> HeadError {
        if self.moving {
            let _ = self.halt();
        }
        e
    }

    /// The rates actually sent: a joint at a limit is not driven further into it (the servo
    /// in velocity mode has no position limits of its own).
    fn guarded(&self, rates: &[f64]) -> [f64; 2] {
        let mut r = [rates[0], rates[1]];
        if let Some(th) = self.last_theta {
            for j in 0..2 {
                let l = &self.limits[j];
                if (th[j] >= l.upper && r[j] > 0.0) || (th[j] <= l.lower && r[j] < 0.0) {
                    r[j] = 0.0;
                }
            }
        }
        r
    }

    /// Send the rates (one SYNC_WRITE of Goal Velocity) without reading anything back.
    pub fn send_rates(&mut self, rates: &[f64]) -> Result<(), HeadError> {
        if let Err(e) = check_rates(&self.info.device, &self.limits, rates) {
            return Err(self.refuse(e));
        }
        self.ensure_mode(1)?;
        let r = self.guarded(rates);
        let units = [self.velocity_units(0, r[0]), self.velocity_units(1, r[1])];
        self.sync_write_i32(GOAL_VELOCITY, units)?;
        self.moving = units != [0, 0];
        Ok(())
    }

    /// Move to `positions` (rad) in position mode at `speed` (rad/s; `None`: the servo's
    /// Velocity Limit); with `wait`, poll `Moving` until both servos stop.
    pub fn goto(
        &mut self,
        positions: &[f64],
        speed: Option<f64>,
        wait: bool,
    ) -> Result<(), HeadError> {
        if let Err(e) = check_move(&self.info.device, &self.limits, &[], positions, speed) {
            return Err(self.refuse(e));
        }
        self.ensure_mode(3)?;
        let units = match speed {
            Some(s) => ((s / RAD_S_PER_VELOCITY_UNIT).round() as i32).max(1),
            None => 0, // 0 = the Velocity Limit
        };
        self.sync_write_i32(PROFILE_VELOCITY, [units; 2])?;
        let goals = [self.count(0, positions[0]), self.count(1, positions[1])];
        self.sync_write_i32(GOAL_POSITION, goals)?;
        self.moving = true;
        if wait {
            self.wait_until_still(goals)?;
        }
        Ok(())
    }

    fn wait_until_still(&mut self, goals: [i32; 2]) -> Result<(), HeadError> {
        let polls = (self.config.motion_timeout.as_secs_f64()
            / self.config.poll_interval.as_secs_f64().max(1e-3))
        .ceil() as u64;
        for _ in 0..polls.max(1) {
            (self.pause)(self.config.poll_interval);
            let (d, _) = self.sync_read(PRESENT_POSITION, 4)?;
            let at: Vec<i32> = d
                .iter()
                .map(|v| i32::from_le_bytes([v[0], v[1], v[2], v[3]]))
                .collect();
            if at[0] == goals[0] && at[1] == goals[1] {
                self.moving = false;
                return Ok(());
            }
        }
        Err(HeadError::Timeout {
            head: self.info.device.clone(),
            command: "goto (waiting for the goal position)".into(),
            timeout_ms: self.config.motion_timeout.as_millis() as u64,
        })
    }

    /// Home: goto 0 rad on both joints and wait.
    pub fn home(&mut self) -> Result<(), HeadError> {
        self.goto(&[0.0, 0.0], None, true)
    }

    /// REBOOT both servos (clears a hardware error; torque comes back off).
    pub fn reboot(&mut self) -> Result<(), HeadError> {
        for j in 0..2 {
            let id = self.joints[j].id;
            self.transfer(id, REBOOT, &[], Some(0), &format!("reboot ID {id}"))?;
        }
        self.mode = None;
        Ok(())
    }

    /// Read θ (and θ̇) with one SYNC_READ; `t` on the driver's wall clock.
    fn read_into(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        let (d, sampled) = self.sync_read(PRESENT_VELOCITY, 8)?;
        let mut theta = [0.0; 2];
        let mut rate = [0.0; 2];
        for j in 0..2 {
            let v = i32::from_le_bytes([d[j][0], d[j][1], d[j][2], d[j][3]]);
            let p = i32::from_le_bytes([d[j][4], d[j][5], d[j][6], d[j][7]]);
            theta[j] = self.theta(j, p);
            rate[j] = f64::from(self.joints[j].sign) * f64::from(v) * RAD_S_PER_VELOCITY_UNIT;
        }
        self.last_theta = Some(theta);
        out.set(&theta, Some(&rate), (sampled - self.epoch).as_secs_f64());
        Ok(())
    }
}

impl Head for DynamixelHead {
    fn info(&self) -> &HeadInfo {
        &self.info
    }

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn time_base(&self) -> TimeBase {
        TimeBase::Wall { epoch: self.epoch }
    }

    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.read_into(out)
    }

    fn apply_rates(&mut self, rates: &[f64], _dt: f64) -> Result<(), HeadError> {
        self.send_rates(rates)
    }

    fn halt(&mut self) -> Result<(), HeadError> {
        match self.mode {
            Some(1) => self.sync_write_i32(GOAL_VELOCITY, [0, 0])?,
            _ => {
                let (d, _) = self.sync_read(PRESENT_POSITION, 4)?;
                let at = [0, 1].map(|j| i32::from_le_bytes([d[j][0], d[j][1], d[j][2], d[j][3]]));
                self.sync_write_i32(GOAL_POSITION, at)?;
            }
        }
        self.moving = false;
        Ok(())
    }
}

/// A head file limit as written (`unbounded` when not given).
fn fmt_limit(v: Option<f64>) -> String {
    match v {
        Some(x) => x.to_string(),
        None => "unbounded".into(),
    }
}
