//! # sightline-camera: camera models, calibration files, triangulation
//!
//! The geometric half of the vision front end: a pinhole camera with Brown–Conrady / rational
//! lens distortion that agrees with OpenCV's `projectPoints` and `undistortPoints`; OpenCV
//! `FileStorage` YAML/XML and ROS `camera_info` files, read and written; a calibrated stereo rig;
//! triangulation of a target seen in both images with a validity verdict; and Middlebury-style
//! rectified stereo (disparity → 3-D).
//!
//! ## Conventions (OpenCV's, everywhere)
//! - Camera frame: x right, y down, z forward along the optical axis. Lengths in metres.
//! - Pixels: `(0, 0)` is the **centre** of the top-left pixel; u right, v down.
//! - Distortion coefficients in OpenCV order `(k1, k2, p1, p2, k3, k4, k5, k6)`.
//! - Stereo: `X_right = R·X_left + T` (`stereoCalibrate`'s R, T).
//! - The paper's reference vector V_s is the target in the **right** camera frame
//!   ([`Frame::Right`], the default), and its direction `V_s/|V_s|`.
//!
//! ## Design decisions
//! - **Own model, OpenCV's arithmetic.** `distort_normalized` and `undistort_pixel` follow the
//!   operation order of OpenCV's `projectPoints` / `undistortPoints` source, so results agree to
//!   ~1e-13 px (tests against opencv-python-headless 5.1.0 fixtures). No OpenCV dependency.
//! - **Two undistortions.** [`CameraModel::undistort_pixel`] is OpenCV's (exactly 5 fixed-point
//!   iterations, its default; up to 0.46 px off in the corners of the demo rig's right camera);
//!   [`CameraModel::undistort_pixel_accurate`] adds Newton steps and is the exact inverse. Geometry
//!   ([`triangulate`], [`CameraModel::pixel_ray`]) uses the accurate one.
//! - **Files are data, not code.** [`FileStorage`] keeps every node in order, so a file can be
//!   read, amended and written back; YAML goes through `serde-saphyr` after removing OpenCV's
//!   non-standard `%YAML:1.0` line, XML through `roxmltree`; the writers are hand-written in
//!   OpenCV's layout and are checked by reading them back with `cv2.FileStorage`.
//! - **No panics on input.** Every reader returns [`CameraError`] naming the file, key, expected
//!   and found values; documents nested deeper than [`MAX_DEPTH`] and matrices of an unknown
//!   element type are refused; [`triangulate`] never fails but says why a result is not valid.
//! - **Plausible rigs only.** Files load only within documented ranges (focal length,
//!   principal point, distortion, rotation orthonormality, baseline: [`CameraModel::check`],
//!   [`StereoRig::check`]), so every real calibration loads and an absurd one (fx = 1e-200,
//!   |T| = 1e308, a zero baseline) is refused naming the field; every iterative solver is bounded
//!   by [`MAX_SOLVER_ITERATIONS`] whatever the input.
//!
//! ```
//! use sightline_camera::{triangulate, Frame, StereoRig, TriangulateOptions};
//! use nalgebra::Vector3;
//! # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/rig/opencv_samples_stereo.yml");
//! let rig = StereoRig::from_file(std::path::Path::new(path)).unwrap();
//! let target = Vector3::new(0.1, -0.05, 1.2); // left camera frame, metres
//! let (l, r) = rig.project(&target);
//! let t = triangulate(&rig, l.unwrap(), r.unwrap(), &TriangulateOptions::default());
//! assert!(t.valid);
//! assert!((t.point_left - target).norm() < 1e-9);
//! let dir = t.direction(Frame::Right).unwrap(); // unit V_s in the right camera frame
//! assert!((dir.norm() - 1.0).abs() < 1e-15);
//! ```

mod error;
mod middlebury;
mod model;
mod ros;
mod stereo;
mod storage;
mod triangulate;

pub use error::{CameraError, ParseFrameError};
pub use middlebury::{MiddleburyCalib, Pfm, parse_pfm, read_pfm};
pub use model::{
    CameraModel, Distortion, MAX_SOLVER_ITERATIONS, ProjectionJacobian, UndistortMethod,
};
pub use ros::RosCameraInfo;
pub use stereo::{StereoRig, rodrigues};
pub use storage::{FileStorage, MAX_DEPTH, MatNode, Node};
pub use triangulate::{
    Frame, InvalidReason, TriangulateOptions, Triangulation, TriangulationMethod, dlt,
    epipolar_distance, triangulate,
};

use std::path::Path;

impl CameraModel {
    /// Reads a single camera from an OpenCV FileStorage (`camera_matrix`,
    /// `distortion_coefficients`, optional `image_width`/`image_height`, as written by OpenCV's
    /// `calibration` sample and `calibrateCamera` tools) or from a ROS `camera_info` YAML
    /// (recognised by its `distortion_model` or `projection_matrix` key).
    pub fn from_file(path: &Path) -> Result<CameraModel, CameraError> {
        let fs = FileStorage::read(path)?;
        if fs.contains("distortion_model") || fs.contains("projection_matrix") {
            let info = RosCameraInfo::read(path)?;
            return info.camera_model().map_err(|e| relabel_file(e, &fs.source));
        }
        Self::from_storage(&fs)
    }

    /// Reads a single camera from parsed FileStorage (see [`from_file`](Self::from_file)).
    pub fn from_storage(fs: &FileStorage) -> Result<CameraModel, CameraError> {
        let (w, h) = stereo::image_size(fs)?;
        let k = fs.matrix_shaped("camera_matrix", 3, 3)?;
        let d = stereo::distortion_vector(fs, "distortion_coefficients")?;
        let k = nalgebra::Matrix3::from_fn(|r, c| k[(r, c)]);
        CameraModel::from_opencv(
            &k,
            &d,
            w,
            h,
            &fs.source,
            "camera_matrix",
            "distortion_coefficients",
        )
    }

    /// The OpenCV FileStorage of this camera: `image_width`, `image_height` (if known),
    /// `camera_matrix`, `distortion_coefficients` (5×1, or 8×1 for the rational model).
    pub fn to_storage(&self) -> FileStorage {
        let mut fs = FileStorage::new();
        if self.width > 0 && self.height > 0 {
            fs.set_int("image_width", self.width as i64);
            fs.set_int("image_height", self.height as i64);
        }
        let k = self.camera_matrix();
        fs.set_matrix(
            "camera_matrix",
            &nalgebra::DMatrix::from_fn(3, 3, |r, c| k[(r, c)]),
        );
        let d = self.distortion.to_opencv_vec();
        fs.set_matrix(
            "distortion_coefficients",
            &nalgebra::DMatrix::from_column_slice(d.len(), 1, &d),
        );
        fs
    }
}

fn relabel_file(e: CameraError, file: &str) -> CameraError {
    match e {
        CameraError::InvalidValue { key, message, .. } => CameraError::InvalidValue {
            file: file.into(),
            key,
            message,
        },
        CameraError::WrongShape {
            key,
            expected,
            rows,
            cols,
            ..
        } => CameraError::WrongShape {
            file: file.into(),
            key,
            expected,
            rows,
            cols,
        },
        other => other,
    }
}
