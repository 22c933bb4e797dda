//! Blobs (8-connected components of a mask), whole-mask moments, and blob selection.

/// Binary moments of a whole mask, equal to `cv2.moments(mask, binaryImage=True)`'s
/// `m00`, `m10`, `m01` (every non-zero pixel counts 1; pixel centres at integer coordinates,
/// x to the right, y down, origin at the centre of the top-left pixel).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct MaskMoments {
    /// Number of mask pixels (exact).
    pub count: u64,
    /// Zeroth moment (= `count` as f64).
    pub m00: f64,
    /// Σ x over mask pixels (exact up to 2⁵³).
    pub m10: f64,
    /// Σ y over mask pixels.
    pub m01: f64,
}

impl MaskMoments {
    /// From exact integer sums.
    pub fn from_sums(count: u64, sum_x: u64, sum_y: u64) -> Self {
        MaskMoments {
            count,
            m00: count as f64,
            m10: sum_x as f64,
            m01: sum_y as f64,
        }
    }

    /// Centroid `(m10/m00, m01/m00)` in pixels, or `None` for an empty mask.
    pub fn centroid(&self) -> Option<[f64; 2]> {
        (self.count > 0).then(|| [self.m10 / self.m00, self.m01 / self.m00])
    }
}

/// One 8-connected component of a mask.
///
/// Coordinates are in pixels, x right, y down, pixel centres at integers (as OpenCV).
/// Invariants: `area >= 1`; `bbox = [x, y, w, h]` with `w, h >= 1` encloses every pixel and
/// the centroid; `mu20, mu02 >= 0`; `mu20·mu02 >= mu11²`; the areas of all blobs of a mask
/// add up to its pixel count.
///
/// ```
/// use sightline_vision::{ColorSpec, SelectPolicy, Segmenter};
/// // An L-shaped blob and a diagonal pair (8-connected, so one component each).
/// #[rustfmt::skip]
/// let mask = [
///     255, 0,   0, 0, 255,
///     255, 0,   0, 255, 0,
///     255, 255, 0, 0,   0,
/// ];
/// let mut seg = Segmenter::new(ColorSpec::parse(&["0,0,0:179,255,255"], false).unwrap());
/// let d = seg.detect_mask(&mask, 5, 3, &SelectPolicy::Largest).unwrap();
/// assert_eq!(d.blobs.len(), 2);
/// assert_eq!(d.blobs.iter().map(|b| b.area as u64).sum::<u64>(), d.moments.count);
/// for b in d.blobs {
///     let [x, y, w, h] = b.bbox.map(f64::from);
///     assert!(b.centroid[0] >= x && b.centroid[0] <= x + w - 1.0);
///     assert!(b.centroid[1] >= y && b.centroid[1] <= y + h - 1.0);
///     assert!(b.mu20 >= 0.0 && b.mu02 >= 0.0 && b.mu20 * b.mu02 >= b.mu11 * b.mu11);
/// }
/// let l = d.selected.unwrap();
/// assert_eq!((l.area, l.bbox, l.centroid), (4, [0, 0, 2, 3], [0.25, 1.25]));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Blob {
    /// Index of the component in [`crate::Detection::blobs`] (in raster order of first pixel).
    pub label: u32,
    /// Number of pixels (`connectedComponentsWithStats` `CC_STAT_AREA`).
    pub area: u32,
    /// Binary-moment centroid (m10/m00, m01/m00), equal to OpenCV's component centroid.
    pub centroid: [f64; 2],
    /// Bounding box `[x, y, w, h]` (`CC_STAT_LEFT, TOP, WIDTH, HEIGHT`).
    pub bbox: [u32; 4],
    /// Central second moment Σ(x − x̄)² (pixels², unnormalised, as `cv2.moments` `mu20`).
    pub mu20: f64,
    /// Central second moment Σ(x − x̄)(y − ȳ).
    pub mu11: f64,
    /// Central second moment Σ(y − ȳ)².
    pub mu02: f64,
    /// Boundary length in pixels: the length of the marching-squares contour (the iso-line
    /// between pixel centres of the component and its background, holes included), i.e.
    /// `0.7071·crack + 0.2929·straight` where `crack` counts pixel edges between the component
    /// and background and `straight` counts 2×2 windows split into two straight halves.
    /// A single pixel has 2√2 ≈ 2.83, an s×s square 4s − 4 + 2√2.
    pub perimeter: f64,
    /// `4π·(area − ½)/perimeter²`: ≈ 0.9 for a digital disc of radius ≥ 10 px (the contour of
    /// a digitised circle is ~5 % longer than the circle), π/4 for a square, → 0 for
    /// thin or ragged shapes (`area − ½` is the area enclosed by that contour for a blob
    /// without holes).
    pub circularity: f64,
    /// `area / (w·h)` of the bounding box: π/4 ≈ 0.785 for a disc, 1 for an axis-aligned box.
    pub fill: f64,
    /// `sqrt(λmin/λmax)` of the second-moment matrix: 1 for a disc or square, → 0 for a line.
    pub axis_ratio: f64,
}

impl Blob {
    /// The score the [`SelectPolicy::Ball`] maximises: `area · min(circularity, 1)³`.
    ///
    /// The cube lets shape dominate: a disc (circularity ≈ 0.8–0.95) beats a bar or a ragged
    /// patch (≤ 0.4) of up to ~8× its area. Elongation ([`Blob::axis_ratio`]) is deliberately
    /// not used: balls seen through wide-angle lenses image as ellipses (axis ratio 0.65–0.9 in
    /// `data/robocup-msl-yellow-ball`).
    pub fn ball_score(&self) -> f64 {
        self.area as f64 * self.circularity.min(1.0).powi(3)
    }
}

/// How to pick one blob among the components of a mask.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum SelectPolicy {
    /// The blob with the largest area (ties: the first in raster order).
    #[default]
    Largest,
    /// The most ball-like blob: maximum [`Blob::ball_score`].
    Ball,
    /// The blob whose centroid is nearest (Euclidean) to `(x, y)`, e.g. the previous position.
    Nearest {
        /// Previous x in pixels.
        x: f64,
        /// Previous y in pixels.
        y: f64,
    },
}

impl SelectPolicy {
    /// Picks one blob, or `None` when `blobs` is empty.
    pub fn select(&self, blobs: &[Blob]) -> Option<Blob> {
        let key = |b: &Blob| -> f64 {
            match *self {
                SelectPolicy::Largest => b.area as f64,
                SelectPolicy::Ball => b.ball_score(),
                SelectPolicy::Nearest { x, y } => {
                    -((b.centroid[0] - x).powi(2) + (b.centroid[1] - y).powi(2))
                }
            }
        };
        let mut best: Option<(f64, &Blob)> = None;
        for b in blobs {
            let k = key(b);
            if best.is_none_or(|(bk, _)| k > bk) {
                best = Some((k, b));
            }
        }
        best.map(|(_, b)| *b)
    }
}

impl std::str::FromStr for SelectPolicy {
    type Err = crate::VisionError;

    /// `largest`, `ball`, or `nearest:X,Y` (finite pixel coordinates). The error
    /// ([`crate::VisionError::BadPolicy`]) names the text.
    ///
    /// ```
    /// use sightline_vision::SelectPolicy;
    /// assert_eq!("nearest:3,4.5".parse::<SelectPolicy>().unwrap(), SelectPolicy::Nearest { x: 3.0, y: 4.5 });
    /// let e = "biggest".parse::<SelectPolicy>().unwrap_err();
    /// assert_eq!(e.to_string(), r#""biggest": expected largest, ball or nearest:X,Y"#);
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || crate::VisionError::BadPolicy {
            text: s.to_string(),
            reason: "expected largest, ball or nearest:X,Y".into(),
        };
        match s {
            "largest" => Ok(SelectPolicy::Largest),
            "ball" => Ok(SelectPolicy::Ball),
            _ => {
                let rest = s.strip_prefix("nearest:").ok_or_else(bad)?;
                let (x, y) = rest.split_once(',').ok_or_else(bad)?;
                let x: f64 = x.trim().parse().map_err(|_| bad())?;
                let y: f64 = y.trim().parse().map_err(|_| bad())?;
                if !(x.is_finite() && y.is_finite()) {
                    return Err(bad());
                }
                Ok(SelectPolicy::Nearest { x, y })
            }
        }
    }
}
