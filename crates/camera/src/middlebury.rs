//! Rectified stereo with a Middlebury-style calibration (`calib.txt`) and PFM disparity maps
//! (Middlebury 2014 stereo data sets, Scharstein et al., GCPR 2014).
//!
//! Conventions of the data set: `x_right = x_left − d`, depth `Z = baseline·f / (d + doffs)`,
//! `X = (x − cx0)·Z / f`, `Y = (y − cy)·Z / f` in the left (cam0) frame, in the units of
//! `baseline` (millimetres in Middlebury's files); unknown disparities are `+inf`.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::{CameraError, CameraModel, StereoRig};

/// The contents of a Middlebury `calib.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct MiddleburyCalib {
    /// `cam0`: the left camera matrix `[f 0 cx0; 0 f cy; 0 0 1]`.
    pub cam0: Matrix3<f64>,
    /// `cam1`: the right camera matrix `[f 0 cx1; 0 f cy; 0 0 1]`.
    pub cam1: Matrix3<f64>,
    /// `doffs = cx1 − cx0` (pixels).
    pub doffs: f64,
    /// Camera baseline (millimetres in the data set).
    pub baseline: f64,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// A conservative bound on the number of disparity levels, if given.
    pub ndisp: Option<u32>,
    /// Whether the GT disparities only have integer precision, if given.
    pub isint: Option<bool>,
    /// Tight bounds on minimum and maximum disparity, if given.
    pub vmin: Option<f64>,
    /// See `vmin`.
    pub vmax: Option<f64>,
    /// Average absolute y-disparity (perfect / imperfect rectification), if given.
    pub dyavg: Option<f64>,
    /// Maximum absolute y-disparity, if given.
    pub dymax: Option<f64>,
}

impl MiddleburyCalib {
    /// Reads `calib.txt`.
    pub fn read(path: &Path) -> Result<Self, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|e| CameraError::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the `key=value` lines; matrices are written `[a b c; d e f; g h i]`.
    /// `file` labels errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, CameraError> {
        let mut kv: Vec<(String, String, usize)> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let Some((k, v)) = line.split_once('=') else {
                return Err(CameraError::Parse {
                    file: file.into(),
                    format: "Middlebury calib.txt",
                    message: format!("line {}: expected key=value, got {line:?}", i + 1),
                });
            };
            kv.push((k.trim().to_string(), v.trim().to_string(), i + 1));
        }
        let get = |k: &str| {
            kv.iter()
                .find(|(key, _, _)| key == k)
                .map(|(_, v, l)| (v.as_str(), *l))
        };
        let need = |k: &str| {
            get(k).ok_or_else(|| CameraError::MissingKey {
                file: file.into(),
                key: k.into(),
            })
        };
        let num = |k: &str, v: &str, l: usize| -> Result<f64, CameraError> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    CameraError::invalid(file, k, format!("line {l}: not a number: {v:?}"))
                })
        };
        let mat = |k: &str| -> Result<Matrix3<f64>, CameraError> {
            let (v, l) = need(k)?;
            let inner = v
                .trim()
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .ok_or_else(|| {
                    CameraError::invalid(
                        file,
                        k,
                        format!("line {l}: expected [a b c; d e f; g h i], got {v:?}"),
                    )
                })?;
            let rows: Vec<&str> = inner.split(';').collect();
            let vals: Vec<Vec<&str>> = rows
                .iter()
                .map(|r| r.split_whitespace().collect())
                .collect();
            if vals.len() != 3 || vals.iter().any(|r| r.len() != 3) {
                return Err(CameraError::WrongShape {
                    file: file.into(),
                    key: k.into(),
                    expected: "3x3".into(),
                    rows: vals.len(),
                    cols: vals.first().map_or(0, |r| r.len()),
                });
            }
            let mut m = Matrix3::zeros();
            for (r, row) in vals.iter().enumerate() {
                for (c, t) in row.iter().enumerate() {
                    m[(r, c)] = num(k, t, l)?;
                }
            }
            Ok(m)
        };
        let scalar = |k: &str| -> Result<f64, CameraError> {
            let (v, l) = need(k)?;
            num(k, v, l)
        };
        let opt = |k: &str| -> Result<Option<f64>, CameraError> {
            match get(k) {
                Some((v, l)) => num(k, v, l).map(Some),
                None => Ok(None),
            }
        };
        let uint = |k: &str, v: f64| -> Result<u32, CameraError> {
            if v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64 {
                Ok(v as u32)
            } else {
                Err(CameraError::invalid(
                    file,
                    k,
                    format!("expected a non-negative integer, got {v}"),
                ))
            }
        };
        let cam0 = mat("cam0")?;
        let cam1 = mat("cam1")?;
        for (k, m) in [("cam0", &cam0), ("cam1", &cam1)] {
            if m[(0, 0)] <= 0.0 || m[(2, 2)] != 1.0 {
                return Err(CameraError::invalid(
                    file,
                    k,
                    format!(
                        "not a camera matrix (f = {}, K33 = {})",
                        m[(0, 0)],
                        m[(2, 2)]
                    ),
                ));
            }
            CameraModel::pinhole(m[(0, 0)], m[(1, 1)], m[(0, 2)], m[(1, 2)], 0, 0)
                .check(file, k, k)?;
        }
        let baseline = scalar("baseline")?;
        // Millimetres in the file, metres in the rig (see `stereo_rig`).
        let range = StereoRig::BASELINE_RANGE;
        if !range.contains(&(baseline / 1000.0)) {
            return Err(CameraError::invalid(
                file,
                "baseline",
                format!(
                    "{baseline:?} mm is outside the accepted [{:e}, {:e}] mm",
                    range.start() * 1000.0,
                    range.end() * 1000.0
                ),
            ));
        }
        Ok(MiddleburyCalib {
            cam0,
            cam1,
            doffs: scalar("doffs")?,
            baseline,
            width: uint("width", scalar("width")?)?,
            height: uint("height", scalar("height")?)?,
            ndisp: opt("ndisp")?.map(|v| uint("ndisp", v)).transpose()?,
            isint: opt("isint")?.map(|v| v != 0.0),
            vmin: opt("vmin")?,
            vmax: opt("vmax")?,
            dyavg: opt("dyavg")?,
            dymax: opt("dymax")?,
        })
    }

    /// The focal length `f` (pixels), `cam0[0][0]`.
    pub fn focal(&self) -> f64 {
        self.cam0[(0, 0)]
    }

    /// Depth of a disparity, `Z = baseline·f / (d + doffs)`, in the units of `baseline`.
    /// `None` for non-finite `d` (unknown) or `d + doffs ≤ 0`.
    pub fn depth(&self, d: f64) -> Option<f64> {
        let den = d + self.doffs;
        (d.is_finite() && den > 0.0).then(|| self.baseline * self.focal() / den)
    }

    /// The 3-D point (left/cam0 frame, units of `baseline`) of pixel `(x, y)` with disparity `d`:
    /// `X = (x − cx0)·Z/f`, `Y = (y − cy)·Z/f`.
    ///
    /// ```
    /// use sightline_camera::MiddleburyCalib;
    /// let c = MiddleburyCalib::parse("cam0=[994.978 0 311.193; 0 994.978 254.877; 0 0 1]\n\
    ///     cam1=[994.978 0 342.279; 0 994.978 254.877; 0 0 1]\ndoffs=31.086\nbaseline=193.001\n\
    ///     width=741\nheight=500\n", "calib.txt").unwrap();
    /// let p = c.point(311.193, 254.877, 60.0).unwrap();
    /// assert!((p.z - 193.001 * 994.978 / (60.0 + 31.086)).abs() < 1e-9);
    /// assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12);
    /// ```
    pub fn point(&self, x: f64, y: f64, d: f64) -> Option<Vector3<f64>> {
        let z = self.depth(d)?;
        let f = self.focal();
        Some(Vector3::new(
            (x - self.cam0[(0, 2)]) * z / f,
            (y - self.cam0[(1, 2)]) * z / self.cam0[(1, 1)],
            z,
        ))
    }

    /// The equivalent [`StereoRig`] in **metres** (`baseline` is taken as millimetres): two
    /// distortion-free cameras, `R = I`, `T = (−baseline/1000, 0, 0)` (the right camera sits at
    /// +baseline on the left camera's x axis).
    pub fn stereo_rig(&self) -> StereoRig {
        let cam = |k: &Matrix3<f64>| {
            CameraModel::pinhole(
                k[(0, 0)],
                k[(1, 1)],
                k[(0, 2)],
                k[(1, 2)],
                self.width,
                self.height,
            )
        };
        StereoRig {
            left: cam(&self.cam0),
            right: cam(&self.cam1),
            rotation: Matrix3::identity(),
            translation: Vector3::new(-self.baseline / 1000.0, 0.0, 0.0),
        }
    }

    /// Converts a whole disparity map (row-major, `width × height`) to points; unknown
    /// disparities give `None`.
    pub fn points(&self, disparity: &Pfm) -> Vec<Option<Vector3<f64>>> {
        let w = disparity.width as usize;
        disparity
            .data
            .iter()
            .enumerate()
            .map(|(i, d)| self.point((i % w) as f64, (i / w) as f64, *d as f64))
            .collect()
    }
}

/// A single-channel PFM image (Portable Float Map, `Pf`), rows stored **top to bottom** here (the
/// file stores them bottom to top).
#[derive(Debug, Clone, PartialEq)]
pub struct Pfm {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` values, row-major, row 0 = top of the image.
    pub data: Vec<f32>,
}

impl Pfm {
    /// The value at pixel `(x, y)` (y down), `None` outside.
    pub fn get(&self, x: u32, y: u32) -> Option<f32> {
        (x < self.width && y < self.height)
            .then(|| self.data[(y as usize) * self.width as usize + x as usize])
    }
}

/// Reads a greyscale PFM file (`Pf` header, width height, scale; negative scale = little
/// endian). Colour PFMs (`PF`) are rejected.
pub fn read_pfm(path: &Path) -> Result<Pfm, CameraError> {
    let bytes = std::fs::read(path).map_err(|e| CameraError::io(path, e))?;
    parse_pfm(&bytes, &path.display().to_string())
}

/// Parses PFM bytes (see [`read_pfm`]); `file` labels errors.
pub fn parse_pfm(bytes: &[u8], file: &str) -> Result<Pfm, CameraError> {
    let perr = |m: String| CameraError::Parse {
        file: file.into(),
        format: "PFM",
        message: m,
    };
    // Three whitespace-separated header tokens after the magic, then exactly one whitespace byte.
    let mut pos = 0usize;
    let token = |pos: &mut usize| -> Option<String> {
        while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        (start < *pos).then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let magic = token(&mut pos).ok_or_else(|| perr("empty file".into()))?;
    match magic.as_str() {
        "Pf" => {}
        "PF" => {
            return Err(perr(
                "colour PFM (PF) is not supported, expected greyscale Pf".into(),
            ));
        }
        other => return Err(perr(format!("bad magic {other:?}, expected Pf"))),
    }
    let w: u32 = token(&mut pos)
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| perr("bad width".into()))?;
    let h: u32 = token(&mut pos)
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| perr("bad height".into()))?;
    let scale: f64 = token(&mut pos)
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| perr("bad scale".into()))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(perr(format!("bad scale {scale}")));
    }
    pos += 1; // the single whitespace byte after the scale
    let n = (w as usize) * (h as usize);
    let need = n * 4;
    if bytes.len() < pos + need {
        return Err(perr(format!(
            "truncated: {w}x{h} needs {need} data bytes, file has {}",
            bytes.len().saturating_sub(pos)
        )));
    }
    let little = scale < 0.0;
    let mut data = vec![0f32; n];
    for row in 0..h as usize {
        let src_row = h as usize - 1 - row; // bottom-to-top in the file
        for x in 0..w as usize {
            let o = pos + (src_row * w as usize + x) * 4;
            let b = [bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]];
            data[row * w as usize + x] = if little {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
        }
    }
    Ok(Pfm {
        width: w,
        height: h,
        data,
    })
}
