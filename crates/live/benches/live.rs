//! Benchmarks of sightline-live (divan): the per-frame costs a live loop pays.
//!
//! `cargo bench -p sightline-live --bench live`

use std::time::{Duration, Instant};

use divan::{Bencher, black_box};
use sightline_head::JointState;
use sightline_live::multipart::MultipartParser;
use sightline_live::{
    Beyond, Frame, HeadHistory, Pairer, PairingOptions, Side, decode_jpeg, encode_jpeg,
    split_side_by_side, yuyv_to_rgb,
};

fn main() {
    divan::main();
}

fn sample_jpeg() -> Vec<u8> {
    std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard/left01.jpg"
    ))
    .unwrap()
}

/// A 30-frame MJPEG stream of the 640x480 sample JPEG (28 KB each), with or without
/// Content-Length.
fn stream(with_length: bool) -> Vec<u8> {
    let j = sample_jpeg();
    let mut s = Vec::new();
    for _ in 0..30 {
        s.extend_from_slice(b"--frame\r\nContent-Type: image/jpeg\r\n");
        if with_length {
            s.extend_from_slice(format!("Content-Length: {}\r\n", j.len()).as_bytes());
        }
        s.extend_from_slice(b"\r\n");
        s.extend_from_slice(&j);
        s.extend_from_slice(b"\r\n");
    }
    s.extend_from_slice(b"--frame\r\n");
    s
}

/// Parse 30 parts fed in 64 KiB reads (as the client reads the socket).
#[divan::bench(args = [true, false])]
fn parse_30_parts(b: Bencher, with_length: bool) {
    let s = stream(with_length);
    b.counter(divan::counter::BytesCount::new(s.len()))
        .bench(|| {
            let mut p = MultipartParser::new(Some("frame"));
            let mut n = 0;
            for c in s.chunks(64 << 10) {
                p.feed(c);
                while let Some(part) = p.next_part().unwrap() {
                    n += black_box(part.body.len());
                }
            }
            n
        });
}

/// Decode one 640x480 greyscale JPEG (the sample) into RGB.
#[divan::bench]
fn decode_640x480_jpeg(b: Bencher) {
    let j = sample_jpeg();
    b.bench(|| decode_jpeg(black_box(&j)).unwrap());
}

/// Encode a 640x480 RGB frame as JPEG quality 80 (what the server's publisher does).
#[divan::bench]
fn encode_640x480_jpeg(b: Bencher) {
    let img = decode_jpeg(&sample_jpeg()).unwrap();
    b.bench(|| encode_jpeg(black_box(&img), 80).unwrap());
}

/// YUYV 640x480 → RGB (the V4L2 raw path).
#[divan::bench]
fn yuyv_640x480_to_rgb(b: Bencher) {
    let data: Vec<u8> = (0..640 * 480 * 2).map(|i| (i * 7 % 251) as u8).collect();
    let mut out = image::RgbImage::new(640, 480);
    b.bench_local(|| yuyv_to_rgb(black_box(&data), 640, 480, 1280, &mut out).unwrap());
}

/// Split a 1280x480 side-by-side frame.
#[divan::bench]
fn split_1280x480_side_by_side(b: Bencher) {
    let img = image::RgbImage::new(1280, 480);
    let t = Instant::now();
    b.with_inputs(|| Frame::new(img.clone(), t, 0))
        .bench_values(|f| split_side_by_side("sbs:bench", f).unwrap());
}

/// Pair 1000 frames per side (30 fps, 4 ms apart).
#[divan::bench]
fn pair_1000_frames(b: Bencher) {
    let t0 = Instant::now();
    let frames: Vec<(Side, Frame)> = (0..1000u64)
        .flat_map(|k| {
            let t = t0 + Duration::from_micros(k * 33_333);
            [
                (Side::Left, Frame::new(image::RgbImage::new(0, 0), t, k)),
                (
                    Side::Right,
                    Frame::new(image::RgbImage::new(0, 0), t + Duration::from_millis(4), k),
                ),
            ]
        })
        .collect();
    b.with_inputs(|| frames.clone()).bench_values(|frames| {
        let mut p = Pairer::new(PairingOptions::default());
        let mut n = 0;
        for (s, f) in frames {
            p.push(s, f);
            while p.pop().is_some() {
                n += 1;
            }
        }
        n
    });
}

/// Look up the pose in a full 256-sample history (2 joints).
#[divan::bench]
fn pose_at_in_256_samples(b: Bencher) {
    let mut h = HeadHistory::new(256);
    let mut s = JointState::default();
    for k in 0..256 {
        let t = k as f64 * 0.01;
        s.set(&[t.sin(), t.cos()], None, t);
        h.push(&s).unwrap();
    }
    b.bench(|| h.pose_at(black_box(1.234_5), Beyond::Extrapolate).unwrap());
}
