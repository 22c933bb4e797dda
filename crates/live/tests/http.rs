//! The MJPEG client against our server and against hand-written servers, all on 127.0.0.1.
//! Expected values: the JPEGs served (bytes, and pixels as decoded by the same decoder), the
//! sequence numbers and timestamps the server put on them, and the HTTP status lines sent.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::time::{Duration, Instant};

use sightline_live::{
    Camera, LiveError, MjpegCamera, MjpegServer, PairingOptions, Region, SourceEvent, SourceUri,
    StampSource, StereoStream, decode_jpeg, encode_jpeg, open_camera,
};

fn jpeg(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/opencv-stereo-chessboard")
            .join(name),
    )
    .unwrap()
}

fn open(url: &str) -> Result<MjpegCamera, LiveError> {
    let SourceUri::Http(spec) = SourceUri::parse(url).unwrap() else {
        unreachable!()
    };
    MjpegCamera::open(&spec)
}

#[test]
fn frames_served_arrive_intact_with_their_numbers_and_stamps() {
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let stream = server.stream("/left.mjpg");
    let files = ["left01.jpg", "left02.jpg", "left03.jpg"];
    let epoch = server.epoch();
    // Publish the first frame before the client connects: it is sent at once on connect.
    stream.publish_jpeg(jpeg(files[0]), epoch + Duration::from_millis(100));
    let mut cam = open(&format!(
        "http://{}/left.mjpg#timeout_ms=5000",
        server.local_addr()
    ))
    .unwrap();
    let mut got = vec![cam.next_frame().unwrap().unwrap()];
    for (k, f) in files.iter().enumerate().skip(1) {
        stream.publish_jpeg(jpeg(f), epoch + Duration::from_millis(100 + 40 * k as u64));
        got.push(cam.next_frame().unwrap().unwrap());
    }
    for (k, (frame, f)) in got.iter().zip(files).enumerate() {
        let bytes = jpeg(f);
        assert_eq!(frame.seq, k as u64, "X-Sequence");
        assert_eq!(frame.stamp, StampSource::Stream, "X-Timestamp");
        let enc = frame.encoded.as_ref().unwrap();
        assert_eq!((&*enc.jpeg, enc.region), (&bytes[..], Region::Whole));
        assert_eq!(frame.image, decode_jpeg(&bytes).unwrap());
    }
    // The mapped stamps never lie after the arrival, never go backwards, and (lower envelope
    // of arrival − stamp: the offset only decreases) are never further apart than the
    // server's 40 ms. Exactness of the mapping itself: `clock_mapper_*` in tests/sources.rs.
    for w in got.windows(2) {
        let d = (w[1].captured - w[0].captured).as_secs_f64();
        assert!(d <= 0.040 + 1e-6, "spacing {d}");
    }
    assert!(got.iter().all(|f| f.captured <= f.received));
    let s = cam.stats();
    assert_eq!((s.frames, s.skipped, s.disconnects), (3, 0, 0));
    assert!(matches!(
        cam.take_events()[0],
        SourceEvent::Connected { .. }
    ));
    // The server counts a part as sent after its write returns, which may be after the client
    // has read it: wait (bounded) for the count.
    let mut st = stream.stats();
    for _ in 0..200 {
        if st.sent == 3 {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
        st = stream.stats();
    }
    assert_eq!((st.published, st.sent, st.connections), (3, 3, 1));
}

#[test]
fn the_client_reconnects_after_the_server_drops_the_connection() {
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let stream = server.stream("/cam");
    let img = decode_jpeg(&jpeg("right05.jpg")).unwrap();
    // A producer at 50 fps: frames keep coming across the drop.
    let producer = stream.spawn_producer(50.0, 80, move |_, _| Some(img.clone()));
    let mut cam = open(&format!(
        "http://{}/cam#timeout_ms=3000&reconnect=20",
        server.local_addr()
    ))
    .unwrap();
    let before = cam.next_frame().unwrap().unwrap();
    server.drop_clients();
    // Bounded: at most 200 frames until one arrives over the new connection.
    let mut after = None;
    for _ in 0..200 {
        let f = cam.next_frame().unwrap().unwrap();
        if cam.stats().reconnects == 1 {
            after = Some(f);
            break;
        }
    }
    let after = after.expect("a frame after reconnecting");
    assert!(after.seq > before.seq);
    assert_eq!(after.image.dimensions(), (640, 480));
    let events = cam.take_events();
    assert!(
        events
            .iter()
            .any(|e| matches!(e, SourceEvent::Disconnected { .. })),
        "{events:?}"
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, SourceEvent::Reconnected { attempts: 1.., .. })),
        "{events:?}"
    );
    assert_eq!(cam.stats().disconnects, 1);
    assert_eq!(producer.stop(), 0);
}

#[test]
fn a_stream_that_stays_down_is_lost_after_the_attempts() {
    // reconnect=2: two attempts after the drop, both refused, then a one-line error.
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let addr = server.local_addr();
    server
        .stream("/stays-down")
        .publish_jpeg(jpeg("left01.jpg"), Instant::now());
    let mut cam = open(&format!(
        "http://{addr}/stays-down#timeout_ms=2000&reconnect=2"
    ))
    .unwrap();
    cam.next_frame().unwrap().unwrap();
    drop(server);
    let e = cam.next_frame().unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "http://{addr}/stays-down: stream lost after 2 reconnection attempts; last error:"
        )),
        "{e}"
    );
}

#[test]
fn responses_that_are_not_mjpeg_are_errors() {
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    server.add_file("/calib.yml", "text/yaml", b"%YAML:1.0\n".to_vec());
    let a = server.local_addr();
    let e = open(&format!("http://{a}/calib.yml")).err().unwrap();
    assert_eq!(
        e.to_string(),
        format!(
            "http://{a}/calib.yml: not an MJPEG stream: Content-Type is `text/yaml` (expected multipart/x-mixed-replace)"
        )
    );
    let e = open(&format!("http://{a}/nope")).err().unwrap();
    assert_eq!(
        e.to_string(),
        format!("http://{a}/nope: the server answered `HTTP/1.0 404 Not Found`")
    );
    // The file itself is served as is.
    let mut s = TcpStream::connect(a).unwrap();
    s.write_all(b"GET /calib.yml HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    let mut body = String::new();
    s.read_to_string(&mut body).unwrap();
    assert!(body.starts_with("HTTP/1.0 200 OK\r\n") && body.ends_with("\r\n\r\n%YAML:1.0\n"));
}

#[test]
fn an_unreachable_url_is_an_error() {
    // A port that was just free: connection refused.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let e = open(&format!("http://127.0.0.1:{port}/x#timeout_ms=1000"))
        .err()
        .unwrap();
    assert!(matches!(e, LiveError::Connect { .. }));
    assert!(
        e.to_string().starts_with(&format!(
            "http://127.0.0.1:{port}/x: cannot connect: 127.0.0.1:{port}:"
        )),
        "{e}"
    );
}

/// A one-shot server writing `response` (in pieces of `piece` bytes) to the first client, then
/// keeping the connection open until the client goes.
fn raw_server(response: Vec<u8>, piece: usize) -> (String, std::thread::JoinHandle<String>) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/video", l.local_addr().unwrap());
    let h = std::thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut req = vec![0u8; 4096];
        let n = s.read(&mut req).unwrap_or(0);
        for c in response.chunks(piece.max(1)) {
            if s.write_all(c).is_err() {
                break;
            }
            let _ = s.flush();
        }
        // Hold the connection until the client closes it (bounded by the read timeout).
        let _ = s.read(&mut [0u8; 16]);
        String::from_utf8_lossy(&req[..n]).into_owned()
    });
    (url, h)
}

fn chunked(body: &[u8], size: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for c in body.chunks(size) {
        out.extend_from_slice(format!("{:x}\r\n", c.len()).as_bytes());
        out.extend_from_slice(c);
        out.extend_from_slice(b"\r\n");
    }
    out
}

#[test]
fn camera_style_framings_over_a_real_socket() {
    // ESP32-CAM style: HTTP/1.1 chunked, boundary with a quoted, dashed parameter; and an
    // mjpg-streamer style HTTP/1.0 stream with LF only and no Content-Length.
    let a = jpeg("left04.jpg");
    let b = jpeg("right04.jpg");
    let mut body = Vec::new();
    for (j, ts) in [(&a, "17.250000"), (&b, "17.283333")] {
        body.extend_from_slice(
            format!(
                "\r\n--123456789000000000000987654321\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\nX-Timestamp: {ts}\r\n\r\n",
                j.len()
            )
            .as_bytes(),
        );
        body.extend_from_slice(j);
    }
    body.extend_from_slice(b"\r\n--123456789000000000000987654321\r\n");
    let mut resp = b"HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace;boundary=\"--123456789000000000000987654321\"\r\nTransfer-Encoding: chunked\r\nAccess-Control-Allow-Origin: *\r\n\r\n".to_vec();
    resp.extend_from_slice(&chunked(&body, 1000));
    let (url, h) = raw_server(resp, 777);
    let mut cam = open(&format!("{url}?action=stream")).unwrap();
    let f0 = cam.next_frame().unwrap().unwrap();
    let f1 = cam.next_frame().unwrap().unwrap();
    assert_eq!(&*f0.encoded.unwrap().jpeg, &a[..]);
    assert_eq!(f1.image, decode_jpeg(&b).unwrap());
    assert_eq!((f0.seq, f1.seq), (0, 1), "no X-Sequence: counted");
    assert_eq!(
        (f0.stamp, f1.stamp),
        (StampSource::Stream, StampSource::Stream)
    );
    let d = (f1.captured - f0.captured).as_secs_f64();
    assert!(d <= 0.033333 + 1e-6, "X-Timestamp spacing {d}");
    drop(cam);
    let req = h.join().unwrap();
    assert!(
        req.starts_with("GET /video?action=stream HTTP/1.1\r\n"),
        "{req}"
    );

    let mut resp =
        b"HTTP/1.0 200 OK\nServer: MJPG-Streamer/0.2\nContent-Type: multipart/x-mixed-replace;boundary=boundarydonotcross\n\n".to_vec();
    for j in [&b, &a] {
        resp.extend_from_slice(b"--boundarydonotcross\nContent-Type: image/jpeg\n\n");
        resp.extend_from_slice(j);
        resp.extend_from_slice(b"\n");
    }
    resp.extend_from_slice(b"--boundarydonotcross\n");
    let (url, h) = raw_server(resp, 1);
    // With credentials in the URL: sent as Basic authorisation (RFC 7617: base64 of "u:p").
    let mut cam = open(&url.replace("http://", "http://u:p@")).unwrap();
    let f0 = cam.next_frame().unwrap().unwrap();
    let f1 = cam.next_frame().unwrap().unwrap();
    assert_eq!(&*f0.encoded.unwrap().jpeg, &b[..]);
    assert_eq!(&*f1.encoded.unwrap().jpeg, &a[..]);
    assert_eq!(
        f1.stamp,
        StampSource::Arrival,
        "no X-Timestamp: arrival time"
    );
    drop(cam);
    let req = h.join().unwrap();
    assert!(req.contains("\r\nAuthorization: Basic dTpw\r\n"), "{req}");
}

#[test]
fn a_corrupt_jpeg_in_the_stream_is_skipped_and_the_next_one_used() {
    let a = jpeg("left06.jpg");
    let mut resp =
        b"HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=f\r\n\r\n".to_vec();
    for j in [&a[..500], &a[..]] {
        resp.extend_from_slice(
            format!(
                "--f\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n",
                j.len()
            )
            .as_bytes(),
        );
        resp.extend_from_slice(j);
        resp.extend_from_slice(b"\r\n");
    }
    resp.extend_from_slice(b"--f\r\n");
    let (url, h) = raw_server(resp, 4096);
    let mut cam = open(&url).unwrap();
    let f = cam.next_frame().unwrap().unwrap();
    assert_eq!((f.seq, f.image.dimensions()), (1, (640, 480)));
    assert_eq!(cam.stats().skipped, 1);
    let skipped = cam
        .take_events()
        .into_iter()
        .find(|e| matches!(e, SourceEvent::Skipped { .. }))
        .unwrap();
    assert!(
        skipped.to_string().starts_with(
            "frame 0 skipped: truncated JPEG (500 bytes, no end-of-image marker FF D9)"
        )
    );
    drop(cam);
    h.join().unwrap();
}

#[test]
fn a_slow_client_never_blocks_the_producer_or_other_clients() {
    // One client connects and never reads; 300 frames of a 640x480 JPEG are published; every
    // publish returns, and a reading client still receives the last one.
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let stream = server.stream("/s");
    let jpg = jpeg("left07.jpg");
    stream.publish_jpeg(jpg.clone(), Instant::now());
    let mut stuck = TcpStream::connect(server.local_addr()).unwrap();
    stuck.write_all(b"GET /s HTTP/1.0\r\n\r\n").unwrap();
    let mut cam = open(&format!("http://{}/s", server.local_addr())).unwrap();
    cam.next_frame().unwrap().unwrap();
    for _ in 0..300 {
        stream.publish_jpeg(jpg.clone(), Instant::now());
    }
    let mut seqs = Vec::new();
    for _ in 0..301 {
        let seq = cam.next_frame().unwrap().unwrap().seq;
        seqs.push(seq);
        if seq == 300 {
            break;
        }
    }
    // The reading client got the newest frame, and only ever newer frames (newest-first: a
    // frame skipped is never sent late).
    assert_eq!(seqs.last(), Some(&300));
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
    let st = stream.stats();
    assert_eq!(st.published, 301);
    assert_eq!(st.clients, 2, "the stuck client is still connected");
    drop(stuck);
}

#[test]
fn two_served_cameras_pair_by_their_stamps() {
    // The digital twin's layout: /left.mjpg and /right.mjpg on one server. Pairs match frame
    // n with n.
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let (l, r) = (server.stream("/left.mjpg"), server.stream("/right.mjpg"));
    let a = server.local_addr();
    let left = SourceUri::parse(&format!("http://{a}/left.mjpg")).unwrap();
    let right = SourceUri::parse(&format!("http://{a}/right.mjpg")).unwrap();
    let limg = encode_jpeg(
        &image::RgbImage::from_pixel(64, 48, image::Rgb([200, 10, 10])),
        90,
    )
    .unwrap();
    let rimg = encode_jpeg(
        &image::RgbImage::from_pixel(64, 48, image::Rgb([10, 10, 200])),
        90,
    )
    .unwrap();
    // Frames stamped with their real publish instants (a renderer's capture time), right
    // just after left; round k+1 is published once pair k is out, so each round pairs alone.
    l.publish_jpeg(limg.clone(), Instant::now());
    r.publish_jpeg(rimg.clone(), Instant::now());
    let mut rig = StereoStream::open(
        &left,
        Some(&right),
        PairingOptions {
            max_skew: Some(Duration::from_millis(30)),
            ..Default::default()
        },
    )
    .unwrap();
    let mut pairs = vec![rig.next_pair(Duration::from_secs(5)).unwrap().unwrap()];
    for _ in 1..6u64 {
        l.publish_jpeg(limg.clone(), Instant::now());
        r.publish_jpeg(rimg.clone(), Instant::now());
        pairs.push(rig.next_pair(Duration::from_secs(5)).unwrap().unwrap());
    }
    for (k, p) in pairs.iter().enumerate() {
        assert_eq!((p.left.seq, p.right.seq), (k as u64, k as u64));
        // Colours: the left stream's red, the right's blue (JPEG keeps them apart).
        assert!(
            p.left.image.get_pixel(5, 5).0[0] > 150 && p.right.image.get_pixel(5, 5).0[2] > 150
        );
    }
    let st = rig.stats();
    assert_eq!(st.pairing.pairs, 6);
    assert_eq!(st.right.unwrap().frames, 6);
    // An http source opens as a single camera too.
    assert!(open_camera(&left).is_ok());
}
