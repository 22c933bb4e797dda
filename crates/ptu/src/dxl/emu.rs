//! An emulated Dynamixel X-series bus: one or more servos sharing a Protocol 2.0 line.

use std::collections::VecDeque;
use std::time::Duration;

use super::packet::{BROADCAST, Instruction, PacketReader, status};
use super::table::*;
use crate::emu::{Emulator, Queued, secs};
use crate::fault::{Fault, FaultSpec};
use crate::motion::{Axis, Goal};

const PING: u8 = 0x01;
const READ: u8 = 0x02;
const WRITE: u8 = 0x03;
const REG_WRITE: u8 = 0x04;
const ACTION: u8 = 0x05;
const FACTORY_RESET: u8 = 0x06;
const REBOOT: u8 = 0x08;
const SYNC_READ: u8 = 0x82;
const SYNC_WRITE: u8 = 0x83;
const BULK_READ: u8 = 0x92;
const BULK_WRITE: u8 = 0x93;

/// Status error numbers.
const ERR_INSTRUCTION: u8 = 2;
const ERR_CRC: u8 = 3;
const ERR_RANGE: u8 = 4;
const ERR_LENGTH: u8 = 5;
const ERR_LIMIT: u8 = 6;
const ERR_ACCESS: u8 = 7;

/// A servo model: what the control table holds at factory reset.
#[derive(Debug, Clone, PartialEq)]
pub struct DxlModel {
    /// Name (`XM430-W350`).
    pub name: String,
    /// Model Number (address 0).
    pub model_number: u16,
    /// Firmware Version (address 6).
    pub firmware: u8,
    /// Velocity Limit default (0.229 rpm units).
    pub velocity_limit: u32,
}

impl DxlModel {
    /// XM430-W350-T/R. Model number 1020 and firmware 45 are from ROBOTIS' tables but marked
    /// unverified in our notes (§8); Velocity Limit 167 (≈ 38 rpm, 4.0 rad/s) is the e-manual
    /// default.
    pub fn xm430_w350() -> DxlModel {
        DxlModel {
            name: "XM430-W350".into(),
            model_number: 1020,
            firmware: 45,
            velocity_limit: 167,
        }
    }

    /// XM430-W210: model number 1030 (e-manual, seen), Velocity Limit 330.
    pub fn xm430_w210() -> DxlModel {
        DxlModel {
            name: "XM430-W210".into(),
            model_number: 1030,
            firmware: 45,
            velocity_limit: 330,
        }
    }

    /// A preset by name (`xm430-w350`, `xm430-w210`, case-insensitive).
    ///
    /// ```
    /// use sightline_ptu::dxl::DxlModel;
    /// assert_eq!(DxlModel::by_name("XM430-W210").unwrap().model_number, 1030);
    /// assert!(DxlModel::by_name("ax-12").is_none());
    /// ```
    pub fn by_name(name: &str) -> Option<DxlModel> {
        match name.to_ascii_lowercase().as_str() {
            "xm430-w350" => Some(DxlModel::xm430_w350()),
            "xm430-w210" => Some(DxlModel::xm430_w210()),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
struct Motor {
    model: DxlModel,
    table: [u8; TABLE_SIZE],
    axis: Axis,
    registered: Option<(u16, Vec<u8>)>,
}

fn get(t: &[u8], addr: u16, n: usize) -> u32 {
    let a = usize::from(addr);
    let mut v = [0u8; 4];
    v[..n].copy_from_slice(&t[a..a + n]);
    u32::from_le_bytes(v)
}

fn put(t: &mut [u8], addr: u16, n: usize, value: u32) {
    let a = usize::from(addr);
    t[a..a + n].copy_from_slice(&value.to_le_bytes()[..n]);
}

impl Motor {
    fn new(model: &DxlModel, id: u8) -> Motor {
        let mut m = Motor {
            model: model.clone(),
            table: [0; TABLE_SIZE],
            axis: Axis::new(2048.0, f64::INFINITY),
            registered: None,
        };
        m.factory_reset(Some(id), true);
        m
    }

    fn factory_reset(&mut self, keep_id: Option<u8>, keep_baud: bool) {
        let id = keep_id.unwrap_or(1);
        let baud = if keep_baud {
            self.table[usize::from(BAUD_RATE)]
        } else {
            1
        };
        let t = &mut self.table;
        t.fill(0);
        put(t, MODEL_NUMBER, 2, u32::from(self.model.model_number));
        put(t, FIRMWARE, 1, u32::from(self.model.firmware));
        put(t, ID, 1, u32::from(id));
        put(t, BAUD_RATE, 1, u32::from(if keep_baud { baud } else { 1 }));
        put(t, RETURN_DELAY, 1, 250);
        put(t, OPERATING_MODE, 1, 3);
        put(t, MOVING_THRESHOLD, 4, 10);
        put(t, VELOCITY_LIMIT, 4, self.model.velocity_limit);
        put(t, MAX_POSITION, 4, 4095);
        put(t, MIN_POSITION, 4, 0);
        put(t, STATUS_RETURN_LEVEL, 1, 2);
        put(t, PRESENT_VOLTAGE, 2, 120);
        put(t, PRESENT_TEMPERATURE, 1, 38);
        self.axis.v = 0.0;
        self.axis.goal = Goal::Velocity(0.0);
        self.registered = None;
    }

    fn id(&self) -> u8 {
        self.table[usize::from(ID)]
    }
    fn mode(&self) -> u8 {
        self.table[usize::from(OPERATING_MODE)]
    }
    fn torque(&self) -> bool {
        self.table[usize::from(TORQUE_ENABLE)] != 0
    }
    fn hw_error(&self) -> u8 {
        self.table[usize::from(HARDWARE_ERROR)]
    }
    fn srl(&self) -> u8 {
        self.table[usize::from(STATUS_RETURN_LEVEL)]
    }
    fn return_delay(&self) -> Duration {
        Duration::from_micros(2 * u64::from(self.table[usize::from(RETURN_DELAY)]))
    }
    fn error_byte(&self, number: u8) -> u8 {
        number | if self.hw_error() != 0 { 0x80 } else { 0 }
    }

    /// Re-derive the motion goal from the table.
    fn update_goal(&mut self) {
        let t = &self.table;
        let accel_units = get(t, PROFILE_ACCELERATION, 4);
        self.axis.accel = if accel_units == 0 {
            f64::INFINITY
        } else {
            f64::from(accel_units) * PULSES_PER_S2_PER_ACCEL_UNIT
        };
        if !self.torque() {
            self.axis.v = 0.0;
            self.axis.goal = Goal::Velocity(0.0);
            return;
        }
        let vlimit = f64::from(get(t, VELOCITY_LIMIT, 4)) * PULSES_PER_S_PER_VELOCITY_UNIT;
        self.axis.goal = match self.mode() {
            1 => Goal::Velocity(
                f64::from(get(t, GOAL_VELOCITY, 4) as i32) * PULSES_PER_S_PER_VELOCITY_UNIT,
            ),
            3..=5 => {
                let pv = get(t, PROFILE_VELOCITY, 4);
                let speed = if pv == 0 {
                    vlimit.max(1.0)
                } else {
                    f64::from(pv) * PULSES_PER_S_PER_VELOCITY_UNIT
                };
                Goal::Position {
                    target: f64::from(get(t, GOAL_POSITION, 4) as i32),
                    speed,
                }
            }
            _ => Goal::Velocity(0.0),
        };
        // With Profile Acceleration 0 the new speed holds at once.
        self.axis.advance(0.0, None);
    }

    /// Refresh the read-only registers from the mechanism.
    fn refresh(&mut self, now: Duration) {
        let v_units = (self.axis.v / PULSES_PER_S_PER_VELOCITY_UNIT).round() as i32;
        let threshold = get(&self.table, MOVING_THRESHOLD, 4) as i32;
        let moving = (v_units.abs() > threshold || !self.axis.settled()) && self.torque();
        let t = &mut self.table;
        put(t, PRESENT_VELOCITY, 4, v_units as u32);
        put(t, PRESENT_POSITION, 4, self.axis.x.round() as i32 as u32);
        put(t, VELOCITY_TRAJECTORY, 4, v_units as u32);
        put(t, POSITION_TRAJECTORY, 4, self.axis.x.round() as i32 as u32);
        put(t, MOVING, 1, u32::from(moving));
        put(t, REALTIME_TICK, 2, (now.as_millis() % 32768) as u32);
    }

    /// Apply a write of `data` at `addr`; `Err(error number)` leaves the table unchanged.
    fn write(&mut self, addr: u16, data: &[u8]) -> Result<(), u8> {
        let a = usize::from(addr);
        let end = a + data.len();
        if data.is_empty() || end > TABLE_SIZE {
            return Err(ERR_LENGTH);
        }
        if (addr..addr + data.len() as u16).any(read_only) {
            return Err(ERR_ACCESS);
        }
        if addr < RAM_START && self.torque() {
            return Err(ERR_ACCESS);
        }
        let mut t = self.table;
        t[a..end].copy_from_slice(data);
        let touches = |field: u16, n: u16| addr < field + n && field < addr + data.len() as u16;
        if touches(OPERATING_MODE, 1)
            && !matches!(t[usize::from(OPERATING_MODE)], 0 | 1 | 3 | 4 | 5 | 16)
        {
            return Err(ERR_RANGE);
        }
        if touches(ID, 1) && t[usize::from(ID)] > 252 {
            return Err(ERR_RANGE);
        }
        if touches(BAUD_RATE, 1) && baud_of(t[usize::from(BAUD_RATE)]).is_none() {
            return Err(ERR_RANGE);
        }
        if touches(STATUS_RETURN_LEVEL, 1) && t[usize::from(STATUS_RETURN_LEVEL)] > 2 {
            return Err(ERR_RANGE);
        }
        if touches(TORQUE_ENABLE, 1) && t[64] > 1 {
            return Err(ERR_RANGE);
        }
        if touches(TORQUE_ENABLE, 1) && t[64] == 1 && self.hw_error() != 0 {
            // A servo in shutdown refuses torque until rebooted.
            return Err(1);
        }
        let vlimit = get(&t, VELOCITY_LIMIT, 4) as i64;
        if touches(GOAL_VELOCITY, 4) && i64::from(get(&t, GOAL_VELOCITY, 4) as i32).abs() > vlimit {
            return Err(ERR_LIMIT);
        }
        if touches(GOAL_POSITION, 4) && self.mode() == 3 {
            let g = get(&t, GOAL_POSITION, 4) as i32;
            if g < get(&t, MIN_POSITION, 4) as i32 || g > get(&t, MAX_POSITION, 4) as i32 {
                return Err(ERR_LIMIT);
            }
        }
        let mode_changed = touches(OPERATING_MODE, 1) && t[11] != self.table[11];
        let torque_on = touches(TORQUE_ENABLE, 1) && t[64] == 1 && self.table[64] == 0;
        self.table = t;
        if mode_changed {
            // Changing Operating Mode resets the profiles (e-manual).
            put(&mut self.table, PROFILE_ACCELERATION, 4, 0);
            put(&mut self.table, PROFILE_VELOCITY, 4, 0);
            put(&mut self.table, GOAL_VELOCITY, 4, 0);
        }
        if torque_on {
            if self.mode() == 3 {
                // Present Position snaps back into 0..4095 in position mode.
                self.axis.x = self.axis.x.rem_euclid(4096.0);
            }
            // The goal starts where the servo is: no jump when torque comes on.
            put(
                &mut self.table,
                GOAL_POSITION,
                4,
                self.axis.x.round() as i32 as u32,
            );
            put(&mut self.table, GOAL_VELOCITY, 4, 0);
        }
        self.update_goal();
        Ok(())
    }

    fn read(&self, addr: u16, len: u16) -> Result<Vec<u8>, u8> {
        let a = usize::from(addr);
        let end = a + usize::from(len);
        if len == 0 || end > TABLE_SIZE {
            return Err(ERR_LENGTH);
        }
        Ok(self.table[a..end].to_vec())
    }

    fn fault(&mut self, bits: u8) {
        self.table[usize::from(HARDWARE_ERROR)] = bits;
        self.table[usize::from(TORQUE_ENABLE)] = 0;
        self.update_goal();
    }
}

/// An emulated Protocol 2.0 bus of X-series servos: control table (EEPROM writable only with
/// torque off, read-only areas, range and limit checks with the protocol's error numbers),
/// PING/READ/WRITE/REG_WRITE/ACTION/FACTORY_RESET/REBOOT/SYNC_READ/SYNC_WRITE/BULK_READ/
/// BULK_WRITE, Status Return Level, Return Delay Time, velocity and position modes with
/// Profile Acceleration/Velocity, and the faults of [`crate::fault`] (bad CRC, missing status,
/// alert bit, garbage, late status, disconnect).
///
/// ```
/// use std::time::Duration;
/// use sightline_ptu::dxl::DxlBus;
/// use sightline_ptu::dxl::packet::{encode, status};
/// use sightline_ptu::emu::Emulator;
/// let mut bus = DxlBus::pan_tilt();
/// bus.receive(Duration::ZERO, &encode(1, 0x01, &[]));
/// let mut out = Vec::new();
/// bus.poll(Duration::from_millis(1), &mut out);
/// // PING ID 1 → model 1020 (0x03FC), firmware 45, after the 500 µs Return Delay Time.
/// assert_eq!(out, status(1, 0, &[0xFC, 0x03, 45]));
/// ```
#[derive(Debug, Clone)]
pub struct DxlBus {
    motors: Vec<Motor>,
    reader: PacketReader,
    now: Duration,
    out: VecDeque<(Duration, Vec<u8>)>,
    instructions: u64,
    faults: Vec<Fault>,
    disconnected: bool,
    /// Time per byte of a status, for chaining the statuses of a SYNC_READ; `None`: from the
    /// Baud Rate register.
    status_byte_time: Option<Duration>,
}

impl DxlBus {
    /// Servos of `model` with the given IDs, factory settings (position mode, torque off,
    /// Present Position 2048), no faults.
    pub fn new(model: DxlModel, ids: &[u8]) -> DxlBus {
        DxlBus::with_faults(model, ids, &FaultSpec::none())
    }

    /// As [`DxlBus::new`], with injected faults.
    pub fn with_faults(model: DxlModel, ids: &[u8], faults: &FaultSpec) -> DxlBus {
        DxlBus {
            motors: ids.iter().map(|&id| Motor::new(&model, id)).collect(),
            reader: PacketReader::default(),
            now: Duration::ZERO,
            out: VecDeque::new(),
            instructions: 0,
            faults: faults.faults().to_vec(),
            disconnected: false,
            status_byte_time: None,
        }
    }

    /// Chain statuses as if bytes took `byte_time` (the emulated heads on simulated time use
    /// zero: exchanges take no simulated time). By default the Baud Rate register decides.
    pub fn set_status_byte_time(&mut self, byte_time: Duration) {
        self.status_byte_time = Some(byte_time);
    }

    fn byte_time_of(&self, motor: usize) -> Duration {
        self.status_byte_time.unwrap_or_else(|| {
            let code = self.motors[motor].table[usize::from(BAUD_RATE)];
            crate::emu::byte_time(baud_of(code).unwrap_or(57_600))
        })
    }

    /// Two XM430-W350, ID 1 (pan) and ID 2 (tilt): the default head.
    pub fn pan_tilt() -> DxlBus {
        DxlBus::new(DxlModel::xm430_w350(), &[1, 2])
    }

    /// Instruction packets received so far (including corrupt ones).
    pub fn instructions_received(&self) -> u64 {
        self.instructions
    }

    /// The true position (pulses) and velocity (pulses/s) of servo `id`.
    pub fn motion(&self, id: u8) -> Option<(f64, f64)> {
        self.motors
            .iter()
            .find(|m| m.id() == id)
            .map(|m| (m.axis.x, m.axis.v))
    }

    /// A control table byte of servo `id` (tests look at modes and torque).
    pub fn register(&self, id: u8, addr: u16) -> Option<u8> {
        self.motors
            .iter()
            .find(|m| m.id() == id)
            .and_then(|m| m.table.get(usize::from(addr)).copied())
    }

    /// Set control table bytes of servo `id` directly, bypassing the access rules (how a bench
    /// setup tool would have configured it beforehand; e.g. Return Delay Time 0).
    pub fn poke(&mut self, id: u8, addr: u16, bytes: &[u8]) {
        if let Some(m) = self.motors.iter_mut().find(|m| m.id() == id) {
            let a = usize::from(addr);
            if a + bytes.len() <= TABLE_SIZE {
                m.table[a..a + bytes.len()].copy_from_slice(bytes);
                m.update_goal();
            }
        }
    }

    /// The IDs on the bus.
    pub fn ids(&self) -> Vec<u8> {
        self.motors.iter().map(Motor::id).collect()
    }

    /// Put servo `id` at `pulses`, at rest (a test fixture).
    pub fn place(&mut self, id: u8, pulses: f64) {
        if let Some(m) = self.motors.iter_mut().find(|m| m.id() == id) {
            m.axis.x = pulses;
            m.axis.v = 0.0;
            m.update_goal();
            if let Goal::Position { .. } = m.axis.goal {
                put(&mut m.table, GOAL_POSITION, 4, pulses.round() as i32 as u32);
                m.update_goal();
            }
        }
    }

    fn advance_to(&mut self, t: Duration) {
        if t > self.now {
            let dt = (t - self.now).as_secs_f64();
            for m in &mut self.motors {
                m.axis.advance(dt, None);
            }
            self.now = t;
        }
    }

    /// Queue status packets answering instruction `index`, each after the previous one plus
    /// the replying servo's Return Delay Time, applying the faults of `index`.
    fn answer(&mut self, index: u64, replies: Vec<(Duration, Vec<u8>)>) {
        let mut late = Duration::ZERO;
        let mut drop_first = false;
        let mut garbage = Vec::new();
        let mut bad_crc = false;
        for f in &self.faults {
            match f {
                Fault::Drop { at } if *at == index => drop_first = true,
                Fault::Late { at, seconds } if *at == index => late += secs(*seconds),
                Fault::Garbage { at, bytes } if *at == index => garbage.extend_from_slice(bytes),
                Fault::BadCrc { at } if *at == index => bad_crc = true,
                _ => {}
            }
        }
        // Each status goes out after the previous one has left the bus, plus the replying
        // servo's Return Delay Time (a half-duplex bus: one talker at a time).
        let bt = if self.motors.is_empty() {
            Duration::ZERO
        } else {
            self.byte_time_of(0)
        };
        let mut t = self.now;
        for (k, (delay, mut packet)) in replies.into_iter().enumerate() {
            t += delay;
            let sent_at = t;
            t += bt * packet.len() as u32;
            if k == 0 {
                if !garbage.is_empty() {
                    self.push_out(sent_at, std::mem::take(&mut garbage));
                }
                if drop_first {
                    continue;
                }
                if bad_crc {
                    let n = packet.len();
                    packet[n - 1] ^= 0x5A;
                }
            }
            self.push_out(sent_at + late, packet);
        }
    }

    fn push_out(&mut self, at: Duration, bytes: Vec<u8>) {
        let at = self.out.back().map_or(at, |&(t, _)| t.max(at));
        self.out.push_back((at, bytes));
    }

    fn motor_index(&self, id: u8) -> Option<usize> {
        self.motors.iter().position(|m| m.id() == id)
    }

    fn handle(&mut self, ins: Instruction) {
        self.instructions += 1;
        let index = self.instructions;
        for f in self.faults.clone() {
            match f {
                Fault::Disconnect { at } if at == index => {
                    self.disconnected = true;
                    self.out.clear();
                    return;
                }
                Fault::Alert { at, bits } if at == index => {
                    for m in &mut self.motors {
                        m.fault(bits);
                    }
                }
                _ => {}
            }
        }
        let now = self.now;
        for m in &mut self.motors {
            m.refresh(now);
        }
        let single = self.motor_index(ins.id);
        let mut replies: Vec<(Duration, Vec<u8>)> = Vec::new();
        if !ins.crc_ok {
            if let Some(i) = single {
                let m = &self.motors[i];
                if m.srl() >= 2 || ins.inst == PING {
                    replies.push((m.return_delay(), status(m.id(), m.error_byte(ERR_CRC), &[])));
                }
            }
            self.answer(index, replies);
            return;
        }
        let p = &ins.params;
        let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
        match ins.inst {
            PING => {
                let targets: Vec<usize> = if ins.id == BROADCAST {
                    (0..self.motors.len()).collect()
                } else {
                    single.into_iter().collect()
                };
                for i in targets {
                    let m = &self.motors[i];
                    let mn = m.model.model_number.to_le_bytes();
                    let body = [mn[0], mn[1], m.model.firmware];
                    replies.push((m.return_delay(), status(m.id(), m.error_byte(0), &body)));
                }
            }
            READ => {
                if let Some(i) = single {
                    let m = &self.motors[i];
                    if m.srl() >= 1 {
                        let r = if p.len() == 4 {
                            m.read(u16_at(0), u16_at(2))
                        } else {
                            Err(ERR_LENGTH)
                        };
                        let pkt = match r {
                            Ok(data) => status(m.id(), m.error_byte(0), &data),
                            Err(e) => status(m.id(), m.error_byte(e), &[]),
                        };
                        replies.push((m.return_delay(), pkt));
                    }
                }
            }
            WRITE | REG_WRITE => {
                let targets: Vec<usize> = if ins.id == BROADCAST {
                    (0..self.motors.len()).collect()
                } else {
                    single.into_iter().collect()
                };
                for i in targets {
                    // The level in force when the instruction arrived decides the status.
                    let srl = self.motors[i].srl();
                    let r = if p.len() < 3 {
                        Err(ERR_LENGTH)
                    } else if ins.inst == WRITE {
                        self.motors[i].write(u16_at(0), &p[2..])
                    } else {
                        self.motors[i].registered = Some((u16_at(0), p[2..].to_vec()));
                        Ok(())
                    };
                    let m = &self.motors[i];
                    if ins.id != BROADCAST && srl >= 2 {
                        let e = r.err().unwrap_or(0);
                        replies.push((m.return_delay(), status(m.id(), m.error_byte(e), &[])));
                    }
                }
            }
            ACTION => {
                let targets: Vec<usize> = if ins.id == BROADCAST {
                    (0..self.motors.len()).collect()
                } else {
                    single.into_iter().collect()
                };
                for i in targets {
                    if let Some((addr, data)) = self.motors[i].registered.take() {
                        let _ = self.motors[i].write(addr, &data);
                    }
                    let m = &self.motors[i];
                    if ins.id != BROADCAST && m.srl() >= 2 {
                        replies.push((m.return_delay(), status(m.id(), m.error_byte(0), &[])));
                    }
                }
            }
            FACTORY_RESET | REBOOT => {
                if let Some(i) = single {
                    let m = &mut self.motors[i];
                    if ins.inst == REBOOT {
                        // RAM back to defaults: torque off, error cleared.
                        m.table[usize::from(TORQUE_ENABLE)] = 0;
                        m.table[usize::from(HARDWARE_ERROR)] = 0;
                        put(&mut m.table, GOAL_VELOCITY, 4, 0);
                        m.update_goal();
                    } else {
                        let kind = p.first().copied().unwrap_or(0xFF);
                        let id = m.id();
                        match kind {
                            0x01 => m.factory_reset(Some(id), false),
                            0x02 => m.factory_reset(Some(id), true),
                            _ => m.factory_reset(None, false),
                        }
                    }
                    let m = &self.motors[i];
                    if m.srl() >= 2 {
                        replies.push((m.return_delay(), status(m.id(), m.error_byte(0), &[])));
                    }
                }
            }
            SYNC_READ if ins.id == BROADCAST && p.len() >= 4 => {
                let (addr, len) = (u16_at(0), u16_at(2));
                for &id in &p[4..] {
                    if let Some(i) = self.motor_index(id) {
                        let m = &self.motors[i];
                        if m.srl() >= 1 {
                            let pkt = match m.read(addr, len) {
                                Ok(data) => status(id, m.error_byte(0), &data),
                                Err(e) => status(id, m.error_byte(e), &[]),
                            };
                            replies.push((m.return_delay(), pkt));
                        }
                    }
                }
            }
            SYNC_WRITE if ins.id == BROADCAST && p.len() >= 4 => {
                let (addr, len) = (u16_at(0), usize::from(u16_at(2)));
                for chunk in p[4..].chunks(1 + len) {
                    if chunk.len() == 1 + len
                        && let Some(i) = self.motor_index(chunk[0])
                    {
                        let _ = self.motors[i].write(addr, &chunk[1..]);
                    }
                }
            }
            BULK_READ if ins.id == BROADCAST => {
                for c in p.chunks(5) {
                    if c.len() == 5
                        && let Some(i) = self.motor_index(c[0])
                    {
                        let (addr, len) = (
                            u16::from_le_bytes([c[1], c[2]]),
                            u16::from_le_bytes([c[3], c[4]]),
                        );
                        let m = &self.motors[i];
                        if m.srl() >= 1 {
                            let pkt = match m.read(addr, len) {
                                Ok(data) => status(c[0], m.error_byte(0), &data),
                                Err(e) => status(c[0], m.error_byte(e), &[]),
                            };
                            replies.push((m.return_delay(), pkt));
                        }
                    }
                }
            }
            BULK_WRITE if ins.id == BROADCAST => {
                let mut k = 0;
                while k + 5 <= p.len() {
                    let id = p[k];
                    let addr = u16::from_le_bytes([p[k + 1], p[k + 2]]);
                    let len = usize::from(u16::from_le_bytes([p[k + 3], p[k + 4]]));
                    if k + 5 + len > p.len() {
                        break;
                    }
                    if let Some(i) = self.motor_index(id) {
                        let _ = self.motors[i].write(addr, &p[k + 5..k + 5 + len]);
                    }
                    k += 5 + len;
                }
            }
            _ => {
                if let Some(i) = single {
                    let m = &self.motors[i];
                    if m.srl() >= 2 {
                        let e = m.error_byte(ERR_INSTRUCTION);
                        replies.push((m.return_delay(), status(m.id(), e, &[])));
                    }
                }
            }
        }
        self.answer(index, replies);
    }
}

crate::emu::queued_by_fields!(DxlBus);

impl Emulator for DxlBus {
    fn receive(&mut self, now: Duration, bytes: &[u8]) {
        if !self.wake(now) {
            return;
        }
        self.reader.push(bytes);
        // Bounded by the bytes buffered: every packet consumes at least 10.
        while let Some(ins) = self.reader.next_packet() {
            self.handle(ins);
            if self.disconnected {
                return;
            }
        }
    }

    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        self.poll_queued(now, out);
    }

    fn next_event(&self) -> Option<Duration> {
        if self.disconnected {
            return None;
        }
        self.out.front().map(|&(t, _)| t)
    }

    fn disconnected(&self) -> bool {
        self.disconnected
    }
}
