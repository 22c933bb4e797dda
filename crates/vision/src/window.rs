//! Search windows: once the target is locked, segment only a window around its predicted blob
//! ([`crate::Segmenter::detect_window`]).
//!
//! # What "inside" means, and the equality it buys
//! A blob lies **inside** a window when its bounding box does: `x ≤ bx`, `bx + bw ≤ x + width`,
//! and the same for y (touching the window's edge is inside). For such a blob the windowed
//! detection is *exactly* the full-frame one: the segmenter labels the window grown by one pixel
//! (so that a component crossing the window's edge is seen to cross it) and, with morphology,
//! thresholds a region grown further by [`crate::Morphology::reach`] (so that the mask inside is
//! the full frame's, bit for bit); every statistic is summed in frame coordinates. It then
//! reports exactly the full-frame blobs that lie inside the window, in the same order and with
//! the same values (only [`crate::Blob::label`], an index into the list, differs), and its
//! policy picks the full-frame choice whenever that one lies inside. Components cut by the
//! window's edge are never reported (a cut piece is not the blob).

/// A rectangle of pixels, `x..x + width` × `y..y + height` (x right, y down, frame coordinates).
///
/// ```
/// use sightline_vision::Window;
/// let w = Window::around([100, 50, 20, 10], 8); // a blob's bbox grown by 8 px
/// assert_eq!(w, Window::new(92, 42, 36, 26));
/// assert!(w.contains_bbox([100, 50, 20, 10]) && w.contains_bbox([92, 42, 36, 26]));
/// assert!(!w.contains_bbox([91, 42, 2, 2]));
/// // Clipped to a 120×60 frame; a window entirely outside it is empty.
/// assert_eq!(w.clip(120, 60), Some(Window::new(92, 42, 28, 18)));
/// assert_eq!(Window::new(500, 0, 10, 10).clip(120, 60), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Window {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Window {
    /// A window from its corner and size.
    pub const fn new(x: u32, y: u32, width: u32, height: u32) -> Window {
        Window {
            x,
            y,
            width,
            height,
        }
    }

    /// The whole `width`×`height` frame.
    pub const fn full(width: u32, height: u32) -> Window {
        Window::new(0, 0, width, height)
    }

    /// A bounding box `[x, y, w, h]` (as [`crate::Blob::bbox`]) grown by `margin` pixels on
    /// every side (not below 0; clip to the frame with [`Window::clip`], which the segmenter
    /// does).
    pub fn around(bbox: [u32; 4], margin: u32) -> Window {
        let [x, y, w, h] = bbox;
        let (x0, y0) = (x.saturating_sub(margin), y.saturating_sub(margin));
        let x1 = x.saturating_add(w).saturating_add(margin);
        let y1 = y.saturating_add(h).saturating_add(margin);
        Window::new(x0, y0, x1 - x0, y1 - y0)
    }

    /// A `size = [w, h]` window centred on a predicted position (pixels, e.g. the last centroid
    /// plus its velocity), its corner rounded down and held at 0.
    ///
    /// ```
    /// use sightline_vision::Window;
    /// assert_eq!(Window::centred([50.4, 20.0], [20, 10]), Window::new(40, 15, 20, 10));
    /// assert_eq!(Window::centred([-30.0, f64::NAN], [20, 10]), Window::new(0, 0, 20, 10));
    /// ```
    pub fn centred(centre: [f64; 2], size: [u32; 2]) -> Window {
        let corner = |c: f64, s: u32| {
            let v = (c - s as f64 / 2.0).floor();
            // NaN and negative corners go to 0; `as` saturates large values.
            if v > 0.0 { v as u32 } else { 0 }
        };
        Window::new(
            corner(centre[0], size[0]),
            corner(centre[1], size[1]),
            size[0],
            size[1],
        )
    }

    /// The part inside a `width`×`height` frame, or `None` if there is none.
    pub fn clip(&self, width: u32, height: u32) -> Option<Window> {
        let x1 = self.x.saturating_add(self.width).min(width);
        let y1 = self.y.saturating_add(self.height).min(height);
        (self.x < x1 && self.y < y1).then(|| Window::new(self.x, self.y, x1 - self.x, y1 - self.y))
    }

    /// Whether a bounding box `[x, y, w, h]` lies inside (edges included; see the module doc).
    pub fn contains_bbox(&self, bbox: [u32; 4]) -> bool {
        let [x, y, w, h] = bbox.map(u64::from);
        let (wx, wy) = (self.x as u64, self.y as u64);
        x >= wx && y >= wy && x + w <= wx + self.width as u64 && y + h <= wy + self.height as u64
    }

    /// Number of pixels.
    pub fn area(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// Grown by `r` on every side and clipped to the frame (`self` must lie inside it).
    pub(crate) fn grow(&self, r: u32, width: u32, height: u32) -> Window {
        let x0 = self.x.saturating_sub(r);
        let y0 = self.y.saturating_sub(r);
        let x1 = self
            .x
            .saturating_add(self.width)
            .saturating_add(r)
            .min(width);
        let y1 = self
            .y
            .saturating_add(self.height)
            .saturating_add(r)
            .min(height);
        Window::new(x0, y0, x1 - x0, y1 - y0)
    }

    /// `self` in the coordinates of `outer` (which must contain it).
    pub(crate) fn relative_to(&self, outer: Window) -> Window {
        Window::new(self.x - outer.x, self.y - outer.y, self.width, self.height)
    }
}
