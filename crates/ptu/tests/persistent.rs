//! One FLIR unit served persistently over loopback TCP (`TcpServer::run_persistent`): its pose
//! survives reconnects, the test observes the same mechanism, and the control hooks drop the
//! connection or take the listener down. Bounded: every wait has a deadline of seconds; the
//! server stops at the end of each test (also on failure, through `Served`'s drop). Expected
//! values: D46 resolution 185.1428 arc-s/position (manual), positions = round(rad / resolution)
//! (the driver's documented rounding), the unit's documented behaviour on hang-up.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use sightline_head::{Head, HeadError, JointState};
use sightline_ptu::PtuError;
use sightline_ptu::emu::Emulator;
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, Framing};
use sightline_ptu::open::{OpenOptions, open};
use sightline_ptu::server::{ServeOptions, ServeStats, ServerControl, SharedUnit, TcpServer};

const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;

struct Served {
    unit: SharedUnit<FlirEmu>,
    control: Arc<ServerControl>,
    dev: String,
    thread: Option<JoinHandle<Result<ServeStats, PtuError>>>,
}

impl Served {
    fn finish(mut self) -> ServeStats {
        self.control.stop();
        self.thread.take().unwrap().join().unwrap().unwrap()
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        self.control.stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serve(faults: &str) -> Served {
    let server = TcpServer::bind("127.0.0.1:0", false).unwrap();
    let dev = format!("tcp://{}", server.local_addr());
    let spec = FaultSpec::parse(faults).unwrap();
    let unit = SharedUnit::new(FlirEmu::with(FlirModel::d46(), Framing::Tcp, &spec));
    let control = Arc::new(ServerControl::default());
    let (u, c) = (unit.clone(), control.clone());
    let opts = ServeOptions {
        poll: Duration::from_millis(5),
        ..ServeOptions::default()
    };
    let thread = std::thread::spawn(move || server.run_persistent(&u, &c, &opts));
    Served {
        unit,
        control,
        dev,
        thread: Some(thread),
    }
}

fn quick() -> OpenOptions {
    OpenOptions {
        flir: FlirConfig {
            reply_timeout: Duration::from_millis(500),
            quiet: Duration::from_millis(40),
            ..FlirConfig::default()
        },
        ..OpenOptions::default()
    }
}

/// Wait (bounded) until `f` holds.
fn eventually(what: &str, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(5);
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn the_pose_survives_a_reconnect_and_the_test_sees_the_same_mechanism() {
    let served = serve("");
    let mut head = open(&served.dev, &quick()).unwrap();
    head.goto(&[0.2, -0.3], None, true).unwrap();
    drop(head);
    eventually("the hang-up", || !served.control.is_connected());
    // 0.2 rad → 222.8 → 223 positions; −0.3 → −334.2 → −334.
    assert_eq!(served.unit.lock().positions(), [223.0, -334.0]);
    let mut head = open(&served.dev, &quick()).unwrap();
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    assert!(
        (s.theta[0] - 223.0 * D46_RAD).abs() < 1e-12,
        "{:?}",
        s.theta
    );
    assert!((s.theta[1] + 334.0 * D46_RAD).abs() < 1e-12);
    // Velocity mode seen from the test side: the mode flag and a moving mechanism.
    head.apply_rates(&[0.1, 0.0], 0.1).unwrap();
    eventually("pan moving", || {
        let mut u = served.unit.lock();
        u.advance(served.unit.elapsed());
        u.velocity_mode() && u.speeds()[0] > 0.0
    });
    head.halt().unwrap();
    drop(head);
    assert_eq!(served.finish().connections, 2);
}

#[test]
fn a_dropped_connection_is_lost_for_the_host_and_the_unit_keeps_moving() {
    let served = serve("");
    let mut head = open(&served.dev, &quick()).unwrap();
    let mut s = JointState::default();
    head.apply_and_read(&[0.2, 0.0], 0.1, &mut s).unwrap();
    served.control.drop_connection();
    eventually("the drop", || !served.control.is_connected());
    let e = head.read_state(&mut s).unwrap_err();
    assert!(matches!(e, HeadError::Disconnected { .. }), "{e}");
    assert!(e.to_string().starts_with(&served.dev), "{e}");
    // Nobody halted it: a unit in pure velocity mode keeps turning.
    let p0 = served.unit.lock().positions()[0];
    eventually("more pan", || {
        let mut u = served.unit.lock();
        u.advance(served.unit.elapsed());
        u.positions()[0] > p0 + 5.0 && u.velocity_mode()
    });
    // A new host can connect and stop it.
    let mut head = open(&served.dev, &quick()).unwrap();
    head.halt().unwrap();
    eventually("the halt", || {
        let mut u = served.unit.lock();
        u.advance(served.unit.elapsed());
        u.speeds() == [0.0, 0.0]
    });
}

#[test]
fn a_unit_held_down_refuses_connections_until_it_is_up_again() {
    let served = serve("");
    let head = open(&served.dev, &quick()).unwrap();
    served.control.set_down(true);
    eventually("the server to act", || served.control.is_settled());
    assert!(!served.control.is_connected() && !served.control.is_listening());
    drop(head);
    // The listener is closed: connecting is refused, at once.
    let e = open(&served.dev, &quick()).unwrap_err().to_string();
    assert!(e.contains("Connection refused"), "{e}");
    served.control.set_down(false);
    eventually("the server to act", || served.control.is_settled());
    assert!(served.control.is_listening());
    let mut head = open(&served.dev, &quick()).unwrap();
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    assert_eq!(s.theta, [0.0, 0.0]);
}

#[test]
fn a_link_cut_by_the_unit_can_be_opened_again() {
    // `disconnect@19`: the unit cuts the link at the first command after the 18 of the
    // start-up. The next host gets a working unit; command numbers keep counting.
    let served = serve("disconnect@19");
    let mut head = open(&served.dev, &quick()).unwrap();
    let mut s = JointState::default();
    assert!(matches!(
        head.read_state(&mut s),
        Err(HeadError::Disconnected { .. })
    ));
    drop(head);
    let mut head = open(&served.dev, &quick()).unwrap();
    head.read_state(&mut s).unwrap();
    assert_eq!(s.theta, [0.0, 0.0]);
    assert!(served.unit.lock().commands_received() > 36);
}

#[test]
fn hanging_up_discards_output_meant_for_the_old_host() {
    // In memory, no clock: the documented hang-up semantics of the FLIR emulator.
    let mut emu = FlirEmu::with(FlirModel::d46(), Framing::Tcp, &FaultSpec::none());
    emu.receive(Duration::ZERO, b"pp1000 a pp");
    emu.hang_up(Duration::from_millis(100));
    // The `A` reply (due when the 1.5 s move ends) and the half command are gone; the motion
    // is not.
    let mut out = Vec::new();
    emu.poll(Duration::from_secs(3), &mut out);
    assert!(out.is_empty(), "{:?}", String::from_utf8_lossy(&out));
    assert_eq!(emu.positions(), [1000.0, 0.0]);
    emu.receive(Duration::from_secs(3), b" pp ");
    emu.poll(Duration::from_secs(3), &mut out);
    assert_eq!(out, b"\n* 1000\r\n");
}
