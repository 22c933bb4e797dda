//! Dynamixel driver (on dynamixel2 0.9.1) against the X-series bus emulator: golden frames,
//! modes and torque, bad input, and the bus faults. Expected frames come from the protocol notes
//! §2.2 (checked against the ROBOTIS e-manual and DynamixelSDK); unit conversions from the
//! X-series e-manual (0.229 rpm, 4096 pulses/rev).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serial2::SerialPort;
use sightline_head::{Head, HeadError, JointState};
use sightline_ptu::dxl::packet::{encode, status};
use sightline_ptu::dxl::table::{self, RAD_PER_PULSE, RAD_S_PER_VELOCITY_UNIT};
use sightline_ptu::dxl::{DxlBus, DxlConfig, DxlHeadFile, DxlModel, DynamixelHead};
use sightline_ptu::emu::Emulator;
use sightline_ptu::emulated::EmulatedDynamixel;
use sightline_ptu::fault::FaultSpec;

/// A bus served on the wall clock over a pty pair, recording every byte the host sends.
struct Rig {
    head: DynamixelHead,
    log: Arc<Mutex<Vec<u8>>>,
    bus: Arc<Mutex<DxlBus>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Rig {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
    }
}

/// A start-up that failed, with what the host had sent.
type Failed = (HeadError, Arc<Mutex<Vec<u8>>>);

fn rig(faults: &str) -> Result<Rig, Failed> {
    let (host, mut unit) = SerialPort::pair().unwrap();
    let bus = Arc::new(Mutex::new(DxlBus::with_faults(
        DxlModel::xm430_w350(),
        &[1, 2],
        &FaultSpec::parse(faults).unwrap(),
    )));
    let log = Arc::new(Mutex::new(Vec::new()));
    let stop = Arc::new(AtomicBool::new(false));
    let thread = {
        let (bus, log, stop) = (bus.clone(), log.clone(), stop.clone());
        std::thread::spawn(move || {
            let epoch = Instant::now();
            let mut buf = [0u8; 512];
            let mut out = Vec::new();
            unit.set_read_timeout(Duration::from_millis(2)).unwrap();
            while !stop.load(Ordering::Relaxed) {
                if let Ok(n) = unit.read(&mut buf) {
                    log.lock().unwrap().extend_from_slice(&buf[..n]);
                    bus.lock().unwrap().receive(epoch.elapsed(), &buf[..n]);
                }
                out.clear();
                bus.lock().unwrap().poll(epoch.elapsed(), &mut out);
                if !out.is_empty() {
                    unit.write_all(&out).unwrap();
                }
            }
        })
    };
    let config = DxlConfig {
        reply_timeout: Duration::from_millis(300),
        ..DxlConfig::default()
    };
    match DynamixelHead::new(
        host,
        57_600,
        DxlHeadFile::default(),
        "/dev/pts/test",
        config,
    ) {
        Ok(head) => Ok(Rig {
            head,
            log,
            bus,
            stop,
            thread: Some(thread),
        }),
        Err(e) => {
            stop.store(true, Ordering::Relaxed);
            thread.join().unwrap();
            Err((e, log))
        }
    }
}

#[test]
fn golden_frames_on_the_wire() {
    let mut r = rig("").unwrap();
    let log = r.log.lock().unwrap().clone();
    // Start-up begins with PING ID 1 exactly as the notes §2.6 capture it.
    assert_eq!(
        &log[..10],
        [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
    );
    let n = log.len();
    r.head.home().unwrap();
    let log = r.log.lock().unwrap().clone();
    let sent = &log[n..];
    // home() in position mode: SYNC_WRITE IDs 1, 2, Goal Position (116) = 2048 each: the
    // notes' worked frame, byte for byte.
    let frame = [
        0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x83, 0x74, 0x00, 0x04, 0x00, 0x01, 0x00, 0x08,
        0x00, 0x00, 0x02, 0x00, 0x08, 0x00, 0x00, 0x68, 0x4C,
    ];
    assert!(
        sent.windows(frame.len()).any(|w| w == frame),
        "no goal-position sync write in {sent:02X?}"
    );
    // A step: SYNC_WRITE Goal Velocity then SYNC_READ 8 bytes at 128 from IDs 1, 2; the
    // frames dynamixel2 builds equal our own codec's (two implementations of §2.1).
    let n = r.log.lock().unwrap().len();
    let mut s = JointState::default();
    r.head.apply_and_read(&[1.0, -0.5], 0.1, &mut s).unwrap();
    let log = r.log.lock().unwrap().clone();
    let sent = &log[n..];
    // 1 rad/s / (0.229·2π/60 rad/s) = 41.70 → 42; −0.5 → −20.85 → −21.
    let mut sw = vec![104, 0, 4, 0, 1];
    sw.extend_from_slice(&42i32.to_le_bytes());
    sw.push(2);
    sw.extend_from_slice(&(-21i32).to_le_bytes());
    let sync_write = encode(0xFE, 0x83, &sw);
    let sync_read = encode(0xFE, 0x82, &[128, 0, 8, 0, 1, 2]);
    let tail = [sync_write.clone(), sync_read.clone()].concat();
    assert!(sent.ends_with(&tail), "{sent:02X?}");
    // Bytes per step: 10 + 14 sync write, 10 + 6 sync read, 2 × (11 + 8) status.
    assert_eq!(sync_write.len() + sync_read.len(), 40);
}

#[test]
fn velocity_mode_is_entered_with_torque_off_and_rates_come_back() {
    let mut head = EmulatedDynamixel::new(DxlBus::pan_tilt(), DxlHeadFile::default()).unwrap();
    let mut s = JointState::default();
    head.apply_and_read(&[0.5, 0.25], 1.0, &mut s).unwrap();
    head.with_bus(|b| {
        assert_eq!(b.register(1, table::OPERATING_MODE), Some(1));
        assert_eq!(b.register(2, table::TORQUE_ENABLE), Some(1));
    });
    // 0.5 rad/s → 20.85 → 21 units; 0.25 → 10.42 → 10 units (0.229 rpm each).
    let rd = s.theta_dot.clone().unwrap();
    assert!((rd[0] - 21.0 * RAD_S_PER_VELOCITY_UNIT).abs() < 1e-12);
    assert!((rd[1] - 10.0 * RAD_S_PER_VELOCITY_UNIT).abs() < 1e-12);
    // Profile Acceleration 0 = instant: 1 s at 21 units = 21·0.229·4096/60 = 328.3 pulses.
    let pulses = (21.0 * 0.229 * 4096.0 / 60.0f64).round();
    assert!(
        (s.theta[0] - pulses * RAD_PER_PULSE).abs() < 1e-12,
        "{}",
        s.theta[0]
    );
    assert!((s.t - 1.0).abs() < 1e-12);
}

#[test]
fn sign_and_zero_of_the_head_file_map_counts_to_radians() {
    let h = DxlHeadFile::parse("[pan]\nid = 1\nsign = -1\nzero = 1000\n", "head.toml").unwrap();
    let mut bus = DxlBus::pan_tilt();
    bus.place(1, 1512.0); // 512 counts above zero, reversed: −512·2π/4096 = −π/4
    let mut head = EmulatedDynamixel::new(bus, h).unwrap();
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    assert!((s.theta[0] + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    assert_eq!(s.theta[1], 0.0);
    // Limits follow: counts 0..4095 → θ = −(count − 1000)·r ∈ [−3095 r, 1000 r].
    let l = head.limits()[0];
    assert!((l.lower + 3095.0 * RAD_PER_PULSE).abs() < 1e-12);
    assert!((l.upper - 1000.0 * RAD_PER_PULSE).abs() < 1e-12);
}

#[test]
fn goto_waits_on_virtual_time_and_lands_on_the_counts() {
    let mut head = EmulatedDynamixel::new(DxlBus::pan_tilt(), DxlHeadFile::default()).unwrap();
    head.driver().goto(&[0.5, -0.3], Some(1.0), true).unwrap();
    // 0.5 rad = 325.9 → 326 counts from 2048; −0.3 → −195.6 → −196.
    head.with_bus(|b| {
        assert_eq!(b.motion(1).unwrap().0, 2048.0 + 326.0);
        assert_eq!(b.motion(2).unwrap().0, 2048.0 - 196.0);
        assert_eq!(b.register(1, table::OPERATING_MODE), Some(3));
    });
}

#[test]
fn bad_input_is_refused_before_sending_and_a_moving_head_halts() {
    let mut head = EmulatedDynamixel::new(DxlBus::pan_tilt(), DxlHeadFile::default()).unwrap();
    let sent = head.driver().wire_stats().instructions;
    // Counts 0..4095 around 2048: |θ| ≤ π; 4 rad is out.
    let e = head.driver().goto(&[4.0, 0.0], None, false).unwrap_err();
    assert!(
        matches!(e, HeadError::PositionLimit { joint: 0, .. }),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("emu:dynamixel: joint 0 position 4 rad")
    );
    // Velocity Limit 167 × 0.229 rpm = 4.005 rad/s; 5 rad/s is out.
    let e = head.apply_rates(&[0.0, 5.0], 0.1).unwrap_err();
    assert!(matches!(e, HeadError::RateLimit { joint: 1, .. }), "{e}");
    assert_eq!(head.driver().wire_stats().instructions, sent);
    head.apply_rates(&[1.0, 0.0], 0.1).unwrap();
    assert!(head.with_bus(|b| b.motion(1).unwrap().1) > 0.0);
    assert!(head.apply_rates(&[9.0, 0.0], 0.1).is_err());
    head.apply_rates(&[0.0, 0.0], 0.0).unwrap(); // a barrier: the halt has been processed
    assert_eq!(head.with_bus(|b| b.motion(1).unwrap().1), 0.0);
}

#[test]
fn emulator_enforces_eeprom_torque_rule_and_status_return_level() {
    // X-series e-manual: EEPROM (addr < 64) is writable only with torque off (else Access
    // Error 7); Status Return Level 1 answers reads but not writes.
    let mut bus = DxlBus::pan_tilt();
    let mut out = Vec::new();
    let mut clock = Duration::ZERO;
    let mut xfer = |bus: &mut DxlBus, pkt: Vec<u8>| {
        out.clear();
        bus.receive(clock, &pkt);
        clock += Duration::from_millis(1); // past the 500 µs Return Delay Time
        bus.poll(clock, &mut out);
        out.clone()
    };
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[64, 0, 1])),
        status(1, 0, &[])
    );
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[11, 0, 1])),
        status(1, 7, &[])
    );
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[64, 0, 0])),
        status(1, 0, &[])
    );
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[11, 0, 1])),
        status(1, 0, &[])
    );
    // Goal Velocity beyond the Velocity Limit (167): Data Limit Error 6.
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[104, 0, 200, 0, 0, 0])),
        status(1, 6, &[])
    );
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[68, 0, 1])),
        status(1, 0, &[])
    );
    assert_eq!(
        xfer(&mut bus, encode(1, 0x03, &[65, 0, 1])),
        Vec::<u8>::new()
    );
    assert_eq!(
        xfer(&mut bus, encode(1, 0x02, &[65, 0, 1, 0])),
        status(1, 0, &[1])
    );
    // Unknown instruction: Instruction Error 2 (only with SRL 2, so on ID 2).
    assert_eq!(xfer(&mut bus, encode(2, 0x55, &[])), status(2, 2, &[]));
}

#[test]
fn fault_alert_bit_is_a_hardware_fault_naming_the_joint() {
    // alert@18 = the first step's SYNC_READ (10 start-up instructions, 6 mode writes, 1 sync
    // write): the servos report overheating (Hardware Error Status 0x04) and drop torque.
    let bus = DxlBus::with_faults(
        DxlModel::xm430_w350(),
        &[1, 2],
        &FaultSpec::parse("alert@18").unwrap(),
    );
    let mut head = EmulatedDynamixel::new(bus, DxlHeadFile::default()).unwrap();
    let mut s = JointState::default();
    let e = head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap_err();
    assert!(matches!(e, HeadError::Fault { joint: 0, .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "emu:dynamixel: hardware fault on joint 0: ID 1 Hardware Error Status 0x04 \
         (overheating); torque is off until the servo is rebooted"
    );
    head.driver().reboot().unwrap();
    head.with_bus(|b| assert_eq!(b.register(1, table::HARDWARE_ERROR), Some(0)));
}

fn short_timeout_head(faults: &str) -> EmulatedDynamixel {
    let bus = DxlBus::with_faults(
        DxlModel::xm430_w350(),
        &[1, 2],
        &FaultSpec::parse(faults).unwrap(),
    );
    let config = DxlConfig {
        reply_timeout: Duration::from_millis(200),
        ..DxlConfig::default()
    };
    EmulatedDynamixel::with_config("emu:dynamixel", bus, DxlHeadFile::default(), config).unwrap()
}

#[test]
fn fault_missing_status_is_a_timeout_and_the_next_step_works() {
    let mut head = short_timeout_head("no-status@18");
    let mut s = JointState::default();
    let e = head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap_err();
    assert!(matches!(e, HeadError::Timeout { .. }), "{e}");
    head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap();
    assert!(s.theta[0] > 0.0);
}

#[test]
fn fault_bad_crc_is_an_invalid_status_and_the_next_step_works() {
    let mut head = short_timeout_head("bad-crc@18");
    let mut s = JointState::default();
    let e = head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap_err();
    assert!(e.to_string().contains("invalid status packet"), "{e}");
    head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap();
}

#[test]
fn fault_garbage_before_a_status_is_skipped() {
    // The driver skips bytes before a header (notes §2.4), as dynamixel2 does: the step
    // succeeds.
    let mut head = short_timeout_head("garbage@18=00FF42");
    let mut s = JointState::default();
    head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap();
}

#[test]
fn fuzz_dxl_driver_status_length_below_two_is_skipped_not_a_panic() {
    // Found by the `dxl_driver` fuzz target: a header whose length field is 0 or 1 (a status
    // needs at least 4: instruction, error byte, CRC; Protocol 2.0, notes §2.1) made
    // dynamixel2 0.9.1's status reader subtract past zero (a panic with overflow checks, a
    // slice out of range without). Expected: such a header is garbage (the step succeeds on
    // the real status after it), as the emulator's reader treats it.
    for bogus in ["FFFFFD0001000055000000", "FFFFFD000101005500000000"] {
        let mut head = short_timeout_head(&format!("garbage@18={bogus}"));
        let mut s = JointState::default();
        head.apply_and_read(&[0.5, 0.0], 0.1, &mut s)
            .unwrap_or_else(|e| panic!("{bogus}: {e}"));
        assert!(s.theta.iter().all(|t| t.is_finite()), "{s:?}");
    }
}

#[test]
fn fault_late_status_then_recovery() {
    let mut head = short_timeout_head("late@18=0.5");
    let mut s = JointState::default();
    assert!(matches!(
        head.apply_and_read(&[0.5, 0.0], 0.1, &mut s),
        Err(HeadError::Timeout { .. })
    ));
    // The late status is due on the virtual clock: advancing time releases it onto the pty,
    // and the next instruction discards it (dynamixel2 empties the input before each
    // transfer), so it is never taken for the answer to a later read.
    head.apply_and_read(&[0.5, 0.0], 1.0, &mut s).unwrap();
    head.apply_and_read(&[0.5, 0.0], 0.1, &mut s).unwrap();
}

#[test]
fn fault_disconnect_over_a_real_pty_is_silence_then_timeouts() {
    // disconnect@11: the bus goes silent at the first mode write.
    let mut r = rig("disconnect@11").unwrap();
    let e = r.head.apply_rates(&[0.1, 0.0], 0.1).unwrap_err();
    assert!(matches!(e, HeadError::Timeout { .. }), "{e}");
    assert!(r.bus.lock().unwrap().disconnected());
}

#[test]
fn a_servo_missing_at_start_up_is_named() {
    let Err((e, _)) = rig("disconnect@1") else {
        panic!("start-up succeeded without servos");
    };
    // The deadline: 300 ms + the status' 14 bytes at 57 600 baud (2.43 ms) + the default
    // Return Delay Time (500 µs) = 302.9 ms.
    assert_eq!(
        e.to_string(),
        "/dev/pts/test: no reply to `ping ID 1` within 302 ms"
    );
}

#[test]
fn head_file_errors_name_the_file_and_key() {
    let dir = std::env::temp_dir().join(format!("sightline-ptu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("head.toml");
    std::fs::write(&p, "[pan]\nid = 1\n[tilt]\nid = 1\n").unwrap();
    let e = DxlHeadFile::load(&p).unwrap_err().to_string();
    assert_eq!(e, format!("{}: pan.id and tilt.id are both 1", p.display()));
    std::fs::write(&p, "[pan]\nid = 1\nzero = 2048\ngain = 3\n").unwrap();
    let e = DxlHeadFile::load(&p).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: line 4: unknown field `gain`", p.display())),
        "{e}"
    );
    assert!(!e.contains('\n'));
    std::fs::write(&p, "[roll]\nid = 3\n").unwrap();
    let e = DxlHeadFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("unknown field `roll`"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn regression_dynamixel2_unstuffing_after_an_ff() {
    // Present Velocity −1 unit (FF FF FF FF) followed by Present Position 2045 (FD 07 00 00):
    // the servo stuffs the `FF FF FD` (Protocol 2.0: after every FF FF FD in the body an extra
    // FD), and dynamixel2 0.9.1's unstuffer misses it; the driver must still read 8 bytes.
    let mut bus = DxlBus::pan_tilt();
    // −1 unit = −0.229·4096/60 = −15.633 pulses/s; after 0.5 s from here it is at 2045.08.
    bus.place(1, 2045.08 + 0.5 * 0.229 * 4096.0 / 60.0);
    let mut head = EmulatedDynamixel::new(bus, DxlHeadFile::default()).unwrap();
    let mut s = JointState::default();
    head.apply_and_read(&[-RAD_S_PER_VELOCITY_UNIT, 0.0], 0.5, &mut s)
        .unwrap();
    assert!(
        (s.theta[0] - (2045.0 - 2048.0) * RAD_PER_PULSE).abs() < 1e-12,
        "{}",
        s.theta[0]
    );
    assert!((s.theta_dot.unwrap()[0] + RAD_S_PER_VELOCITY_UNIT).abs() < 1e-12);
    // The status really is stuffed: our codec puts the extra FD in.
    let st = status(1, 0, &[0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0x07, 0x00, 0x00]);
    assert_eq!(u16::from_le_bytes([st[5], st[6]]), 8 + 1 + 4);
}

#[test]
fn random_bytes_never_panic_either_emulator() {
    // 200 kB of deterministic noise (a 64-bit LCG, Knuth's MMIX constants), with valid packets
    // mixed in: the emulators skip what does not parse and keep answering what does.
    use sightline_ptu::flir::{FlirEmu, FlirModel};
    let mut x: u64 = 0x5EED;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) as u8
    };
    let mut bus = DxlBus::pan_tilt();
    let mut flir = FlirEmu::new(FlirModel::d46());
    let mut out = Vec::new();
    let mut t = Duration::ZERO;
    for round in 0..400 {
        let noise: Vec<u8> = (0..500).map(|_| next()).collect();
        t += Duration::from_millis(3);
        bus.receive(t, &noise);
        flir.receive(t, &noise);
        if round % 50 == 0 {
            bus.receive(t, &encode(1, 0x01, &[]));
        }
        out.clear();
        bus.poll(t + Duration::from_millis(1), &mut out);
        flir.poll(t + Duration::from_millis(1), &mut out);
        assert!(out.len() < 1 << 20);
    }
    // Still a working bus and unit afterwards.
    let ping = encode(2, 0x01, &[]);
    // Flush any partial packet the noise left: a header-less run of bytes cannot start one.
    bus.receive(t, &[0u8; 2048]);
    bus.receive(t, &ping);
    out.clear();
    bus.poll(t + Duration::from_millis(5), &mut out);
    assert!(
        out.ends_with(&status(2, 0, &[0xFC, 0x03, 45])),
        "{out:02X?}"
    );
}

#[test]
fn fuzz_dxl_driver_limits_do_not_intersect() {
    // Fuzz finding (fuzz/regressions/dxl_driver/limits_do_not_intersect): with zero = 4095 the
    // servo's counts 0..4095 are θ = (count − 4095)·2π/4096 ∈ [−6.2817, 0] rad, which misses the
    // head file's 0.5..1.0 rad: the head used to open with lower > upper (no angle allowed).
    // Expected: refused at open, one line naming the servo, both ranges.
    let h = DxlHeadFile::parse(
        "[pan]\nid = 1\nzero = 4095\nlower = 0.5\nupper = 1.0\n",
        "head.toml",
    )
    .unwrap();
    let Err(e) = EmulatedDynamixel::new(DxlBus::pan_tilt(), h) else {
        panic!("a head with no allowed pan angle was opened");
    };
    let m = e.to_string();
    assert!(
        m.contains("ID 1: the head file's limits 0.5..1 rad do not meet the servo's Position Limits 0..4095"),
        "{m}"
    );
    assert_eq!(m.lines().count(), 1, "{m}");
}

#[test]
fn fuzz_dxl_driver_velocity_limit_above_i32_max() {
    // Fuzz finding (fuzz/regressions/dxl_driver/velocity_limit_above_i32_max): a servo whose
    // Velocity Limit (address 44, 4 bytes unsigned) reads 0xFF000000 used to open, and the first
    // rate command panicked: the bound was cast to i32 (negative) and clamp(−lim, lim) asserts
    // min ≤ max. Goal Velocity (address 104) is a signed 4-byte value (ROBOTIS X-series
    // e-manual), so such a limit bounds nothing. Expected: refused at open, one line naming the
    // servo and the value.
    let mut model = DxlModel::xm430_w350();
    model.velocity_limit = 0xFF00_0000;
    let h = DxlHeadFile::parse("[pan]\nid = 1\n[tilt]\nid = 2\n", "head.toml").unwrap();
    let Err(e) = EmulatedDynamixel::new(DxlBus::new(model, &[1, 2]), h) else {
        panic!("a servo with Velocity Limit 0xFF000000 was opened");
    };
    let m = e.to_string();
    assert!(
        m.contains("ID 1: Velocity Limit 4278190080 or Position Limits 0..4095 are not usable"),
        "{m}"
    );
    assert_eq!(m.lines().count(), 1, "{m}");
}
