//! Law: render → segment → triangulate returns the sphere's centre. Property-tested over
//! random positions in view of the real demo rig (OpenCV's sample calibration, with distortion).

use image::RgbImage;
use nalgebra::Vector3;
use proptest::prelude::*;
use sightline_camera::StereoRig;
use sightline_scene::{Backdrop, Background, CameraPose, Sphere, StereoRenderer};
use sightline_track::Localizer;
use sightline_vision::{ColorSpec, SelectPolicy};

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/rig/opencv_samples_stereo.yml"
);

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    // Expected: the sphere's centre (the scene's truth), seen from the right camera. Tolerances:
    // direction 0.05° (the silhouette centroid is within ~0.02 px of the projected centre),
    // depth 1 % (at Z ≤ 2.5 m a 0.05 px disparity error moves Z by Z²·0.05/(f·B) ≈ 0.7 %).
    #[test]
    fn render_segment_triangulate_returns_the_centre(
        x in -0.45f64..0.45,
        y in -0.3f64..0.3,
        z in 1.2f64..2.5,
        r in 0.03f64..0.06,
    ) {
        let rig = StereoRig::from_file(std::path::Path::new(RIG)).unwrap();
        let mut ren = StereoRenderer::from_rig(&rig).unwrap();
        ren.background = Background { distance_m: 20.0, backdrop: Backdrop::Uniform([40, 50, 60]) };
        let c = Vector3::new(x * z / 2.0, y * z / 2.0, z);
        let s = Sphere { center: c, radius: r, color: [230, 80, 30] };
        let (mut l, mut rr) = (RgbImage::new(640, 480), RgbImage::new(640, 480));
        ren.render_pair(&CameraPose::identity(), Some(&s), 0, &mut l, &mut rr).unwrap();
        let spec = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
        let mut loc = Localizer::new(rig, spec, SelectPolicy::Ball, 4).unwrap();
        let m = loc.measure(&l, &rr);
        let d = m.direction_camera.expect("measured");
        let ang = d.angle(&c.normalize()).to_degrees();
        prop_assert!(ang < 0.05, "direction off by {}°", ang);
        let p = m.triangulation.unwrap().point_right;
        prop_assert!((p.norm() / c.norm() - 1.0).abs() < 0.01, "range {} vs {}", p.norm(), c.norm());
    }
}
