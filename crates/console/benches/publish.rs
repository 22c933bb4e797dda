//! What the console costs the control thread, per step, with and without a connected client.
//! Run: `cargo bench -p sightline-console --bench publish`.
//!
//! - `publish/*`: `Publisher::publish` of one sample: with no client, with an event-stream
//!   client reading, with a whole page connected (the stream and both MJPEG streams).
//! - `step/*`: what a loop does per step: `poll` + `publish` + `wants_frames` and, when the
//!   console asks for them, `publish_frames` of two shared 640×480 images.
//! - `render_pair_640x480`: the off-thread work per image pair (overlays + two JPEGs), for
//!   scale; it never runs on the control thread.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use divan::Bencher;
use image::RgbImage;
use sightline_console::{
    BlobMark, CameraView, Console, ConsoleConfig, ControllerInfo, HaltHook, Joints, Overlay,
    Publisher, Sample, TargetState,
};
use sightline_control::{DismcParams, LoopLaw};
use sightline_vision::ColorSpec;

fn main() {
    divan::main();
}

fn console() -> (Console, Publisher) {
    let controllers = vec![ControllerInfo {
        name: "dismc".into(),
        law: LoopLaw::Dismc(DismcParams::default()),
    }];
    let range = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
    let mut cfg = ConsoleConfig::new(0.05, 2, controllers, range);
    cfg.addr = "127.0.0.1:0".parse().unwrap();
    Console::start(cfg, HaltHook::callback(|| {})).unwrap()
}

fn sample(k: u64) -> Sample {
    Sample {
        k,
        t: k as f64 * 0.05,
        theta: Joints::from_slice(&[0.1, 0.2]),
        u: Joints::from_slice(&[0.01, -0.02]),
        a: [0.0, 0.0, 1.0],
        a_d: [0.0, 0.01, 1.0],
        error_deg: 0.57,
        target: TargetState::Track,
        gain: -0.5,
        s: Some([1e-3, 0.0, 0.0]),
        z: Some([0.0, 1e-3, 0.0]),
        latency_s: Some(0.03),
        ..Sample::default()
    }
}

/// A client that reads `path` and discards everything until the server closes.
fn reader(addr: SocketAddr, path: &str) -> JoinHandle<()> {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 1 << 16];
        while let Ok(n) = s.read(&mut buf) {
            if n == 0 {
                break;
            }
        }
    })
}

fn wait(what: &str, mut cond: impl FnMut() -> bool) {
    for _ in 0..2000 {
        if cond() {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("timed out waiting for {what}");
}

fn views() -> (CameraView, CameraView) {
    let img = Arc::new(RgbImage::from_fn(640, 480, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    }));
    let overlay = Overlay {
        blob: Some(BlobMark {
            centroid: [320.0, 240.0],
            bbox: [300, 220, 41, 41],
            area: 1300,
        }),
        search_window: Some([260, 180, 120, 120]),
        optical_axis: Some([319.5, 239.5]),
    };
    let v = CameraView {
        image: img,
        overlay,
    };
    (v.clone(), v)
}

#[divan::bench(sample_count = 2000, sample_size = 50)]
fn publish_no_client(b: Bencher) {
    let (_console, mut p) = console();
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        p.publish(divan::black_box(&sample(k)));
    });
}

#[divan::bench(sample_count = 2000, sample_size = 50)]
fn publish_stream_client(b: Bencher) {
    let (console, mut p) = console();
    let _r = reader(console.local_addr(), "/api/stream");
    wait("the stream client", || console.stats().stream_clients == 1);
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        p.publish(divan::black_box(&sample(k)));
    });
}

#[divan::bench(sample_count = 2000, sample_size = 50)]
fn publish_page_connected(b: Bencher) {
    let (console, mut p) = console();
    let addr = console.local_addr();
    let _r = [
        reader(addr, "/api/stream"),
        reader(addr, "/left.mjpg"),
        reader(addr, "/right.mjpg"),
    ];
    wait("a page's three clients", || {
        let s = console.stats();
        s.stream_clients == 1 && s.mjpeg_clients == 2
    });
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        p.publish(divan::black_box(&sample(k)));
    });
}

/// One step's console calls: poll, publish, and images when asked.
fn step(p: &mut Publisher, k: u64, v: &(CameraView, CameraView)) {
    while p.poll().is_some() {}
    p.publish(&sample(k));
    if p.wants_frames() {
        p.publish_frames(k, v.0.clone(), v.1.clone());
    }
}

#[divan::bench(sample_count = 2000, sample_size = 50)]
fn step_no_client(b: Bencher) {
    let (_console, mut p) = console();
    let v = views();
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        step(&mut p, k, &v);
    });
}

#[divan::bench(sample_count = 2000, sample_size = 50)]
fn step_page_connected(b: Bencher) {
    let (console, mut p) = console();
    let addr = console.local_addr();
    let _r = [
        reader(addr, "/api/stream"),
        reader(addr, "/left.mjpg"),
        reader(addr, "/right.mjpg"),
    ];
    wait("a page's three clients", || {
        let s = console.stats();
        s.stream_clients == 1 && s.mjpeg_clients == 2
    });
    let v = views();
    wait("the first request for images", || p.wants_frames());
    let mut k = 0;
    b.bench_local(|| {
        k += 1;
        step(&mut p, k, &v);
    });
    assert!(
        console.stats().frames_published > 0,
        "images were handed over"
    );
}

#[divan::bench(sample_count = 30)]
fn render_pair_640x480(b: Bencher) {
    let (l, r) = views();
    b.bench_local(|| {
        divan::black_box(l.to_jpeg(80).unwrap());
        divan::black_box(r.to_jpeg(80).unwrap());
    });
}
