//! Frame sources: where stereo pairs come from (a rendered scene, folders of images, later
//! cameras).

use std::path::{Path, PathBuf};

use image::RgbImage;
use nalgebra::Vector3;
use sightline_scene::{CameraPose, Sphere, StereoRenderer};
use sightline_sim::TargetPath;

use crate::error::{Result, TrackError};

/// Ground truth of a synthetic frame (base frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// The target's centre (m, base frame), also while it is hidden.
    pub target: Vector3<f64>,
    /// Whether the target was drawn (not occluded).
    pub visible: bool,
}

/// One acquired stereo pair.
#[derive(Debug)]
pub enum Acquired<'a> {
    /// Both images were obtained.
    Pair {
        /// Left image (RGB).
        left: &'a RgbImage,
        /// Right image (RGB) — the reference camera.
        right: &'a RgbImage,
        /// Ground truth, for synthetic sources.
        truth: Option<Truth>,
    },
    /// This frame could not be read (missing, truncated, undecodable, mismatched sizes): a
    /// lost-target frame, not a fatal error. The message names the file.
    Unreadable(String),
}

/// The images of the pair a source read last, kept so that [`Acquired::Pair`] can lend them
/// (sources that read pairs from storage: [`DirSource`], a live run's recording).
///
/// ```
/// use image::RgbImage;
/// use sightline_track::{Acquired, PairBuffer};
/// let mut buf = PairBuffer::default();
/// match buf.keep(RgbImage::new(4, 3), RgbImage::new(4, 3)) {
///     Acquired::Pair { left, right, truth } => {
///         assert_eq!((left.dimensions(), right.dimensions(), truth), ((4, 3), (4, 3), None));
///     }
///     Acquired::Unreadable(m) => panic!("{m}"),
/// }
/// ```
#[derive(Debug, Default)]
pub struct PairBuffer {
    left: RgbImage,
    right: RgbImage,
}

impl PairBuffer {
    /// Keeps `left` and `right` (the previous pair is dropped) and lends them as a pair
    /// without ground truth.
    pub fn keep(&mut self, left: RgbImage, right: RgbImage) -> Acquired<'_> {
        self.left = left;
        self.right = right;
        Acquired::Pair {
            left: &self.left,
            right: &self.right,
            truth: None,
        }
    }
}

/// A source of stereo pairs, one per sample `k`.
///
/// `head` is the pose of the right (chain) camera at the moment of capture: synthetic sources
/// render from it; recorded sources ignore it.
pub trait FrameSource {
    /// The pair for sample `k` (k = 0, 1, … in order).
    fn acquire(&mut self, k: usize, head: &CameraPose) -> Result<Acquired<'_>>;
    /// The pair of frame `k` exposed at time `t` (s), for a loop whose images are not taken at
    /// the sample instants (a latency; `TrackOptions::latency`): synthetic sources show the
    /// world at `t`; recorded ones have no other instant than their frame's (the default:
    /// [`FrameSource::acquire`]).
    fn acquire_at(&mut self, k: usize, t: f64, head: &CameraPose) -> Result<Acquired<'_>> {
        let _ = t;
        self.acquire(k, head)
    }
    /// How many pairs the source has (`None` = unbounded).
    fn len(&self) -> Option<usize>;
    /// Whether the source is known to be empty.
    fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
}

/// A rendered scene: the target sphere on its path, rendered from the head's current pose.
pub struct SceneSource {
    /// The renderer (rig, backdrop, light, sensor).
    pub renderer: StereoRenderer,
    /// Target path in the base frame.
    pub path: TargetPath,
    /// Target radius (m).
    pub radius: f64,
    /// Target colour.
    pub color: [u8; 3],
    /// Hidden frames, inclusive intervals.
    pub occlusions: Vec<(u64, u64)>,
    /// Sample time (s): frame k shows the target at t = k·T.
    pub sample_time: f64,
    left: RgbImage,
    right: RgbImage,
}

impl SceneSource {
    /// A scene source; image buffers are allocated once here.
    pub fn new(
        renderer: StereoRenderer,
        path: TargetPath,
        radius: f64,
        color: [u8; 3],
        occlusions: Vec<(u64, u64)>,
        sample_time: f64,
    ) -> Self {
        let l = renderer.ray_map(sightline_scene::Side::Left);
        let r = renderer.ray_map(sightline_scene::Side::Right);
        let left = RgbImage::new(l.width(), l.height());
        let right = RgbImage::new(r.width(), r.height());
        Self {
            renderer,
            path,
            radius,
            color,
            occlusions,
            sample_time,
            left,
            right,
        }
    }

    /// Whether the target is hidden in frame `k`.
    pub fn hidden(&self, k: u64) -> bool {
        self.occlusions.iter().any(|&(a, b)| (a..=b).contains(&k))
    }

    /// The last rendered pair (left, right).
    pub fn images(&self) -> (&RgbImage, &RgbImage) {
        (&self.left, &self.right)
    }
}

impl FrameSource for SceneSource {
    fn acquire(&mut self, k: usize, head: &CameraPose) -> Result<Acquired<'_>> {
        self.acquire_at(k, k as f64 * self.sample_time, head)
    }

    /// Frame `k` (its noise and occlusion) with the target where it is at `t`.
    fn acquire_at(&mut self, k: usize, t: f64, head: &CameraPose) -> Result<Acquired<'_>> {
        let p = self.path.point(t);
        let visible = !self.hidden(k as u64);
        let sphere = Sphere {
            center: p,
            radius: self.radius,
            color: self.color,
        };
        self.renderer.render_pair(
            head,
            visible.then_some(&sphere),
            k as u64,
            &mut self.left,
            &mut self.right,
        )?;
        Ok(Acquired::Pair {
            left: &self.left,
            right: &self.right,
            truth: Some(Truth { target: p, visible }),
        })
    }

    fn len(&self) -> Option<usize> {
        None
    }
}

/// Image extensions a [`DirSource`] reads.
pub const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "bmp"];

/// Two folders of images paired by sorted file name (the paper's offline mode).
pub struct DirSource {
    left_files: Vec<PathBuf>,
    right_files: Vec<PathBuf>,
    expected: Option<(u32, u32)>,
    pair: PairBuffer,
}

fn list_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|source| TrackError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut v = Vec::new();
    for e in rd {
        let e = e.map_err(|source| TrackError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let p = e.path();
        let ok = p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| IMAGE_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()));
        if ok {
            v.push(p);
        }
    }
    v.sort();
    if v.is_empty() {
        return Err(TrackError::NoImages {
            path: dir.to_path_buf(),
        });
    }
    Ok(v)
}

impl DirSource {
    /// Lists both folders (files with [`IMAGE_EXTENSIONS`], sorted by name). A missing folder,
    /// an empty folder or different counts are errors naming the folder(s). `expected` is the
    /// image size the rig was calibrated for: a pair of another size is an unreadable frame.
    pub fn new(left_dir: &Path, right_dir: &Path, expected: Option<(u32, u32)>) -> Result<Self> {
        let left_files = list_images(left_dir)?;
        let right_files = list_images(right_dir)?;
        if left_files.len() != right_files.len() {
            return Err(TrackError::CountMismatch {
                left: left_dir.to_path_buf(),
                right: right_dir.to_path_buf(),
                n_left: left_files.len(),
                n_right: right_files.len(),
            });
        }
        Ok(Self {
            left_files,
            right_files,
            expected,
            pair: PairBuffer::default(),
        })
    }

    /// The paired file names.
    pub fn files(&self) -> impl Iterator<Item = (&Path, &Path)> {
        self.left_files
            .iter()
            .zip(&self.right_files)
            .map(|(a, b)| (a.as_path(), b.as_path()))
    }
}

fn load(path: &Path) -> std::result::Result<RgbImage, String> {
    // The project's loader: a truncated JPEG/PNG is an unreadable frame, not grey filler; its
    // messages already name the file.
    let img = sightline_vision::image_io::load_rgb(path).map_err(|e| e.to_string())?;
    if img.width() == 0 || img.height() == 0 {
        return Err(format!("{}: zero-size image", path.display()));
    }
    Ok(img)
}

impl FrameSource for DirSource {
    fn acquire(&mut self, k: usize, _head: &CameraPose) -> Result<Acquired<'_>> {
        let (Some(lf), Some(rf)) = (self.left_files.get(k), self.right_files.get(k)) else {
            return Ok(Acquired::Unreadable(format!("no image pair #{k}")));
        };
        let l = match load(lf) {
            Ok(i) => i,
            Err(m) => return Ok(Acquired::Unreadable(m)),
        };
        let r = match load(rf) {
            Ok(i) => i,
            Err(m) => return Ok(Acquired::Unreadable(m)),
        };
        if l.dimensions() != r.dimensions() {
            return Ok(Acquired::Unreadable(format!(
                "{} is {}×{} but {} is {}×{}",
                lf.display(),
                l.width(),
                l.height(),
                rf.display(),
                r.width(),
                r.height()
            )));
        }
        if let Some((w, h)) = self.expected
            && l.dimensions() != (w, h)
        {
            return Ok(Acquired::Unreadable(format!(
                "{} is {}×{}, the rig is calibrated for {w}×{h}",
                lf.display(),
                l.width(),
                l.height()
            )));
        }
        Ok(self.pair.keep(l, r))
    }

    fn len(&self) -> Option<usize> {
        Some(self.left_files.len())
    }
}
