//! FLIR driver against the FLIR emulator, in memory on virtual time: start-up, motion, bad
//! input, and every injected fault. Expected values come from the D46 manual (resolutions,
//! limits, error texts as captured from units, see the protocol notes §1.4) and closed-form
//! trapezoid kinematics.

mod common;

use std::time::Duration;

use common::*;
use sightline_head::{Head, HeadError, JointState};
use sightline_ptu::emu::Emulator;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirEvent, FlirModel, FlirPtu, Framing};

fn drain(emu: &mut FlirEmu, t: Duration) -> String {
    let mut out = Vec::new();
    emu.poll(t, &mut out);
    String::from_utf8(out).unwrap()
}

#[test]
fn ros_flir_ptu_startup_transcript_gets_the_replies_it_parses() {
    // The exact bytes ros-drivers/flir_ptu (driver.cpp, master 0.2.1) sends at init, one
    // command per write; expected replies: terse `*`/`* value` + CR LF (notes §1.1), values
    // from the D46 manual (PR/TR 185.1428, PN/PX −3090/3090, TN/TX −907/604, PL 31, PU 2902).
    let mut emu = FlirEmu::new(FlirModel::d46());
    let t = Duration::ZERO;
    let mut transcript = String::new();
    for cmd in [
        "ft ", "ed ", "ci ", "tr ", "pr ", "pn ", "px ", "tn ", "tx ", "pl ", "pu ", "tl ", "tu ",
    ] {
        emu.receive(t, cmd.as_bytes());
        transcript.push_str(&drain(&mut emu, t));
    }
    assert_eq!(
        transcript,
        "*\r\n*\r\n*\r\n* 185.1428\r\n* 185.1428\r\n* -3090\r\n* 3090\r\n* -907\r\n* 604\r\n\
         * 31\r\n* 2902\r\n* 31\r\n* 2902\r\n"
    );
    // Its home(): ` r ` then exactly 9 bytes `!T!T!P!P*`, after the reset time.
    emu.receive(t, b" r ");
    assert_eq!(drain(&mut emu, Duration::from_secs(5)), "");
    assert_eq!(drain(&mut emu, Duration::from_secs(6)), "!T!T!P!P*\r\n");
}

#[test]
fn our_startup_transcript_and_what_it_learns() {
    // Expected bytes: the start-up of FlirPtu's docs; values: the D46 manual.
    let (ptu, _link, log) = flir("");
    assert_eq!(
        String::from_utf8(log.lock().unwrap().clone()).unwrap(),
        "ft ed v vm pr tr pn px tn tx pu pl tu tl pa ta i ci "
    );
    let u = ptu.unit_info();
    assert!(u.version.starts_with("Pan-Tilt Controller v2.12.1d1"));
    assert_eq!(u.model, None); // a D46 answers `vm` with `! Illegal Command Entered`
    assert_eq!((u.axes[0].min, u.axes[0].max), (-3090, 3090));
    assert_eq!((u.axes[1].min, u.axes[1].max), (-907, 604));
    let l = ptu.limits();
    assert!((l[0].upper - 3090.0 * D46_RAD).abs() < 1e-12);
    assert!((l[1].lower + 907.0 * D46_RAD).abs() < 1e-12);
    assert!((l[0].max_velocity - 2902.0 * D46_RAD).abs() < 1e-12);
    assert_eq!(ptu.info().protocol, "flir");
}

#[test]
fn goto_and_await_reach_the_target_counts() {
    // 0.5 rad / (185.1428 arc-s) = 557.04 → 557 positions; −0.2 rad → −222.8 → −223.
    let (mut ptu, link, _) = flir("");
    let t0 = link.state().clock;
    ptu.goto(&[0.5, -0.2], None, true).unwrap();
    let p = link.state().emu.inner().positions();
    assert_eq!(p, [557.0, -223.0]);
    let mut s = JointState::default();
    ptu.read_state(&mut s).unwrap();
    assert!((s.theta[0] - 557.0 * D46_RAD).abs() < 1e-12);
    assert!((s.theta[1] + 223.0 * D46_RAD).abs() < 1e-12);
    // 557 positions at the default 1000 pos/s, 2000 pos/s²: triangle-free trapezoid, the
    // longer (pan) move takes 557/1000 + 1000/2000 = 1.057 s; tilt is shorter.
    let t = (link.state().clock - t0).as_secs_f64();
    assert!((t - 1.057).abs() < 1e-6, "{t}");
    ptu.home().unwrap();
    assert_eq!(link.state().emu.inner().positions(), [0.0, 0.0]);
}

#[test]
fn out_of_limits_goto_and_fast_rates_are_refused_before_sending() {
    // The limits are the unit's (D46: pan ≤ 3090 positions); nothing reaches the unit.
    let (mut ptu, link, log) = flir("");
    let sent = log.lock().unwrap().len();
    let err = ptu.goto(&[3.0, 0.0], None, false).unwrap_err();
    assert!(
        matches!(err, HeadError::PositionLimit { joint: 0, .. }),
        "{err}"
    );
    assert!(
        err.to_string()
            .starts_with("emu:flir: joint 0 position 3 rad is outside")
    );
    assert_eq!(log.lock().unwrap().len(), sent);
    // 2902 positions/s is the bound: 1 rad/s is 1114 positions/s, fine; 3 rad/s is not.
    let err = ptu.apply_rates(&[3.0, 0.0], 0.1).unwrap_err();
    assert!(
        matches!(err, HeadError::RateLimit { joint: 0, .. }),
        "{err}"
    );
    assert_eq!(log.lock().unwrap().len(), sent);
    // Moving, then a refused rate: the unit is halted.
    ptu.apply_rates(&[1.0, 0.0], 0.1).unwrap();
    link.state().advance(Duration::from_millis(500));
    assert!(link.state().emu.inner().speeds()[0] > 0.0);
    assert!(ptu.apply_rates(&[f64::NAN, 0.0], 0.1).is_err());
    link.state().advance(Duration::from_secs(2));
    assert_eq!(link.state().emu.inner().speeds(), [0.0, 0.0]);
    let tail = String::from_utf8(log.lock().unwrap()[sent..].to_vec()).unwrap();
    assert_eq!(tail, "cv ps1114 ts0 h ");
}

#[test]
fn the_unit_refusal_is_a_typed_error_with_its_message() {
    // Widen our limits beyond the unit's by talking to the unit directly: the emulator answers
    // with the D46's text (notes §1.4, DY capture) and the driver passes it on verbatim.
    let (mut ptu, _link, _) = flir("");
    let r = ptu
        .exchange(&[("pp4000".into(), sightline_ptu::flir::Expect::Ack)])
        .unwrap();
    assert_eq!(r[0], Err("Maximum allowable Pan position is 3090".into()));
    let r = ptu
        .exchange(&[("ts5000".into(), sightline_ptu::flir::Expect::Ack)])
        .unwrap();
    assert_eq!(r[0], Err("Tilt speed cannot exceed 2902 pos/sec".into()));
    let r = ptu
        .exchange(&[("xyz".into(), sightline_ptu::flir::Expect::Ack)])
        .unwrap();
    assert_eq!(r[0], Err("Illegal Command Entered".into()));
}

#[test]
fn velocity_mode_tracks_the_emulated_mechanism() {
    // apply_and_read batches `pp tp ps.. ts..`; the state read is what the unit has.
    let (mut ptu, link, log) = flir("");
    let mut s = JointState::default();
    let sent = log.lock().unwrap().len();
    ptu.apply_and_read(&[0.3, -0.1], 0.1, &mut s).unwrap();
    assert_eq!(s.theta, [0.0, 0.0]);
    link.state().advance(Duration::from_secs(2));
    ptu.apply_and_read(&[0.3, -0.1], 0.1, &mut s).unwrap();
    let truth = link.state().emu.inner().positions();
    assert!((s.theta[0] - truth[0].round() * D46_RAD).abs() < 1e-12);
    assert!((s.theta[1] - truth[1].round() * D46_RAD).abs() < 1e-12);
    // 0.3 rad/s = 334.2 → 334 positions/s; ramp 334/2000 s: x = 334·2 − 334²/(2·2000).
    let expect = 334.0 * 2.0 - 334.0 * 334.0 / 4000.0;
    assert!((truth[0] - expect).abs() < 1e-6, "{} vs {expect}", truth[0]);
    let tail = String::from_utf8(log.lock().unwrap()[sent..].to_vec()).unwrap();
    // Speeds are sent only when they change.
    assert_eq!(tail, "cv pp tp ps334 ts-111 pp tp ");
}

#[test]
fn a_limit_hit_in_velocity_mode_is_an_event_and_the_axis_stops() {
    // Notes §1.8: hitting a limit in CV stops the axis and sends an unprompted `!P`.
    let (mut ptu, link, _) = flir("");
    ptu.apply_rates(&[2.0, 0.0], 0.1).unwrap();
    link.state().advance(Duration::from_secs(5)); // 3090 positions at 2228 pos/s: < 2 s
    let mut s = JointState::default();
    ptu.read_state(&mut s).unwrap();
    assert!((s.theta[0] - 3090.0 * D46_RAD).abs() < 1e-12);
    let ev = ptu.take_events();
    assert!(
        matches!(ev.as_slice(), [FlirEvent::LimitHit { joint: 0, .. }]),
        "{ev:?}"
    );
}

#[test]
fn fault_banner_boot_verbose_echo_startup_survives() {
    // ROS flir_ptu #13 (started during power-up homing), #22 (verbose text), echo left on.
    for faults in [
        "banner",
        "boot=5",
        "verbose, echo",
        "banner, boot=3, verbose",
    ] {
        let link = flir_link(faults, Framing::Serial);
        let ptu = FlirPtu::connect(link.clone(), "emu:flir", FlirConfig::default())
            .unwrap_or_else(|e| panic!("{faults}: {e}"));
        assert_eq!(ptu.unit_info().axes[1].max, 604, "{faults}");
        if faults.starts_with("banner") {
            assert!(
                ptu.unit_info().banner.contains("Initializing..."),
                "{faults}"
            );
        }
    }
}

#[test]
fn fault_tcp_framing_with_banner_and_leading_line_feeds() {
    // D48E over TCP (notes §1.4, PA): `\n* 23.142857\r\n`; banner ending in Initializing...
    let link = flir_link("", Framing::Tcp);
    let mut ptu = FlirPtu::connect(link, "emu:flir", FlirConfig::default()).unwrap();
    assert!(ptu.unit_info().banner.ends_with("Initializing..."));
    ptu.goto(&[0.1, 0.1], None, true).unwrap();
    let mut s = JointState::default();
    ptu.read_state(&mut s).unwrap();
    // 0.1 rad / (185.1428 arc-s) = 111.41 → 111 positions.
    assert!((s.theta[0] - 111.0 * D46_RAD).abs() < 1e-12);
}

#[test]
fn fault_marker_before_a_reply_is_stripped_and_reported() {
    // Command 19 is the first `pp` after the 18 start-up commands.
    let (mut ptu, _link, _) = flir("marker@19=T");
    let mut s = JointState::default();
    ptu.read_state(&mut s).unwrap();
    assert_eq!(s.theta, [0.0, 0.0]);
    assert!(matches!(
        ptu.take_events().as_slice(),
        [FlirEvent::LimitHit { joint: 1, .. }]
    ));
}

#[test]
fn fault_dropped_reply_is_a_timeout_then_resync_never_out_of_step() {
    // Command 20 = the `tp` of the first state read: pp's reply arrives, tp's never.
    let (mut ptu, link, _) = flir("drop@20");
    link.state().emu.inner_mut().place([100.0, -50.0]);
    let mut s = JointState::default();
    let err = ptu.read_state(&mut s).unwrap_err();
    assert!(matches!(err, HeadError::Timeout { .. }), "{err}");
    assert_eq!(err.to_string(), "emu:flir: no reply to `tp` within 2000 ms");
    assert_eq!(ptu.wire_stats().resyncs, 1);
    ptu.read_state(&mut s).unwrap();
    assert!((s.theta[0] - 100.0 * D46_RAD).abs() < 1e-12);
    assert!((s.theta[1] + 50.0 * D46_RAD).abs() < 1e-12);
}

#[test]
fn fault_late_reply_is_never_read_as_the_next_answer() {
    // ROS flir_ptu #29: a late reply shifted every later read by one. Here pp's reply (cmd 19)
    // is 3 s late: a timeout, a re-sync that discards it, then correct values.
    let (mut ptu, link, _) = flir("late@19=3");
    link.state().emu.inner_mut().place([300.0, 20.0]);
    let mut s = JointState::default();
    assert!(matches!(
        ptu.read_state(&mut s),
        Err(HeadError::Timeout { .. })
    ));
    link.state().emu.inner_mut().place([-400.0, 30.0]);
    for _ in 0..3 {
        ptu.read_state(&mut s).unwrap();
        assert!(
            (s.theta[0] + 400.0 * D46_RAD).abs() < 1e-12,
            "{:?}",
            s.theta
        );
        assert!((s.theta[1] - 30.0 * D46_RAD).abs() < 1e-12);
    }
}

#[test]
fn fault_garbage_before_a_reply_is_an_error_then_recovered() {
    let (mut ptu, link, _) = flir("garbage@19=5a5a");
    link.state().emu.inner_mut().place([10.0, 10.0]);
    let mut s = JointState::default();
    let err = ptu.read_state(&mut s).unwrap_err();
    assert!(err.to_string().contains("out of step"), "{err}");
    ptu.read_state(&mut s).unwrap();
    assert!((s.theta[0] - 10.0 * D46_RAD).abs() < 1e-12);
}

#[test]
fn fault_disconnect_is_a_disconnected_error_every_time() {
    let (mut ptu, _link, _) = flir("disconnect@19");
    let mut s = JointState::default();
    let err = ptu.read_state(&mut s).unwrap_err();
    assert!(matches!(err, HeadError::Disconnected { .. }), "{err}");
    assert!(err.to_string().starts_with("emu:flir: connection lost"));
    assert!(matches!(ptu.halt(), Err(HeadError::Disconnected { .. })));
}

#[test]
fn reset_waits_for_the_completion_and_requeries() {
    // `r ` → `!T!T!P!P*` after the model's reset time (6 s); then the unit is at 0, and the
    // driver re-reads the limits.
    let (mut ptu, link, _) = flir("");
    ptu.goto(&[0.3, 0.2], None, true).unwrap();
    let t0 = link.state().clock;
    ptu.reset().unwrap();
    assert!(link.state().clock - t0 >= Duration::from_secs(6));
    assert_eq!(link.state().emu.inner().positions(), [0.0, 0.0]);
    assert_eq!(ptu.unit_info().axes[0].max, 3090);
    assert!(ptu.take_events().is_empty());
}

#[test]
fn state_stamp_counts_the_bytes_before_the_query_at_9600_baud() {
    // On a paced line the unit samples `pp` when its 3 bytes have arrived: 3 × 1.0417 ms.
    use sightline_ptu::emu::Line;
    use sightline_ptu::transport::{MemLink, Transport};
    let line = Line::new(FlirEmu::new(FlirModel::d46()), 9600);
    let bt = line.byte_time();
    let link = MemLink::new(line).with_byte_time(bt);
    let mut ptu = FlirPtu::connect(link.clone(), "emu:flir", FlirConfig::default()).unwrap();
    let t_write = link.now();
    let mut s = JointState::default();
    ptu.read_state(&mut s).unwrap();
    assert!((s.t - (t_write + bt * 3).as_secs_f64()).abs() < 1e-12);
}

#[test]
fn hostile_input_to_the_emulator_gets_errors_not_panics() {
    // Out-of-range numbers, huge offsets, junk bytes: each token is answered (manual texts).
    let mut emu = FlirEmu::new(FlirModel::d46());
    let t = Duration::ZERO;
    emu.receive(
        t,
        b"pp99999999999999999999 po9223372036854775807 ps-9223372036854775808 \xff\xfe pd9223372036854775807 ",
    );
    let out = drain(&mut emu, t);
    assert_eq!(
        out,
        "! Illegal argument\r\n! Maximum allowable Pan position is 3090\r\n\
         ! Pan speed cannot exceed 2902 pos/sec\r\n! Illegal Command Entered\r\n\
         ! Pan speed cannot exceed 2902 pos/sec\r\n"
    );
}

#[test]
fn fuzz_flir_emu_non_ascii_command_is_echoed_as_received() {
    // Finding of the `flir_emu` fuzz target (fuzz/regressions/flir_emu/non_ascii_command_echoed):
    // with echo on the unit repeats a command byte for byte before its reply (`PP * 22`, D46
    // manual p. 19), non-ASCII bytes included; the reply itself is the D46's ASCII text for an
    // unknown command (notes §1.4). Expected bytes: that echo, a space, the reply, CR LF.
    let mut emu = FlirEmu::new(FlirModel::d46());
    let t = Duration::ZERO;
    emu.receive(t, b"ee ");
    let mut out = Vec::new();
    emu.poll(t, &mut out);
    out.clear();
    emu.receive(t, b"\x98\x92m ");
    emu.poll(t, &mut out);
    assert_eq!(out, b"\x98\x92m ! Illegal Command Entered\r\n".to_vec());
}
