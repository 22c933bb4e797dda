//! ROS `camera_info` calibration YAML (the format of `camera_calibration_parsers`, written by
//! the ROS `camera_calibration` tool and read by `camera_info_manager`).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4};

use crate::storage::fmt_real;
use crate::{CameraError, CameraModel, Distortion, FileStorage, Node};

/// A ROS `camera_info` calibration file.
///
/// Fields as in the file: `image_width`, `image_height`, `camera_name`, `camera_matrix` (K,
/// 3×3), `distortion_model` (`plumb_bob` = 5 coefficients `k1 k2 p1 p2 k3`, or
/// `rational_polynomial` = 8 coefficients `k1 k2 p1 p2 k3 k4 k5 k6`), `distortion_coefficients`,
/// `rectification_matrix` (R, 3×3), `projection_matrix` (P, 3×4).
///
/// ```
/// use sightline_camera::{CameraModel, RosCameraInfo};
/// let cam = CameraModel::pinhole(500.0, 501.0, 320.0, 240.0, 640, 480);
/// let info = RosCameraInfo::from_camera("left", &cam);
/// let text = info.to_yaml_string();
/// let back = RosCameraInfo::from_yaml_str(&text).unwrap();
/// assert_eq!(back.camera_model().unwrap(), cam);
/// assert_eq!(back.distortion_model, "plumb_bob");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RosCameraInfo {
    /// Image width (pixels).
    pub image_width: u32,
    /// Image height (pixels).
    pub image_height: u32,
    /// The camera's name.
    pub camera_name: String,
    /// K.
    pub camera_matrix: Matrix3<f64>,
    /// `plumb_bob` or `rational_polynomial` (others are kept but rejected by
    /// [`camera_model`](Self::camera_model)).
    pub distortion_model: String,
    /// D.
    pub distortion_coefficients: Vec<f64>,
    /// R (rectification; identity for a monocular camera).
    pub rectification_matrix: Matrix3<f64>,
    /// P (projection after rectification; `[K | 0]` for a monocular camera).
    pub projection_matrix: Matrix3x4<f64>,
}

impl RosCameraInfo {
    /// Reads a file.
    pub fn read(path: &Path) -> Result<Self, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|e| CameraError::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses YAML text.
    pub fn from_yaml_str(text: &str) -> Result<Self, CameraError> {
        Self::parse(text, "<string>")
    }

    fn parse(text: &str, name: &str) -> Result<Self, CameraError> {
        let mut fs = FileStorage::from_yaml_str(text).map_err(|e| match e {
            CameraError::Parse { message, .. } => CameraError::Parse {
                file: name.to_string(),
                format: "ROS camera_info YAML",
                message,
            },
            other => other,
        })?;
        fs.source = name.to_string();
        let size = |k: &str| -> Result<u32, CameraError> {
            let v = fs.int(k)?;
            u32::try_from(v).map_err(|_| {
                CameraError::invalid(name, k, format!("must be a non-negative integer, got {v}"))
            })
        };
        let mat = |k: &str, rows: usize, cols: usize| -> Result<Vec<f64>, CameraError> {
            let node = fs.get(k).ok_or_else(|| CameraError::MissingKey {
                file: name.into(),
                key: k.into(),
            })?;
            ros_matrix(name, k, node, Some((rows, cols)))
        };
        let k = mat("camera_matrix", 3, 3)?;
        let d = {
            let node =
                fs.get("distortion_coefficients")
                    .ok_or_else(|| CameraError::MissingKey {
                        file: name.into(),
                        key: "distortion_coefficients".into(),
                    })?;
            ros_matrix(name, "distortion_coefficients", node, None)?
        };
        let r = if fs.contains("rectification_matrix") {
            mat("rectification_matrix", 3, 3)?
        } else {
            Matrix3::<f64>::identity().as_slice().to_vec()
        };
        let km = Matrix3::from_row_slice(&k);
        let p = if fs.contains("projection_matrix") {
            Matrix3x4::from_row_slice(&mat("projection_matrix", 3, 4)?)
        } else {
            let mut p = Matrix3x4::zeros();
            p.fixed_view_mut::<3, 3>(0, 0).copy_from(&km);
            p
        };
        Ok(RosCameraInfo {
            image_width: size("image_width")?,
            image_height: size("image_height")?,
            camera_name: match fs.get("camera_name") {
                Some(Node::Str(s)) => s.clone(),
                Some(Node::Int(i)) => i.to_string(),
                None | Some(Node::Null) => String::new(),
                Some(other) => {
                    return Err(CameraError::WrongType {
                        file: name.into(),
                        key: "camera_name".into(),
                        expected: "a string".into(),
                        got: other.type_name(),
                    });
                }
            },
            camera_matrix: km,
            distortion_model: match fs.get("distortion_model") {
                Some(Node::Str(s)) => s.clone(),
                None => "plumb_bob".into(),
                Some(other) => {
                    return Err(CameraError::WrongType {
                        file: name.into(),
                        key: "distortion_model".into(),
                        expected: "a string".into(),
                        got: other.type_name(),
                    });
                }
            },
            distortion_coefficients: d,
            rectification_matrix: Matrix3::from_row_slice(&r),
            projection_matrix: p,
        })
    }

    /// A monocular camera_info for a model: R = I, P = [K | 0], `plumb_bob` or
    /// `rational_polynomial` depending on the distortion.
    pub fn from_camera(name: &str, cam: &CameraModel) -> Self {
        let k = cam.camera_matrix();
        let mut p = Matrix3x4::zeros();
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(&k);
        RosCameraInfo {
            image_width: cam.width,
            image_height: cam.height,
            camera_name: name.to_string(),
            camera_matrix: k,
            distortion_model: if cam.distortion.is_plumb_bob() {
                "plumb_bob"
            } else {
                "rational_polynomial"
            }
            .into(),
            distortion_coefficients: cam.distortion.to_opencv_vec(),
            rectification_matrix: Matrix3::identity(),
            projection_matrix: p,
        }
    }

    /// The camera model (K, D, size). Errors on an unknown distortion model or a coefficient
    /// count that does not fit it.
    pub fn camera_model(&self) -> Result<CameraModel, CameraError> {
        let file = "<camera_info>";
        let n = self.distortion_coefficients.len();
        let ok = match self.distortion_model.as_str() {
            "plumb_bob" => matches!(n, 0 | 4 | 5),
            "rational_polynomial" => matches!(n, 0 | 8),
            other => {
                return Err(CameraError::invalid(
                    file,
                    "distortion_model",
                    format!(
                        "unsupported distortion model {other:?} (expected plumb_bob or rational_polynomial)"
                    ),
                ));
            }
        };
        if !ok {
            return Err(CameraError::invalid(
                file,
                "distortion_coefficients",
                format!(
                    "{n} coefficients do not fit distortion_model {}",
                    self.distortion_model
                ),
            ));
        }
        let mut cam = CameraModel::from_opencv(
            &self.camera_matrix,
            &self.distortion_coefficients,
            self.image_width,
            self.image_height,
            file,
            "camera_matrix",
            "distortion_coefficients",
        )?;
        cam.distortion = Distortion::from_opencv_slice(
            &self.distortion_coefficients,
            file,
            "distortion_coefficients",
        )?;
        Ok(cam)
    }

    /// The YAML text in `camera_calibration_parsers`' layout.
    pub fn to_yaml_string(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "image_width: {}", self.image_width);
        let _ = writeln!(s, "image_height: {}", self.image_height);
        let _ = writeln!(
            s,
            "camera_name: {}",
            yaml_plain_or_quoted(&self.camera_name)
        );
        let row_major = |rows: usize, cols: usize, f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
            (0..rows)
                .flat_map(|r| (0..cols).map(move |c| (r, c)))
                .map(|(r, c)| f(r, c))
                .collect()
        };
        let block = |s: &mut String, key: &str, rows: usize, cols: usize, data: &[f64]| {
            let _ = writeln!(s, "{key}:");
            let _ = writeln!(s, "  rows: {rows}");
            let _ = writeln!(s, "  cols: {cols}");
            let vals: Vec<String> = data.iter().map(|v| fmt_real(*v)).collect();
            let _ = writeln!(s, "  data: [{}]", vals.join(", "));
        };
        block(
            &mut s,
            "camera_matrix",
            3,
            3,
            &row_major(3, 3, &|r, c| self.camera_matrix[(r, c)]),
        );
        let _ = writeln!(
            s,
            "distortion_model: {}",
            yaml_plain_or_quoted(&self.distortion_model)
        );
        block(
            &mut s,
            "distortion_coefficients",
            1,
            self.distortion_coefficients.len(),
            &self.distortion_coefficients,
        );
        block(
            &mut s,
            "rectification_matrix",
            3,
            3,
            &row_major(3, 3, &|r, c| self.rectification_matrix[(r, c)]),
        );
        block(
            &mut s,
            "projection_matrix",
            3,
            4,
            &row_major(3, 4, &|r, c| self.projection_matrix[(r, c)]),
        );
        s
    }

    /// Writes the file atomically ([`sightline_io::write_atomic`]).
    pub fn write(&self, path: &Path) -> Result<(), CameraError> {
        Ok(sightline_io::write_atomic(
            path,
            self.to_yaml_string().as_bytes(),
        )?)
    }
}

fn yaml_plain_or_quoted(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '/')
        && s.parse::<f64>().is_err()
    {
        s.to_string()
    } else {
        format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
    }
}

/// A ROS matrix block `{rows, cols, data}` (or an OpenCV matrix, or a bare sequence), checked
/// against the expected shape; returns row-major data.
fn ros_matrix(
    file: &str,
    key: &str,
    node: &Node,
    shape: Option<(usize, usize)>,
) -> Result<Vec<f64>, CameraError> {
    let (rows, cols, data): (usize, usize, Vec<f64>) = match node {
        Node::Matrix(m) => (m.rows, m.cols, m.data.clone()),
        Node::Map(_) => {
            let get_dim = |k: &str| -> Result<usize, CameraError> {
                let n = node.get(k).ok_or_else(|| CameraError::MissingKey {
                    file: file.into(),
                    key: format!("{key}.{k}"),
                })?;
                n.as_i64()
                    .and_then(|v| usize::try_from(v).ok())
                    .ok_or_else(|| CameraError::WrongType {
                        file: file.into(),
                        key: format!("{key}.{k}"),
                        expected: "a non-negative integer".into(),
                        got: n.type_name(),
                    })
            };
            let rows = get_dim("rows")?;
            let cols = get_dim("cols")?;
            let data = match node.get("data") {
                Some(Node::Seq(s)) => seq_numbers(file, &format!("{key}.data"), s)?,
                Some(Node::Null) => Vec::new(),
                Some(other) => {
                    return Err(CameraError::WrongType {
                        file: file.into(),
                        key: format!("{key}.data"),
                        expected: "a sequence of numbers".into(),
                        got: other.type_name(),
                    });
                }
                None => {
                    return Err(CameraError::MissingKey {
                        file: file.into(),
                        key: format!("{key}.data"),
                    });
                }
            };
            (rows, cols, data)
        }
        Node::Seq(s) => {
            let d = seq_numbers(file, key, s)?;
            (1, d.len(), d)
        }
        other => {
            return Err(CameraError::WrongType {
                file: file.into(),
                key: key.into(),
                expected: "a matrix {rows, cols, data}".into(),
                got: other.type_name(),
            });
        }
    };
    let want = rows.saturating_mul(cols);
    if data.len() != want {
        return Err(CameraError::invalid(
            file,
            key,
            format!(
                "data has {} values, expected rows*cols = {rows}*{cols} = {want}",
                data.len()
            ),
        ));
    }
    if let Some((er, ec)) = shape {
        if (rows, cols) != (er, ec) {
            return Err(CameraError::WrongShape {
                file: file.into(),
                key: key.into(),
                expected: format!("{er}x{ec}"),
                rows,
                cols,
            });
        }
    } else if rows > 1 && cols > 1 {
        return Err(CameraError::WrongShape {
            file: file.into(),
            key: key.into(),
            expected: "1xN".into(),
            rows,
            cols,
        });
    }
    if let Some(v) = data.iter().find(|v| !v.is_finite()) {
        return Err(CameraError::invalid(
            file,
            key,
            format!("non-finite entry {v}"),
        ));
    }
    Ok(data)
}

fn seq_numbers(file: &str, key: &str, s: &[Node]) -> Result<Vec<f64>, CameraError> {
    s.iter()
        .map(|n| {
            n.as_f64().ok_or_else(|| CameraError::WrongType {
                file: file.into(),
                key: key.into(),
                expected: "a number".into(),
                got: n.type_name(),
            })
        })
        .collect()
}
