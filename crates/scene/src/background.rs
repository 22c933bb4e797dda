//! What is behind the target: a textured backdrop sphere around the head, and the lighting.

use image::RgbImage;
use nalgebra::Vector3;

/// The texture painted on the backdrop sphere, addressed by the direction `q` (unit, base frame)
/// from the base origin to the backdrop point. The photo is addressed by longitude
/// `atan2(q_y, q_x)` and latitude `asin(q_z)` (e3 is "up", the PTU's pan axis).
#[derive(Debug, Clone)]
pub enum Backdrop {
    /// One flat colour.
    Uniform([u8; 3]),
    /// A solid (3-D) checkerboard: the backdrop point `q·distance` falls in the lattice cell
    /// `floor(q·distance / (distance·cell_rad))` (cubes of edge `distance·cell_rad` metres), whose
    /// parity picks the colour, with a seeded per-cell brightness variation. No trigonometry per
    /// pixel, and the cells subtend about `cell_rad` seen from the base origin.
    Checker {
        /// Cell size (radians seen from the base origin).
        cell_rad: f64,
        /// The two cell colours.
        colors: [[u8; 3]; 2],
        /// Relative per-cell brightness variation in [0, 1) (0 = none).
        variation: f64,
        /// Seed of the per-cell variation.
        seed: u64,
    },
    /// A photograph tiled (mirrored) over longitude/latitude.
    Photo {
        /// The picture.
        image: RgbImage,
        /// Angular size of one tile: (longitude, latitude) span in radians.
        tile_rad: [f64; 2],
    },
}

/// A backdrop sphere of radius `distance_m` centred on the base origin, so both cameras see
/// it with correct parallax. The head's camera centres must lie inside it.
#[derive(Debug, Clone)]
pub struct Background {
    /// Radius of the backdrop sphere (m), > |camera centre|.
    pub distance_m: f64,
    /// Its texture.
    pub backdrop: Backdrop,
}

impl Default for Background {
    fn default() -> Self {
        Self {
            distance_m: 6.0,
            backdrop: Backdrop::Checker {
                cell_rad: 5f64.to_radians(),
                colors: [[70, 80, 95], [150, 155, 160]],
                variation: 0.25,
                seed: 1,
            },
        }
    }
}

/// Directional light: Lambert shading `ambient + diffuse · max(0, n·l)` times the surface colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Unit direction from the scene *towards* the light, base frame.
    pub to_light: Vector3<f64>,
    /// Ambient term (≥ 0).
    pub ambient: f64,
    /// Diffuse term (≥ 0).
    pub diffuse: f64,
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            // From behind and above-left of a PTU looking along its initial axis
            // A0 = (0.866, 0, 0.5): the side of the target facing the cameras is lit
            // (n·l ≈ 0.73 at the facing point), with a visible shading gradient.
            to_light: Vector3::new(-0.8, -0.35, 0.1).normalize(),
            ambient: 0.45,
            diffuse: 0.6,
        }
    }
}

#[inline(always)]
fn hash3(a: i32, b: i32, c: i32, seed: u64) -> f32 {
    // A 32-bit integer hash (lowbias32 finaliser) of the cell index: deterministic, platform
    // independent, cheap (no 64-bit integer → float conversion), uniform in [0, 1).
    let mut x = (a as u32).wrapping_mul(0x9E37_79B1)
        ^ (b as u32).wrapping_mul(0x85EB_CA77)
        ^ (c as u32).wrapping_mul(0xC2B2_AE3D)
        ^ (seed as u32)
        ^ ((seed >> 32) as u32).rotate_left(13);
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846C_A68B);
    x ^= x >> 16;
    (x >> 8) as i32 as f32 * (1.0 / 16_777_216.0)
}

/// `floor(x)` as an integer without a libm call (|x| < 2³¹).
#[inline(always)]
fn ifloor(x: f32) -> i32 {
    let i = x as i32;
    i - ((x < i as f32) as i32)
}

/// A backdrop's texture with its parameters converted to the renderer's `f32` once (per frame,
/// not per pixel): [`Background::color`] and the renderer's pixel loops both paint through it.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Texture<'a> {
    /// [`Backdrop::Uniform`].
    Uniform([f32; 3]),
    /// [`Backdrop::Checker`].
    Checker(Checker),
    /// [`Backdrop::Photo`].
    Photo {
        image: &'a RgbImage,
        tile_rad: [f64; 2],
    },
}

/// [`Backdrop::Checker`] in `f32`: `inv_cell` = 1 / cell size in radians.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Checker {
    inv_cell: f32,
    colors: [[f32; 3]; 2],
    variation: f32,
    seed: u64,
}

impl Checker {
    /// The solid checker's colour at unit direction `q`.
    #[inline(always)]
    pub(crate) fn color(&self, q: [f32; 3]) -> [f32; 3] {
        let a = ifloor(q[0] * self.inv_cell);
        let b = ifloor(q[1] * self.inv_cell);
        let c = ifloor(q[2] * self.inv_cell);
        let col = self.colors[((a + b + c) & 1) as usize];
        let k = 1.0 + self.variation * (2.0 * hash3(a, b, c, self.seed) - 1.0);
        [col[0] * k, col[1] * k, col[2] * k]
    }
}

impl Texture<'_> {
    /// Colour (linear 0..255 floats) in direction `q` (unit, base frame).
    #[inline]
    pub(crate) fn color(&self, q: [f32; 3]) -> [f32; 3] {
        match self {
            Texture::Uniform(c) => *c,
            Texture::Checker(checker) => checker.color(q),
            Texture::Photo { image, tile_rad } => {
                let lon = q[1].atan2(q[0]) as f64;
                let lat = q[2].clamp(-1.0, 1.0).asin() as f64;
                let (w, h) = (image.width() as i64, image.height() as i64);
                // mirrored tiling: seamless at tile borders
                let fold = |x: f64, n: i64| -> u32 {
                    let p = (x * n as f64).floor() as i64;
                    let m = p.rem_euclid(2 * n);
                    (if m < n { m } else { 2 * n - 1 - m }) as u32
                };
                let u = fold(lon / tile_rad[0], w);
                let v = fold(-lat / tile_rad[1], h);
                let p = image.get_pixel(u, v).0;
                [p[0] as f32, p[1] as f32, p[2] as f32]
            }
        }
    }
}

impl Backdrop {
    /// The texture, its parameters in `f32`.
    pub(crate) fn texture(&self) -> Texture<'_> {
        let rgb = |c: &[u8; 3]| [c[0] as f32, c[1] as f32, c[2] as f32];
        match self {
            Backdrop::Uniform(c) => Texture::Uniform(rgb(c)),
            Backdrop::Checker {
                cell_rad,
                colors,
                variation,
                seed,
            } => Texture::Checker(Checker {
                inv_cell: (1.0 / cell_rad) as f32,
                colors: [rgb(&colors[0]), rgb(&colors[1])],
                variation: *variation as f32,
                seed: *seed,
            }),
            Backdrop::Photo { image, tile_rad } => Texture::Photo {
                image,
                tile_rad: *tile_rad,
            },
        }
    }
}

impl Background {
    /// Colour (linear 0..255 floats) of the backdrop in direction `q` (unit, base frame).
    #[inline]
    pub fn color(&self, q: [f32; 3]) -> [f32; 3] {
        self.backdrop.texture().color(q)
    }
}
