//! A calibrated stereo pair in OpenCV's `stereoCalibrate` convention.

use std::ops::RangeInclusive;
use std::path::Path;

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::{CameraError, CameraModel, FileStorage, Node};

/// Two cameras and the rigid transform between them.
///
/// Convention (OpenCV's `stereoCalibrate`): a point with coordinates `X_left` in the left camera
/// frame has coordinates `X_right = R·X_left + T` in the right camera frame. `T` is in **metres**
/// in this crate (OpenCV uses whatever unit the board's square size was given in; the files this
/// project writes use metres). For a usual side-by-side rig with the right camera to the right of
/// the left one, `T ≈ (−baseline, 0, 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoRig {
    /// The left camera (camera 1; `M1`, `D1`).
    pub left: CameraModel,
    /// The right camera (camera 2; `M2`, `D2`).
    pub right: CameraModel,
    /// `R`: rotation from the left to the right camera frame (orthonormal, det +1).
    pub rotation: Matrix3<f64>,
    /// `T`: translation, right frame, metres.
    pub translation: Vector3<f64>,
}

impl StereoRig {
    /// The accepted baselines `|T|` at load time: `[1e-6, 1e6]` in the file's length unit (metres
    /// in this crate; a file in millimetres, as OpenCV writes when the board was measured in mm,
    /// is inside too). Zero is refused: a rig needs two distinct camera centres.
    pub const BASELINE_RANGE: RangeInclusive<f64> = 1e-6..=1e6;

    /// The accepted departure of `R` from a rotation at load time: `|RᵀR − I|max ≤ 1e-3` and
    /// `det R > 0`. A rotation printed with 4 significant digits is off by about 1e-4, so every
    /// real file loads; `R` is used as written.
    pub const ROTATION_TOLERANCE: f64 = 1e-3;

    /// Checks the accepted ranges of a rig built in code (the files' readers check the same):
    /// both cameras ([`CameraModel::check`], labelled `M1 D1` / `M2 D2`), `R` a rotation within
    /// [`StereoRig::ROTATION_TOLERANCE`], `|T|` within [`StereoRig::BASELINE_RANGE`]. `file`
    /// labels errors.
    ///
    /// ```
    /// use nalgebra::{Matrix3, Vector3};
    /// use sightline_camera::{CameraModel, StereoRig};
    /// let cam = CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480);
    /// let mut rig = StereoRig { left: cam, right: cam, rotation: Matrix3::identity(),
    ///                           translation: Vector3::new(-0.1, 0.0, 0.0) };
    /// assert!(rig.check("rig").is_ok());
    /// rig.translation = Vector3::zeros();
    /// assert!(rig.check("rig").unwrap_err().to_string().contains("baseline |T| = 0.0"));
    /// ```
    pub fn check(&self, file: &str) -> Result<(), CameraError> {
        self.left.check(file, "M1", "D1")?;
        self.right.check(file, "M2", "D2")?;
        check_rotation(&self.rotation, file, "R")?;
        check_baseline(&self.translation, file, "T")
    }

    /// Reads an OpenCV FileStorage (`.yml`, `.yaml` or `.xml`) with `M1, D1, M2, D2, R, T`.
    ///
    /// Image size, when present, is taken from `image_width`/`image_height`, `width`/`height`, or
    /// `imageSize`/`image_size` (`[w, h]`); otherwise it is 0 (unknown). `R` must be 3×3 and a
    /// rotation (orthonormal to [`StereoRig::ROTATION_TOLERANCE`], det > 0); a 3×1 (or 1×3) `R` is accepted as a Rodrigues
    /// vector, as OpenCV does. `T` must be 3×1 or 1×3. Errors name the file and key.
    ///
    /// Physically absurd rigs are refused at load time, naming the field: the accepted ranges are
    /// those of [`StereoRig::check`] (focal length, principal point, distortion, rotation
    /// orthonormality, baseline; a zero baseline is refused).
    pub fn from_file(path: &Path) -> Result<StereoRig, CameraError> {
        let fs = FileStorage::read(path)?;
        Self::from_storage(&fs)
    }

    /// Reads the OpenCV sample layout with intrinsics and extrinsics in two files
    /// (`intrinsics.yml` with `M1 D1 M2 D2`, `extrinsics.yml` with `R T`).
    pub fn from_files(intrinsics: &Path, extrinsics: &Path) -> Result<StereoRig, CameraError> {
        let i = FileStorage::read(intrinsics)?;
        let e = FileStorage::read(extrinsics)?;
        let (left, right) = Self::cameras_from_storage(&i)?;
        let (rotation, translation) = Self::extrinsics_from_storage(&e)?;
        Ok(StereoRig {
            left,
            right,
            rotation,
            translation,
        })
    }

    /// Builds the rig from an already-parsed FileStorage (see [`from_file`](Self::from_file)).
    pub fn from_storage(fs: &FileStorage) -> Result<StereoRig, CameraError> {
        let (left, right) = Self::cameras_from_storage(fs)?;
        let (rotation, translation) = Self::extrinsics_from_storage(fs)?;
        Ok(StereoRig {
            left,
            right,
            rotation,
            translation,
        })
    }

    fn cameras_from_storage(fs: &FileStorage) -> Result<(CameraModel, CameraModel), CameraError> {
        let (w, h) = image_size(fs)?;
        let cam = |mk: &str, dk: &str| -> Result<CameraModel, CameraError> {
            let k = fs.matrix_shaped(mk, 3, 3)?;
            let d = distortion_vector(fs, dk)?;
            CameraModel::from_opencv(&to_matrix3(&k), &d, w, h, &fs.source, mk, dk)
        };
        Ok((cam("M1", "D1")?, cam("M2", "D2")?))
    }

    fn extrinsics_from_storage(
        fs: &FileStorage,
    ) -> Result<(Matrix3<f64>, Vector3<f64>), CameraError> {
        let r = fs.matrix("R")?;
        let rotation = match (r.nrows(), r.ncols()) {
            (3, 3) => to_matrix3(&r),
            (3, 1) | (1, 3) => {
                let v = Vector3::new(r[0], r[1], r[2]);
                let m = rodrigues(&v);
                if !m.iter().all(|e| e.is_finite()) {
                    return Err(CameraError::invalid(
                        &fs.source,
                        "R",
                        format!(
                            "the Rodrigues vector [{:?}, {:?}, {:?}] gives no finite rotation",
                            v.x, v.y, v.z
                        ),
                    ));
                }
                m
            }
            (rows, cols) => {
                return Err(CameraError::WrongShape {
                    file: fs.source.clone(),
                    key: "R".into(),
                    expected: "3x3 (or a 3x1 Rodrigues vector)".into(),
                    rows,
                    cols,
                });
            }
        };
        check_rotation(&rotation, &fs.source, "R")?;
        let t = fs.matrix("T")?;
        if t.len() != 3 || (t.nrows() != 1 && t.ncols() != 1) {
            return Err(CameraError::WrongShape {
                file: fs.source.clone(),
                key: "T".into(),
                expected: "3x1".into(),
                rows: t.nrows(),
                cols: t.ncols(),
            });
        }
        let translation = Vector3::new(t[0], t[1], t[2]);
        check_baseline(&translation, &fs.source, "T")?;
        Ok((rotation, translation))
    }

    /// A rig from a ROS stereo pair of `camera_info` files (as written by ROS's
    /// `camera_calibration` for a stereo camera or from `cv::stereoRectify`'s `R1 R2 P1 P2`).
    ///
    /// ROS/OpenCV rectification convention: `X_rect = R_i·X_i` maps camera i's frame to the common
    /// rectified frame shifted by `t_i = (P_i[0][3]/P_i[0][0], P_i[1][3]/P_i[1][1], 0)` (the right
    /// camera's `P[0][3] = −f'·baseline`). Hence `R = R₂ᵀR₁` and `T = R₂ᵀ(t₂ − t₁)` (metres).
    /// Errors: a rectification matrix that is not a rotation, `P[2][3] ≠ 0`, or a non-positive
    /// rectified focal length.
    pub fn from_ros_pair(
        left: &crate::RosCameraInfo,
        right: &crate::RosCameraInfo,
    ) -> Result<StereoRig, CameraError> {
        let side = |info: &crate::RosCameraInfo,
                    name: &str|
         -> Result<(CameraModel, Matrix3<f64>, Vector3<f64>), CameraError> {
            let file = format!("<{name} camera_info>");
            let cam = info.camera_model()?;
            let r = info.rectification_matrix;
            check_rotation(&r, &file, "rectification_matrix")?;
            let p = info.projection_matrix;
            if p[(2, 3)] != 0.0 || p[(0, 0)] <= 0.0 || p[(1, 1)] <= 0.0 {
                return Err(CameraError::invalid(
                    &file,
                    "projection_matrix",
                    format!(
                        "expected [f' 0 cx' Tx·f'; 0 f' cy' Ty·f'; 0 0 1 0], got P[0][0] = {}, P[1][1] = {}, P[2][3] = {}",
                        p[(0, 0)],
                        p[(1, 1)],
                        p[(2, 3)]
                    ),
                ));
            }
            Ok((
                cam,
                r,
                Vector3::new(p[(0, 3)] / p[(0, 0)], p[(1, 3)] / p[(1, 1)], 0.0),
            ))
        };
        let (lcam, r1, t1) = side(left, "left")?;
        let (rcam, r2, t2) = side(right, "right")?;
        let translation = r2.transpose() * (t2 - t1);
        check_baseline(&translation, "<right camera_info>", "projection_matrix")?;
        Ok(StereoRig {
            left: lcam,
            right: rcam,
            rotation: r2.transpose() * r1,
            translation,
        })
    }

    /// The distance between the two camera centres, `|T|` (metres).
    pub fn baseline(&self) -> f64 {
        self.translation.norm()
    }

    /// Maps a point from the left to the right camera frame: `R·p + T`.
    pub fn left_to_right(&self, p_left: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p_left + self.translation
    }

    /// Maps a point from the right to the left camera frame: `Rᵀ·(p − T)`.
    pub fn right_to_left(&self, p_right: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (p_right - self.translation)
    }

    /// Projects a point given in the **left** camera frame into both images.
    pub fn project(&self, p_left: &Vector3<f64>) -> (Option<[f64; 2]>, Option<[f64; 2]>) {
        (
            self.left.project(p_left),
            self.right.project(&self.left_to_right(p_left)),
        )
    }

    /// The essential matrix `E = [T]ₓ R` (so that `x_rᵀ E x_l = 0` for normalised coordinates).
    pub fn essential(&self) -> Matrix3<f64> {
        self.translation.cross_matrix() * self.rotation
    }

    /// The fundamental matrix `F = K₂⁻ᵀ E K₁⁻¹` for ideal (undistorted) pixels.
    pub fn fundamental(&self) -> Matrix3<f64> {
        let k1i = self
            .left
            .camera_matrix()
            .try_inverse()
            .unwrap_or_else(Matrix3::zeros);
        let k2i = self
            .right
            .camera_matrix()
            .try_inverse()
            .unwrap_or_else(Matrix3::zeros);
        k2i.transpose() * self.essential() * k1i
    }

    /// The OpenCV FileStorage of this rig: `image_width`, `image_height` (if known), `M1, D1, M2,
    /// D2, R, T, E, F` (`D` has 5 or 8 coefficients).
    pub fn to_storage(&self) -> FileStorage {
        let mut fs = FileStorage::new();
        if self.left.width > 0 && self.left.height > 0 {
            fs.set_int("image_width", self.left.width as i64);
            fs.set_int("image_height", self.left.height as i64);
        }
        let dm = |m: &Matrix3<f64>| DMatrix::from_fn(3, 3, |r, c| m[(r, c)]);
        let dv = |d: Vec<f64>| DMatrix::from_row_slice(1, d.len(), &d);
        fs.set_matrix("M1", &dm(&self.left.camera_matrix()));
        fs.set_matrix("D1", &dv(self.left.distortion.to_opencv_vec()));
        fs.set_matrix("M2", &dm(&self.right.camera_matrix()));
        fs.set_matrix("D2", &dv(self.right.distortion.to_opencv_vec()));
        fs.set_matrix("R", &dm(&self.rotation));
        fs.set_matrix(
            "T",
            &DMatrix::from_column_slice(3, 1, self.translation.as_slice()),
        );
        fs.set_matrix("E", &dm(&self.essential()));
        fs.set_matrix("F", &dm(&self.fundamental()));
        fs
    }

    /// Writes [`to_storage`](Self::to_storage) atomically; format by extension (`.yml`, `.yaml`,
    /// `.xml`).
    pub fn write(&self, path: &Path) -> Result<(), CameraError> {
        self.to_storage().write(path)
    }
}

/// Every value is finite, else an error naming the first that is not.
fn all_finite<'a>(
    mut values: impl Iterator<Item = &'a f64>,
    file: &str,
    key: &str,
) -> Result<(), CameraError> {
    match values.find(|v| !v.is_finite()) {
        Some(v) => Err(CameraError::invalid(
            file,
            key,
            format!("non-finite entry {v}"),
        )),
        None => Ok(()),
    }
}

/// `r` is finite and a rotation within [`StereoRig::ROTATION_TOLERANCE`].
fn check_rotation(r: &Matrix3<f64>, file: &str, key: &str) -> Result<(), CameraError> {
    all_finite(r.iter(), file, key)?;
    let ortho = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if !(ortho <= StereoRig::ROTATION_TOLERANCE && det > 0.0) {
        return Err(CameraError::invalid(
            file,
            key,
            format!(
                "not a rotation matrix (|RᵀR − I|max = {ortho:.3e}, accepted ≤ {:e}; det = {det:.6})",
                StereoRig::ROTATION_TOLERANCE
            ),
        ));
    }
    Ok(())
}

/// `t` is finite and `|t|` within [`StereoRig::BASELINE_RANGE`]; the message shows `t` as written.
fn check_baseline(t: &Vector3<f64>, file: &str, key: &str) -> Result<(), CameraError> {
    all_finite(t.iter(), file, key)?;
    // |t| without overflow for components up to f64::MAX.
    let m = t.amax();
    let b = if m > 0.0 { m * (t / m).norm() } else { 0.0 };
    let range = StereoRig::BASELINE_RANGE;
    if !range.contains(&b) {
        return Err(CameraError::invalid(
            file,
            key,
            format!(
                "baseline |T| = {b:?} (T = [{:?}, {:?}, {:?}]) is outside the accepted [{:e}, {:e}]: a stereo rig needs two distinct camera centres at a plausible distance",
                t.x,
                t.y,
                t.z,
                range.start(),
                range.end()
            ),
        ));
    }
    Ok(())
}

fn to_matrix3(m: &DMatrix<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| m[(r, c)])
}

/// Rotation matrix of a Rodrigues (axis·angle) vector, like `cv::Rodrigues`.
pub fn rodrigues(r: &Vector3<f64>) -> Matrix3<f64> {
    nalgebra::Rotation3::new(*r).into_inner()
}

/// The image size keys OpenCV's tools and this project write.
pub(crate) fn image_size(fs: &FileStorage) -> Result<(u32, u32), CameraError> {
    let to_u32 = |key: &str, v: i64| -> Result<u32, CameraError> {
        u32::try_from(v).ok().filter(|v| *v > 0).ok_or_else(|| {
            CameraError::invalid(
                &fs.source,
                key,
                format!("image size must be positive, got {v}"),
            )
        })
    };
    for (wk, hk) in [("image_width", "image_height"), ("width", "height")] {
        if fs.contains(wk) || fs.contains(hk) {
            return Ok((to_u32(wk, fs.int(wk)?)?, to_u32(hk, fs.int(hk)?)?));
        }
    }
    for key in ["imageSize", "image_size"] {
        if fs.contains(key) {
            let v = fs.vector(key)?;
            if v.len() != 2 {
                return Err(CameraError::invalid(
                    &fs.source,
                    key,
                    format!("expected [width, height], got {} values", v.len()),
                ));
            }
            return Ok((to_u32(key, v[0] as i64)?, to_u32(key, v[1] as i64)?));
        }
    }
    Ok((0, 0))
}

/// A distortion vector: a 1×N / N×1 matrix, an empty matrix, or absent key → error.
pub(crate) fn distortion_vector(fs: &FileStorage, key: &str) -> Result<Vec<f64>, CameraError> {
    match fs.get(key) {
        Some(Node::Matrix(m)) if m.rows == 0 || m.cols == 0 => Ok(Vec::new()),
        Some(Node::Matrix(_)) => {
            let m = fs.matrix(key)?;
            if m.nrows() != 1 && m.ncols() != 1 {
                return Err(CameraError::WrongShape {
                    file: fs.source.clone(),
                    key: key.to_string(),
                    expected: "1xN or Nx1 (N = 4, 5, 8, 12 or 14)".into(),
                    rows: m.nrows(),
                    cols: m.ncols(),
                });
            }
            Ok(m.iter().copied().collect())
        }
        _ => fs.vector(key),
    }
}
