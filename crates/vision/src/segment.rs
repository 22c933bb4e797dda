//! The per-frame segmenter: LUT threshold, moments, connected components, blobs.

use crate::components::Labeller;
use crate::morphology::{self, MorphBuffers};
use crate::threshold::{bit_moments, crop_bits, expand_bits, fused, pack_bits};
use crate::{
    Blob, ChannelOrder, ColorLut, ColorSpec, MaskMoments, Morphology, SelectPolicy, VisionError,
    Window,
};

/// The per-channel-order shorthands of [`Segmenter`] methods whose fourth argument is a
/// [`ChannelOrder`]: `fn name(data, extra…) = method(Order) -> T;` defines
/// `name(&mut self, data, width, height, extra…)` as `self.method(data, width, height,
/// ChannelOrder::Order, extra…)`, one definition for every `_rgb`/`_bgr` method.
macro_rules! channel_order_shorthands {
    ($(
        $(#[$attr:meta])*
        fn $name:ident($data:ident $(, $arg:ident: $ty:ty)*) = $method:ident($order:ident) -> $ret:ty;
    )*) => {$(
        $(#[$attr])*
        pub fn $name(
            &mut self,
            $data: &[u8],
            width: u32,
            height: u32,
            $($arg: $ty,)*
        ) -> Result<$ret, VisionError> {
            self.$method($data, width, height, ChannelOrder::$order $(, $arg)*)
        }
    )*};
}

/// Options of a [`Segmenter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct SegmenterOptions {
    /// Morphology applied to the mask before moments and components.
    pub morphology: Morphology,
    /// Components smaller than this many pixels are dropped from the blob list (they still
    /// count in the whole-mask moments). 0 or 1 keeps everything.
    pub min_area: u32,
}

/// The result of [`Segmenter::detect`]: whole-mask moments, all blobs, the selected one.
#[derive(Debug, Clone, Copy)]
pub struct Detection<'a> {
    /// Moments over the whole (post-morphology) mask.
    pub moments: MaskMoments,
    /// All components with `area >= min_area`, in raster order of their first pixel.
    pub blobs: &'a [Blob],
    /// The blob chosen by the policy (`None` when there is no blob: a normal result).
    pub selected: Option<Blob>,
}

/// The result of [`Segmenter::detect_window`]: the detection and where it was searched.
#[derive(Debug, Clone, Copy)]
pub struct WindowedDetection<'a> {
    /// In the window: the blobs lying inside it (exactly the full-frame blobs that do, see
    /// [`crate::window`]), `moments` of the components lying inside it. After a fall-back: the
    /// full-frame detection.
    pub detection: Detection<'a>,
    /// The window as searched (clipped to the frame), or the whole frame after a fall-back.
    pub searched: Window,
    /// True when the window held no blob (or did not meet the frame) and the whole frame was
    /// searched.
    pub fell_back: bool,
}

/// Colour segmentation of packed 8-bit 3-channel frames with a precomputed 2²⁴-bit table.
///
/// Owns the lookup table and all buffers; after the first frame of a given size, calls do not
/// allocate (buffers only grow). `clone()` shares the (immutable, 2 MiB) table, so a second
/// camera's segmenter costs no second build. One `Segmenter` per thread: it is `Send` but not `Sync`
/// (the byte mask is materialised lazily behind a `&self` accessor).
///
/// ```
/// use sightline_vision::{ColorSpec, SelectPolicy, Segmenter};
/// let spec = ColorSpec::parse(&["20,100,100:35,255,255"], false).unwrap();
/// let mut seg = Segmenter::new(spec);
/// // A 4x3 RGB image with a 2x2 yellow square at x = 1..=2, y = 1..=2.
/// let mut img = vec![0u8; 4 * 3 * 3];
/// for (x, y) in [(1, 1), (2, 1), (1, 2), (2, 2)] {
///     img[(y * 4 + x) * 3..][..3].copy_from_slice(&[250, 220, 20]);
/// }
/// let m = seg.moments_rgb(&img, 4, 3).unwrap();
/// assert_eq!((m.count, m.centroid()), (4, Some([1.5, 1.5])));
/// let d = seg.detect_rgb(&img, 4, 3, &SelectPolicy::Largest).unwrap();
/// let b = d.selected.unwrap();
/// assert_eq!((b.area, b.bbox, b.centroid), (4, [1, 1, 2, 2], [1.5, 1.5]));
/// ```
#[derive(Debug, Clone)]
pub struct Segmenter {
    spec: ColorSpec,
    lut: std::sync::Arc<ColorLut>,
    options: SegmenterOptions,
    /// The byte mask of the last frame, materialised from `bits` on first request.
    mask: std::cell::OnceCell<Vec<u8>>,
    /// The recycled allocation of `mask`.
    spare: std::cell::RefCell<Vec<u8>>,
    /// The bit-packed mask of `mask_window`.
    bits: Vec<u64>,
    /// The frame region `bits` covers.
    mask_window: Window,
    /// Scratch bits (the crop of a windowed detection).
    crop: Vec<u64>,
    morph: MorphBuffers,
    labeller: Labeller,
    blobs: Vec<Blob>,
}

impl Segmenter {
    /// A segmenter with default options (no morphology, keep all blobs).
    ///
    /// An invalid spec (no ranges, more than [`crate::MAX_RANGES`]) segments nothing beyond
    /// its first 64 boxes; use [`Segmenter::with_options`] to get the error instead.
    pub fn new(spec: ColorSpec) -> Segmenter {
        Self::build(spec, SegmenterOptions::default())
    }

    /// A segmenter with options; validates the spec.
    pub fn with_options(
        spec: ColorSpec,
        options: SegmenterOptions,
    ) -> Result<Segmenter, VisionError> {
        spec.validate()?;
        Ok(Self::build(spec, options))
    }

    fn build(spec: ColorSpec, options: SegmenterOptions) -> Segmenter {
        let lut = std::sync::Arc::new(ColorLut::new(&spec));
        Segmenter {
            spec,
            lut,
            options,
            mask: std::cell::OnceCell::new(),
            spare: std::cell::RefCell::new(Vec::new()),
            bits: Vec::new(),
            mask_window: Window::full(0, 0),
            crop: Vec::new(),
            morph: MorphBuffers::default(),
            labeller: Labeller::default(),
            blobs: Vec::new(),
        }
    }

    /// The colour specification.
    pub fn spec(&self) -> &ColorSpec {
        &self.spec
    }
    /// The lookup table.
    pub fn lut(&self) -> &ColorLut {
        &self.lut
    }
    /// The options.
    pub fn options(&self) -> &SegmenterOptions {
        &self.options
    }
    /// Changes the options (the table is kept).
    pub fn set_options(&mut self, options: SegmenterOptions) {
        self.options = options;
    }

    /// The mask of the last [`Segmenter::threshold`], [`Segmenter::detect`],
    /// [`Segmenter::detect_window`] or [`Segmenter::detect_mask`] (after morphology): one byte
    /// per pixel, 0 or 255, row-major, of the region [`Segmenter::mask_window`] (the whole frame
    /// except after a windowed detection that did not fall back); empty before the first one.
    ///
    /// `detect` keeps the mask bit-packed internally; the bytes are expanded on the first call
    /// of this method after a frame (≈ 0.2 ms for 1024×768), reusing the previous allocation.
    pub fn mask(&self) -> &[u8] {
        self.mask.get_or_init(|| {
            let (w, h) = self.mask_dims();
            let (w, h) = (w as usize, h as usize);
            let mut v = std::mem::take(&mut *self.spare.borrow_mut());
            v.clear();
            v.resize(w * h, 0);
            if w > 0 {
                expand_bits(&self.bits, w, &mut v);
            }
            v
        })
    }

    /// Forgets the byte mask of the previous frame (keeping its allocation).
    fn invalidate_mask(&mut self) {
        if let Some(v) = self.mask.take() {
            *self.spare.get_mut() = v;
        }
    }

    /// `(width, height)` of [`Segmenter::mask`].
    pub fn mask_dims(&self) -> (u32, u32) {
        (self.mask_window.width, self.mask_window.height)
    }

    /// The frame region [`Segmenter::mask`] covers: the whole frame, or after a windowed
    /// detection in the window the window grown by one pixel (clipped to the frame).
    pub fn mask_window(&self) -> Window {
        self.mask_window
    }

    channel_order_shorthands! {
        /// Threshold + whole-mask moments in one fused pass over packed RGB (no mask is written
        /// unless morphology is configured, in which case the moments are of the final mask).
        fn moments_rgb(rgb) = moments(Rgb) -> MaskMoments;
        /// [`Segmenter::moments_rgb`] for packed BGR (OpenCV's `imread` order).
        fn moments_bgr(bgr) = moments(Bgr) -> MaskMoments;
        /// Threshold (packed RGB), morphology, 8-connected components, blob statistics and
        /// selection.
        fn detect_rgb(rgb, policy: &SelectPolicy) = detect(Rgb) -> Detection<'_>;
        /// [`Segmenter::detect_rgb`] for packed BGR.
        fn detect_bgr(bgr, policy: &SelectPolicy) = detect(Bgr) -> Detection<'_>;
        /// [`Segmenter::detect_window`] for packed RGB.
        fn detect_window_rgb(rgb, policy: &SelectPolicy, window: Window)
            = detect_window(Rgb) -> WindowedDetection<'_>;
    }

    /// [`Segmenter::moments_rgb`] with an explicit channel order.
    pub fn moments(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
    ) -> Result<MaskMoments, VisionError> {
        VisionError::check_image(data, width, height, 3)?;
        if !self.options.morphology.is_identity() {
            self.threshold_region(data, width, order, Window::full(width, height));
            return Ok(bit_moments(&self.bits, width as usize));
        }
        let (w, full) = (width as usize, Window::full(width, height));
        let (c, sx, sy) = match order {
            ChannelOrder::Rgb => fused::<false, false>(self.lut.words(), data, w, full, &mut []),
            ChannelOrder::Bgr => fused::<true, false>(self.lut.words(), data, w, full, &mut []),
        };
        Ok(MaskMoments::from_sums(c, sx, sy))
    }

    /// Writes the mask (0/255 per pixel, after morphology) and returns it.
    pub fn threshold(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
    ) -> Result<&[u8], VisionError> {
        VisionError::check_image(data, width, height, 3)?;
        self.threshold_region(data, width, order, Window::full(width, height));
        Ok(self.mask())
    }

    /// Threshold of `region` (inside the checked frame, `frame_w` wide) into the bit-packed
    /// mask, then morphology (on the bits).
    fn threshold_region(&mut self, data: &[u8], frame_w: u32, order: ChannelOrder, region: Window) {
        self.invalidate_mask();
        self.mask_window = region;
        let (w, fw) = (region.width as usize, frame_w as usize);
        self.bits.clear();
        self.bits.resize(w.div_ceil(64) * region.height as usize, 0);
        let lut = self.lut.words();
        match order {
            ChannelOrder::Rgb => fused::<false, true>(lut, data, fw, region, &mut self.bits),
            ChannelOrder::Bgr => fused::<true, true>(lut, data, fw, region, &mut self.bits),
        };
        let m: Morphology = self.options.morphology;
        if !m.is_identity() {
            morphology::apply(
                &mut self.bits,
                w,
                region.height as usize,
                m,
                &mut self.morph,
            );
        }
    }

    /// [`Segmenter::detect_rgb`] with an explicit channel order.
    pub fn detect(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
        policy: &SelectPolicy,
    ) -> Result<Detection<'_>, VisionError> {
        VisionError::check_image(data, width, height, 3)?;
        self.threshold_region(data, width, order, Window::full(width, height));
        let moments = self.components(None);
        Ok(self.detection(moments, policy))
    }

    /// Detection inside `window` first, the whole frame when the window holds no blob: the
    /// per-frame call of a tracker that has locked on its target (a window around the blob
    /// predicted from the previous frames, e.g. [`Window::around`] its last bounding box).
    ///
    /// In the window, the detection lists exactly the full-frame blobs lying inside it (bounding
    /// box inside, edges included), with identical statistics, and the policy chooses among
    /// them: whenever the full-frame choice lies inside the window, the result equals it (see
    /// [`crate::window`] for why; only `label`, an index, differs). `moments` are then those of
    /// the components inside the window. If the window (clipped to the frame) holds no blob of
    /// at least `min_area` pixels, or does not meet the frame, the whole frame is searched and
    /// `fell_back` is true.
    ///
    /// Cost: proportional to the window's area (plus [`Morphology::reach`] around it): ≈ 25 µs
    /// per frame for a ball's window of about 200×160 px instead of ≈ 0.45 ms for the whole
    /// 640×480 frame (`benches/segment.rs`, `pair_640x480_*`).
    ///
    /// ```
    /// use sightline_vision::{ChannelOrder, ColorSpec, Segmenter, SelectPolicy, Window};
    /// let mut seg = Segmenter::new(ColorSpec::parse(&["20,100,100:35,255,255"], false).unwrap());
    /// // 64×48 frame, yellow 4×4 squares at x = 10..14 and x = 40..44 (rows 20..24).
    /// let img: Vec<u8> = (0..64 * 48).flat_map(|i| {
    ///     let (x, y) = (i % 64, i / 64);
    ///     let on = (20..24).contains(&y) && ((10..14).contains(&x) || (40..44).contains(&x));
    ///     if on { [250, 220, 20] } else { [0, 0, 0] }
    /// }).collect();
    /// let full = seg.detect_rgb(&img, 64, 48, &SelectPolicy::Largest).unwrap().blobs.to_vec();
    /// let d = seg
    ///     .detect_window(&img, 64, 48, ChannelOrder::Rgb, &SelectPolicy::Largest, Window::new(36, 16, 12, 12))
    ///     .unwrap();
    /// assert!(!d.fell_back);
    /// assert_eq!(d.detection.blobs.len(), 1);
    /// assert_eq!(d.detection.selected.unwrap().centroid, full[1].centroid);
    /// // A window that cuts the right square holds no whole blob: the frame is searched.
    /// let d = seg
    ///     .detect_window(&img, 64, 48, ChannelOrder::Rgb, &SelectPolicy::Largest, Window::new(42, 16, 12, 12))
    ///     .unwrap();
    /// assert!(d.fell_back && d.detection.blobs.len() == 2);
    /// ```
    pub fn detect_window(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
        policy: &SelectPolicy,
        window: Window,
    ) -> Result<WindowedDetection<'_>, VisionError> {
        VisionError::check_image(data, width, height, 3)?;
        let mut hit = None;
        if let Some(win) = window.clip(width, height) {
            // Label the window grown by one pixel (to see components cross its edge), from a
            // mask thresholded over a region grown by the morphology's reach (exact inside).
            let ring = win.grow(1, width, height);
            let reach = self.options.morphology.reach();
            let region = ring.grow(reach, width, height);
            self.threshold_region(data, width, order, region);
            if region != ring {
                // Keep only the ring's part of the mask.
                self.crop.clear();
                self.crop
                    .resize((ring.width as usize).div_ceil(64) * ring.height as usize, 0);
                let sub = ring.relative_to(region);
                crop_bits(&self.bits, region.width as usize, sub, &mut self.crop);
                self.bits.clear();
                self.bits.extend_from_slice(&self.crop);
                self.mask_window = ring;
            }
            let moments = self.components(Some(win));
            if !self.blobs.is_empty() {
                hit = Some((win, moments));
            }
        }
        if let Some((searched, moments)) = hit {
            return Ok(WindowedDetection {
                detection: self.detection(moments, policy),
                searched,
                fell_back: false,
            });
        }
        let detection = self.detect(data, width, height, order, policy)?;
        Ok(WindowedDetection {
            detection,
            searched: Window::full(width, height),
            fell_back: true,
        })
    }

    /// Components of an external mask (non-zero = foreground), `width·height` bytes; the
    /// mask is copied into the segmenter (no morphology is applied).
    pub fn detect_mask(
        &mut self,
        mask: &[u8],
        width: u32,
        height: u32,
        policy: &SelectPolicy,
    ) -> Result<Detection<'_>, VisionError> {
        VisionError::check_image(mask, width, height, 1)?;
        self.invalidate_mask();
        self.mask_window = Window::full(width, height);
        self.bits.clear();
        self.bits
            .resize((width as usize).div_ceil(64) * height as usize, 0);
        pack_bits(mask, width as usize, &mut self.bits);
        let moments = self.components(None);
        Ok(self.detection(moments, policy))
    }

    /// The blobs of the last detection.
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// The detection of the last labelling: `moments`, the blobs, the policy's choice.
    fn detection(&self, moments: MaskMoments, policy: &SelectPolicy) -> Detection<'_> {
        Detection {
            moments,
            blobs: &self.blobs,
            selected: policy.select(&self.blobs),
        }
    }

    /// Labels `self.bits` (the region `mask_window`); fills `self.blobs`, returns the moments
    /// (see [`Labeller::label`] for `keep`).
    fn components(&mut self, keep: Option<Window>) -> MaskMoments {
        let win = self.mask_window;
        self.labeller.label(
            &self.bits,
            (win.width as usize, win.height as usize),
            (win.x, win.y),
            self.options.min_area,
            keep,
            &mut self.blobs,
        )
    }
}
