//! `dir:` and `sbs:` sources on the real images of `data/opencv-stereo-chessboard`.
//! Expected values: the files themselves (their bytes, and their pixels as decoded by the same
//! `image` decoder), and the replay schedule `start + n/fps` (closed form).

use std::path::{Path, PathBuf};
use std::time::Duration;

use sightline_live::{
    Camera, DirCamera, LiveError, PairingOptions, Region, SourceUri, StampSource, StereoStream,
    decode_jpeg, open_camera,
};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/opencv-stereo-chessboard")
}

fn dir_uri(path: &Path, query: &str) -> SourceUri {
    SourceUri::parse(&format!("dir:{}{query}", path.display())).unwrap()
}

/// A fresh empty folder under the target directory (no tempfile dependency).
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_folder_replays_every_image_in_name_order_on_its_schedule() {
    let SourceUri::Dir(spec) = dir_uri(&data(), "?fps=1000") else {
        unreachable!()
    };
    let mut cam = DirCamera::open(&spec).unwrap();
    let files = cam.files().to_vec();
    assert_eq!(files.len(), 26); // 13 pairs, left01..14 and right01..14 without 10
    let mut first = None;
    for (n, file) in files.iter().enumerate() {
        let f = cam.next_frame().unwrap().unwrap();
        let bytes = std::fs::read(file).unwrap();
        assert_eq!(f.seq, n as u64);
        assert_eq!(f.stamp, StampSource::Schedule);
        assert_eq!(f.image, decode_jpeg(&bytes).unwrap(), "{}", file.display());
        let enc = f.encoded.as_ref().unwrap();
        assert_eq!((&*enc.jpeg, enc.region), (&bytes[..], Region::Whole));
        let t0 = *first.get_or_insert(f.captured);
        // captured = start + n / fps, exactly (1 ms is exact in Duration).
        assert_eq!(f.captured - t0, Duration::from_millis(n as u64));
        assert!(f.received >= f.captured);
    }
    assert!(cam.next_frame().unwrap().is_none(), "played once");
    assert_eq!(cam.stats().frames, 26);
    assert_eq!(cam.nominal_period(), Some(Duration::from_millis(1)));
}

#[test]
fn a_looped_folder_wraps_and_keeps_counting() {
    let d = scratch("looped");
    for name in ["b.jpg", "a.jpg"] {
        std::fs::copy(data().join("left01.jpg"), d.join(name)).unwrap();
    }
    std::fs::write(d.join("notes.txt"), "not an image").unwrap();
    let mut cam = open_camera(&dir_uri(&d, "?fps=2000&loop=1")).unwrap();
    let seqs: Vec<u64> = (0..5)
        .map(|_| cam.next_frame().unwrap().unwrap().seq)
        .collect();
    assert_eq!(seqs, [0, 1, 2, 3, 4]);
}

#[test]
fn an_undecodable_file_is_skipped_and_reported() {
    let d = scratch("corrupt");
    std::fs::copy(data().join("left01.jpg"), d.join("0.jpg")).unwrap();
    let bytes = std::fs::read(data().join("left02.jpg")).unwrap();
    std::fs::write(d.join("1.jpg"), &bytes[..600]).unwrap(); // truncated JPEG
    std::fs::copy(data().join("left03.jpg"), d.join("2.jpg")).unwrap();
    let mut cam = open_camera(&dir_uri(&d, "?fps=2000")).unwrap();
    let a = cam.next_frame().unwrap().unwrap();
    let b = cam.next_frame().unwrap().unwrap();
    assert_eq!((a.seq, b.seq), (0, 2));
    assert_eq!(cam.stats().skipped, 1);
    let ev = cam.take_events();
    assert_eq!(ev.len(), 1);
    let text = ev[0].to_string();
    assert!(
        text.starts_with("frame 1 skipped: ") && text.contains("1.jpg"),
        "{text}"
    );
    // A folder where nothing decodes, in a loop, ends with an error instead of spinning.
    let d = scratch("nothing");
    std::fs::write(d.join("x.png"), b"garbage").unwrap();
    let mut cam = open_camera(&dir_uri(&d, "?loop=1&fps=1000")).unwrap();
    let e = cam.next_frame().unwrap_err().to_string();
    assert!(e.ends_with("none of the 1 images decodes"), "{e}");
}

#[test]
fn bad_folders_are_errors_naming_them() {
    let d = scratch("empty");
    let e = open_camera(&dir_uri(&d, "")).err().unwrap();
    assert!(matches!(e, LiveError::NoImages { .. }));
    assert!(e.to_string().contains("empty: no images"), "{e}");
    let e = open_camera(&dir_uri(&d.join("missing"), "")).err().unwrap();
    assert!(e.to_string().contains("missing: "), "{e}");
}

#[test]
fn side_by_side_frames_split_into_the_original_images() {
    // Build side-by-side PNGs (lossless) from the real left|right pairs, replay them as
    // `sbs:dir:`, and get the original decoded images back, same stamp and number.
    let d = scratch("sbs");
    let mut originals = Vec::new();
    for k in ["01", "02", "03"] {
        let l = decode_jpeg(&std::fs::read(data().join(format!("left{k}.jpg"))).unwrap()).unwrap();
        let r = decode_jpeg(&std::fs::read(data().join(format!("right{k}.jpg"))).unwrap()).unwrap();
        let mut sbs = image::RgbImage::new(l.width() * 2, l.height());
        image::imageops::replace(&mut sbs, &l, 0, 0);
        image::imageops::replace(&mut sbs, &r, i64::from(l.width()), 0);
        sbs.save(d.join(format!("{k}.png"))).unwrap();
        originals.push((l, r));
    }
    let uri = SourceUri::parse(&format!("sbs:dir:{}?fps=500", d.display())).unwrap();
    let mut s = StereoStream::open(&uri, None, PairingOptions::default()).unwrap();
    assert!(s.is_side_by_side());
    for (n, (l, r)) in originals.iter().enumerate() {
        let p = s.next_pair(Duration::from_secs(10)).unwrap().unwrap();
        assert_eq!((&p.left.image, &p.right.image), (l, r));
        assert_eq!((p.left.seq, p.right.seq), (n as u64, n as u64));
        assert_eq!(p.skew_s(), 0.0);
        assert!(p.left.encoded.is_none(), "PNG frames carry no JPEG");
    }
    let e = s.next_pair(Duration::from_secs(10)).unwrap_err();
    assert!(matches!(e, LiveError::Ended { .. }));
    let st = s.stats();
    assert_eq!(
        (st.pairing.pairs, st.pairing.used, st.left.frames),
        (3, 3, 3)
    );
    assert!(st.right.is_none());
}

#[test]
fn an_odd_width_side_by_side_frame_is_an_error() {
    let d = scratch("odd");
    image::RgbImage::new(5, 2).save(d.join("a.png")).unwrap();
    let uri = SourceUri::parse(&format!("sbs:dir:{}?fps=500", d.display())).unwrap();
    let mut s = StereoStream::open(&uri, None, PairingOptions::default()).unwrap();
    let e = s
        .next_pair(Duration::from_secs(10))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with(
            "side-by-side frame 0 is 5x2: the width must be even and > 0 to split at half width"
        ),
        "{e}"
    );
}

#[test]
fn two_folders_pair_frame_by_frame() {
    // Left and right folders of the sample (13 files each): one schedule, frame n with n.
    let (l, r) = (scratch("pair_l"), scratch("pair_r"));
    for k in ["01", "02", "03", "04"] {
        std::fs::copy(
            data().join(format!("left{k}.jpg")),
            l.join(format!("{k}.jpg")),
        )
        .unwrap();
        std::fs::copy(
            data().join(format!("right{k}.jpg")),
            r.join(format!("{k}.jpg")),
        )
        .unwrap();
    }
    let mut s = StereoStream::open(
        &dir_uri(&l, "?fps=400"),
        Some(&dir_uri(&r, "?fps=400")),
        PairingOptions::default(),
    )
    .unwrap();
    for n in 0..4u64 {
        let p = s.next_pair(Duration::from_secs(10)).unwrap().unwrap();
        assert_eq!((p.left.seq, p.right.seq, p.skew_s()), (n, n, 0.0));
        let k = format!("{:02}", n + 1);
        let want = std::fs::read(r.join(format!("{k}.jpg"))).unwrap();
        assert_eq!(&*p.right.encoded.unwrap().jpeg, &want[..]);
    }
    // Default skew: half the folders' 2.5 ms period.
    assert_eq!(s.max_skew(), Some(Duration::from_micros(1250)));
}

#[test]
fn stereo_inputs_are_checked() {
    let d = data();
    let single = dir_uri(&d, "");
    let sbs = SourceUri::parse(&format!("sbs:dir:{}", d.display())).unwrap();
    let e = |l: &SourceUri, r: Option<&SourceUri>| {
        StereoStream::open(l, r, PairingOptions::default())
            .err()
            .unwrap()
            .to_string()
    };
    assert!(e(&single, None).contains("is a single camera: give a right source too"));
    assert!(e(&sbs, Some(&single)).contains("already carries both images"));
    assert!(e(&single, Some(&sbs)).contains("use it as the left source alone"));
    #[cfg(not(feature = "v4l2"))]
    {
        let v = SourceUri::parse("v4l2:/dev/video0").unwrap();
        assert_eq!(
            open_camera(&v).err().unwrap().to_string(),
            "v4l2:/dev/video0: this build has no V4L2 support; rebuild with `--features v4l2` (needs libclang-dev)"
        );
    }
}

mod clock_mapper {
    use std::time::{Duration, Instant};

    use proptest::prelude::*;
    use sightline_live::ClockMapper;

    proptest! {
        /// Frames captured at c_k (camera clock = capture time + an arbitrary offset), arriving
        /// after latencies l_k: the mapped instant is c_k + min over j ≤ k of l_j (the lower
        /// envelope), i.e. exact up to the smallest latency seen so far. Closed form derived in
        /// the `ClockMapper` docs.
        #[test]
        fn clock_mapper_is_capture_plus_running_minimum_latency(
            gaps in prop::collection::vec(1u64..100_000, 1..50),
            lats in prop::collection::vec(0u64..50_000, 50),
            offset_s in -1.0e6f64..1.0e6,
        ) {
            let t0 = Instant::now();
            let mut m = ClockMapper::default();
            let (mut c, mut min_lat, mut arrival) = (0u64, u64::MAX, 0u64);
            for (k, g) in gaps.iter().enumerate() {
                c += g; // µs
                // One stream delivers in order: a frame cannot arrive before the previous one.
                arrival = arrival.max(c + lats[k]);
                let lat = arrival - c;
                min_lat = min_lat.min(lat);
                let stamp = offset_s + c as f64 * 1e-6;
                let mapped = m.map(stamp, t0 + Duration::from_micros(arrival)).unwrap();
                let want = t0 + Duration::from_micros(c + min_lat);
                let err = if mapped > want { mapped - want } else { want - mapped };
                // f64 stamps of magnitude 1e6 s carry ~0.1 µs of rounding.
                prop_assert!(err < Duration::from_micros(1), "k {} err {:?}", k, err);
            }
        }
    }

    #[test]
    fn a_clock_going_back_restarts_the_mapping() {
        // Expected: `None` once (the caller reports a ClockReset), then a fresh mapping.
        let t0 = Instant::now();
        let mut m = ClockMapper::default();
        assert!(m.map(50.0, t0).is_some());
        assert!(m.map(10.0, t0 + Duration::from_millis(1)).is_none());
        assert_eq!(
            m.map(10.0, t0 + Duration::from_millis(2)),
            Some(t0 + Duration::from_millis(2))
        );
        assert!(m.map(f64::NAN, t0).is_none());
    }
}
