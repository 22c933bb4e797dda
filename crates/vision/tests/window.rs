//! Issue 11 ("Speed"): windowed detection equals the full-frame detection whenever the blob lies
//! inside the window.
//!
//! Expected values come from the segmenter itself on the whole frame (the reference, checked
//! against OpenCV in `opencv_color_samples.rs`): for a window `W` (clipped to the frame), the
//! windowed detection must list exactly the full-frame blobs whose bounding box lies inside `W`
//! (edges included), in the same order and with every statistic equal (`label` aside, an index
//! into the list); select among them with the policy; and fall back to exactly the full-frame
//! detection when there is none. This is checked for every window position around every blob of
//! real images (windows whose edges touch the blob, cut it by one pixel, or clear it), for
//! sliding windows over whole images, and on synthetic masks with blobs at window edges and
//! image borders, with and without morphology.

use sightline_vision::{
    Blob, ChannelOrder, ColorSpec, Morphology, Segmenter, SegmenterOptions, SelectPolicy, Window,
    image_io,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data");

fn load(rel: &str) -> (Vec<u8>, u32, u32) {
    let img = image_io::load_rgb(std::path::Path::new(&format!("{DATA}/{rel}"))).unwrap();
    let (w, h) = img.dimensions();
    (img.into_raw(), w, h)
}

/// A blob with its label cleared (labels index different lists).
fn unlabelled(b: &Blob) -> Blob {
    Blob { label: 0, ..*b }
}

struct Case {
    rgb: Vec<u8>,
    w: u32,
    h: u32,
    full: Vec<Blob>,
    full_selected: Option<Blob>,
    full_moments: sightline_vision::MaskMoments,
}

fn case(seg: &mut Segmenter, rgb: Vec<u8>, w: u32, h: u32, policy: &SelectPolicy) -> Case {
    let d = seg.detect_rgb(&rgb, w, h, policy).unwrap();
    Case {
        full: d.blobs.to_vec(),
        full_selected: d.selected,
        full_moments: d.moments,
        rgb,
        w,
        h,
    }
}

/// Checks one window against the full-frame reference; returns whether it fell back.
fn check(seg: &mut Segmenter, c: &Case, policy: &SelectPolicy, win: Window) -> bool {
    let min_area = seg.options().min_area;
    let d = seg
        .detect_window(&c.rgb, c.w, c.h, ChannelOrder::Rgb, policy, win)
        .unwrap();
    let clipped = win.clip(c.w, c.h);
    let inside: Vec<Blob> = c
        .full
        .iter()
        .filter(|b| clipped.is_some_and(|cw| cw.contains_bbox(b.bbox)))
        .map(unlabelled)
        .collect();
    if d.fell_back {
        assert!(
            inside.iter().all(|b| b.area < min_area.max(1)),
            "{win:?}: fell back with {} blobs inside",
            inside.len()
        );
        assert_eq!(d.searched, Window::full(c.w, c.h));
        assert_eq!(d.detection.blobs, &c.full[..], "{win:?}: fall-back blobs");
        assert_eq!(d.detection.selected, c.full_selected);
        assert_eq!(d.detection.moments, c.full_moments);
        return true;
    }
    assert_eq!(Some(d.searched), clipped);
    let got: Vec<Blob> = d.detection.blobs.iter().map(unlabelled).collect();
    assert_eq!(got, inside, "{win:?}: blobs inside the window");
    for (k, b) in d.detection.blobs.iter().enumerate() {
        assert_eq!(b.label as usize, k);
    }
    assert_eq!(
        d.detection.selected.map(|b| unlabelled(&b)),
        policy.select(&inside).map(|b| unlabelled(&b))
    );
    if let (Some(fs), Some(cw)) = (c.full_selected, clipped)
        && cw.contains_bbox(fs.bbox)
    {
        assert_eq!(
            d.detection.selected.map(|b| unlabelled(&b)),
            Some(unlabelled(&fs)),
            "{win:?}: the full-frame choice lies inside"
        );
    }
    false
}

/// Windows whose four edges are at every combination of `offsets` from `bbox` (negative: the
/// edge cuts into the box; 0: touching).
fn windows_around(bbox: [u32; 4], offsets: &[i64]) -> Vec<Window> {
    let [x, y, w, h] = bbox.map(i64::from);
    let mut out = Vec::new();
    for &l in offsets {
        for &t in offsets {
            for &r in offsets {
                for &b in offsets {
                    let (x0, y0) = ((x - l).max(0), (y - t).max(0));
                    let (x1, y1) = (x + w + r, y + h + b);
                    if x1 > x0 && y1 > y0 {
                        out.push(Window::new(
                            x0 as u32,
                            y0 as u32,
                            (x1 - x0) as u32,
                            (y1 - y0) as u32,
                        ));
                    }
                }
            }
        }
    }
    out
}

fn segmenter(ranges: &[&str], morphology: Morphology, min_area: u32) -> Segmenter {
    Segmenter::with_options(
        ColorSpec::parse(ranges, false).unwrap(),
        SegmenterOptions {
            morphology,
            min_area,
        },
    )
    .unwrap()
}

#[test]
fn windows_around_every_blob_of_real_images_equal_the_full_frame() {
    let red = ["0,100,100:10,255,255", "170,100,100:179,255,255"];
    let yellow = ["20,100,100:35,255,255"];
    let images: [(&str, &[&str]); 3] = [
        ("opencv-color-samples/smarties.png", &red),
        (
            "robocup-msl-yellow-ball/20240717_r6_cam0_20240717_153809.jpg",
            &yellow,
        ),
        (
            "robocup-msl-yellow-ball/20260503_r3_cam0_20260503_191935.jpg",
            &yellow,
        ),
    ];
    let morphs = [
        Morphology::default(),
        Morphology { open: 0, close: 2 },
        Morphology { open: 1, close: 1 },
    ];
    let policies = [SelectPolicy::Ball, SelectPolicy::Largest];
    let offsets = [0i64, 1, 3];
    let (mut total, mut fell) = (0usize, 0usize);
    for (file, ranges) in images {
        let (rgb, w, h) = load(file);
        for m in morphs {
            let mut seg = segmenter(ranges, m, 4);
            for policy in &policies {
                let c = case(&mut seg, rgb.clone(), w, h, policy);
                // The 6 largest blobs, and the selected one.
                let mut blobs = c.full.clone();
                blobs.sort_by_key(|b| std::cmp::Reverse(b.area));
                blobs.truncate(6);
                blobs.extend(c.full_selected);
                for b in &blobs {
                    // Every combination of edges touching or clearing the blob, and the
                    // windows cutting one pixel off one side.
                    let [x, y, bw, bh] = b.bbox;
                    let cut = [
                        Window::new(x + 1, y, bw.saturating_sub(1).max(1), bh),
                        Window::new(x, y + 1, bw, bh.saturating_sub(1).max(1)),
                        Window::new(x, y, bw.saturating_sub(1).max(1), bh),
                        Window::new(x, y, bw, bh.saturating_sub(1).max(1)),
                    ];
                    for win in windows_around(b.bbox, &offsets).into_iter().chain(cut) {
                        fell += check(&mut seg, &c, policy, win) as usize;
                        total += 1;
                    }
                }
            }
        }
    }
    // The offsets include windows cutting the blob (-1), so some searches fall back.
    assert!(
        total > 10_000 && fell > 0 && fell < total,
        "{fell} of {total}"
    );
}

#[test]
fn sliding_windows_over_a_whole_image_equal_the_full_frame() {
    // Every position on a 23-px grid of 48×40 and 120×90 windows over smarties.png (many cut
    // blobs at the window edges), with the closing that merges nearby specks.
    let (rgb, w, h) = load("opencv-color-samples/smarties.png");
    let mut seg = segmenter(
        &["0,100,100:10,255,255", "170,100,100:179,255,255"],
        Morphology { open: 0, close: 2 },
        0,
    );
    let policy = SelectPolicy::Ball;
    let c = case(&mut seg, rgb, w, h, &policy);
    let mut n = 0;
    for (ww, wh) in [(48u32, 40u32), (120, 90)] {
        for y in (0..h).step_by(23) {
            for x in (0..w).step_by(23) {
                check(&mut seg, &c, &policy, Window::new(x, y, ww, wh));
                n += 1;
            }
        }
    }
    assert!(n > 500, "{n}");
}

/// A synthetic frame: yellow where `on(x, y)`, else dark blue.
fn synth(w: u32, h: u32, on: impl Fn(i64, i64) -> bool) -> Vec<u8> {
    (0..w as i64 * h as i64)
        .flat_map(|i| {
            if on(i % w as i64, i / w as i64) {
                [250u8, 220, 20]
            } else {
                [10, 20, 90]
            }
        })
        .collect()
}

#[test]
fn synthetic_blobs_at_window_edges_and_image_borders() {
    // Blobs: a disc, a square touching the left image border, a one-pixel speck, a diagonal
    // chain (8-connected only through corners), two squares 3 px apart (merged by a closing of
    // radius 2), a ring with a hole and a bar touching the bottom-right corner of the image.
    let (w, h) = (96u32, 72u32);
    let rgb = synth(w, h, |x, y| {
        let disc = (x - 30).pow(2) + (y - 20).pow(2) <= 49;
        let left = x < 4 && (30..38).contains(&y);
        let speck = x == 60 && y == 8;
        let diag = (50..58).contains(&x) && y == 40 + (x - 50);
        let pair = (20..24).contains(&y) && ((70..74).contains(&x) || (77..81).contains(&x));
        let r2 = (x - 20).pow(2) + (y - 55).pow(2);
        let ring = (16..=36).contains(&r2);
        let corner = x >= 88 && y >= 66;
        disc || left || speck || diag || pair || ring || corner
    });
    let morphs = [
        Morphology::default(),
        Morphology { open: 0, close: 2 },
        Morphology { open: 1, close: 0 },
        Morphology { open: 1, close: 2 },
    ];
    let policies = [
        SelectPolicy::Largest,
        SelectPolicy::Ball,
        SelectPolicy::Nearest { x: 60.0, y: 30.0 },
    ];
    let mut n = 0;
    for m in morphs {
        let mut seg = segmenter(&["20,100,100:35,255,255"], m, 0);
        for policy in &policies {
            let c = case(&mut seg, rgb.clone(), w, h, policy);
            // (An opening removes the speck, the chain and the thin ring.)
            assert!(c.full.len() >= 4, "{m:?}: {} blobs", c.full.len());
            for b in c.full.clone() {
                for win in windows_around(b.bbox, &[-1, 0, 1, 4]) {
                    check(&mut seg, &c, policy, win);
                    n += 1;
                }
            }
            // Windows partly or wholly outside the frame.
            for win in [
                Window::new(90, 60, 50, 50),
                Window::new(0, 0, 1000, 1000),
                Window::new(500, 500, 10, 10),
                Window::new(0, 28, 5, 12),
            ] {
                check(&mut seg, &c, policy, win);
            }
        }
    }
    assert!(n > 5_000, "{n}");
}

#[test]
fn the_morphology_margin_is_needed() {
    // Falsifiability of the check above: two squares 3 px apart, the window ending between
    // them. With a closing of radius 2 the squares merge into one blob in the full frame, so
    // the left square alone is not a blob of the frame; a segmenter that thresholded only the
    // window would see it whole and report it. Ours must not, and must fall back.
    let (w, h) = (40u32, 20u32);
    let rgb = synth(w, h, |x, y| {
        (8..12).contains(&y) && ((5..10).contains(&x) || (13..18).contains(&x))
    });
    let mut seg = segmenter(
        &["20,100,100:35,255,255"],
        Morphology { open: 0, close: 2 },
        0,
    );
    let c = case(&mut seg, rgb, w, h, &SelectPolicy::Largest);
    assert_eq!(c.full.len(), 1, "closing merges the squares");
    let win = Window::new(3, 5, 9, 10); // x 3..12: the left square and one px of the gap
    assert!(check(&mut seg, &c, &SelectPolicy::Largest, win));
}
