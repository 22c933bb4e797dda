//! Stereo pair → target position → reference direction (the paper's V_s).

use image::RgbImage;
use nalgebra::Vector3;
use sightline_camera::{StereoRig, TriangulateOptions, Triangulation, triangulate};
use sightline_vision::{
    Blob, BlobDetector, ColorSpec, Detector, Segmenter, SegmenterOptions, SelectPolicy, Window,
};

use crate::error::{Result, TrackError};

/// Why no reference could be measured from a frame.
#[derive(Debug, Clone, PartialEq)]
pub enum LostReason {
    /// The frame could not be read (message names the file).
    Unreadable(String),
    /// No blob in the left image.
    NoBlobLeft,
    /// No blob in the right image.
    NoBlobRight,
    /// No blob in either image.
    NoBlobs,
    /// Both blobs found but the triangulation is not valid (behind a camera, epipolar).
    Invalid(sightline_camera::InvalidReason),
    /// The frame's measurement is still in the delay line (first `delay` samples).
    Delayed,
}

impl std::fmt::Display for LostReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LostReason::Unreadable(m) => write!(f, "unreadable frame: {m}"),
            LostReason::NoBlobLeft => f.write_str("no blob in the left image"),
            LostReason::NoBlobRight => f.write_str("no blob in the right image"),
            LostReason::NoBlobs => f.write_str("no blob in either image"),
            LostReason::Invalid(r) => write!(f, "{r}"),
            LostReason::Delayed => f.write_str("no measurement yet (delay line filling)"),
        }
    }
}

/// What one stereo pair says about the target.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Selected blob in the left image.
    pub left: Option<Blob>,
    /// Selected blob in the right image.
    pub right: Option<Blob>,
    /// The triangulation of both centroids, when both blobs exist.
    pub triangulation: Option<Triangulation>,
    /// Unit `V_s / |V_s|` in the right camera frame, when the triangulation is valid.
    pub direction_camera: Option<Vector3<f64>>,
    /// Why there is no direction.
    pub lost: Option<LostReason>,
}

impl Measurement {
    /// A measurement of an unreadable frame.
    pub fn unreadable(msg: String) -> Self {
        Self {
            left: None,
            right: None,
            triangulation: None,
            direction_camera: None,
            lost: Some(LostReason::Unreadable(msg)),
        }
    }

    /// The measurement's cells of the trace, in the order of the first 13
    /// [`crate::EXTRA_COLUMNS`] (`found_left, found_right, cx_left, cy_left, cx_right,
    /// cy_right, valid, vs_x, vs_y, vs_z, meas_x, meas_y, meas_z`): flags as 1/0, centroids (px),
    /// `V_s` (m, right camera) of a valid triangulation, and `base`, the measured direction in
    /// the base frame. A cell with nothing to say is `None`; the flags are always there.
    ///
    /// ```
    /// use sightline_track::Measurement;
    /// let cells = Measurement::unreadable("bad".into()).cells(None);
    /// assert_eq!(&cells[..2], &[Some(0.0), Some(0.0)]); // found_left, found_right
    /// assert_eq!(cells[6], Some(0.0)); // valid
    /// assert!(cells.iter().enumerate().all(|(i, c)| c.is_some() == [0, 1, 6].contains(&i)));
    /// ```
    pub fn cells(&self, base: Option<Vector3<f64>>) -> [Option<f64>; 13] {
        let flag = |x: bool| Some(if x { 1.0 } else { 0.0 });
        let tri = self.triangulation.as_ref().filter(|t| t.valid);
        [
            flag(self.left.is_some()),
            flag(self.right.is_some()),
            self.left.map(|b| b.centroid[0]),
            self.left.map(|b| b.centroid[1]),
            self.right.map(|b| b.centroid[0]),
            self.right.map(|b| b.centroid[1]),
            flag(tri.is_some()),
            tri.map(|t| t.point_right.x),
            tri.map(|t| t.point_right.y),
            tri.map(|t| t.point_right.z),
            base.map(|v| v.x),
            base.map(|v| v.y),
            base.map(|v| v.z),
        ]
    }
}

/// The search window of a locked [`Localizer`] (issue 11, "Speed"): after a detection, the
/// next image of the same camera is segmented only in the blob's bounding box grown by
/// `max(w, h) · scale + margin` pixels on every side (clipped to the frame); when the window
/// holds no whole blob (none there, or the blob crosses the window's edge and may be cut) the
/// whole frame is segmented instead.
///
/// Whenever the full frame's choice lies inside the window, the windowed detection is the full
/// frame's, bit for bit (blob, centroid, area, moments; see [`sightline_vision::Window`]'s
/// module doc; only [`Blob::label`], an index into the blob list, differs). It differs only
/// when the policy's full-frame choice lies outside the window while another blob lies inside:
/// the localiser then keeps following the blob it locked on (a tracker's choice).
///
/// ```
/// use sightline_track::SearchWindow;
/// let w = SearchWindow::default(); // half the blob's size plus 16 px on every side
/// assert_eq!(w.window([100, 50, 20, 10]), sightline_vision::Window::new(74, 24, 72, 62));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchWindow {
    /// Growth per pixel of the bbox's larger side (default 0.5).
    pub scale: f64,
    /// Fixed growth in pixels (default 16: the motion allowance of a tracker between frames).
    pub margin: u32,
}

impl Default for SearchWindow {
    fn default() -> Self {
        SearchWindow {
            scale: 0.5,
            margin: 16,
        }
    }
}

impl SearchWindow {
    /// The window around a blob's bounding box `[x, y, w, h]` (not clipped; the segmenter
    /// clips it to the frame). A non-finite or negative `scale` counts as 0.
    pub fn window(&self, bbox: [u32; 4]) -> Window {
        let side = bbox[2].max(bbox[3]) as f64 * self.scale;
        // `as` saturates; NaN → 0.
        let grow = if side > 0.0 { side.floor() as u32 } else { 0 };
        Window::around(bbox, grow.saturating_add(self.margin))
    }
}

/// How the last image of one camera was searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Search {
    /// The whole frame (no lock, or the window is off).
    Full,
    /// Only the window (the blob was found there).
    Window(Window),
    /// The window held no whole blob; the whole frame was searched.
    FellBack(Window),
}

/// The vision front end of the loop: detect the target in both images (any
/// [`sightline_vision::Detector`]; by default HSV segmentation with a blob selection policy),
/// triangulate the two centroids (refined, through the full distortion model) and return `V_s`.
///
/// With [`Localizer::window`] set, [`Localizer::measure`] segments each camera's image in a
/// window around that camera's last blob ([`SearchWindow`]); [`Localizer::try_measure`] always
/// segments whole frames.
pub struct Localizer {
    /// The stereo rig.
    pub rig: StereoRig,
    detector: Box<dyn Detector + Send>,
    /// Triangulation options (default: refined, 2 px epipolar gate).
    pub options: TriangulateOptions,
    /// The search window once locked; `None` (the default of [`Localizer::new`]): whole frames.
    pub window: Option<SearchWindow>,
    /// Per camera (left, right): the bbox of the last blob found by [`Localizer::measure`].
    locked: [Option<[u32; 4]>; 2],
    /// Per camera: how the last image was searched.
    searched: [Search; 2],
}

impl Localizer {
    /// A localiser segmenting `spec` and selecting a blob with `policy` (blobs smaller than
    /// `min_area` pixels are ignored).
    pub fn new(
        rig: StereoRig,
        spec: ColorSpec,
        policy: SelectPolicy,
        min_area: u32,
    ) -> Result<Self> {
        let segmenter = Segmenter::with_options(
            spec,
            SegmenterOptions {
                min_area,
                ..Default::default()
            },
        )
        .map_err(|source| TrackError::Vision {
            what: "colour ranges".into(),
            source,
        })?;
        Ok(Self::with_detector(
            rig,
            Box::new(BlobDetector { segmenter, policy }),
        ))
    }

    /// A localiser with any detector (the same detector is applied to both images).
    pub fn with_detector(rig: StereoRig, detector: Box<dyn Detector + Send>) -> Self {
        Self {
            rig,
            detector,
            options: TriangulateOptions::default(),
            window: None,
            locked: [None; 2],
            searched: [Search::Full; 2],
        }
    }

    /// The same localiser searching windows once locked ([`Localizer::window`]).
    pub fn with_window(mut self, window: Option<SearchWindow>) -> Self {
        self.window = window;
        self
    }

    /// How the last images of [`Localizer::measure`] were searched (left, right).
    pub fn searched(&self) -> [Search; 2] {
        self.searched
    }

    /// Forgets the lock: the next images are searched whole.
    pub fn unlock(&mut self) {
        self.locked = [None; 2];
    }

    /// Measures one pair; a detector error (e.g. an image of the wrong size) means no blob in
    /// that image (the loop treats the frame as lost). With [`Localizer::window`] set, each
    /// image is searched around its camera's last blob first (see [`SearchWindow`]).
    pub fn measure(&mut self, left: &RgbImage, right: &RgbImage) -> Measurement {
        let bl = self.detect_camera(0, left);
        let br = self.detect_camera(1, right);
        self.measure_blobs(bl, br)
    }

    /// One camera's detection, windowed when locked; updates the lock.
    fn detect_camera(&mut self, cam: usize, image: &RgbImage) -> Option<Blob> {
        let (blob, search) = match (self.window, self.locked[cam]) {
            (Some(sw), Some(bbox)) => {
                let win = sw.window(bbox);
                match self.detector.detect_in_window(image, win) {
                    Ok(d) if d.fell_back => (d.blob, Search::FellBack(win)),
                    Ok(d) => (d.blob, Search::Window(win)),
                    Err(_) => (None, Search::FellBack(win)),
                }
            }
            _ => (self.detector.detect(image).ok().flatten(), Search::Full),
        };
        self.searched[cam] = search;
        self.locked[cam] = blob.map(|b| b.bbox);
        blob
    }

    /// Measures one pair; a detector error is returned (a one-shot measurement, e.g.
    /// `sightline locate`, reports it instead of calling the target lost).
    pub fn try_measure(&mut self, left: &RgbImage, right: &RgbImage) -> Result<Measurement> {
        let vision = |source| TrackError::Vision {
            what: "detector".into(),
            source,
        };
        let bl = self.detector.detect(left).map_err(vision)?;
        let br = self.detector.detect(right).map_err(vision)?;
        Ok(self.measure_blobs(bl, br))
    }

    /// Triangulates two detections (either may be missing).
    pub fn measure_blobs(&self, bl: Option<Blob>, br: Option<Blob>) -> Measurement {
        let (l, r) = match (bl, br) {
            (Some(l), Some(r)) => (l, r),
            (None, None) => return self.lost(bl, br, LostReason::NoBlobs),
            (None, _) => return self.lost(bl, br, LostReason::NoBlobLeft),
            (_, None) => return self.lost(bl, br, LostReason::NoBlobRight),
        };
        let t = triangulate(&self.rig, l.centroid, r.centroid, &self.options);
        if !t.valid {
            let reason = t
                .reason
                .unwrap_or(sightline_camera::InvalidReason::NonFinite);
            return Measurement {
                left: bl,
                right: br,
                triangulation: Some(t),
                direction_camera: None,
                lost: Some(LostReason::Invalid(reason)),
            };
        }
        let n = t.point_right.norm();
        let dir = (n > 0.0 && n.is_finite()).then(|| t.point_right / n);
        Measurement {
            left: bl,
            right: br,
            triangulation: Some(t),
            direction_camera: dir,
            lost: dir.is_none().then_some(LostReason::Invalid(
                sightline_camera::InvalidReason::NonFinite,
            )),
        }
    }

    fn lost(&self, l: Option<Blob>, r: Option<Blob>, reason: LostReason) -> Measurement {
        Measurement {
            left: l,
            right: r,
            triangulation: None,
            direction_camera: None,
            lost: Some(reason),
        }
    }
}
