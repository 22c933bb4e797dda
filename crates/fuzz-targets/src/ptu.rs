//! Targets of `sightline-ptu`: the FLIR driver's reply handling, the two emulators' input
//! parsers (`ptu-emu` serves them on a socket, so anyone can send them bytes) and the Dynamixel
//! head file.

use std::time::Duration;

use sightline_head::{Head, HeadError, JointState, TimeBase};
use sightline_ptu::TransportError;
use sightline_ptu::dxl::packet::PacketReader;
use sightline_ptu::dxl::{DxlBus, DxlHeadFile};
use sightline_ptu::emu::Emulator;
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::reply::{Reply, first_number, parse_line};
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, FlirPtu, Framing};
use sightline_ptu::transport::Transport;

use crate::{check_error, text};

/// The device string the fuzzed heads carry; every head error must name it.
const DEVICE: &str = "fuzz:ptu";

/// The most bytes a driver may send for one input before the link reports it closed (bounds
/// the work of an input that keeps the driver busy).
const MAX_HOST_BYTES: usize = 1 << 16;

/// A link whose unit says the fuzz input: each read returns the input up to and including the
/// next line end (at most the caller's buffer); a `0x00` byte is a read that times out; after
/// the input, the unit is silent. Time is virtual: a timed-out read moves the clock by its
/// timeout, a read with bytes by their time on a 9600 Bd line, so nothing sleeps.
#[derive(Debug)]
pub struct ScriptedLink {
    script: Vec<u8>,
    pos: usize,
    clock: Duration,
    sent: usize,
}

impl ScriptedLink {
    /// A link replaying `script`.
    pub fn new(script: &[u8]) -> ScriptedLink {
        ScriptedLink {
            script: script.to_vec(),
            pos: 0,
            clock: Duration::ZERO,
            sent: 0,
        }
    }
}

/// One byte at 9600 Bd, 8N1.
const BYTE_TIME: Duration = Duration::from_nanos(1_041_667);

impl Transport for ScriptedLink {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.sent += bytes.len();
        if self.sent > MAX_HOST_BYTES {
            return Err(TransportError::Closed(
                "fuzz link: host sent too much".into(),
            ));
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        let rest = &self.script[self.pos..];
        if rest.first().is_none_or(|&b| b == 0) {
            self.pos += usize::from(!rest.is_empty());
            self.clock += timeout;
            return Ok(0);
        }
        let line = rest
            .iter()
            .position(|&b| b == b'\n' || b == 0)
            .map_or(rest.len(), |i| i + usize::from(rest[i] == b'\n'));
        let n = line.min(buf.len());
        buf[..n].copy_from_slice(&rest[..n]);
        self.pos += n;
        self.clock += BYTE_TIME * n as u32;
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), TransportError> {
        Ok(())
    }

    fn now(&self) -> Duration {
        self.clock
    }

    fn time_base(&self) -> TimeBase {
        TimeBase::Simulated
    }
}

/// The FLIR driver ([`FlirPtu::connect`], then a state read, a rate command with a state read,
/// a goto and a halt) against a unit that answers with the fuzz input, every line of which also
/// goes through [`parse_line`] and [`first_number`].
///
/// Properties: every head error is one line naming the device; a head that starts has finite
/// limits with `lower ≤ upper` and positive speed bounds, and reports finite joint angles;
/// [`parse_line`] returns markers `P`/`T` only, trimmed texts, and [`first_number`] only finite
/// numbers.
pub fn flir_driver(data: &[u8]) {
    for line in data.split(|&b| b == b'\n') {
        let line = String::from_utf8_lossy(line);
        let l = parse_line(&line);
        assert!(l.markers.iter().all(|m| matches!(m, 'P' | 'T')));
        assert_eq!(l.echo, l.echo.trim());
        if let Some(Reply::Ok(t) | Reply::Err(t)) = &l.reply {
            assert_eq!(t, t.trim());
            if let Some(v) = first_number(t) {
                assert!(v.is_finite());
            }
        }
    }
    let config = FlirConfig {
        reply_timeout: Duration::from_millis(200),
        startup_timeout: Duration::from_secs(5),
        quiet: Duration::from_millis(50),
        motion_timeout: Duration::from_secs(2),
        measure_speed: data.first().is_some_and(|b| b & 1 == 1),
        resync_attempts: 2,
    };
    let mut head = match FlirPtu::connect(ScriptedLink::new(data), DEVICE, config) {
        Ok(h) => h,
        Err(e) => return check_head_error(&e),
    };
    check_started(&mut head, |h| Some(h.goto(&[0.0, 0.0], None, true)));
}

/// The properties of a head that started: finite limits with `lower ≤ upper` and a positive
/// speed bound; a state read, a rate command with a state read, `motion` (a unit's own move,
/// `None` for none) and a halt each succeed with finite joint angles or fail with a one-line
/// error naming the device.
fn check_started<H: Head>(
    head: &mut H,
    motion: impl FnOnce(&mut H) -> Option<Result<(), HeadError>>,
) {
    for l in head.limits() {
        assert!(
            l.lower.is_finite() && l.upper.is_finite() && l.lower <= l.upper,
            "limits {l:?}"
        );
        assert!(l.max_velocity > 0.0, "speed bound {l:?}");
    }
    let mut s = JointState::default();
    let checks = [
        Some(head.read_state(&mut s)),
        Some(head.apply_and_read(&[0.01, -0.01], 0.05, &mut s)),
        motion(head),
        Some(head.halt()),
    ];
    for r in checks.into_iter().flatten() {
        match r {
            Ok(()) => assert!(s.theta.iter().all(|x| x.is_finite()), "state {s:?}"),
            Err(e) => check_head_error(&e),
        }
    }
}

fn check_head_error(e: &HeadError) {
    check_error(e, DEVICE);
}

/// Splits an emulator fuzz input into timed writes: `[dt_ms, len, bytes × len]…` (a last
/// short record takes what is left).
fn timed_writes(data: &[u8]) -> impl Iterator<Item = (Duration, &[u8])> {
    let mut rest = data;
    std::iter::from_fn(move || {
        let (&dt, tail) = rest.split_first()?;
        let (&len, tail) = tail.split_first().unwrap_or((&0, &[]));
        let n = usize::from(len).min(tail.len());
        let (bytes, tail) = tail.split_at(n);
        rest = tail;
        Some((Duration::from_millis(u64::from(dt) * 4), bytes))
    })
}

/// The FLIR emulator's command parser ([`FlirEmu`] as `ptu-emu` serves it; serial framing for
/// an even first byte, TCP framing for an odd one), fed timed writes.
///
/// Properties: the unit never moves beyond its mechanical stops (the model's `PN`..`PX`,
/// `TN`..`TX`), its positions and speeds stay finite, and everything it sends is ASCII text
/// except the echo of a command (echo on), which repeats the command's bytes as received.
pub fn flir_emu(data: &[u8]) {
    let model = FlirModel::d46();
    let framing = if data.first().is_some_and(|b| b & 1 == 1) {
        Framing::Tcp
    } else {
        Framing::Serial
    };
    let mut emu = FlirEmu::with(model.clone(), framing, &FaultSpec::none());
    let mut now = Duration::ZERO;
    emu.connected(now);
    let mut out = Vec::new();
    for (dt, bytes) in timed_writes(data.get(1..).unwrap_or_default()) {
        now += dt;
        emu.receive(now, bytes);
        emu.poll(now, &mut out);
        let stops = [
            (model.pan.min, model.pan.max),
            (model.tilt.min, model.tilt.max),
        ];
        for ((x, v), (lo, hi)) in emu.positions().into_iter().zip(emu.speeds()).zip(stops) {
            assert!(x.is_finite() && v.is_finite(), "position {x}, speed {v}");
            assert!(
                x >= lo as f64 - 1e-6 && x <= hi as f64 + 1e-6,
                "position {x} beyond the stops [{lo}, {hi}]"
            );
        }
    }
    // Let every pending reply and motion finish.
    now += Duration::from_secs(120);
    emu.poll(now, &mut out);
    // With echo on (`EE`) a unit repeats each command as it received it, byte for byte, then a
    // space (`PP * 22`, D46 manual p. 19): a command of non-ASCII bytes comes back as it was
    // sent (finding `non_ascii_command_echoed`). Everything else the unit says is ASCII. A
    // command holds no space or line end (they end it), so the echo is what precedes the first
    // space of its line.
    for line in out.split(|&b| b == b'\n') {
        let said = line
            .iter()
            .position(|&b| b == b' ')
            .map_or(line, |i| &line[i..]);
        assert!(
            said.is_ascii(),
            "non-ASCII output beyond an echo {:?}",
            String::from_utf8_lossy(line)
        );
    }
}

/// The Dynamixel bus emulator's instruction parser ([`DxlBus::pan_tilt`]: IDs 1 and 2), fed
/// timed writes.
///
/// Properties: everything the bus sends is a sequence of whole status packets (instruction
/// 0x55) with a correct CRC, each from a servo on the bus (IDs change with a factory reset or
/// a write of the ID register), and the servos' positions and speeds stay finite.
pub fn dxl_emu(data: &[u8]) {
    let mut bus = DxlBus::pan_tilt();
    let mut now = Duration::ZERO;
    let mut out = Vec::new();
    let mut ids = bus.ids();
    for (dt, bytes) in timed_writes(data) {
        now += dt;
        bus.receive(now, bytes);
        bus.poll(now, &mut out);
        for id in bus.ids() {
            let (x, v) = bus.motion(id).expect("a servo on the bus");
            assert!(
                x.is_finite() && v.is_finite(),
                "ID {id}: position {x}, speed {v}"
            );
            if !ids.contains(&id) {
                ids.push(id);
            }
        }
    }
    now += Duration::from_secs(120);
    bus.poll(now, &mut out);
    let mut reader = PacketReader::default();
    reader.push(&out);
    let mut packets = 0;
    while let Some(p) = reader.next_packet() {
        assert!(p.crc_ok, "status with a bad CRC: {p:?}");
        assert_eq!(p.inst, 0x55, "not a status: {p:?}");
        assert!(
            ids.contains(&p.id),
            "status from ID {}, the bus has {ids:?}",
            p.id
        );
        packets += 1;
    }
    assert!(
        out.is_empty() || packets > 0,
        "bytes out that are no packet: {out:02X?}"
    );
}

/// The Dynamixel head file ([`DxlHeadFile::parse`]).
///
/// Properties: errors are one line naming the file; an accepted file keeps the documented
/// ranges (IDs 0–252 and distinct, signs ±1, zero within ±1048575, finite `lower < upper`), and
/// written back as TOML it parses to the same value.
pub fn dxl_head_toml(data: &[u8]) {
    const FILE: &str = "head.toml";
    let Some(t) = text(data) else { return };
    let head = match DxlHeadFile::parse(t, FILE) {
        Ok(h) => h,
        Err(e) => return check_error(&e, FILE),
    };
    assert_ne!(head.pan.id, head.tilt.id);
    let mut toml = String::new();
    for (key, j) in [("pan", head.pan), ("tilt", head.tilt)] {
        assert!(j.id <= 252 && (j.sign == 1 || j.sign == -1));
        assert!(j.zero.unsigned_abs() <= 1_048_575);
        toml += &format!(
            "[{key}]\nid = {}\nsign = {}\nzero = {}\n",
            j.id, j.sign, j.zero
        );
        for (k, v) in [("lower", j.lower), ("upper", j.upper)] {
            if let Some(v) = v {
                assert!(v.is_finite());
                toml += &format!("{k} = {v:?}\n");
            }
        }
        if let (Some(lo), Some(hi)) = (j.lower, j.upper) {
            assert!(lo < hi);
        }
    }
    let back = DxlHeadFile::parse(&toml, FILE)
        .unwrap_or_else(|e| panic!("written head file does not parse: {e}\n{toml}"));
    assert_eq!(back, head, "head file round trip:\n{toml}");
}

/// A Dynamixel bus that answers the driver's instructions from the fuzz input, over a
/// pseudo-terminal pair (the driver reads a real serial port). For each instruction one tag
/// byte decides the answer:
/// - `< 0xC0`: the status the instruction asks for (from its ID, or each ID of a SYNC_READ),
///   with the right number of parameter bytes taken from the input; with bit 7 set the next
///   byte is the error byte;
/// - `0xC0..0xE0`: raw bytes (count = next byte % 48);
/// - `0xE0..0xF0`: a status of any shape: ID, error, count % 16, parameters;
/// - `≥ 0xF0`: silence (the driver times out).
///
/// When the input is used up the bus goes away (the pseudo-terminal closes).
fn respond(unit: serial2::SerialPort, script: &[u8]) {
    use sightline_ptu::dxl::packet::status;
    let mut unit = unit;
    let _ = unit.set_read_timeout(Duration::from_millis(200));
    let mut script = script.iter().copied();
    let mut next = move || script.next();
    let mut reader = PacketReader::default();
    let mut buf = [0u8; 512];
    // Bounded: every instruction consumes at least one input byte.
    loop {
        let n = match unit.read(&mut buf) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        reader.push(&buf[..n]);
        while let Some(inst) = reader.next_packet() {
            let Some(tag) = next() else { return };
            let mut out = Vec::new();
            match tag {
                0..0xC0 => {
                    let word = |i: usize| {
                        u16::from_le_bytes([
                            inst.params.get(i).copied().unwrap_or(0),
                            inst.params.get(i + 1).copied().unwrap_or(0),
                        ])
                    };
                    let (ids, len): (Vec<u8>, usize) = match inst.inst {
                        0x01 => (vec![inst.id], 3),
                        0x02 => (vec![inst.id], usize::from(word(2))),
                        0x82 => (
                            inst.params.iter().skip(4).copied().collect(),
                            usize::from(word(2)),
                        ),
                        0x03 | 0x08 => (vec![inst.id], 0),
                        _ => (Vec::new(), 0),
                    };
                    for id in ids.into_iter().filter(|&id| id != 0xFE) {
                        let error = if tag & 0x80 != 0 {
                            next().unwrap_or(0)
                        } else {
                            0
                        };
                        let params: Vec<u8> =
                            (0..len.min(64)).map(|_| next().unwrap_or(0)).collect();
                        out.extend(status(id, error, &params));
                    }
                }
                0xC0..0xE0 => {
                    let n = next().unwrap_or(0) % 48;
                    out.extend((0..n).map_while(|_| next()));
                }
                0xE0..0xF0 => {
                    let id = next().unwrap_or(1);
                    let error = next().unwrap_or(0);
                    let n = next().unwrap_or(0) % 16;
                    let params: Vec<u8> = (0..n).map_while(|_| next()).collect();
                    out.extend(status(id, error, &params));
                }
                _ => {}
            }
            if std::io::Write::write_all(&mut unit, &out).is_err() {
                return;
            }
        }
    }
}

/// The Dynamixel driver (`DynamixelHead::new`: start-up, then a state read, a rate command
/// with a state read and a halt) against a bus answering from the fuzz input (see
/// `respond`). The first byte chooses the head file: bit 0 set gives pan the extra limits
/// `0.5..1.0` rad, bit 1 reverses tilt.
///
/// Properties: every head error is one line naming the device; a head that starts has finite
/// limits with `lower ≤ upper` and a positive speed bound, and reports finite joint angles.
pub fn dxl_driver(data: &[u8]) {
    use sightline_ptu::dxl::{DxlConfig, DynamixelHead};
    let Some((&mode, script)) = data.split_first() else {
        return;
    };
    let Ok((host, unit)) = serial2::SerialPort::pair() else {
        return;
    };
    let mut file = DxlHeadFile::default();
    if mode & 1 != 0 {
        file.pan.lower = Some(0.5);
        file.pan.upper = Some(1.0);
    }
    if mode & 2 != 0 {
        file.tilt.sign = -1;
    }
    let script = script.to_vec();
    let bus = std::thread::spawn(move || respond(unit, &script));
    let config = DxlConfig {
        reply_timeout: Duration::from_millis(3),
        motion_timeout: Duration::from_millis(20),
        poll_interval: Duration::from_millis(1),
    };
    match DynamixelHead::new(host, 1_000_000, file, DEVICE, config) {
        Ok(mut head) => {
            head.set_pause(Box::new(|_| {}));
            check_started(&mut head, |_| None);
        }
        Err(e) => check_head_error(&e),
    }
    let _ = bus.join();
}
