//! The localiser's search window (issue 11, "Speed"): once locked, each camera's image is
//! segmented in a window around its last blob, and the detections equal the whole-frame ones
//! whenever the blob lies inside the window; a target outside the window is found by the
//! fall-back to the whole frame.

use image::RgbImage;
use nalgebra::Vector3;
use sightline_scene::{CameraPose, Sphere, StereoRenderer};
use sightline_track::{Acquired, FrameSource, Measurement, Search, SearchWindow, TrackScene};
use sightline_vision::Blob;

fn demo() -> (TrackScene, CameraPose) {
    let scene = TrackScene::demo().unwrap();
    let fwd = scene.chain.forward(&scene.resolved.theta0).unwrap();
    let pose = CameraPose {
        center: fwd.camera_center,
        base_from_camera: fwd.base_from_camera.to_rotation_matrix(),
    };
    (scene, pose)
}

/// A blob without its label (an index into the detection's blob list, which differs between a
/// window's list and the frame's).
fn unlabelled(b: Option<Blob>) -> Option<Blob> {
    b.map(|b| Blob { label: 0, ..b })
}

/// Exact equality of two measurements' blobs (every field: area, centroid, bbox, moments), the
/// triangulation and the direction.
fn assert_same(w: &Measurement, f: &Measurement, k: usize) {
    assert_eq!(
        unlabelled(w.left),
        unlabelled(f.left),
        "left blob, frame {k}"
    );
    assert_eq!(
        unlabelled(w.right),
        unlabelled(f.right),
        "right blob, frame {k}"
    );
    assert_eq!(w.triangulation, f.triangulation, "triangulation, frame {k}");
    assert_eq!(
        w.direction_camera, f.direction_camera,
        "direction, frame {k}"
    );
    assert_eq!(w.lost, f.lost, "lost, frame {k}");
}

// Expected: the whole-frame detection of the same images (the reference the window must match
// exactly, `sightline_vision::Window`'s guarantee), on the demo scene's rendered sequence (the
// ball on its trajectory, head still, 640×480 with shading, blur and noise).
#[test]
fn windowed_detections_equal_the_whole_frame_ones_on_a_rendered_sequence() {
    let (scene, pose) = demo();
    let mut full = scene.localizer().unwrap();
    let mut win = scene
        .localizer()
        .unwrap()
        .with_window(Some(SearchWindow::default()));
    let mut src = scene.source();
    let mut windowed = 0;
    for k in 0..40 {
        let (l, r) = match src.acquire(k, &pose).unwrap() {
            Acquired::Pair { left, right, .. } => (left.clone(), right.clone()),
            Acquired::Unreadable(m) => panic!("{m}"),
        };
        let f = full.measure(&l, &r);
        let w = win.measure(&l, &r);
        assert!(
            f.left.is_some() && f.right.is_some(),
            "frame {k}: ball in view"
        );
        assert_same(&w, &f, k);
        let searched = win.searched();
        if k == 0 {
            assert_eq!(searched, [Search::Full; 2], "no lock yet");
        }
        for (s, b) in searched.iter().zip([f.left, f.right]) {
            if let Search::Window(wnd) = s {
                assert!(wnd.contains_bbox(b.unwrap().bbox));
                windowed += 1;
            }
        }
        assert_eq!(
            full.searched(),
            [Search::Full; 2],
            "the window is off by default"
        );
    }
    // Every image after the first is searched in its window (the ball moves a few pixels per
    // frame, well inside the 16 px allowance).
    assert_eq!(windowed, 2 * 39);
}

fn render(scene: &TrackScene, pose: &CameraPose, ball: Vector3<f64>) -> (RgbImage, RgbImage) {
    let mut ren = StereoRenderer::from_rig(&scene.rig).unwrap();
    let sphere = Sphere {
        center: ball,
        radius: 0.04,
        color: [230, 80, 30],
    };
    let (mut l, mut r) = (RgbImage::new(640, 480), RgbImage::new(640, 480));
    ren.render_pair(pose, Some(&sphere), 0, &mut l, &mut r)
        .unwrap();
    (l, r)
}

// Expected: the ball jumps 0.5 m sideways (≈ 130 px) between two frames, far outside the window
// around its last blob: the window holds nothing, the whole frame is searched (`FellBack`) and
// the detection is the whole-frame one; the frame after is windowed again around the new blob.
// A frame without the ball loses the lock (the next one is searched whole).
#[test]
fn a_target_jumping_out_of_the_window_is_found_by_the_fall_back() {
    let (scene, pose) = demo();
    let ahead = pose.base_from_camera * Vector3::new(0.0, 0.0, 2.0) + pose.center;
    let side = pose.base_from_camera * Vector3::new(0.5, 0.0, 0.0);
    let mut full = scene.localizer().unwrap();
    let mut win = scene
        .localizer()
        .unwrap()
        .with_window(Some(SearchWindow::default()));
    let a = render(&scene, &pose, ahead);
    let b = render(&scene, &pose, ahead + side);
    let expect = ["full", "window", "fell back", "window"];
    for (i, (l, r)) in [&a, &a, &b, &b].into_iter().enumerate() {
        let f = full.measure(l, r);
        let w = win.measure(l, r);
        assert!(f.direction_camera.is_some(), "pair {i}: ball measured");
        assert_same(&w, &f, i);
        for s in win.searched() {
            let kind = match s {
                Search::Full => "full",
                Search::Window(_) => "window",
                Search::FellBack(_) => "fell back",
            };
            assert_eq!(kind, expect[i], "pair {i}: {s:?}");
        }
    }
    // No ball: lost (after a whole-frame fall-back), and the lock with it.
    let empty = RgbImage::from_pixel(640, 480, image::Rgb([40, 50, 60]));
    let w = win.measure(&empty, &empty);
    assert!(w.left.is_none() && w.right.is_none());
    assert!(matches!(win.searched()[0], Search::FellBack(_)));
    win.measure(&b.0, &b.1);
    assert_eq!(win.searched(), [Search::Full; 2]);
}
