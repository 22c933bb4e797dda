//! The seam the tracking loop uses: an image in, at most one blob out.

use crate::{Blob, ColorSpec, Segmenter, SelectPolicy, VisionError, Window};

/// The outcome of [`Detector::detect_in_window`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowedBlob {
    /// The blob found (`None`: none in the window nor, after the fall-back, in the frame).
    pub blob: Option<Blob>,
    /// True when the window held no blob (or did not meet the frame) and the whole frame was
    /// searched instead.
    pub fell_back: bool,
}

/// Image → at most one blob: the seam the tracking loop uses.
pub trait Detector {
    /// Detects the target in an RGB image; `Ok(None)` when there is none (a normal result).
    fn detect(&mut self, image: &image::RgbImage) -> Result<Option<Blob>, VisionError>;

    /// Detects the target inside `window` (e.g. around the blob predicted from the previous
    /// frame), falling back to the whole frame when the window holds none. The default searches
    /// the whole frame and reports a fall-back; [`BlobDetector`] segments only the window
    /// (see [`Segmenter::detect_window`] for the exactness guarantee).
    fn detect_in_window(
        &mut self,
        image: &image::RgbImage,
        window: Window,
    ) -> Result<WindowedBlob, VisionError> {
        let _ = window;
        Ok(WindowedBlob {
            blob: self.detect(image)?,
            fell_back: true,
        })
    }
}

/// A [`Segmenter`] plus a [`SelectPolicy`]: the standard [`Detector`].
///
/// ```
/// use sightline_vision::{BlobDetector, ColorSpec, Detector, SelectPolicy, Window};
/// let spec = ColorSpec::parse(&["20,100,100:35,255,255"], false).unwrap();
/// let mut det = BlobDetector::new(spec, SelectPolicy::Largest);
/// // A 40×30 frame with a yellow 3×3 square at x = 30..=32, y = 5..=7.
/// let img = image::RgbImage::from_fn(40, 30, |x, y| {
///     if (30..33).contains(&x) && (5..8).contains(&y) { image::Rgb([250, 220, 20]) } else { image::Rgb([0, 0, 0]) }
/// });
/// let full = det.detect(&img).unwrap().unwrap();
/// let near = det.detect_in_window(&img, Window::around(full.bbox, 2)).unwrap();
/// assert!(!near.fell_back);
/// assert_eq!(near.blob.unwrap().centroid, full.centroid);
/// let far = det.detect_in_window(&img, Window::new(0, 0, 10, 10)).unwrap(); // nothing there
/// assert!(far.fell_back && far.blob.unwrap().centroid == [31.0, 6.0]);
/// ```
#[derive(Debug, Clone)]
pub struct BlobDetector {
    /// The segmenter (its channel order should be RGB for `image::RgbImage` input).
    pub segmenter: Segmenter,
    /// How to pick the blob.
    pub policy: SelectPolicy,
}

impl BlobDetector {
    /// A detector for `spec` with default options and the given policy.
    pub fn new(spec: ColorSpec, policy: SelectPolicy) -> Self {
        BlobDetector {
            segmenter: Segmenter::new(spec),
            policy,
        }
    }
}

impl Detector for BlobDetector {
    fn detect(&mut self, image: &image::RgbImage) -> Result<Option<Blob>, VisionError> {
        let (w, h) = image.dimensions();
        let policy = self.policy;
        Ok(self
            .segmenter
            .detect_rgb(image.as_raw(), w, h, &policy)?
            .selected)
    }

    fn detect_in_window(
        &mut self,
        image: &image::RgbImage,
        window: Window,
    ) -> Result<WindowedBlob, VisionError> {
        let (w, h) = image.dimensions();
        let policy = self.policy;
        let d = self.segmenter.detect_window(
            image.as_raw(),
            w,
            h,
            crate::ChannelOrder::Rgb,
            &policy,
            window,
        )?;
        Ok(WindowedBlob {
            blob: d.detection.selected,
            fell_back: d.fell_back,
        })
    }
}
