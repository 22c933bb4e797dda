//! Segmentation of real photos against OpenCV.
//!
//! Expected values: `fixtures/opencv_color_samples.txt`, written by `scripts/hsv_fixture.py`
//! with OpenCV 5.1.0 (opencv-python-headless): `cvtColor(BGR2HSV)`, `inRange` per box OR-ed,
//! `moments(mask, binaryImage=True)` and `connectedComponentsWithStats(mask, 8)` on the lossless
//! images of `data/opencv-color-samples`.

use sightline_vision::{ColorSpec, Segmenter, SelectPolicy};

const FIXTURE: &str = include_str!("fixtures/opencv_color_samples.txt");
const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-color-samples/"
);

#[test]
fn counts_moments_and_components_equal_opencv() {
    let mut cases = 0;
    let mut images = std::collections::HashSet::new();
    for line in FIXTURE.lines().filter(|l| l.starts_with("case ")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let img = image::open(format!("{DATA}{}", f[1])).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        let ranges: Vec<&str> = f[2].split('+').collect();
        let spec = ColorSpec::parse(&ranges, false).unwrap();
        let mut seg = Segmenter::new(spec);
        let num = |k: usize| f[k].parse::<f64>().unwrap();
        let ctx = format!("{} {}", f[1], f[2]);

        let m = seg.moments_rgb(img.as_raw(), w, h).unwrap();
        assert_eq!(m.count as f64, num(3), "{ctx}: count");
        assert_eq!(m.m10, num(4), "{ctx}: m10");
        assert_eq!(m.m01, num(5), "{ctx}: m01");
        let c = m.centroid().unwrap();
        assert!(
            (c[0] - num(6)).abs() < 1e-9 && (c[1] - num(7)).abs() < 1e-9,
            "{ctx}: centroid"
        );

        // OpenCV's own channel order gives the same mask.
        let bgr: Vec<u8> = img
            .as_raw()
            .chunks_exact(3)
            .flat_map(|p| [p[2], p[1], p[0]])
            .collect();
        assert_eq!(seg.moments_bgr(&bgr, w, h).unwrap(), m, "{ctx}: BGR");

        let d = seg
            .detect_rgb(img.as_raw(), w, h, &SelectPolicy::Largest)
            .unwrap();
        assert_eq!(d.moments, m, "{ctx}: detect moments = fused moments");
        assert_eq!(d.blobs.len() as f64, num(8), "{ctx}: number of components");
        let b = d.selected.unwrap();
        assert_eq!(b.area as f64, num(9), "{ctx}: largest area");
        assert!((b.centroid[0] - num(10)).abs() < 1e-9, "{ctx}: largest cx");
        assert!((b.centroid[1] - num(11)).abs() < 1e-9, "{ctx}: largest cy");
        let bb: Vec<u32> = f[12..16].iter().map(|x| x.parse().unwrap()).collect();
        assert_eq!(b.bbox.to_vec(), bb, "{ctx}: largest bbox");
        for (k, got) in [b.mu20, b.mu11, b.mu02].into_iter().enumerate() {
            let want = num(16 + k);
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{ctx}: mu {k}: {got} vs {want}"
            );
        }
        // The blob areas partition the mask.
        assert_eq!(d.blobs.iter().map(|b| b.area as u64).sum::<u64>(), m.count);
        cases += 1;
        images.insert(f[1].to_string());
    }
    assert!(cases >= 12 && images.len() == 3, "{cases} cases");
}

/// Morphology on real masks against OpenCV: `fixtures/opencv_morphology.txt` (OpenCV 5.1.0,
/// `scripts/hsv_fixture.py morph`): `morphologyEx(MORPH_OPEN)` then `MORPH_CLOSE` with
/// (2R+1)² squares of ones and OpenCV's default border, for every range above and four
/// (open, close) pairs: pixel count, m10, m01, number of components, largest area and an exact
/// digest of the mask (Σ index² over set pixels), so a single differing pixel fails.
#[test]
fn morphology_equals_opencv_morphology_ex() {
    use sightline_vision::{Morphology, SegmenterOptions};
    let fixture = include_str!("fixtures/opencv_morphology.txt");
    let mut cases = 0;
    let mut tables: std::collections::HashMap<String, Segmenter> = Default::default();
    for line in fixture.lines().filter(|l| l.starts_with("morph ")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let img = image::open(format!("{DATA}{}", f[1])).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        let ranges: Vec<&str> = f[2].split('+').collect();
        let (open, close): (u32, u32) = (f[3].parse().unwrap(), f[4].parse().unwrap());
        let options = SegmenterOptions {
            morphology: Morphology { open, close },
            min_area: 0,
        };
        // One table per range (clones share it); only the morphology changes.
        let base = tables
            .entry(f[2].to_string())
            .or_insert_with(|| Segmenter::new(ColorSpec::parse(&ranges, false).unwrap()));
        let mut seg = base.clone();
        seg.set_options(options);
        let ctx = format!("{} {} open {open} close {close}", f[1], f[2]);
        let d = seg
            .detect_rgb(img.as_raw(), w, h, &SelectPolicy::Largest)
            .unwrap();
        assert_eq!(
            d.moments.count,
            f[5].parse::<u64>().unwrap(),
            "{ctx}: count"
        );
        assert_eq!(d.moments.m10, f[6].parse::<f64>().unwrap(), "{ctx}: m10");
        assert_eq!(d.moments.m01, f[7].parse::<f64>().unwrap(), "{ctx}: m01");
        assert_eq!(
            d.blobs.len(),
            f[8].parse::<usize>().unwrap(),
            "{ctx}: components"
        );
        let largest = d.selected.map_or(0, |b| b.area);
        assert_eq!(largest, f[9].parse::<u32>().unwrap(), "{ctx}: largest area");
        let digest: u128 = seg
            .mask()
            .iter()
            .enumerate()
            .filter(|(_, v)| **v != 0)
            .map(|(i, _)| (i as u128) * (i as u128))
            .sum();
        assert_eq!(digest, f[10].parse::<u128>().unwrap(), "{ctx}: mask digest");
        cases += 1;
    }
    assert_eq!(cases, 52);
}
