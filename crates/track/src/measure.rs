//! Stereo pair → target position → reference direction (the paper's V_s).

use image::RgbImage;
use nalgebra::Vector3;
use sightline_camera::{StereoRig, TriangulateOptions, Triangulation, triangulate};
use sightline_vision::{
    Blob, BlobDetector, ColorSpec, Detector, Segmenter, SegmenterOptions, SelectPolicy,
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
}

/// The vision front end of the loop: detect the target in both images (any
/// [`sightline_vision::Detector`]; by default HSV segmentation with a blob selection policy),
/// triangulate the two centroids (refined, through the full distortion model) and return `V_s`.
pub struct Localizer {
    /// The stereo rig.
    pub rig: StereoRig,
    detector: Box<dyn Detector + Send>,
    /// Triangulation options (default: refined, 2 px epipolar gate).
    pub options: TriangulateOptions,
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
        }
    }

    /// Measures one pair; a detector error (e.g. an image of the wrong size) means no blob in
    /// that image (the loop treats the frame as lost).
    pub fn measure(&mut self, left: &RgbImage, right: &RgbImage) -> Measurement {
        let bl = self.detector.detect(left).ok().flatten();
        let br = self.detector.detect(right).ok().flatten();
        self.measure_blobs(bl, br)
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
