//! Law: render → segment → triangulate returns the sphere's centre. Property-tested over
//! random positions in view of the real demo rig (OpenCV's sample calibration, with distortion).

use image::RgbImage;
use nalgebra::Vector3;
use proptest::prelude::*;
use sightline_camera::StereoRig;
use sightline_scene::{Backdrop, Background, CameraPose, Lighting, Sphere, StereoRenderer};
use sightline_track::Localizer;
use sightline_vision::{ColorSpec, SelectPolicy};

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/rig/opencv_samples_stereo.yml"
);

fn measure(c: Vector3<f64>, r: f64, flat: bool) -> (f64, f64) {
    let rig = StereoRig::from_file(std::path::Path::new(RIG)).unwrap();
    let mut ren = StereoRenderer::from_rig(&rig).unwrap();
    ren.background = Background {
        distance_m: 20.0,
        backdrop: Backdrop::Uniform([40, 50, 60]),
    };
    if flat {
        ren.lighting = Lighting {
            to_light: Vector3::z(),
            ambient: 1.0,
            diffuse: 0.0,
        };
    }
    let s = Sphere {
        center: c,
        radius: r,
        color: [230, 80, 30],
    };
    let (mut l, mut rr) = (RgbImage::new(640, 480), RgbImage::new(640, 480));
    ren.render_pair(&CameraPose::identity(), Some(&s), 0, &mut l, &mut rr)
        .unwrap();
    let spec = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
    let mut loc = Localizer::new(rig, spec, SelectPolicy::Ball, 4).unwrap();
    let m = loc.measure(&l, &rr);
    let d = m.direction_camera.expect("measured");
    let p = m.triangulation.unwrap().point_right;
    (
        d.angle(&c.normalize()).to_degrees(),
        (p.norm() / c.norm() - 1.0).abs(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    // Expected: the sphere's centre (the scene's truth), seen from the right camera. The range
    // error is bounded through the disparity error δ it implies, ΔZ/Z = Z·δ/(f·B) (f ≈ 535 px,
    // B = 83.2 mm for this rig):
    // - unshaded sphere (flat light): binary centroids are within a few hundredths of a pixel of
    //   the projected centre, with pixelisation noise independent in the two views, so
    //   δ ≤ 0.25 px (the most towards the corners, where distortion bends the silhouette) and
    //   the direction is within 0.02°;
    // - shaded (the default Lambert light): the dark limb falls below the V threshold first,
    //   moving each binary centroid towards the lit side by up to ~0.15 px, differently in the
    //   two views (a real effect of thresholding a shaded ball): δ ≤ 0.5 px, direction ≤ 0.05°.
    #[test]
    fn render_segment_triangulate_returns_the_centre(
        x in -0.45f64..0.45,
        y in -0.3f64..0.3,
        z in 1.2f64..2.5,
        r in 0.03f64..0.06,
    ) {
        let c = Vector3::new(x * z / 2.0, y * z / 2.0, z);
        let per_px = c.norm() / (535.0 * 0.0832); // ΔZ/Z per pixel of disparity error
        let (ang, range) = measure(c, r, true);
        prop_assert!(ang < 0.02, "flat: direction off by {}°", ang);
        prop_assert!(range < 0.25 * per_px, "flat: range off by {} ({} px)", range, range / per_px);
        let (ang, range) = measure(c, r, false);
        prop_assert!(ang < 0.05, "shaded: direction off by {}°", ang);
        prop_assert!(range < 0.5 * per_px, "shaded: range off by {} ({} px)", range, range / per_px);
    }
}

/// A detector that delegates and counts its calls: the seam for other detectors.
struct Counting(
    sightline_vision::BlobDetector,
    std::sync::Arc<std::sync::atomic::AtomicUsize>,
);

impl sightline_vision::Detector for Counting {
    fn detect(
        &mut self,
        image: &RgbImage,
    ) -> Result<Option<sightline_vision::Blob>, sightline_vision::VisionError> {
        self.1.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        self.0.detect(image)
    }
}

#[test]
fn any_detector_plugs_into_the_localizer() {
    // Expected: the custom detector is called once per image and gives the same measurement as
    // the default HSV localiser.
    let rig = StereoRig::from_file(std::path::Path::new(RIG)).unwrap();
    let mut ren = StereoRenderer::from_rig(&rig).unwrap();
    let s = Sphere {
        center: Vector3::new(0.1, -0.05, 2.0),
        radius: 0.05,
        color: [230, 80, 30],
    };
    let (mut l, mut r) = (RgbImage::new(640, 480), RgbImage::new(640, 480));
    ren.render_pair(&CameraPose::identity(), Some(&s), 0, &mut l, &mut r)
        .unwrap();
    let spec = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
    let calls = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let det = Counting(
        sightline_vision::BlobDetector::new(spec.clone(), SelectPolicy::Ball),
        calls.clone(),
    );
    let mut custom = Localizer::with_detector(rig, Box::new(det));
    let mut default = Localizer::new(rig, spec, SelectPolicy::Ball, 1).unwrap();
    let a = custom.measure(&l, &r);
    let b = default.measure(&l, &r);
    assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 2);
    assert_eq!(a.direction_camera, b.direction_camera);
    assert!(a.direction_camera.is_some());
}
