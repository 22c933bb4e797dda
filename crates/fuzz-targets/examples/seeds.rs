//! Writes the seed inputs of the fuzz targets to `fuzz/seeds/<target>/` (a scratch folder:
//! `cargo fuzz cmin` minimises seeds and findings into the committed `fuzz/corpus/<target>/`).
//!
//! Seeds are real inputs: the repository's calibration files, URDFs and JPEG frames, the bytes a
//! FLIR emulator sends to the real driver in a session (recorded, in the scripted-link format
//! of `sightline_fuzz_targets::ScriptedLink`), the command streams the drivers send to the emulators, and MJPEG
//! streams in the framings of `sightline_live::multipart`'s module docs.
//!
//! `cargo run -p sightline-fuzz-targets --example seeds`

use std::path::{Path, PathBuf};
use std::time::Duration;

use sightline_head::{Head, JointState, TimeBase};
use sightline_ptu::TransportError;
use sightline_ptu::dxl::packet::encode;
use sightline_ptu::dxl::table;
use sightline_ptu::emu::Line;
use sightline_ptu::fault::FaultSpec;
use sightline_ptu::flir::{FlirConfig, FlirEmu, FlirModel, FlirPtu, Framing};
use sightline_ptu::transport::{MemLink, Transport};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn put(target: &str, name: &str, bytes: &[u8]) {
    let dir = root().join("fuzz/seeds").join(target);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(name), bytes).unwrap();
}

fn copy(target: &str, files: &[&str]) {
    for f in files {
        let bytes = std::fs::read(root().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let name = f.replace('/', "_");
        put(target, &name, &bytes);
    }
}

/// A link that records what the unit sent, in the scripted-link format (`0x00` for a read that
/// timed out).
struct Recorder<T> {
    inner: T,
    script: Vec<u8>,
}

impl<T: Transport> Transport for Recorder<T> {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        self.inner.write_all(bytes)
    }
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        let n = self.inner.read(buf, timeout)?;
        if n == 0 {
            self.script.push(0);
        }
        self.script.extend_from_slice(&buf[..n]);
        Ok(n)
    }
    fn discard_input(&mut self) -> Result<(), TransportError> {
        self.inner.discard_input()
    }
    fn now(&self) -> Duration {
        self.inner.now()
    }
    fn time_base(&self) -> TimeBase {
        self.inner.time_base()
    }
}

fn flir_session(model: FlirModel, framing: Framing, measure_speed: bool) -> Vec<u8> {
    let emu = FlirEmu::with(model, framing, &FaultSpec::none());
    let link = Recorder {
        inner: MemLink::new(Line::new(emu, 9600)),
        script: Vec::new(),
    };
    let config = FlirConfig {
        measure_speed,
        ..FlirConfig::default()
    };
    let mut head = FlirPtu::connect(link, "seed", config).expect("emulated unit starts");
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    head.apply_and_read(&[0.01, -0.01], 0.05, &mut s).unwrap();
    head.goto(&[0.0, 0.0], None, true).unwrap();
    head.halt().unwrap();
    let mut script = head.link().script.clone();
    // The target reads its first byte as `measure_speed` (odd) or not (even).
    if script
        .first()
        .is_some_and(|b| (b & 1 == 1) != measure_speed)
    {
        script.insert(0, if measure_speed { b'\r' } else { b'\n' });
    }
    script
}

/// `[dt/4 ms, len, bytes]` records.
fn timed(records: &[(u8, &[u8])]) -> Vec<u8> {
    let mut out = Vec::new();
    for (dt, bytes) in records {
        out.push(*dt);
        out.push(bytes.len() as u8);
        out.extend_from_slice(bytes);
    }
    out
}

fn main() {
    let cal_yaml = [
        "crates/camera/tests/fixtures/cv2_written.yml",
        "crates/camera/tests/fixtures/opencv_samples_stereo.yml",
        "crates/camera/tests/fixtures/written_stereo.yml",
        "crates/camera/tests/fixtures/written_storage.yml",
        "data/opencv-stereo-chessboard/calibration.yml",
        "data/opencv-stereo-chessboard/intrinsics.yml",
        "data/rig/opencv_reference_stereo.yml",
    ];
    copy("opencv_yaml", &cal_yaml);
    copy(
        "opencv_xml",
        &[
            "crates/camera/tests/fixtures/cv2_written.xml",
            "crates/camera/tests/fixtures/written_stereo.xml",
            "crates/camera/tests/fixtures/written_storage.xml",
            "data/opencv-stereo-chessboard/stereo_calib.xml",
        ],
    );
    copy(
        "ros_camera_info",
        &[
            "crates/camera/tests/fixtures/ros_camera_info.yaml",
            "crates/camera/tests/fixtures/ros_stereo_left.yaml",
            "data/rig/opencv_samples_stereo_right.yaml",
        ],
    );
    copy(
        "middlebury_calib",
        &["data/middlebury2014-motorcycle-quarter/calib.txt"],
    );
    // A small PFM of each byte order, and the head of the real map (the whole is 1.4 MB).
    put(
        "pfm",
        "le.pfm",
        b"Pf\n2 2\n-1.0\n\0\0\x80\x3f\0\0\0\x40\0\0\x80\x7f\0\0\0\0",
    );
    put("pfm", "be.pfm", b"Pf\n1 2\n1.0\n\x3f\x80\0\0\x40\0\0\0");
    let real =
        std::fs::read(root().join("data/middlebury2014-motorcycle-quarter/disp0_from_npz.pfm"))
            .unwrap();
    put("pfm", "real_head.pfm", &real[..64]);
    copy(
        "urdf",
        &[
            "data/urdf/ur3_unnamed.urdf",
            "data/urdf/panda.urdf",
            "data/urdf/ur5_robot.urdf",
        ],
    );
    put(
        "urdf",
        "ptu.urdf",
        br#"<robot name="ptu"><link name="base"/><link name="pan_link"/><link name="cam"/>
<joint name="pan" type="revolute"><parent link="base"/><child link="pan_link"/>
<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="tilt" type="continuous"><parent link="pan_link"/><child link="cam"/>
<origin xyz="0.05 0 0" rpy="1.5707963 0 0"/><axis xyz="0 1 0"/><mimic joint="pan" multiplier="2"/></joint>
</robot>"#,
    );

    put(
        "flir_driver",
        "d46_serial",
        &flir_session(FlirModel::d46(), Framing::Serial, false),
    );
    put(
        "flir_driver",
        "e46_tcp_speeds",
        &flir_session(FlirModel::e46(), Framing::Tcp, true),
    );

    let cmds: [&[u8]; 6] = [
        b"pr tr pn px tn tx pu tu pl tl pa ta v vm ",
        b"ft ed ci i pp1000 tp-300 a pp tp ",
        b"cv ps500 ts-200 pd td ",
        b"h pp4000 ps99999 ls le lu r ",
        b"ee pp0 tp0 a \r\n",
        b"pb pb500 ta5000 pa1000 pm tm wpm whm pas",
    ];
    for (i, framing) in [b'\0', b'\x01'].iter().enumerate() {
        let records: Vec<(u8, &[u8])> = cmds.iter().map(|c| (25, *c)).collect();
        let mut seed = vec![*framing];
        seed.extend(timed(&records));
        put("flir_emu", &format!("session{i}"), &seed);
    }

    let u16le = |v: u16| v.to_le_bytes();
    let read = |id: u8, addr: u16, len: u16| {
        let mut b = u16le(addr).to_vec();
        b.extend(u16le(len));
        encode(id, 0x02, &b)
    };
    let write = |id: u8, addr: u16, data: &[u8]| {
        let mut b = u16le(addr).to_vec();
        b.extend(data);
        encode(id, 0x03, &b)
    };
    let mut sync_read = u16le(table::PRESENT_VELOCITY).to_vec();
    sync_read.extend(u16le(8));
    sync_read.extend([1, 2]);
    let mut sync_write = u16le(table::GOAL_VELOCITY).to_vec();
    sync_write.extend(u16le(4));
    sync_write.extend([1, 0x10, 0, 0, 0, 2, 0xF0, 0xFF, 0xFF, 0xFF]);
    let packets = [
        encode(0xFE, 0x01, &[]),
        read(1, table::MODEL_NUMBER, 3),
        read(2, table::VELOCITY_LIMIT, 12),
        write(1, table::TORQUE_ENABLE, &[0]),
        write(1, table::OPERATING_MODE, &[1]),
        write(1, table::TORQUE_ENABLE, &[1]),
        write(2, table::PROFILE_ACCELERATION, &[50, 0, 0, 0, 100, 0, 0, 0]),
        encode(0xFE, 0x82, &sync_read),
        encode(0xFE, 0x83, &sync_write),
        write(2, table::GOAL_POSITION, &[0, 8, 0, 0]),
        read(1, table::HARDWARE_ERROR, 1),
        encode(1, 0x08, &[]),
        encode(2, 0x06, &[0xFF]),
        encode(1, 0x04, &[]),
    ];
    let records: Vec<(u8, &[u8])> = packets.iter().map(|p| (5, p.as_slice())).collect();
    put("dxl_emu", "session", &timed(&records));
    let all: Vec<u8> = packets.concat();
    put(
        "dxl_emu",
        "burst",
        &timed(&[(0, &all[..all.len().min(255)])]),
    );

    // The bus answering a start-up (ping, RAM, delays, limits, hardware error for each servo),
    // then state reads (SYNC_READ of velocity and position) and rate commands (SYNC_WRITE).
    let servo: [&[u8]; 5] = [
        &[0, 0x06, 0x04, 42],
        &[0, 1, 0, 0, 0, 2],
        &[0, 250, 0, 1],
        &[0, 200, 0, 0, 0, 0xFF, 0x0F, 0, 0, 0, 0, 0, 0],
        &[0, 0],
    ];
    let state: &[u8] = &[0, 0, 0, 0, 0, 0, 8, 0, 0, 0, 0, 0, 0, 0, 8, 0, 0];
    let mut session = vec![0u8];
    for _ in 0..2 {
        session.extend(servo.concat());
    }
    for _ in 0..3 {
        session.extend(state);
        session.push(0); // the SYNC_WRITE (no status)
    }
    put("dxl_driver", "session", &session);
    let mut limited = session.clone();
    limited[0] = 3; // pan limited to 0.5..1.0 rad, tilt reversed
    put("dxl_driver", "limited", &limited);

    put("dxl_head_toml", "example", b"[pan]\nid = 1\nsign = 1\nzero = 2048\nlower = -1.5\nupper = 1.5\n\n[tilt]\nid = 2\nsign = -1\nzero = 2048\n");
    put("dxl_head_toml", "short", b"[tilt]\nid = 7\nsign = -1\n");

    let jpeg = std::fs::read(root().join("data/opencv-stereo-chessboard/left01.jpg")).unwrap();
    let small = small_jpeg();
    for (mode, name, body) in [
        (0u8, "sized_crlf", b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: 3\r\n\r\nabc\r\n--frame\r\nContent-Length: 2\r\n\r\nxy\r\n--frame--\r\n".to_vec()),
        (1, "unsized_lf", b"--frame\nContent-Type: image/jpeg\n\n\xFF\xD8xyz\xFF\xD9\n--frame\n\n\xFF\xD8ab\xFF\xD9--frame--\n".to_vec()),
        (2, "learnt", b"junk\r\n----myboundary\r\nContent-Type: image/jpeg\r\n\r\n\xFF\xD8\xFF\xD9\r\n----myboundary\r\n\xFF\xD8q\xFF\xD9\r\n".to_vec()),
    ] {
        let mut seed = vec![mode];
        seed.extend(body);
        put("mjpeg_multipart", name, &seed);
    }
    let mut with_jpeg = b"\x00--frame\r\nContent-Type: image/jpeg\r\n\r\n".to_vec();
    with_jpeg.extend(&small);
    with_jpeg.extend(b"\r\n--frame\r\n");
    put("mjpeg_multipart", "jpeg", &with_jpeg);

    put(
        "http_chunked",
        "wiki",
        b"\x034;ext=1\r\nWiki\r\n5\r\npedia\r\n0\r\nTrailer: x\r\n\r\n",
    );
    put("http_chunked", "lf", b"\x01a\nabcdefghij\n0\n\n");
    put("http_response_head", "mjpeg", b"HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=\"--frame\"\r\nConnection: close\r\n\r\n--frame\r\n");
    put("http_response_head", "chunked", b"\r\nHTTP/1.1 200 OK\nTransfer-Encoding: chunked\nContent-Type: multipart/x-mixed-replace;boundary=x\n\n");
    put(
        "http_response_head",
        "unauthorised",
        b"HTTP/1.1 401 Unauthorized\r\nWWW-Authenticate: Basic realm=\"cam\"\r\n\r\n",
    );
    for (i, u) in [
        "http://user:pw@127.0.0.1:8080/video.mjpg?res=high#timeout_ms=3000&reconnect=5",
        "http://[::1]/stream",
        "v4l2:/dev/video0?width=1280&height=720&fps=30&format=mjpg",
        "sbs:v4l2:/dev/video2?width=2560&height=720&format=yuyv",
        "dir:data/frames?fps=12.5&loop=1",
        "sbs:dir:frames",
    ]
    .iter()
    .enumerate()
    {
        put("source_uri", &format!("uri{i}"), u.as_bytes());
    }
    put("live_jpeg", "small.jpg", &small);
    put("live_jpeg", "chessboard.jpg", &jpeg);

    // The loader: a real JPEG frame, small encoded images in each layout it decodes.
    put("image_io", "small.jpg", &small);
    copy("image_io", &["data/opencv-stereo-chessboard/left01.jpg"]);
    for (name, img) in [
        (
            "rgb8.png",
            image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(9, 5, |x, y| {
                image::Rgb([x as u8 * 20, y as u8 * 40, 7])
            })),
        ),
        (
            "grey16.png",
            image::DynamicImage::ImageLuma16(image::ImageBuffer::from_fn(4, 3, |x, y| {
                image::Luma([(x * 9000 + y * 300) as u16])
            })),
        ),
        (
            "rgba8.png",
            image::DynamicImage::ImageRgba8(image::RgbaImage::from_fn(3, 7, |x, y| {
                image::Rgba([x as u8 * 60, y as u8 * 30, 200, 128])
            })),
        ),
    ] {
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        put("image_io", name, out.get_ref());
    }
    // Colour ranges (first byte: hue scale), as the demo scene and the docs write them.
    for (name, seed) in [
        ("orange", &b"\x000,120,60:20,255,255"[..]),
        (
            "red_union",
            b"\x000,100,100:10,255,255\n170,100,100:180,255,255",
        ),
        ("red_wrap", b"\x00170, 100, 100 : 10, 255, 255"),
        ("full_scale", b"\x01240,50,50:16,255,255"),
    ] {
        put("color_spec", name, seed);
    }

    // Scenarios and scenes: the repository's own files.
    copy("scenario_toml", &["crates/sim/scenarios/paper.toml"]);
    put(
        "scenario_toml",
        "files",
        b"sample_time = 0.1\nsteps = 3\ntheta0 = [0.0, 0.5]\ndisturbance = { csv = \"g.csv\" }\n[reference]\ndirections = \"ref.csv\"\n[[controller]]\nkind = \"pid\"\nkp = 1.0\nki = 0.0\nkd = 0.0\n",
    );
    copy(
        "track_scene_toml",
        &["data/scenes/demo.toml", "data/scenes/photo_backdrop.toml"],
    );
    let demo: toml::Table =
        toml::from_str(&std::fs::read_to_string(root().join("data/scenes/demo.toml")).unwrap())
            .unwrap();
    put(
        "scene_toml",
        "demo_scene",
        toml::to_string(&demo["scene"]).unwrap().as_bytes(),
    );
    copy(
        "points_csv",
        &[
            "crates/track/tests/fixtures/down_past_horizon.csv",
            "crates/track/tests/fixtures/over_the_top.csv",
        ],
    );
    for (name, seed) in [
        (
            "directions",
            &b"\x00k,ad_x,ad_y,ad_z\n0,1,0,0\n1,0.8,0.6,0\n2,0,0,-2.5\n"[..],
        ),
        (
            "points",
            b"\x01# target\nt,x,y,z\n0.0,1.0,0.0,0.5\n0.25,1.0,0.1,0.5\n",
        ),
        (
            "disturbance",
            b"\x02k,g_x,g_y,g_z\r\n0,0.5,0.2,-3\r\n1,0.5,0.25,-2.99\r\n",
        ),
    ] {
        put("sim_csv", name, seed);
    }
}

/// A 16 × 8 baseline JPEG cut from nothing: encoded by the `image` crate.
fn small_jpeg() -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 8, |x, y| {
        image::Rgb([(x * 16) as u8, (y * 32) as u8, 128])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
    out.into_inner()
}
