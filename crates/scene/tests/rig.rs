//! The renderer through the real demo rig (OpenCV's sample stereo calibration, with distortion).

use image::RgbImage;
use nalgebra::Vector3;
use sightline_camera::StereoRig;
use sightline_scene::{Backdrop, Background, CameraPose, Lighting, Side, Sphere, StereoRenderer};

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/rig/opencv_samples_stereo.yml"
);

fn moments(img: &RgbImage) -> (f64, f64, f64) {
    let (mut m0, mut mx, mut my) = (0.0, 0.0, 0.0);
    for (x, y, p) in img.enumerate_pixels() {
        let w = p.0[0] as f64 / 255.0;
        m0 += w;
        mx += w * x as f64;
        my += w * y as f64;
    }
    (m0, mx / m0, my / m0)
}

#[test]
fn rendered_sphere_lands_where_the_camera_model_projects_its_centre() {
    // Expected pixel: sightline_camera's Brown–Conrady projection (OpenCV projectPoints
    // convention) of the sphere centre in each camera's frame; the left frame from the rig's
    // R, T. A small sphere's silhouette centroid equals the projected centre to within the
    // perspective/distortion skew of the silhouette (≪ 0.1 px at r = 3 cm, 2 m).
    let rig = StereoRig::from_file(std::path::Path::new(RIG)).unwrap();
    let mut r = StereoRenderer::from_rig(&rig).unwrap();
    r.background = Background {
        distance_m: 50.0,
        backdrop: Backdrop::Uniform([0, 0, 0]),
    };
    r.lighting = Lighting {
        to_light: Vector3::z(),
        ambient: 1.0,
        diffuse: 0.0,
    };
    let (mut li, mut ri) = (RgbImage::new(640, 480), RgbImage::new(640, 480));
    let mut worst: f64 = 0.0;
    for c in [
        Vector3::new(0.0, 0.0, 2.0),
        Vector3::new(0.5, 0.3, 2.0),
        Vector3::new(-0.6, -0.4, 2.2),
        Vector3::new(0.2, -0.1, 1.2),
    ] {
        let s = Sphere {
            center: c,
            radius: 0.03,
            color: [255, 255, 255],
        };
        r.render_pair(&CameraPose::identity(), Some(&s), 0, &mut li, &mut ri)
            .unwrap();
        let pr = rig.right.project(&c).unwrap();
        let pl = rig.left.project(&rig.right_to_left(&c)).unwrap();
        let (_, xr, yr) = moments(&ri);
        let (_, xl, yl) = moments(&li);
        for (got, want) in [([xr, yr], pr), ([xl, yl], pl)] {
            let d = ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt();
            worst = worst.max(d);
        }
    }
    assert!(worst < 0.1, "worst centroid offset {worst} px");
}

#[test]
fn ray_map_inverts_the_projection() {
    // Every valid ray of the map projects back onto its own pixel centre (≤ 2e-3 px; the ray is stored as
    // f32, ≈ 5e-5 px).
    let rig = StereoRig::from_file(std::path::Path::new(RIG)).unwrap();
    let r = StereoRenderer::from_rig(&rig).unwrap();
    for (side, cam) in [(Side::Left, &rig.left), (Side::Right, &rig.right)] {
        let map = r.ray_map(side);
        let mut n_valid = 0;
        for v in (0..480).step_by(7) {
            for u in (0..640).step_by(5) {
                if let Some(ray) = map.ray(u, v) {
                    n_valid += 1;
                    let p = cam.project(&ray).unwrap();
                    assert!(
                        (p[0] - u as f64).abs() < 2e-3 && (p[1] - v as f64).abs() < 2e-3,
                        "{side:?} ({u},{v}) -> {p:?}"
                    );
                }
            }
        }
        // the whole image is inside the distortion model's invertible region
        assert_eq!(n_valid, 69 * 128);
    }
}
