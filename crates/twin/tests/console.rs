//! The live console on a twin (issue 13, `sightline twin --serve`) over loopback: the state it
//! publishes is the emulated unit's, `POST /api/halt` stops the unit (its actual speed goes to
//! zero and stays there while a host keeps commanding it), `POST /api/resume` releases it, and
//! the console's camera stream carries the twin's images with the optical axis marked.
//! Bounded: every wait has a deadline (10 s) and every socket a read timeout.
//!
//! Expected values come from: the D46 figures (manual: 185.1428 arc-s/position), the FLIR
//! mount's closed form (θ_chain = sign·θ_unit + offset, docs/twin.md), the console's JSON as
//! docs/console.md documents it, and its overlay colours (magenta optical axis).

mod support;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use serde_json::Value;
use sightline_head::{Head, Mounted};
use sightline_ptu::open::{OpenOptions, open};
use sightline_twin::{Twin, TwinOptions};

/// One D46 position (rad).
const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;

/// An HTTP/1.1 request with `Connection: close`: (status, body).
fn request(addr: SocketAddr, method: &str, path: &str) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let end = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let status = String::from_utf8_lossy(&raw[..end])
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    (status, raw[end + 4..].to_vec())
}

/// The console's latest sample (`/api/state`'s `sample`).
fn sample(addr: SocketAddr) -> Value {
    let (status, body) = request(addr, "GET", "/api/state");
    assert_eq!(status, 200);
    let v: Value = serde_json::from_slice(&body).unwrap();
    v["sample"].clone()
}

/// Wait (bounded) until `f` holds.
fn eventually(what: &str, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn rates(s: &Value) -> [f64; 2] {
    let u = &s["u_rad_s"];
    [u[0].as_f64().unwrap(), u[1].as_f64().unwrap()]
}

#[test]
fn the_consoles_halt_stops_the_emulated_unit_and_resume_releases_it() {
    let twin = Twin::start(TwinOptions::demo().unwrap().on_free_ports()).unwrap();
    let console = twin.serve_console("127.0.0.1:0", false).unwrap();
    let addr = console.local_addr().unwrap();
    let mut o = OpenOptions::default();
    o.flir.quiet = Duration::from_millis(50);
    let mut head =
        Mounted::new(open(&twin.ptu_device(), &o).unwrap(), twin.mount().clone()).unwrap();

    // Pan at +0.2 rad/s (chain = unit, sign +1): 0.2 rad/s = 222.8 → 223 positions/s.
    head.apply_rates(&[0.2, 0.0], 0.1).unwrap();
    let moving = 223.0 * D46_RAD;
    eventually("the console showing the pan speed", || {
        let s = sample(addr);
        !s.is_null() && (rates(&s)[0] - moving).abs() < 1e-9 && s["halted"] == false
    });
    // θ as published is the unit's through the mount (chain angles).
    let s = sample(addr);
    let theta = s["theta_rad"][1].as_f64().unwrap();
    assert!((theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{s}");

    let (status, body) = request(addr, "POST", "/api/halt");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    // The hook ran before the answer: the unit is held, and it decelerates to rest.
    assert!(twin.unit().held);
    eventually("the unit at rest", || twin.unit().unit_rates == [0.0, 0.0]);
    // A host keeps commanding it: answered, not obeyed.
    head.apply_rates(&[0.2, 0.0], 0.1).unwrap();
    head.apply_rates(&[0.3, 0.1], 0.1).unwrap();
    assert_eq!(twin.unit().unit_rates, [0.0, 0.0]);
    eventually("the console showing the halt", || {
        let s = sample(addr);
        s["halted"] == true && rates(&s) == [0.0, 0.0]
    });

    let (status, _) = request(addr, "POST", "/api/resume");
    assert_eq!(status, 200);
    assert!(!twin.unit().held);
    head.apply_rates(&[0.2, 0.0], 0.1).unwrap();
    eventually("the unit moving again", || {
        (twin.unit().unit_rates[0] - moving).abs() < 1e-9
    });
    head.halt().unwrap();
}

#[test]
fn the_console_streams_the_twins_images_with_the_optical_axis() {
    let twin = Twin::start(TwinOptions::demo().unwrap().on_free_ports()).unwrap();
    let console = twin.serve_console("127.0.0.1:0", false).unwrap();
    let addr = console.local_addr().unwrap();
    let part = support::mjpeg_parts(addr, "/right.mjpg", 1).remove(0);
    let img = image::load_from_memory(&part.body).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (640, 480));
    // The optical axis is marked at the right camera's principal point, in magenta (240, 60,
    // 240), off the drawn line by JPEG's error only.
    let c = &twin.scene().rig().right;
    let (x, y) = (c.cx.round() as u32, c.cy.round() as u32);
    let near_magenta = (x.saturating_sub(3)..=x + 3)
        .flat_map(|xx| (y.saturating_sub(3)..=y + 3).map(move |yy| (xx, yy)))
        .any(|(xx, yy)| {
            let p = img.get_pixel(xx, yy).0;
            p[0] > 180 && p[1] < 120 && p[2] > 180
        });
    assert!(near_magenta, "no optical axis mark near ({x}, {y})");
}
