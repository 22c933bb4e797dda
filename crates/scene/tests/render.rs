//! Renderer geometry and determinism, against closed forms.

use image::RgbImage;
use nalgebra::{Rotation3, Vector3};
use sightline_scene::{
    Backdrop, Background, CameraPose, Lighting, RayMap, SceneSpec, Sensor, Side, Sphere,
    StereoRenderer,
};

const F: f64 = 500.0;
const CX: f64 = 319.5;
const CY: f64 = 239.5;

fn pinhole() -> RayMap {
    RayMap::from_fn(640, 480, |[u, v]| {
        Some(Vector3::new((u - CX) / F, (v - CY) / F, 1.0))
    })
    .unwrap()
}

/// A renderer whose image value is exactly the sphere's coverage × 255 (black backdrop,
/// white unshaded sphere).
fn coverage_renderer(baseline: f64) -> StereoRenderer {
    let mut r = StereoRenderer::new(
        pinhole(),
        pinhole(),
        Rotation3::identity(),
        Vector3::new(-baseline, 0.0, 0.0),
    );
    r.background = Background {
        distance_m: 50.0,
        backdrop: Backdrop::Uniform([0, 0, 0]),
    };
    r.lighting = Lighting {
        to_light: Vector3::z(),
        ambient: 1.0,
        diffuse: 0.0,
    };
    r
}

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

/// Closed form: the silhouette of a sphere (angular radius ρ, centre at angle β from the optical
/// axis, azimuth φ) on the plane z = 1 is an ellipse with centre at radial distance
/// (tan(β+ρ) + tan(β−ρ))/2, semi-axes a = (tan(β+ρ) − tan(β−ρ))/2 and
/// b = sin ρ / sqrt(cos²β − sin²ρ) (cone–plane intersection).
fn ellipse(c: Vector3<f64>, r: f64) -> ([f64; 2], f64) {
    let d = c.norm();
    let rho = (r / d).asin();
    let beta = (c.z / d).acos();
    let phi = c.y.atan2(c.x);
    let mid = 0.5 * ((beta + rho).tan() + (beta - rho).tan());
    let a = 0.5 * ((beta + rho).tan() - (beta - rho).tan());
    let b = rho.sin() / (beta.cos().powi(2) - rho.sin().powi(2)).sqrt();
    (
        [CX + F * mid * phi.cos(), CY + F * mid * phi.sin()],
        std::f64::consts::PI * a * b * F * F,
    )
}

#[test]
fn silhouette_centroid_and_area_match_the_cone_section() {
    // Expected: the closed-form cone–plane ellipse of `ellipse()` above.
    let mut r = coverage_renderer(0.08);
    let mut img = RgbImage::new(640, 480);
    for c in [
        Vector3::new(0.0, 0.0, 2.0),
        Vector3::new(0.4, -0.25, 2.0),
        Vector3::new(-0.9, 0.5, 1.5),
    ] {
        let s = Sphere {
            center: c,
            radius: 0.05,
            color: [255, 255, 255],
        };
        r.render(Side::Right, &CameraPose::identity(), Some(&s), 0, &mut img)
            .unwrap();
        let (m0, x, y) = moments(&img);
        let (e, area) = ellipse(c, 0.05);
        // coverage anti-aliasing + 8-bit quantisation: sub-0.02 px centroid, 0.5 % area
        assert!(
            (x - e[0]).abs() < 0.02 && (y - e[1]).abs() < 0.02,
            "{c}: ({x},{y}) vs {e:?}"
        );
        assert!((m0 / area - 1.0).abs() < 5e-3, "{c}: area {m0} vs {area}");
    }
}

#[test]
fn left_camera_sees_the_disparity_f_b_over_z() {
    // Pinhole rig, left camera at −B on the x axis of the right camera: a point at depth Z
    // appears shifted by d = f·B/Z to the right in the left image (x_left = x_right + d).
    let mut r = coverage_renderer(0.08);
    let (mut l, mut rr) = (RgbImage::new(640, 480), RgbImage::new(640, 480));
    let s = Sphere {
        center: Vector3::new(0.1, 0.0, 2.0),
        radius: 0.04,
        color: [255, 255, 255],
    };
    r.render_pair(&CameraPose::identity(), Some(&s), 0, &mut l, &mut rr)
        .unwrap();
    let (_, xl, yl) = moments(&l);
    let (_, xr, yr) = moments(&rr);
    let want = F * 0.08 / 2.0;
    assert!(((xl - xr) - want).abs() < 0.05, "{} vs {want}", xl - xr);
    assert!((yl - yr).abs() < 0.02);
}

#[test]
fn camera_pose_moves_the_image() {
    // Rotating the camera by +5° about its own y axis (towards +x) moves a target on the axis
    // to the left by f·tan 5°.
    let mut r = coverage_renderer(0.08);
    let mut img = RgbImage::new(640, 480);
    let s = Sphere {
        center: Vector3::new(0.0, 0.0, 3.0),
        radius: 0.05,
        color: [255, 255, 255],
    };
    let pose = CameraPose {
        center: Vector3::zeros(),
        base_from_camera: Rotation3::from_axis_angle(&Vector3::y_axis(), 5f64.to_radians()),
    };
    r.render(Side::Right, &pose, Some(&s), 0, &mut img).unwrap();
    let (_, x, y) = moments(&img);
    let c_cam = pose.base_from_camera.inverse() * s.center;
    let (e, _) = ellipse(c_cam, 0.05);
    assert!(e[0] < CX - F * 5f64.to_radians().tan() + 0.5);
    assert!((x - e[0]).abs() < 0.02 && (y - e[1]).abs() < 0.02);
}

#[test]
fn rendering_is_deterministic_per_seed_and_frame() {
    // Expected (the renderer's contract): bytes depend only on pose, target, frame and seed.
    let mut r = coverage_renderer(0.08);
    r.background = Background::default();
    r.lighting = Lighting::default();
    r.sensor = Sensor {
        noise_sigma: 3.0,
        blur_sigma_px: 0.7,
        seed: 42,
    };
    let s = Sphere {
        center: Vector3::new(0.0, 0.1, 2.0),
        radius: 0.05,
        color: [220, 60, 20],
    };
    let mut a = RgbImage::new(640, 480);
    let mut b = RgbImage::new(640, 480);
    r.render(Side::Left, &CameraPose::identity(), Some(&s), 7, &mut a)
        .unwrap();
    // render something else in between: must not change frame 7's result
    r.render(Side::Left, &CameraPose::identity(), None, 3, &mut b)
        .unwrap();
    r.render(Side::Left, &CameraPose::identity(), Some(&s), 7, &mut b)
        .unwrap();
    assert_eq!(a.as_raw(), b.as_raw());
    r.render(Side::Left, &CameraPose::identity(), Some(&s), 8, &mut b)
        .unwrap();
    assert_ne!(a.as_raw(), b.as_raw());
    r.sensor.seed = 43;
    r.render(Side::Left, &CameraPose::identity(), Some(&s), 7, &mut b)
        .unwrap();
    assert_ne!(a.as_raw(), b.as_raw());
}

#[test]
fn noise_has_the_requested_sigma() {
    // Sample standard deviation of (noisy − clean) over 307 200 pixels × 3 channels of a
    // mid-grey image: σ within 1 % (the 8-bit rounding adds 1/12 in variance).
    let mut r = coverage_renderer(0.08);
    r.background.backdrop = Backdrop::Uniform([128, 128, 128]);
    let mut clean = RgbImage::new(640, 480);
    r.render(Side::Right, &CameraPose::identity(), None, 0, &mut clean)
        .unwrap();
    r.sensor.noise_sigma = 4.0;
    let mut noisy = RgbImage::new(640, 480);
    r.render(Side::Right, &CameraPose::identity(), None, 0, &mut noisy)
        .unwrap();
    let n = clean.as_raw().len() as f64;
    let (mut s1, mut s2) = (0.0, 0.0);
    for (a, b) in clean.as_raw().iter().zip(noisy.as_raw()) {
        let d = *b as f64 - *a as f64;
        s1 += d;
        s2 += d * d;
    }
    let mean = s1 / n;
    let sd = (s2 / n - mean * mean - 1.0 / 12.0).sqrt();
    assert!(mean.abs() < 0.03, "mean {mean}");
    assert!((sd / 4.0 - 1.0).abs() < 0.01, "sd {sd}");
}

#[test]
fn blur_preserves_the_centroid_and_the_total_coverage() {
    // Expected: a normalised symmetric kernel preserves mass and first moments (away from the
    // borders), so m0 and the centroid are unchanged up to 8-bit rounding.
    let mut r = coverage_renderer(0.08);
    let s = Sphere {
        center: Vector3::new(0.2, 0.1, 2.0),
        radius: 0.05,
        color: [255, 255, 255],
    };
    let mut sharp = RgbImage::new(640, 480);
    r.render(
        Side::Right,
        &CameraPose::identity(),
        Some(&s),
        0,
        &mut sharp,
    )
    .unwrap();
    r.sensor.blur_sigma_px = 1.5;
    let mut blurred = RgbImage::new(640, 480);
    r.render(
        Side::Right,
        &CameraPose::identity(),
        Some(&s),
        0,
        &mut blurred,
    )
    .unwrap();
    let (m0, x0, y0) = moments(&sharp);
    let (m1, x1, y1) = moments(&blurred);
    assert!((m1 / m0 - 1.0).abs() < 5e-3);
    assert!((x1 - x0).abs() < 0.02 && (y1 - y0).abs() < 0.02);
}

#[test]
fn hidden_target_leaves_only_the_backdrop() {
    // Expected: target = None draws the (black) backdrop only.
    let mut r = coverage_renderer(0.08);
    let mut img = RgbImage::new(640, 480);
    r.render(Side::Right, &CameraPose::identity(), None, 0, &mut img)
        .unwrap();
    assert!(img.as_raw().iter().all(|&v| v == 0));
}

#[test]
fn wrong_buffer_size_is_an_error() {
    // Expected: a typed error naming both sizes, never a panic.
    let mut r = coverage_renderer(0.08);
    let mut img = RgbImage::new(320, 240);
    let e = r
        .render(Side::Right, &CameraPose::identity(), None, 0, &mut img)
        .unwrap_err();
    assert!(e.to_string().contains("320×240"), "{e}");
}

#[test]
fn lambert_shading_is_exact_at_the_sphere_centre_pixel() {
    // Ray through the centre hits the sphere at the point facing the camera: n = −z.
    // With the light towards −z (at the camera), shade = ambient + diffuse.
    let mut r = coverage_renderer(0.08);
    r.lighting = Lighting {
        to_light: -Vector3::z(),
        ambient: 0.2,
        diffuse: 0.5,
    };
    let s = Sphere {
        center: Vector3::new(0.0, 0.0, 2.0),
        radius: 0.2,
        color: [200, 100, 40],
    };
    let mut img = RgbImage::new(640, 480);
    r.render(Side::Right, &CameraPose::identity(), Some(&s), 0, &mut img)
        .unwrap();
    // pixel (320, 240) is 0.5 px from the axis: n·l = cos(tiny) ≈ 1
    let p = img.get_pixel(320, 240).0;
    assert_eq!(p, [140, 70, 28]);
}

#[test]
fn scene_file_errors_name_the_key() {
    // Expected (issue 6, bad input): the message names the file and the key or value.
    let e = SceneSpec::from_toml(
        "rig = \"r.yml\"\n[target]\nradius = 0.05\ncolor = [1,2,3]\npath = { fixed = [0,0,2] }\nshiny = true\n",
        std::path::Path::new("s.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("s.toml") && e.contains("shiny"), "{e}");
    let e = SceneSpec::from_toml(
        "rig = \"r.yml\"\n[target]\nradius = -1\ncolor = [1,2,3]\npath = { fixed = [0,0,2] }\n",
        std::path::Path::new("s.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("target.radius") && e.contains("-1"), "{e}");
}

#[test]
fn rendering_does_not_depend_on_the_thread_count() {
    // Rows are shaded, blurred and noised in parallel with per-row noise streams: one thread
    // and four threads give the same bytes.
    let mut r = coverage_renderer(0.08);
    r.background = Background::default();
    r.lighting = Lighting::default();
    r.sensor = Sensor {
        noise_sigma: 2.0,
        blur_sigma_px: 0.8,
        seed: 9,
    };
    let s = Sphere {
        center: Vector3::new(0.1, 0.1, 2.0),
        radius: 0.05,
        color: [220, 60, 20],
    };
    let mut render = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut img = RgbImage::new(640, 480);
        pool.install(|| {
            r.render(Side::Right, &CameraPose::identity(), Some(&s), 3, &mut img)
                .unwrap()
        });
        img
    };
    let a = render(1);
    let b = render(4);
    assert_eq!(a.as_raw(), b.as_raw());
}

#[test]
fn photo_backdrop_loads_a_real_image_and_a_missing_one_is_named() {
    // The backdrop photo is OpenCV's baboon sample (data/opencv-color-samples, lossless PNG);
    // rendering it is deterministic and the image's own colours appear (not the default checker).
    let data = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data"));
    let spec = SceneSpec::from_toml(
        "rig = \"r.yml\"\n[target]\nradius = 0.05\ncolor = [1,2,3]\npath = { fixed = [0,0,2] }\n\
         [background]\nkind = \"photo\"\nimage = \"opencv-color-samples/baboon_decoded.png\"\n\
         tile_deg = [40.0, 40.0]\n",
        std::path::Path::new("s.toml"),
    )
    .unwrap();
    let bg = spec.background(data).unwrap();
    let mut r = coverage_renderer(0.08);
    r.background = bg;
    let mut a = RgbImage::new(640, 480);
    let mut b = RgbImage::new(640, 480);
    r.render(Side::Right, &CameraPose::identity(), None, 0, &mut a)
        .unwrap();
    r.render(Side::Right, &CameraPose::identity(), None, 0, &mut b)
        .unwrap();
    assert_eq!(a.as_raw(), b.as_raw());
    let distinct: std::collections::HashSet<[u8; 3]> = a.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 1000, "{} colours", distinct.len());
    let missing = SceneSpec::from_toml(
        "rig = \"r.yml\"\n[target]\nradius = 0.05\ncolor = [1,2,3]\npath = { fixed = [0,0,2] }\n\
         [background]\nkind = \"photo\"\nimage = \"no_such_backdrop.png\"\n",
        std::path::Path::new("s.toml"),
    )
    .unwrap();
    let e = missing.background(data).unwrap_err().to_string();
    assert!(e.contains("no_such_backdrop.png"), "{e}");
}

#[test]
fn fuzz_scene_toml_empty_file_error_is_one_line() {
    // Finding of the `scene_toml` fuzz target (fuzz/regressions/scene_toml/empty_file): the
    // `toml` crate's report of an empty file is five lines (position, source excerpt, caret,
    // message). Expected: one line naming the file, the position and the missing key.
    let e = SceneSpec::from_toml("", std::path::Path::new("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\n'), "{e:?}");
    assert!(
        e.starts_with("s.toml: TOML parse error at line 1, column 1: missing field"),
        "{e:?}"
    );
}
