//! The stereo renderer: exact ray–sphere shading through precomputed ray maps.

use image::RgbImage;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, RngCore, SeedableRng};
use rayon::prelude::*;

use crate::background::{Background, Lighting, Texture};
use crate::error::{Result, SceneError};
use crate::raymap::RayMap;

/// Pose of a camera in the base frame: `p_base = center + base_from_camera · p_cam`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre in the base frame (m).
    pub center: Vector3<f64>,
    /// Rotation camera → base (camera frame: x = image right, y = image down, z = optical axis).
    pub base_from_camera: Rotation3<f64>,
}

impl CameraPose {
    /// The identity pose (camera frame = base frame), the PTU's pose at θ = 0.
    pub fn identity() -> Self {
        Self {
            center: Vector3::zeros(),
            base_from_camera: Rotation3::identity(),
        }
    }
}

/// The coloured target: a sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre in the base frame (m).
    pub center: Vector3<f64>,
    /// Radius (m), > 0.
    pub radius: f64,
    /// Surface colour (sRGB 8-bit, treated as linear for shading).
    pub color: [u8; 3],
}

/// Sensor effects applied after shading, in this order: Gaussian blur, then additive Gaussian
/// noise, then rounding and clamping to 8 bits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sensor {
    /// Standard deviation of the additive noise (grey levels, per channel; 0 = none).
    pub noise_sigma: f64,
    /// Standard deviation of the Gaussian blur (pixels; 0 = none).
    pub blur_sigma_px: f64,
    /// Seed of the noise. Frame `k` of camera `c`, image row `y` uses a PCG stream derived from
    /// `(seed, k, c, y)`, so a frame renders identically whatever was rendered before it and
    /// however many threads render it. Each sample is a value of a fixed table of 2¹⁶
    /// standard normal numbers (standardised to mean 0, variance 1) picked by 16 random bits.
    pub seed: u64,
}

/// Which camera of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left camera (OpenCV's camera 1).
    Left,
    /// The right camera: the chain's camera and the reference camera.
    Right,
}

/// Renders stereo pairs of a shaded sphere in front of a backdrop.
///
/// Geometry: the **right** camera is the chain's camera (its pose is what forward kinematics
/// gives); the left camera is placed by the stereo calibration (OpenCV convention
/// `X_right = R·X_left + T`), i.e. its centre is `T` and its rotation `R` in the right frame.
///
/// Shading is exact per pixel (ray–sphere intersection, Lambert + ambient); the sphere's edge
/// is anti-aliased by analytic coverage: a pixel whose ray passes at angle `α` from the sphere's
/// centre direction, with the sphere's angular radius `ρ` and the pixel's footprint `φ`, is
/// covered by `clamp(½ − (α − ρ)/φ, 0, 1)`.
#[derive(Debug, Clone)]
pub struct StereoRenderer {
    left: RayMap,
    right: RayMap,
    right_from_left: Rotation3<f64>,
    left_in_right: Vector3<f64>,
    /// The backdrop.
    pub background: Background,
    /// The light.
    pub lighting: Lighting,
    /// Sensor effects.
    pub sensor: Sensor,
    scratch: Vec<f32>,
    scratch2: Vec<f32>,
}

/// Bytes per camera pixel a tracking run keeps: the ray map (12 + 4 + 1), the rendered RGB
/// frame (3), its HSV copy (3), the mask (1) and the blob labels (4), with room for the
/// montage and the decoder's copy (12).
pub const RENDER_BYTES_PER_PIXEL: u64 = 40;

/// Memory budget for rendering a stereo rig: 2 GiB (two 4K cameras need 1.2 GiB).
pub const RENDER_MEMORY_BUDGET: u64 = 2 << 30;

/// Estimated bytes to render one `width × height` camera ([`RENDER_BYTES_PER_PIXEL`] each).
///
/// ```
/// use sightline_scene::{RENDER_MEMORY_BUDGET, render_memory_estimate};
/// assert!(2 * render_memory_estimate(3840, 2160) < RENDER_MEMORY_BUDGET);
/// // The issue's 100000 × 100000 px rig (once a 120 GB allocation) is far over.
/// assert!(render_memory_estimate(100_000, 100_000) > 100 * RENDER_MEMORY_BUDGET);
/// ```
pub fn render_memory_estimate(width: u32, height: u32) -> u64 {
    u64::from(width)
        .saturating_mul(u64::from(height))
        .saturating_mul(RENDER_BYTES_PER_PIXEL)
}

impl StereoRenderer {
    /// A renderer from both cameras' ray maps and the rig's extrinsics
    /// (`X_right = right_from_left · X_left + left_in_right`, metres).
    pub fn new(
        left: RayMap,
        right: RayMap,
        right_from_left: Rotation3<f64>,
        left_in_right: Vector3<f64>,
    ) -> Self {
        Self {
            left,
            right,
            right_from_left,
            left_in_right,
            background: Background::default(),
            lighting: Lighting::default(),
            sensor: Sensor::default(),
            scratch: Vec::new(),
            scratch2: Vec::new(),
        }
    }

    /// A renderer for a calibrated rig: each camera's ray map from its intrinsics and
    /// distortion, the extrinsics from the rig (`X_right = R·X_left + T`). `R` is
    /// re-orthonormalised (nearest rotation) to absorb rounding in calibration files.
    ///
    /// Errors: [`SceneError::TooLarge`] when the two cameras' [`render_memory_estimate`]
    /// exceeds [`RENDER_MEMORY_BUDGET`] (checked before anything is allocated).
    pub fn from_rig(rig: &sightline_camera::StereoRig) -> Result<Self> {
        let (l, r) = (&rig.left, &rig.right);
        let need = render_memory_estimate(l.width, l.height)
            .saturating_add(render_memory_estimate(r.width, r.height));
        if need > RENDER_MEMORY_BUDGET {
            return Err(SceneError::TooLarge {
                left_w: l.width,
                left_h: l.height,
                right_w: r.width,
                right_h: r.height,
                need_mib: need >> 20,
                per_px: RENDER_BYTES_PER_PIXEL,
                budget_mib: RENDER_MEMORY_BUDGET >> 20,
            });
        }
        let left = RayMap::from_camera(&rig.left)?;
        let right = RayMap::from_camera(&rig.right)?;
        let r = Rotation3::from_matrix_eps(&rig.rotation, 1e-12, 100, Rotation3::identity());
        Ok(Self::new(left, right, r, rig.translation))
    }

    /// The ray map of one camera.
    pub fn ray_map(&self, side: Side) -> &RayMap {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// The pose of a camera given the right (chain) camera's pose.
    ///
    /// ```
    /// use nalgebra::{Rotation3, Vector3};
    /// use sightline_scene::{CameraPose, RayMap, Side, StereoRenderer};
    /// let pin = |w, h| RayMap::from_fn(w, h, |[u, v]| Some(Vector3::new(u - 1.0, v - 1.0, 100.0))).unwrap();
    /// let r = StereoRenderer::new(pin(3, 3), pin(3, 3), Rotation3::identity(), Vector3::new(-0.08, 0.0, 0.0));
    /// let right = CameraPose { center: Vector3::new(0.0, 0.0, 1.0),
    ///     base_from_camera: Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2) };
    /// let left = r.pose(Side::Left, &right);
    /// // the left centre is T in the right frame, rotated into the base frame
    /// assert!((left.center - Vector3::new(0.0, -0.08, 1.0)).norm() < 1e-12);
    /// ```
    pub fn pose(&self, side: Side, right: &CameraPose) -> CameraPose {
        match side {
            Side::Right => *right,
            Side::Left => CameraPose {
                center: right.center + right.base_from_camera * self.left_in_right,
                base_from_camera: right.base_from_camera * self.right_from_left,
            },
        }
    }

    /// Renders both images of one stereo pair for frame `frame` (used only to seed the noise).
    /// `target = None` draws the backdrop alone (the target hidden).
    pub fn render_pair(
        &mut self,
        right_pose: &CameraPose,
        target: Option<&Sphere>,
        frame: u64,
        left_img: &mut RgbImage,
        right_img: &mut RgbImage,
    ) -> Result<()> {
        let lp = self.pose(Side::Left, right_pose);
        self.render(Side::Left, &lp, target, frame, left_img)?;
        self.render(Side::Right, right_pose, target, frame, right_img)
    }

    /// Renders one camera's image at `pose` into `img` (which must have the camera's size).
    pub fn render(
        &mut self,
        side: Side,
        pose: &CameraPose,
        target: Option<&Sphere>,
        frame: u64,
        img: &mut RgbImage,
    ) -> Result<()> {
        let map = match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        };
        let (w, h) = (map.width(), map.height());
        if img.width() != w || img.height() != h {
            return Err(SceneError::BufferSize {
                got_w: img.width(),
                got_h: img.height(),
                want_w: w,
                want_h: h,
            });
        }
        let n = (w as usize) * (h as usize);
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        buf.resize(3 * n, 0.0);
        shade(
            map,
            pose,
            target,
            &self.background,
            &self.lighting,
            &mut buf,
        );
        let s = self.sensor;
        if s.blur_sigma_px > 0.0 {
            let mut tmp = std::mem::take(&mut self.scratch2);
            gaussian_blur(&mut buf, &mut tmp, w as usize, h as usize, s.blur_sigma_px);
            self.scratch2 = tmp;
        }
        if s.noise_sigma > 0.0 {
            let stream = s.seed
                ^ frame.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ match side {
                    Side::Left => 0x5151_5151,
                    Side::Right => 0xA3A3_A3A3_0000,
                };
            add_noise(&mut buf, w as usize, s.noise_sigma as f32, stream);
        }
        img.as_mut()
            .par_chunks_mut(4096)
            .zip(buf.par_chunks(4096))
            .for_each(|(d, s)| {
                for (dst, src) in d.iter_mut().zip(s) {
                    // round half up (values are ≥ 0 after clamping; `as` saturates, NaN → 0);
                    // avoids a libm `roundf` call per channel on baseline x86-64
                    *dst = (src.clamp(0.0, 255.0) + 0.5) as u8;
                }
            });
        self.scratch = buf;
        Ok(())
    }
}

fn shade(
    map: &RayMap,
    pose: &CameraPose,
    target: Option<&Sphere>,
    bg: &Background,
    light: &Lighting,
    out: &mut [f32],
) {
    // One monomorphised pixel loop per texture kind (the match is hoisted out of the loop).
    let d = bg.distance_m;
    match bg.backdrop.texture() {
        Texture::Uniform(c) => shade_with(map, pose, target, d, light, out, |_| c),
        Texture::Checker(checker) => {
            shade_with(map, pose, target, d, light, out, move |q| checker.color(q))
        }
        photo => shade_with(map, pose, target, d, light, out, move |q| photo.color(q)),
    }
}

#[allow(clippy::too_many_arguments)]
fn shade_with<F: Fn([f32; 3]) -> [f32; 3] + Sync>(
    map: &RayMap,
    pose: &CameraPose,
    target: Option<&Sphere>,
    distance_m: f64,
    light: &Lighting,
    out: &mut [f32],
    texture: F,
) {
    let (rays, footprint, valid) = map.raw();
    let m: Matrix3<f64> = *pose.base_from_camera.matrix();
    let mf = [
        [m[(0, 0)] as f32, m[(0, 1)] as f32, m[(0, 2)] as f32],
        [m[(1, 0)] as f32, m[(1, 1)] as f32, m[(1, 2)] as f32],
        [m[(2, 0)] as f32, m[(2, 1)] as f32, m[(2, 2)] as f32],
    ];
    let c = pose.center;
    let cf = [c.x as f32, c.y as f32, c.z as f32];
    let rb = distance_m as f32;
    let inv_rb = 1.0 / rb;
    let cc = cf[0] * cf[0] + cf[1] * cf[1] + cf[2] * cf[2] - rb * rb;

    // Target in the camera frame.
    struct T {
        c: Vector3<f64>,
        dir: [f32; 3],
        ang_r: f32,
        cos_outer: f32,
        r2: f64,
        r: f64,
        col: [f32; 3],
        l: Vector3<f64>,
    }
    let max_fp = footprint.iter().copied().fold(0.0f32, f32::max);
    let tgt = target.and_then(|s| {
        let c_cam = pose.base_from_camera.inverse() * (s.center - c);
        let d = c_cam.norm();
        if d.is_nan() || d <= s.radius || s.radius.is_nan() || s.radius <= 0.0 {
            return None;
        }
        let ang_r = (s.radius / d).asin();
        let outer = ang_r + 2.0 * max_fp as f64;
        let dir = c_cam / d;
        Some(T {
            c: c_cam,
            dir: [dir.x as f32, dir.y as f32, dir.z as f32],
            ang_r: ang_r as f32,
            cos_outer: if outer >= std::f64::consts::PI {
                -1.0
            } else {
                outer.cos() as f32
            },
            r2: s.radius * s.radius,
            r: s.radius,
            col: [s.color[0] as f32, s.color[1] as f32, s.color[2] as f32],
            l: pose.base_from_camera.inverse() * light.to_light,
        })
    });

    let w = map.width() as usize;
    out.par_chunks_mut(3 * w)
        .enumerate()
        .for_each(|(row, line)| {
            for (x, px) in line.chunks_exact_mut(3).enumerate() {
                let i = row * w + x;
                if !valid[i] {
                    px.copy_from_slice(&[0.0, 0.0, 0.0]);
                    continue;
                }
                let d = rays[i];
                // backdrop: ray from the camera centre to the backdrop sphere
                let db = [
                    mf[0][0] * d[0] + mf[0][1] * d[1] + mf[0][2] * d[2],
                    mf[1][0] * d[0] + mf[1][1] * d[1] + mf[1][2] * d[2],
                    mf[2][0] * d[0] + mf[2][1] * d[1] + mf[2][2] * d[2],
                ];
                let q = if cc < 0.0 {
                    let b = cf[0] * db[0] + cf[1] * db[1] + cf[2] * db[2];
                    let t = -b + (b * b - cc).max(0.0).sqrt();
                    // the hit point lies on the backdrop sphere: |q| = rb
                    [
                        (cf[0] + t * db[0]) * inv_rb,
                        (cf[1] + t * db[1]) * inv_rb,
                        (cf[2] + t * db[2]) * inv_rb,
                    ]
                } else {
                    db
                };
                let mut col = texture(q);
                if let Some(t) = &tgt {
                    let cosang = d[0] * t.dir[0] + d[1] * t.dir[1] + d[2] * t.dir[2];
                    if cosang > t.cos_outer {
                        let cx = d[1] * t.dir[2] - d[2] * t.dir[1];
                        let cy = d[2] * t.dir[0] - d[0] * t.dir[2];
                        let cz = d[0] * t.dir[1] - d[1] * t.dir[0];
                        let ang = (cx * cx + cy * cy + cz * cz).sqrt().atan2(cosang);
                        let fp = footprint[i].max(1e-9);
                        let cov = (0.5 - (ang - t.ang_r) / fp).clamp(0.0, 1.0);
                        if cov > 0.0 {
                            let dv = Vector3::new(d[0] as f64, d[1] as f64, d[2] as f64);
                            let tca = dv.dot(&t.c);
                            let p = dv * tca;
                            let off = p - t.c;
                            let o2 = off.norm_squared();
                            let normal = if o2 < t.r2 {
                                let hit = dv * (tca - (t.r2 - o2).sqrt());
                                (hit - t.c) / t.r
                            } else {
                                off / o2.sqrt()
                            };
                            let s =
                                (light.ambient + light.diffuse * normal.dot(&t.l).max(0.0)) as f32;
                            for (c, tc) in col.iter_mut().zip(t.col) {
                                *c = cov * (tc * s).min(255.0) + (1.0 - cov) * *c;
                            }
                        }
                    }
                }
                px.copy_from_slice(&col);
            }
        });
}

fn gaussian_blur(buf: &mut [f32], tmp: &mut Vec<f32>, w: usize, h: usize, sigma: f64) {
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= sum);
    tmp.clear();
    tmp.resize(buf.len(), 0.0);
    let (wi, hi) = (w as isize, h as isize);
    // horizontal: buf → tmp (clamped borders)
    tmp.par_chunks_mut(3 * w)
        .zip(buf.par_chunks(3 * w))
        .for_each(|(orow, row)| {
            for x in 0..wi {
                let mut acc = [0.0f32; 3];
                if x >= r && x + r < wi {
                    // interior: no border clamping
                    let base = 3 * (x - r) as usize;
                    for (j, kv) in k.iter().enumerate() {
                        let p = &row[base + 3 * j..base + 3 * j + 3];
                        acc[0] += kv * p[0];
                        acc[1] += kv * p[1];
                        acc[2] += kv * p[2];
                    }
                } else {
                    for (j, kv) in k.iter().enumerate() {
                        let xx = (x + j as isize - r).clamp(0, wi - 1) as usize;
                        for (c, a) in acc.iter_mut().enumerate() {
                            *a += kv * row[3 * xx + c];
                        }
                    }
                }
                orow[3 * x as usize..3 * x as usize + 3].copy_from_slice(&acc);
            }
        });
    // vertical: tmp → buf
    let tmp = &*tmp;
    buf.par_chunks_mut(3 * w).enumerate().for_each(|(y, orow)| {
        let y = y as isize;
        orow.fill(0.0);
        for (j, kv) in k.iter().enumerate() {
            let yy = (y + j as isize - r).clamp(0, hi - 1) as usize;
            let src = &tmp[3 * yy * w..3 * (yy + 1) * w];
            for (o, s) in orow.iter_mut().zip(src) {
                *o += kv * s;
            }
        }
    });
}

/// 2¹⁶ standard normal samples (Box–Muller from a fixed PCG stream, then standardised to
/// mean 0 and variance 1 exactly), indexed by 16 random bits per noise sample.
fn normal_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0x05EE_D0F5_CE4E);
        let n = 1usize << 16;
        let mut v = Vec::with_capacity(n);
        while v.len() < n {
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            let rad = (-2.0 * u1.ln()).sqrt();
            let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
            v.push(rad * c);
            v.push(rad * s);
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        v.iter().map(|x| ((x - mean) / sd) as f32).collect()
    })
}

/// Adds N(0, σ²) noise; row `y` uses its own stream derived from `stream` and `y`, so the result
/// does not depend on the number of threads.
fn add_noise(buf: &mut [f32], w: usize, sigma: f32, stream: u64) {
    let table = normal_table();
    buf.par_chunks_mut(3 * w).enumerate().for_each(|(y, row)| {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(
            stream ^ (y as u64 + 1).wrapping_mul(0xD6E8_FEB8_6659_FD93),
        );
        for pair in row.chunks_mut(2) {
            let r = rng.next_u32();
            pair[0] += sigma * table[(r >> 16) as usize];
            if let Some(x) = pair.get_mut(1) {
                *x += sigma * table[(r & 0xFFFF) as usize];
            }
        }
    });
}
