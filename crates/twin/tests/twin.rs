//! The digital twin end to end over loopback sockets (127.0.0.1, free ports): our FLIR driver
//! over TCP, our MJPEG client, segmentation and triangulation of the served images, the fault
//! hooks. Bounded: every wait has a deadline of seconds and a frame count; every twin stops at
//! the end of its test (its handle's drop). No timing assertions.
//!
//! Expected values come from: the D46 figures (manual: 185.1428 arc-s/position, tilt
//! −907..604), the mount's closed form (θ_chain = sign·θ_unit + offset), the scene's target
//! path (sightline-sim `lissajous-2m`), the pinhole + Brown–Conrady projection of the rig
//! (`sightline_camera::CameraModel::project`), and the documented behaviour of each hook.

mod support;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_6};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use sightline_camera::{FileStorage, StereoRig, TriangulateOptions, triangulate};
use sightline_head::{Head, HeadError, JointState, Mounted};
use sightline_live::{Camera, Frame, MjpegCamera, SourceEvent, SourceUri};
use sightline_ptu::open::{OpenOptions, PtuHead, open};
use sightline_twin::{FrameRecord, Twin, TwinError, TwinHandle, TwinOptions, TwinScene};
use sightline_vision::{ColorSpec, Segmenter, SegmenterOptions, SelectPolicy};

/// One D46 position (rad).
const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;
/// The demo scene's HSV range for its orange ball (`data/scenes/demo.toml`).
const BALL_RANGE: &str = "0,120,60:20,255,255";

fn twin(edit: impl FnOnce(&mut TwinOptions)) -> TwinHandle {
    let mut o = TwinOptions::demo().unwrap().on_free_ports();
    edit(&mut o);
    Twin::start(o).unwrap()
}

/// The paper's θ0 = (π/2, π/3) in the unit's angles through the FLIR mount: pan 0, tilt 30° up.
fn theta0_unit() -> [f64; 2] {
    [0.0, FRAC_PI_6]
}

fn quick() -> OpenOptions {
    let mut o = OpenOptions::default();
    o.flir.quiet = Duration::from_millis(50);
    o.flir.reply_timeout = Duration::from_millis(1500);
    o
}

fn head(twin: &TwinHandle) -> Mounted<Box<dyn PtuHead>> {
    let unit = open(&twin.ptu_device(), &quick()).unwrap();
    Mounted::new(unit, twin.mount().clone()).unwrap()
}

fn camera(url: &str, options: &str) -> MjpegCamera {
    let SourceUri::Http(spec) = SourceUri::parse(&format!("{url}{options}")).unwrap() else {
        panic!("not an http URI: {url}")
    };
    MjpegCamera::open(&spec).unwrap()
}

/// Wait (bounded) until `f` holds.
fn eventually(what: &str, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn next(cam: &mut MjpegCamera) -> Frame {
    cam.next_frame().unwrap().expect("a frame")
}

/// The first stereo pair (same `X-Sequence` on both streams) captured after `after`, with the
/// twin's record of it. Bounded: at most 200 frames per camera.
fn pair_after(
    twin: &TwinHandle,
    left: &mut MjpegCamera,
    right: &mut MjpegCamera,
    after: Instant,
) -> (Frame, Frame, FrameRecord) {
    let mut l = next(left);
    for _ in 0..200 {
        let r = next(right);
        let rec = twin.frame(r.seq).expect("a record of every served frame");
        if rec.captured <= after {
            continue;
        }
        while l.seq < r.seq {
            l = next(left);
        }
        if l.seq == r.seq {
            return (l, r, rec);
        }
    }
    panic!("no stereo pair captured after the instant within 200 frames");
}

/// The demo ball's centroid in an image (the paper's HSV segmentation, `ball` selection).
fn ball(img: &image::RgbImage) -> [f64; 2] {
    let spec = ColorSpec::parse(&[BALL_RANGE], false).unwrap();
    let opts = SegmenterOptions {
        min_area: 4,
        ..SegmenterOptions::default()
    };
    let mut seg = Segmenter::with_options(spec, opts).unwrap();
    let (w, h) = img.dimensions();
    seg.detect_rgb(img.as_raw(), w, h, &SelectPolicy::Ball)
        .unwrap()
        .selected
        .expect("the ball is in view")
        .centroid
}

/// Where the scene's target at `t` projects in both cameras with the chain at `theta`.
fn predicted(twin: &TwinHandle, theta: &[f64], t: f64) -> ([f64; 2], [f64; 2], Vector3<f64>) {
    let f = twin.chain().forward(theta).unwrap();
    let r = f.base_from_camera.to_rotation_matrix();
    let p_right = r.inverse() * (twin.target_at(t) - f.camera_center);
    let rig = twin.scene().rig();
    let right = rig
        .right
        .project(&p_right)
        .expect("in front of the right camera");
    let left = rig
        .left
        .project(&rig.right_to_left(&p_right))
        .expect("in front of the left camera");
    (left, right, p_right)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn the_flir_driver_starts_up_over_tcp_and_moves_the_unit_in_goto_and_velocity_mode() {
    let twin = twin(|o| o.fps = 2.0);
    let mut unit = open(&twin.ptu_device(), &quick()).unwrap();
    let info = unit.unit_info().unwrap();
    assert_eq!(info.protocol, "flir");
    assert!(
        info.firmware
            .unwrap()
            .starts_with("Pan-Tilt Controller v2.12.1d1")
    );
    // The D46's tilt range read from the unit (TN/TX), not assumed.
    assert!((info.joints[1].limits.upper - 604.0 * D46_RAD).abs() < 1e-12);
    assert!((info.joints[1].limits.lower + 907.0 * D46_RAD).abs() < 1e-12);
    let mut head = Mounted::new(unit, twin.mount().clone()).unwrap();
    // Chain limits: tilt −1, π/2 swaps the unit's stops.
    assert!((head.limits()[1].lower - (FRAC_PI_2 - 604.0 * D46_RAD)).abs() < 1e-12);

    // Goto θ0 (position mode, waiting): the unit stands at whole positions nearest to it.
    let target = twin.mount().to_unit(&[FRAC_PI_2, FRAC_PI_3]).unwrap();
    head.head_mut().goto(&target, None, true).unwrap();
    let u = twin.unit();
    assert!(!u.velocity_mode);
    // π/6 / 185.1428″ = 583.3 → 583 positions.
    assert!((u.unit_theta[1] - 583.0 * D46_RAD).abs() < 1e-12, "{u:?}");
    assert!((u.chain_theta[1] - FRAC_PI_3).abs() <= D46_RAD / 2.0);
    assert!(u.chain_theta[0] == FRAC_PI_2);
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    assert!((s.theta[1] - u.chain_theta[1]).abs() < 1e-12);

    // Velocity mode, in chain rates: pan +0.2 rad/s (unit +: sign +1), tilt +0.1 rad/s
    // (looking down: unit tilt negative, sign −1).
    head.apply_rates(&[0.2, 0.1], 0.1).unwrap();
    eventually("the commanded speeds", || {
        let u = twin.unit();
        // 0.2 rad/s = 222.8 → 223 positions/s; 0.1 rad/s = 111.4 → 111 positions/s.
        u.velocity_mode
            && (u.unit_rates[0] - 223.0 * D46_RAD).abs() < 1e-9
            && (u.unit_rates[1] + 111.0 * D46_RAD).abs() < 1e-9
    });
    let u = twin.unit();
    assert!(u.chain_rates[0] > 0.0 && u.chain_rates[1] > 0.0, "{u:?}");
    head.halt().unwrap();
    eventually("the halt", || twin.unit().unit_rates == [0.0, 0.0]);
    assert_eq!(twin.unit().connections, 1);
}

#[test]
fn a_reconnect_keeps_the_pose() {
    let twin = twin(|o| o.fps = 2.0);
    let mut h = head(&twin);
    let unit = twin.mount().to_unit(&[FRAC_PI_2 + 0.1, FRAC_PI_3]).unwrap();
    h.head_mut().goto(&unit, None, true).unwrap();
    let mut before = JointState::default();
    h.read_state(&mut before).unwrap();
    drop(h);
    eventually("the hang-up", || !twin.unit().connected);
    let mut h = head(&twin);
    let mut after = JointState::default();
    h.read_state(&mut after).unwrap();
    assert_eq!(after.theta, before.theta);
    // 0.1 rad → 111.4 → 111 positions of pan.
    assert!((after.theta[0] - (FRAC_PI_2 + 111.0 * D46_RAD)).abs() < 1e-12);
    assert_eq!(twin.unit().connections, 2);
}

#[test]
fn both_streams_the_timestamps_and_the_calibration_are_served() {
    let twin = twin(|o| o.unit_start = theta0_unit());
    let mut left = camera(&twin.left_url(), "");
    let mut right = camera(&twin.right_url(), "");
    let (l, r, rec) = pair_after(&twin, &mut left, &mut right, twin.epoch());
    assert_eq!(l.image.dimensions(), (640, 480));
    assert_eq!(r.image.dimensions(), (640, 480));
    // One exposure for both: the same capture instant (mapped by each client's own clock
    // mapper, so equal up to the two connections' latency difference).
    assert!((l.captured.max(r.captured) - l.captured.min(r.captured)) < Duration::from_millis(50));
    assert_eq!(rec.session, 0);
    // The first session's server started at the twin's epoch: stamp = time since the start.
    assert!((rec.stamp_s - rec.t).abs() < 1e-9, "{rec:?}");

    // The raw stream: X-Timestamp is the record's capture time (%.6f), X-Sequence its number.
    let parts = support::mjpeg_parts(twin.http_addr(), "/right.mjpg", 3);
    for p in &parts {
        let seq: u64 = p.header("x-sequence").unwrap().parse().unwrap();
        let stamp = p.header("x-timestamp").unwrap();
        let rec = twin.frame(seq).unwrap();
        assert_eq!(stamp, format!("{:.6}", rec.stamp_s));
        assert_eq!(p.header("content-type"), Some("image/jpeg"));
    }

    // /calib.yml: OpenCV YAML of exactly the rig the images are rendered through.
    let mut c = TcpStream::connect(twin.http_addr()).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    c.write_all(b"GET /calib.yml HTTP/1.0\r\n\r\n").unwrap();
    let mut text = String::new();
    c.read_to_string(&mut text).unwrap();
    let (status, body) = text.split_once("\r\n\r\n").unwrap();
    assert!(status.starts_with("HTTP/1.0 200"), "{status}");
    let rig = StereoRig::from_storage(&FileStorage::from_yaml_str(body).unwrap()).unwrap();
    assert_eq!(&rig, twin.scene().rig());
}

/// `/sbs.mjpg` (issue 11's `sbs:` source): each part is one exposure's left and right images
/// side by side (twice the rig's width), stamped as the record of that exposure, and each half
/// shows the ball where the rig projects it, as the single streams do (the pinhole +
/// Brown–Conrady projection, within 1 px: the bound of the single-stream test below).
#[test]
fn the_side_by_side_stream_carries_both_images_of_one_exposure() {
    let twin = twin(|o| o.unit_start = theta0_unit());
    let parts = support::mjpeg_parts(twin.http_addr(), "/sbs.mjpg", 3);
    for p in &parts {
        let seq: u64 = p.header("x-sequence").unwrap().parse().unwrap();
        let rec = twin
            .frames()
            .into_iter()
            .find(|f| f.sbs_seq == Some(seq))
            .expect("a frame record of the side-by-side part");
        assert_eq!(
            p.header("x-timestamp").unwrap(),
            format!("{:.6}", rec.stamp_s)
        );
        let both = image::load_from_memory(&p.body).unwrap().to_rgb8();
        assert_eq!(both.dimensions(), (1280, 480));
        let half = |x0: u32| image::imageops::crop_imm(&both, x0, 0, 640, 480).to_image();
        let (pl, pr, _) = predicted(&twin, &rec.chain_theta, rec.t);
        let (bl, br) = (ball(&half(0)), ball(&half(640)));
        assert!(
            dist(bl, pl) < 1.0,
            "left half: seen {bl:?}, predicted {pl:?}"
        );
        assert!(
            dist(br, pr) < 1.0,
            "right half: seen {br:?}, predicted {pr:?}"
        );
    }
}

#[test]
fn the_ball_moves_in_the_images_as_the_head_motion_says_and_triangulates_onto_the_target() {
    let twin = twin(|o| o.unit_start = theta0_unit());
    let mut h = head(&twin);
    let mut left = camera(&twin.left_url(), "");
    let mut right = camera(&twin.right_url(), "");

    let mut look = |h: &mut Mounted<Box<dyn PtuHead>>| {
        // The unit is at rest: its pose as the driver reads it holds for the next frame.
        let mut s = JointState::default();
        h.read_state(&mut s).unwrap();
        let after = Instant::now();
        let (l, r, rec) = pair_after(&twin, &mut left, &mut right, after);
        // The twin rendered from the pose the driver reports (whole positions, at rest).
        assert!(
            (rec.chain_theta[0] - s.theta[0]).abs() < 1e-12,
            "{rec:?} {s:?}"
        );
        assert!((rec.chain_theta[1] - s.theta[1]).abs() < 1e-12);
        let (pl, pr, p_right) = predicted(&twin, &s.theta, rec.t);
        let (bl, br) = (ball(&l.image), ball(&r.image));
        // The segmented centroid is the projection of the sphere's centre to within 1 px:
        // shading biases a binary centroid towards the lit side by up to ~0.15 px (docs/
        // tracking.md), JPEG q90 and the sensor noise (σ 2) add a few tenths.
        assert!(dist(bl, pl) < 1.0, "left: seen {bl:?}, predicted {pl:?}");
        assert!(dist(br, pr) < 1.0, "right: seen {br:?}, predicted {pr:?}");
        // Triangulated through the rig, the ball is where the scene puts the target at the
        // frame's capture time: direction within 0.1°, range within 3 % (docs/tracking.md:
        // 0.05° and 2.8 % for a shaded ball at 2.5 m from binary centroids).
        let tri = triangulate(twin.scene().rig(), bl, br, &TriangulateOptions::default());
        assert!(tri.valid, "{tri:?}");
        let angle = tri.point_right.angle(&p_right).to_degrees();
        assert!(angle < 0.1, "direction error {angle}°");
        let range = (tri.point_right.norm() / p_right.norm() - 1.0).abs();
        assert!(range < 0.03, "range error {:.1} %", 100.0 * range);
        (br, s.theta, rec)
    };

    let (_, theta0, rec0) = look(&mut h);
    // Pan by +0.1 rad (counter-clockwise seen from above) and look again.
    let goal = twin.mount().to_unit(&[FRAC_PI_2 + 0.1, FRAC_PI_3]).unwrap();
    h.head_mut().goto(&goal, None, true).unwrap();
    let (seen, theta1, rec1) = look(&mut h);
    assert!(rec1.t > rec0.t && theta1[0] > theta0[0]);
    // The pan alone moves the ball's image x: where the target of the second frame would be
    // seen had the head not moved, against where the pan puts it (≈ −54 px = −f·tan 0.1 at
    // f ≈ 537 px; negative: looking along +e1 the image x axis is +e2, the base's left, and
    // turning left moves the scene the other way). The ball is seen where the pan puts it,
    // so it moved by that, within 1 px.
    let (_, unmoved, _) = predicted(&twin, &theta0, rec1.t);
    let (_, moved, _) = predicted(&twin, &theta1, rec1.t);
    let (dx_pan, dx_seen) = (moved[0] - unmoved[0], seen[0] - unmoved[0]);
    assert!(dx_pan < -40.0 && dx_pan > -70.0, "{dx_pan}");
    assert_eq!(dx_seen.signum(), dx_pan.signum(), "{dx_seen} vs {dx_pan}");
    assert!((dx_seen - dx_pan).abs() < 1.0, "{dx_seen} vs {dx_pan}");
}

#[test]
fn killed_cameras_drop_their_clients_and_refuse_new_ones_until_they_come_up() {
    let twin = twin(|_| {});
    let opts = "#reconnect=0&timeout_ms=10000";
    let mut cam = camera(&twin.left_url(), opts);
    next(&mut cam);
    twin.cameras_down();
    assert!(!twin.cameras_are_up());
    // The open stream ends: with no reconnection allowed, the client reports it lost.
    let mut lost = None;
    for _ in 0..100 {
        match cam.next_frame() {
            Err(e) => {
                lost = Some(e);
                break;
            }
            Ok(Some(_)) => {}
            Ok(None) => break,
        }
    }
    let lost = lost.expect("the stream is lost").to_string();
    assert!(lost.contains("stream lost"), "{lost}");
    // New connections are refused.
    let SourceUri::Http(spec) = SourceUri::parse(&twin.left_url()).unwrap() else {
        unreachable!()
    };
    let e = MjpegCamera::open(&spec).err().expect("refused").to_string();
    assert!(e.contains("Connection refused"), "{e}");
    // Up again on the same address: a new session, numbered from 0.
    twin.cameras_up().unwrap();
    let mut cam = camera(&twin.left_url(), opts);
    let f = next(&mut cam);
    let rec = twin.frame(f.seq).unwrap();
    assert_eq!(rec.session, 1);
    let stats = twin.stats();
    assert_eq!(stats.camera_sessions, 2);
    let names: Vec<&str> = stats.faults.iter().map(|f| f.fault).collect();
    assert_eq!(names, ["cameras-down", "cameras-up"]);
}

#[test]
fn dropped_camera_clients_reconnect() {
    let twin = twin(|_| {});
    let mut cam = camera(&twin.right_url(), "#timeout_ms=10000");
    let first = next(&mut cam);
    twin.drop_camera_clients();
    let mut later = first.seq;
    for _ in 0..100 {
        later = next(&mut cam).seq;
        if cam.stats().reconnects > 0 {
            break;
        }
    }
    // The drop is seen and survived: the client reconnected and frames keep coming.
    assert!(cam.stats().disconnects >= 1 && cam.stats().reconnects >= 1);
    assert!(
        cam.take_events()
            .iter()
            .any(|e| matches!(e, SourceEvent::Reconnected { .. }))
    );
    assert!(later > first.seq);
}

#[test]
fn a_dropped_ptu_connection_is_lost_for_the_host_while_the_unit_keeps_turning() {
    let twin = twin(|o| o.fps = 2.0);
    let mut h = head(&twin);
    let mut s = JointState::default();
    h.apply_and_read(&[0.2, 0.0], 0.1, &mut s).unwrap();
    twin.drop_ptu_connection();
    eventually("the drop", || !twin.unit().connected);
    let e = h.read_state(&mut s).unwrap_err();
    assert!(matches!(e, HeadError::Disconnected { .. }), "{e}");
    assert!(e.to_string().starts_with(&twin.ptu_device()), "{e}");
    // Nobody halted the unit: in pure velocity mode it keeps turning.
    let p0 = twin.unit().unit_theta[0];
    eventually("more pan", || {
        let u = twin.unit();
        u.velocity_mode && u.unit_theta[0] > p0 + 0.01 && u.unit_rates[0] > 0.0
    });
    // A new host connects to the same unit and stops it.
    let mut h = head(&twin);
    h.halt().unwrap();
    eventually("the halt", || twin.unit().unit_rates == [0.0, 0.0]);
    assert!(twin.unit().unit_theta[0] > p0);
}

#[test]
fn a_ptu_held_down_refuses_connections_until_it_is_up() {
    let twin = twin(|o| o.fps = 2.0);
    twin.ptu_down();
    // The hook returns once the listener is closed: connecting is refused at once.
    let e = open(&twin.ptu_device(), &quick()).unwrap_err().to_string();
    assert!(e.contains("Connection refused"), "{e}");
    twin.ptu_up();
    let mut h = head(&twin);
    let mut s = JointState::default();
    h.read_state(&mut s).unwrap();
    let names: Vec<_> = twin
        .stats()
        .faults
        .iter()
        .map(|f| (f.fault, f.error.clone()))
        .collect();
    assert_eq!(names, [("ptu-down", None), ("ptu-up", None)]);
}

#[test]
fn timed_faults_from_the_spec_string_happen() {
    let twin = twin(|o| o.faults = "cameras-down@0.4s, ptu-drop@0.4s, cameras-up@0.8s".into());
    let mut h = head(&twin);
    eventually("the three faults", || twin.stats().faults.len() == 3);
    let stats = twin.stats();
    let applied: Vec<(&str, bool)> = stats
        .faults
        .iter()
        .map(|f| (f.fault, f.t >= 0.4 && f.error.is_none()))
        .collect();
    assert_eq!(
        applied,
        [
            ("cameras-down", true),
            ("ptu-drop", true),
            ("cameras-up", true)
        ]
    );
    assert!(twin.cameras_are_up());
    let mut s = JointState::default();
    assert!(matches!(
        h.read_state(&mut s),
        Err(HeadError::Disconnected { .. })
    ));
}

#[test]
fn unit_faults_from_the_spec_string_reach_the_emulator() {
    // `drop@19`: no reply to the first command after the 18 of the driver's start-up.
    let twin = twin(|o| {
        o.faults = "drop@19".into();
        o.fps = 2.0;
    });
    let mut h = head(&twin);
    let mut s = JointState::default();
    assert!(matches!(
        h.read_state(&mut s),
        Err(HeadError::Timeout { .. })
    ));
    h.read_state(&mut s).unwrap();
    assert_eq!(s.theta, [FRAC_PI_2, FRAC_PI_2]);
}

#[test]
fn bad_options_are_one_line_errors_naming_the_field_and_value() {
    let start = |edit: &dyn Fn(&mut TwinOptions)| {
        let mut o = TwinOptions::demo().unwrap().on_free_ports();
        edit(&mut o);
        Twin::start(o).err().expect("refused").to_string()
    };
    assert_eq!(
        start(&|o| o.fps = 0.0),
        "twin option `fps` = 0: must be a number of frames per second in (0, 120]"
    );
    assert!(start(&|o| o.fps = f64::NAN).starts_with("twin option `fps` = NaN"));
    assert_eq!(
        // RFC 5737 documentation address: refused before anything is bound.
        start(&|o| o.http_addr = "192.0.2.1:0".into()),
        "HTTP address `192.0.2.1:0`: 192.0.2.1 is not a loopback address; serving beyond this \
         machine must be asked for (allow_non_loopback)"
    );
    // RFC 5737 documentation addresses too: refused before anything is bound.
    assert!(start(&|o| o.ptu_addr = "192.0.2.2:4000".into()).starts_with("PTU address"));
    assert!(start(&|o| o.ptu_addr = "nonsense".into()).contains("not an address"));
    assert_eq!(
        start(&|o| o.faults = "cameras-down@soon".into()),
        "fault spec item `cameras-down@soon`: `soon` is not a time in seconds since the start \
         (e.g. `cameras-down@5s`)"
    );
    let e = start(&|o| o.unit_start = [0.0, 0.6]);
    assert!(
        e.starts_with("twin option `unit_start` = [0, 0.6]: tilt 0.6 rad is outside the D46's"),
        "{e}"
    );
    assert!(start(&|o| o.jpeg_quality = 0).starts_with("twin option `jpeg_quality` = 0"));
    assert!(
        start(&|o| o.mount = sightline_head::Mount::identity(3))
            .starts_with("twin option `mount` = 3 axes")
    );
    // A port already taken: the PTU's listener names its endpoint.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let e = start(&|o| o.ptu_addr = addr.clone());
    assert!(e.starts_with(&format!("PTU {addr}: cannot listen")), "{e}");
}

#[test]
fn bad_scene_files_are_one_line_errors_naming_the_file_and_key() {
    let dir = std::env::temp_dir().join(format!("sightline-twin-scenes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rig = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/rig/opencv_samples_stereo.yml"
    );
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = format!(
        "rig = \"{rig}\"\n[target]\nradius = 0.05\ncolor = [230, 80, 30]\npath = {{ fixed = [1.0, 0.0, 1.0] }}\n"
    );
    // A bare scene table loads; so does the same world inside a track scene file.
    let s = TwinScene::from_file(&write("bare.toml", &good)).unwrap();
    assert_eq!(s.target_at(3.0), Vector3::new(1.0, 0.0, 1.0));
    let track = format!("sample_time = 0.1\n[[controller]]\nkind = \"pid\"\n[scene]\n{good}");
    let track = track.replace("[target]", "[scene.target]");
    let s = TwinScene::from_file(&write("track.toml", &track)).unwrap();
    assert_eq!(s.target_radius(), 0.05);

    let p = write("typo.toml", &good.replace("radius", "radus"));
    let e = TwinScene::from_file(&p).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{}: line 3, column 1: unknown field `radus`",
            p.display()
        )),
        "{e}"
    );
    assert!(!e.contains('\n'));
    let p = write(
        "preset.toml",
        &good.replace("fixed = [1.0, 0.0, 1.0]", "preset = \"spiral\""),
    );
    let e = TwinScene::from_file(&p).unwrap_err().to_string();
    assert!(e.contains("`scene.target.path.preset`"), "{e}");
    let p = write(
        "near.toml",
        &format!("{good}[background]\nkind = \"uniform\"\ncolor = [0, 0, 0]\ndistance = 1.2\n"),
    );
    let e = TwinScene::from_file(&p).unwrap_err().to_string();
    assert!(
        e.contains("`background.distance` = 1.2: must exceed"),
        "{e}"
    );
    let e = TwinScene::from_file(&dir.join("missing.toml")).unwrap_err();
    assert!(matches!(e, TwinError::Scene { .. }), "{e}");
    assert!(e.to_string().contains("cannot read"));
    let p = write("norig.toml", &good.replace(rig, "/nonexistent/rig.yml"));
    let e = TwinScene::from_file(&p).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/rig.yml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inspection_while_frames_are_published_never_blocks_the_camera_thread() {
    // Regression: `stats()` once held the counters while taking the frame log, and the camera
    // thread held the frame log while taking the counters (a lock-order inversion that hung
    // the twin). With a client reading, inspect as fast as possible over 20 served frames; a
    // deadlock shows as no new frame within the client's read timeout (5 s): `next` fails.
    // The inspecting thread is detached, so a deadlock fails the test instead of hanging it.
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let twin = Arc::new(twin(|o| o.fps = 30.0));
    let mut cam = camera(&twin.left_url(), "#reconnect=0");
    let first = next(&mut cam).seq;
    let stop = Arc::new(AtomicBool::new(false));
    let inspector = {
        let (twin, stop) = (twin.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut calls = 0u64;
            while !stop.load(Ordering::Relaxed) && calls < 1_000_000 {
                let _ = (twin.stats(), twin.frames().len(), twin.unit());
                calls += 1;
            }
            calls
        })
    };
    for _ in 0..20 {
        next(&mut cam);
    }
    stop.store(true, Ordering::Relaxed);
    assert!(inspector.join().unwrap() > 0);
    // Served frames are counted: at least the 21 seen from `first` on. The camera thread counts
    // a frame just after publishing it, so the last one may be counted a moment after the
    // client has it: wait for that, bounded (200 × 10 ms).
    let mut s = twin.stats();
    for _ in 0..200 {
        if s.frames >= first + 21 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
        s = twin.stats();
    }
    assert!(s.frames >= first + 21, "{s:?}");
    assert_eq!(s.errors, 0);
}
