//! Speed on the wire: one control step (rate command + state read back) through the real
//! drivers against the emulators served on the wall clock and paced at the line's baud rate.
//!
//! - FLIR at 9600 baud over a pty (target ≤ 30 ms a step) and over loopback TCP (≤ 2 ms);
//! - Dynamixel at 57 600 baud and 1 Mbaud over a pty (one SYNC_WRITE + one SYNC_READ);
//! - the emulated heads on simulated time (CPU cost of a closed-loop step).
//!
//! Each paced bench prints the bytes per step and the line's lower bound for them (the
//! unit→host bytes at one byte per 10 bit times, the direction that carries more), so the
//! measured time can be compared with what the wire allows. Run with
//! `cargo bench -p sightline-ptu --bench wire`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use divan::Bencher;
use sightline_head::{Head, JointState};
use sightline_ptu::dxl::{DxlBus, DxlConfig, DxlHeadFile, DynamixelHead};
use sightline_ptu::emu::{Emulator, byte_time};
use sightline_ptu::emulated::{EmulatedDynamixel, EmulatedFlir};
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, FlirPtu, Framing};
use sightline_ptu::server::{PtyServer, ServeOptions, TcpServer};
use sightline_ptu::transport::{SerialTransport, TcpTransport};

fn main() {
    divan::main();
}

/// An emulator served on a pty until the returned flag is set.
fn pty<E: Emulator + 'static>(
    name: &str,
    emu: E,
    baud: u32,
) -> (Arc<AtomicBool>, std::path::PathBuf) {
    let link = std::env::temp_dir().join(format!("sightline-bench-{}-{name}", std::process::id()));
    let server = PtyServer::create(&link).expect("pty");
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    std::thread::spawn(move || {
        let opts = ServeOptions {
            baud,
            poll: Duration::from_millis(5),
        };
        server.run(emu, &s, &opts)
    });
    (stop, link)
}

/// Alternating rates, so that every step changes both speeds (the worst case: `ps` and `ts`
/// are sent every step) with 4-digit signed counts.
fn rates(k: &mut u64) -> [f64; 2] {
    *k += 1;
    let s = if (*k).is_multiple_of(2) { 1.0 } else { -1.0 };
    [1.9 * s, -1.9 * s]
}

/// Print the bytes per step and the wire's lower bound for them: on a full-duplex line (FLIR
/// RS-232) the longer direction; on a half-duplex bus (Dynamixel) both directions plus the
/// servos' Return Delay Times.
fn report(
    what: &str,
    steps: u64,
    bytes_out: u64,
    bytes_in: u64,
    baud: u32,
    half_duplex: Option<Duration>,
) {
    if steps == 0 {
        return;
    }
    let (o, i) = (
        bytes_out as f64 / steps as f64,
        bytes_in as f64 / steps as f64,
    );
    if baud == 0 {
        eprintln!("{what}: {o:.1} bytes host→unit + {i:.1} bytes unit→host per step");
        return;
    }
    let bt = byte_time(baud).as_secs_f64() * 1e3;
    let bound = match half_duplex {
        None => o.max(i) * bt,
        Some(rdt) => (o + i) * bt + rdt.as_secs_f64() * 1e3,
    };
    eprintln!(
        "{what}: {o:.1} bytes host→unit + {i:.1} bytes unit→host per step; the line needs \
         ≥ {bound:.2} ms at {baud} baud ({})",
        if half_duplex.is_some() {
            "half duplex, incl. Return Delay Times"
        } else {
            "full duplex"
        }
    );
}

#[divan::bench(sample_count = 40, sample_size = 1)]
fn flir_step_9600_baud_pty(bencher: Bencher) {
    let (stop, link) = pty("flir9600", FlirEmu::new(FlirModel::d46()), 9600);
    let link_t = SerialTransport::open(&link, 9600).expect("open pty");
    let config = FlirConfig {
        quiet: Duration::from_millis(50),
        ..FlirConfig::default()
    };
    let mut head = FlirPtu::connect(link_t, "bench-pty", config).expect("start-up");
    let mut s = JointState::default();
    let mut k = 0u64;
    head.apply_and_read(&rates(&mut k), 0.0, &mut s)
        .expect("step");
    let before = head.wire_stats();
    let k0 = k;
    bencher.bench_local(|| {
        head.apply_and_read(&rates(&mut k), 0.0, &mut s)
            .expect("step")
    });
    let after = head.wire_stats();
    report(
        "FLIR 9600 baud",
        k - k0,
        after.bytes_out - before.bytes_out,
        after.bytes_in - before.bytes_in,
        9600,
        None,
    );
    stop.store(true, Ordering::Relaxed);
}

/// The peer: the exchange pattern of ros-drivers/flir_ptu (one command per write, one line
/// read per command: `ps`, `ts`, `pp`, `tp`), through the same transport and emulator.
#[divan::bench(sample_count = 20, sample_size = 1)]
fn flir_step_9600_baud_pty_ros_pattern(bencher: Bencher) {
    use sightline_ptu::flir::Expect;
    let (stop, link) = pty("flir9600ros", FlirEmu::new(FlirModel::d46()), 9600);
    let link_t = SerialTransport::open(&link, 9600).expect("open pty");
    let config = FlirConfig {
        quiet: Duration::from_millis(50),
        ..FlirConfig::default()
    };
    let mut head = FlirPtu::connect(link_t, "bench-pty", config).expect("start-up");
    head.exchange(&[("cv".into(), Expect::Ack)]).expect("cv");
    let mut k = 0u64;
    let before = head.wire_stats();
    bencher.bench_local(|| {
        let [p, t] = rates(&mut k).map(|r| (r / 8.975979e-4).round() as i64);
        for cmd in [
            (format!("ps{p}"), Expect::Ack),
            (format!("ts{t}"), Expect::Ack),
            ("pp".to_string(), Expect::Number),
            ("tp".to_string(), Expect::Number),
        ] {
            head.exchange(&[cmd]).expect("exchange");
        }
    });
    let after = head.wire_stats();
    report(
        "FLIR 9600 baud, ROS flir_ptu pattern",
        k,
        after.bytes_out - before.bytes_out,
        after.bytes_in - before.bytes_in,
        9600,
        None,
    );
    stop.store(true, Ordering::Relaxed);
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn flir_step_tcp_loopback(bencher: Bencher) {
    let server = TcpServer::bind("127.0.0.1:0", false).expect("bind");
    let addr = server.local_addr();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    std::thread::spawn(move || {
        let opts = ServeOptions {
            baud: 0,
            poll: Duration::from_millis(5),
        };
        server.run(
            || FlirEmu::with(FlirModel::e46(), Framing::Tcp, &FaultSpec::none()),
            &s2,
            &opts,
        )
    });
    let link = TcpTransport::connect(&addr.to_string(), Duration::from_secs(2)).expect("connect");
    let config = FlirConfig {
        quiet: Duration::from_millis(50),
        ..FlirConfig::default()
    };
    let mut head = FlirPtu::connect(link, "bench-tcp", config).expect("start-up");
    let mut s = JointState::default();
    let mut k = 0u64;
    head.apply_and_read(&rates(&mut k), 0.0, &mut s)
        .expect("step");
    let before = head.wire_stats();
    let k0 = k;
    bencher.bench_local(|| {
        head.apply_and_read(&rates(&mut k), 0.0, &mut s)
            .expect("step")
    });
    let after = head.wire_stats();
    report(
        "FLIR TCP",
        k - k0,
        after.bytes_out - before.bytes_out,
        after.bytes_in - before.bytes_in,
        0,
        None,
    );
    stop.store(true, Ordering::Relaxed);
}

fn dxl_step(bencher: Bencher, baud: u32, name: &str) {
    let mut bus = DxlBus::pan_tilt();
    // The bus runs at `baud` (Baud Rate register: 1 = 57 600, 3 = 1 M).
    let code = if baud == 57_600 { 1 } else { 3 };
    for id in [1, 2] {
        bus.poke(id, sightline_ptu::dxl::table::BAUD_RATE, &[code]);
    }
    let (stop, link) = pty(name, bus, baud);
    let mut head = DynamixelHead::open(
        &link,
        baud,
        DxlHeadFile::default(),
        "bench-dxl",
        DxlConfig::default(),
    )
    .expect("start-up");
    let mut s = JointState::default();
    let mut k = 0u64;
    let r = |k: &mut u64| {
        let [a, b] = rates(k);
        [a, b * 0.5]
    };
    head.apply_and_read(&r(&mut k), 0.0, &mut s).expect("step");
    let before = head.wire_stats();
    let k0 = k;
    bencher.bench_local(|| head.apply_and_read(&r(&mut k), 0.0, &mut s).expect("step"));
    let after = head.wire_stats();
    report(
        &format!("Dynamixel {baud} baud"),
        k - k0,
        after.bytes_out - before.bytes_out,
        after.bytes_in - before.bytes_in,
        baud,
        // Two statuses, each after the default Return Delay Time of 500 µs.
        Some(Duration::from_micros(1000)),
    );
    stop.store(true, Ordering::Relaxed);
}

#[divan::bench(sample_count = 100, sample_size = 1)]
fn dynamixel_step_57600_baud_pty(bencher: Bencher) {
    dxl_step(bencher, 57_600, "dxl57600");
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn dynamixel_step_1mbaud_pty(bencher: Bencher) {
    dxl_step(bencher, 1_000_000, "dxl1m");
}

#[divan::bench]
fn emulated_flir_step_simulated_time(bencher: Bencher) {
    let mut head =
        EmulatedFlir::new(FlirModel::d46(), &FaultSpec::none(), FlirConfig::default()).unwrap();
    let mut s = JointState::default();
    let mut k = 0u64;
    bencher.bench_local(|| head.apply_and_read(&rates(&mut k), 0.1, &mut s).unwrap());
}

#[divan::bench]
fn emulated_dynamixel_step_simulated_time(bencher: Bencher) {
    let mut head = EmulatedDynamixel::new(DxlBus::pan_tilt(), DxlHeadFile::default()).unwrap();
    let mut s = JointState::default();
    let mut k = 0u64;
    bencher.bench_local(|| {
        let [a, b] = rates(&mut k);
        head.apply_and_read(&[a, b * 0.5], 0.1, &mut s).unwrap()
    });
}
