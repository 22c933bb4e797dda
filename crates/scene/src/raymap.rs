//! Per-pixel viewing rays of one camera, precomputed once.

use nalgebra::Vector3;

use crate::error::{Result, SceneError};

/// The unit viewing ray of every pixel centre of one camera, in that camera's frame
/// (x = image right, y = image down, z = optical axis), plus each pixel's angular footprint.
///
/// Built once per camera (lens distortion inverted here, so rendering never solves the
/// distortion model again). Pixel `(u, v)` has its centre at integer coordinates `(u, v)`, as in
/// OpenCV. Pixels whose ray is undefined (outside the distortion model's valid region) are stored
/// as `None` and rendered black.
#[derive(Debug, Clone)]
pub struct RayMap {
    width: u32,
    height: u32,
    rays: Vec<[f32; 3]>,
    /// Angular size of one pixel (radians), for anti-aliasing by coverage.
    footprint: Vec<f32>,
    valid: Vec<bool>,
}

impl RayMap {
    /// Builds a map from a pixel → ray function (`None` = no ray for that pixel).
    ///
    /// The returned rays need not be normalised; they are normalised here. The footprint of a
    /// pixel is the angle between its ray and its right/lower neighbour's (mean of both).
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_scene::RayMap;
    /// // An ideal pinhole, f = 100 px, centre (1.5, 1.5), 4×4 pixels.
    /// let map = RayMap::from_fn(4, 4, |[u, v]| {
    ///     Some(Vector3::new((u - 1.5) / 100.0, (v - 1.5) / 100.0, 1.0))
    /// }).unwrap();
    /// let r = map.ray(0, 0).unwrap();
    /// assert!((r.norm() - 1.0).abs() < 1e-6);
    /// // one pixel ≈ 1/f radians near the axis
    /// assert!((map.footprint(1, 1) - 0.01).abs() < 1e-4);
    /// ```
    pub fn from_fn(
        width: u32,
        height: u32,
        f: impl Fn([f64; 2]) -> Option<Vector3<f64>>,
    ) -> Result<Self> {
        if width < 2 || height < 2 {
            return Err(SceneError::RayMap {
                width,
                height,
                reason: "needs at least 2×2 pixels".into(),
            });
        }
        // Pixel indices are `u32` (`v·width + u`).
        if u64::from(width) * u64::from(height) > u64::from(u32::MAX) {
            return Err(SceneError::RayMap {
                width,
                height,
                reason: "more than 2^32 pixels".into(),
            });
        }
        let n = (width as usize) * (height as usize);
        let mut rays = vec![[0.0f32; 3]; n];
        let mut valid = vec![false; n];
        for v in 0..height {
            for u in 0..width {
                let i = (v * width + u) as usize;
                if let Some(r) = f([u as f64, v as f64]) {
                    let nrm = r.norm();
                    if nrm.is_finite() && nrm > 0.0 && r.z > 0.0 {
                        let r = r / nrm;
                        rays[i] = [r.x as f32, r.y as f32, r.z as f32];
                        valid[i] = true;
                    }
                }
            }
        }
        let w = width as usize;
        let h = height as usize;
        let angle = |a: [f32; 3], b: [f32; 3]| {
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            // chord ≈ angle for small angles
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        let mut footprint = vec![0.0f32; n];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let iu = if u + 1 < w { i + 1 } else { i - 1 };
                let iv = if v + 1 < h { i + w } else { i - w };
                let a = if valid[i] && valid[iu] {
                    angle(rays[i], rays[iu])
                } else {
                    0.0
                };
                let b = if valid[i] && valid[iv] {
                    angle(rays[i], rays[iv])
                } else {
                    0.0
                };
                let m = 0.5 * (a + b);
                footprint[i] = if m > 0.0 { m } else { a.max(b) };
            }
        }
        Ok(Self {
            width,
            height,
            rays,
            footprint,
            valid,
        })
    }

    /// Builds the map of a calibrated camera: each pixel centre undistorted to its ray with
    /// [`sightline_camera::CameraModel::pixel_ray`] (OpenCV's `undistortPoints` convention).
    pub fn from_camera(camera: &sightline_camera::CameraModel) -> Result<Self> {
        Self::from_fn(camera.width, camera.height, |px| {
            let r = camera.pixel_ray(px);
            let r = r.into_inner();
            // Keep only rays whose reprojection returns to the pixel: outside the distortion
            // model's monotonic region the inverse is not unique.
            match camera.project(&r) {
                Some(p) if (p[0] - px[0]).abs() < 0.05 && (p[1] - px[1]).abs() < 0.05 => Some(r),
                _ => None,
            }
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The unit ray of pixel `(u, v)` in the camera frame, `None` outside the image or where the
    /// ray is undefined.
    pub fn ray(&self, u: u32, v: u32) -> Option<Vector3<f64>> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let i = (v * self.width + u) as usize;
        self.valid[i].then(|| {
            let r = self.rays[i];
            Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64)
        })
    }

    /// Angular footprint of pixel `(u, v)` in radians (0 outside the image).
    pub fn footprint(&self, u: u32, v: u32) -> f64 {
        if u >= self.width || v >= self.height {
            return 0.0;
        }
        self.footprint[(v * self.width + u) as usize] as f64
    }

    pub(crate) fn raw(&self) -> (&[[f32; 3]], &[f32], &[bool]) {
        (&self.rays, &self.footprint, &self.valid)
    }
}
