//! One camera frame of the twin: the unit's angles → the chain's pose → a rendered stereo pair
//! → two JPEGs. The twin's camera thread runs this at `fps`; the benchmarks measure it.

use std::sync::Arc;
use std::time::{Duration, Instant};

use image::RgbImage;
use nalgebra::Vector3;
use sightline_head::Mount;
use sightline_kinematics::{Chain, Forward};

use crate::error::TwinError;
use crate::world::{TwinScene, WorldRenderer};

/// What one capture produced.
#[derive(Debug, Clone)]
pub struct CapturedPair {
    /// The left image, JPEG.
    pub left_jpeg: Vec<u8>,
    /// The right image (the chain's camera), JPEG.
    pub right_jpeg: Vec<u8>,
    /// The chain's θ the pair was rendered from (rad).
    pub chain_theta: [f64; 2],
    /// The target's centre (base frame, m) at the capture time.
    pub target: Vector3<f64>,
    /// Whether the target was drawn (not occluded).
    pub visible: bool,
    /// Time spent rendering both images.
    pub render: Duration,
    /// Time spent encoding both images (in parallel).
    pub encode: Duration,
}

/// Renders and encodes the stereo pair seen from a pose of the unit.
///
/// ```
/// use sightline_head::Mount;
/// use sightline_kinematics::Chain;
/// use sightline_twin::{Capture, TwinScene};
/// let scene = TwinScene::demo().unwrap();
/// let mut cap = Capture::new(&scene, &Chain::ptu(), &Mount::flir_ptu(), 90).unwrap();
/// // The unit's pan 0, tilt 30° up: the paper's θ0 through the FLIR mount.
/// let pair = cap.capture([0.0, std::f64::consts::FRAC_PI_6], 0.0, 0).unwrap();
/// assert!((pair.chain_theta[1] - std::f64::consts::FRAC_PI_3).abs() < 1e-15);
/// assert_eq!(&pair.left_jpeg[..2], &[0xFF, 0xD8]); // JPEG start-of-image
/// assert_eq!(cap.images().0.dimensions(), (640, 480));
/// ```
pub struct Capture {
    scene: TwinScene,
    chain: Chain,
    mount: Mount,
    quality: u8,
    renderer: WorldRenderer,
    forward: Forward,
    left: RgbImage,
    right: RgbImage,
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl Capture {
    /// A capture of `scene` through `chain` (2 joints) and `mount` (unit → chain), JPEG
    /// quality `quality` (1..=100).
    pub fn new(
        scene: &TwinScene,
        chain: &Chain,
        mount: &Mount,
        quality: u8,
    ) -> Result<Capture, TwinError> {
        if chain.dof() != 2 {
            return Err(TwinError::Option {
                field: "chain",
                value: format!("{} joints", chain.dof()),
                reason: "the twin's unit is a pan-tilt unit: the chain needs 2 joints".into(),
            });
        }
        if mount.dof() != 2 {
            return Err(TwinError::Option {
                field: "mount",
                value: format!("{} axes", mount.dof()),
                reason: "the twin's unit has 2 axes (pan, tilt)".into(),
            });
        }
        if !(1..=100).contains(&quality) {
            return Err(TwinError::Option {
                field: "jpeg_quality",
                value: quality.to_string(),
                reason: "must be in 1..=100".into(),
            });
        }
        let (w, h) = scene.image_size();
        Ok(Capture {
            renderer: scene.renderer(),
            scene: scene.clone(),
            chain: chain.clone(),
            mount: mount.clone(),
            quality,
            forward: Forward::zeros(2),
            left: RgbImage::new(w, h),
            right: RgbImage::new(w, h),
            pool: None,
        })
    }

    /// Render and encode on `pool` instead of rayon's global pool.
    pub fn with_pool(mut self, pool: Arc<rayon::ThreadPool>) -> Capture {
        self.pool = Some(pool);
        self
    }

    /// Capture the pair seen when the unit is at `unit_theta` (rad, the unit's own angles) at
    /// time `t` (s since the twin started); `frame` seeds the sensor noise.
    pub fn capture(
        &mut self,
        unit_theta: [f64; 2],
        t: f64,
        frame: u64,
    ) -> Result<CapturedPair, TwinError> {
        match self.pool.clone() {
            Some(pool) => pool.install(|| self.capture_here(unit_theta, t, frame)),
            None => self.capture_here(unit_theta, t, frame),
        }
    }

    /// Render the pair seen from `unit_theta` at `t` without encoding it (the images are then
    /// [`Capture::images`]); returns the chain's θ, whether the target was drawn, and the time
    /// it took.
    pub fn render(
        &mut self,
        unit_theta: [f64; 2],
        t: f64,
        frame: u64,
    ) -> Result<([f64; 2], bool, Duration), TwinError> {
        match self.pool.clone() {
            Some(pool) => pool.install(|| self.render_here(unit_theta, t, frame)),
            None => self.render_here(unit_theta, t, frame),
        }
    }

    fn render_here(
        &mut self,
        unit_theta: [f64; 2],
        t: f64,
        frame: u64,
    ) -> Result<([f64; 2], bool, Duration), TwinError> {
        let a = self.mount.axes();
        let chain_theta = [a[0].to_chain(unit_theta[0]), a[1].to_chain(unit_theta[1])];
        self.chain.forward_into(&chain_theta, &mut self.forward)?;
        let start = Instant::now();
        let visible = self.renderer.render(
            &self.scene,
            &self.forward,
            t,
            frame,
            &mut self.left,
            &mut self.right,
        )?;
        Ok((chain_theta, visible, start.elapsed()))
    }

    fn capture_here(
        &mut self,
        unit_theta: [f64; 2],
        t: f64,
        frame: u64,
    ) -> Result<CapturedPair, TwinError> {
        let (chain_theta, visible, render) = self.render_here(unit_theta, t, frame)?;
        let rendered = Instant::now();
        let q = self.quality;
        let (l, r) = rayon::join(
            || sightline_live::encode_jpeg(&self.left, q),
            || sightline_live::encode_jpeg(&self.right, q),
        );
        let encode = rendered.elapsed();
        let left_jpeg = l.map_err(|message| TwinError::Encode {
            side: "left",
            message,
        })?;
        let right_jpeg = r.map_err(|message| TwinError::Encode {
            side: "right",
            message,
        })?;
        Ok(CapturedPair {
            left_jpeg,
            right_jpeg,
            chain_theta,
            target: self.scene.target_at(t),
            visible,
            render,
            encode,
        })
    }

    /// The last rendered pair as one side-by-side JPEG (left image, then right image, twice
    /// the width), what a ZED or an ELP stereo board sends and an `sbs:` source splits at half
    /// width.
    ///
    /// ```
    /// use sightline_head::Mount;
    /// use sightline_kinematics::Chain;
    /// use sightline_twin::{Capture, TwinScene};
    /// let scene = TwinScene::demo().unwrap();
    /// let mut cap = Capture::new(&scene, &Chain::ptu(), &Mount::flir_ptu(), 90).unwrap();
    /// cap.capture([0.0, 0.0], 0.0, 0).unwrap();
    /// let sbs = image::load_from_memory(&cap.side_by_side_jpeg().unwrap()).unwrap();
    /// assert_eq!((sbs.width(), sbs.height()), (1280, 480));
    /// ```
    pub fn side_by_side_jpeg(&self) -> Result<Vec<u8>, TwinError> {
        let (w, h) = self.left.dimensions();
        let mut both = RgbImage::new(2 * w, h);
        for (x0, img) in [(0, &self.left), (w, &self.right)] {
            for (x, y, p) in img.enumerate_pixels() {
                both.put_pixel(x0 + x, y, *p);
            }
        }
        sightline_live::encode_jpeg(&both, self.quality).map_err(|message| TwinError::Encode {
            side: "side-by-side",
            message,
        })
    }

    /// The last rendered pair, before encoding (left, right).
    pub fn images(&self) -> (&RgbImage, &RgbImage) {
        (&self.left, &self.right)
    }
}
