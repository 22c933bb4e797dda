//! Colour ranges in 8-bit HSV: inclusive boxes like OpenCV's `inRange`, unions, hue wrap.

use crate::{HueScale, VisionError};
use std::str::FromStr;

/// Maximum number of boxes in one [`ColorSpec`] (each box is one bit of a 64-bit mask in the
/// lookup-table builder).
pub const MAX_RANGES: usize = 64;

/// One inclusive box in 8-bit HSV, as OpenCV's `inRange(hsv, lo, hi)`:
/// a pixel is inside when `lo[c] <= p[c] <= hi[c]` for S and V, and for H when
/// `lo[0] <= h <= hi[0]`, or — if `lo[0] > hi[0]` — when `h >= lo[0] || h <= hi[0]`
/// (the hue interval wraps through 0, for reds: `170,100,100:10,255,255`).
///
/// If `lo[1] > hi[1]` or `lo[2] > hi[2]` the box is empty (as `inRange`); parsing rejects that.
///
/// ```
/// use sightline_vision::HsvRange;
/// let red: HsvRange = "170,100,100:10,255,255".parse().unwrap();
/// assert!(red.contains([175, 200, 200]) && red.contains([3, 200, 200]));
/// assert!(!red.contains([60, 200, 200]) && !red.contains([3, 50, 200]));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct HsvRange {
    /// Low corner (H, S, V), inclusive.
    pub lo: [u8; 3],
    /// High corner (H, S, V), inclusive.
    pub hi: [u8; 3],
}

impl HsvRange {
    /// A box from its corners (no validation; see the type docs for the semantics).
    pub const fn new(lo: [u8; 3], hi: [u8; 3]) -> Self {
        HsvRange { lo, hi }
    }

    /// True when the hue interval wraps through 0 (`lo[0] > hi[0]`).
    pub const fn wraps(&self) -> bool {
        self.lo[0] > self.hi[0]
    }

    /// Whether `hsv` is inside the box (inclusive bounds, hue wrap as documented).
    #[inline]
    pub fn contains(&self, hsv: [u8; 3]) -> bool {
        let [h, s, v] = hsv;
        let h_ok = if self.wraps() {
            h >= self.lo[0] || h <= self.hi[0]
        } else {
            h >= self.lo[0] && h <= self.hi[0]
        };
        h_ok && s >= self.lo[1] && s <= self.hi[1] && v >= self.lo[2] && v <= self.hi[2]
    }
}

impl std::fmt::Display for HsvRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [a, b, c] = self.lo;
        let [d, e, g] = self.hi;
        write!(f, "{a},{b},{c}:{d},{e},{g}")
    }
}

impl FromStr for HsvRange {
    type Err = VisionError;

    /// Parses `"H,S,V:H,S,V"` (low corner, high corner; each value 0..=255, spaces allowed).
    /// Errors name the text and the field (`low S`, `high H`, ...).
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let err = |field: &str, reason: String| VisionError::BadRange {
            text: text.to_string(),
            field: field.to_string(),
            reason,
        };
        let (lo, hi) = text
            .split_once(':')
            .ok_or_else(|| err("format", "expected H,S,V:H,S,V".into()))?;
        let parse = |part: &str, which: &str| -> Result<[u8; 3], VisionError> {
            let items: Vec<&str> = part.split(',').collect();
            if items.len() != 3 {
                return Err(err(
                    which,
                    format!("expected 3 comma-separated values, got {}", items.len()),
                ));
            }
            let mut out = [0u8; 3];
            for (k, (item, name)) in items.iter().zip(["H", "S", "V"]).enumerate() {
                let t = item.trim();
                out[k] = t.parse::<u8>().map_err(|_| {
                    err(
                        &format!("{which} {name}"),
                        format!("{t:?} is not an integer in 0..=255"),
                    )
                })?;
            }
            Ok(out)
        };
        let lo = parse(lo, "low")?;
        let hi = parse(hi, "high")?;
        for (k, name) in [(1, "S"), (2, "V")] {
            if lo[k] > hi[k] {
                return Err(err(
                    &format!("low {name}"),
                    format!("low {} > high {} (empty range)", lo[k], hi[k]),
                ));
            }
        }
        Ok(HsvRange { lo, hi })
    }
}

/// Refuses, on the half hue scale (H ∈ [0, 180)), a hue bound above 180 and a box that matches
/// no hue (`180..=180`); `text` is what the error names.
fn check_hue(r: &HsvRange, text: &str, hue_full: bool) -> Result<(), VisionError> {
    if hue_full {
        return Ok(());
    }
    for (v, field) in [(r.lo[0], "low H"), (r.hi[0], "high H")] {
        if v > 180 {
            return Err(VisionError::BadRange {
                text: text.to_string(),
                field: field.to_string(),
                reason: format!(
                    "{v} is above 180: on the half hue scale (OpenCV's 8-bit HSV) hues are 0..=179; values up to 255 need the full hue scale"
                ),
            });
        }
    }
    if !r.wraps() && r.lo[0] >= 180 {
        return Err(VisionError::BadRange {
            text: text.to_string(),
            field: "low H".to_string(),
            reason:
                "the hue interval 180..=180 matches no hue on the half scale (hues are 0..=179)"
                    .to_string(),
        });
    }
    Ok(())
}

/// A colour: the union of one or more [`HsvRange`] boxes, in one hue encoding.
///
/// With `hue_full == false` hue codes are OpenCV's `COLOR_BGR2HSV` (H ∈ [0, 180)); with
/// `hue_full == true` they are `COLOR_BGR2HSV_FULL` (H ∈ [0, 256)).
///
/// ```
/// use sightline_vision::{ColorSpec, HsvRange};
/// let spec = ColorSpec::parse(&["0,100,100:10,255,255", "170,100,100:179,255,255"], false).unwrap();
/// assert!(spec.contains_hsv([5, 150, 150]) && spec.contains_hsv([175, 150, 150]));
/// assert!(spec.contains_rgb([220, 30, 30]));
/// assert!(!spec.contains_rgb([30, 220, 30]));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct ColorSpec {
    /// The boxes; a pixel matches when it is inside any of them. 1..=[`MAX_RANGES`] entries.
    pub ranges: Vec<HsvRange>,
    /// Hue encoding: `false` = H ∈ [0, 180), `true` = H ∈ [0, 256).
    pub hue_full: bool,
}

impl ColorSpec {
    /// A single-box colour with the half hue scale (H ∈ [0, 180)).
    pub fn single(range: HsvRange) -> Self {
        ColorSpec {
            ranges: vec![range],
            hue_full: false,
        }
    }

    /// Parses each text as an [`HsvRange`] and checks the hues against the scale (see
    /// [`ColorSpec::validate`]); errors name the text and the field.
    ///
    /// ```
    /// use sightline_vision::ColorSpec;
    /// // On the half scale (OpenCV's 8-bit HSV) hues end at 179: 190 would match nothing.
    /// let e = ColorSpec::parse(&["170,100,100:190,255,255"], false).unwrap_err();
    /// assert!(e.to_string().contains("high H: 190 is above 180"), "{e}");
    /// assert!(ColorSpec::parse(&["170,100,100:190,255,255"], true).is_ok()); // full scale
    /// assert!(ColorSpec::parse(&["170,100,100:180,255,255"], false).is_ok()); // up to 179
    /// ```
    pub fn parse<S: AsRef<str>>(texts: &[S], hue_full: bool) -> Result<Self, VisionError> {
        let ranges = texts
            .iter()
            .map(|t| {
                let r: HsvRange = t.as_ref().parse()?;
                check_hue(&r, t.as_ref(), hue_full)?;
                Ok(r)
            })
            .collect::<Result<Vec<HsvRange>, VisionError>>()?;
        let spec = ColorSpec { ranges, hue_full };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the number of boxes (1..=[`MAX_RANGES`]) and, on the half hue scale, that no hue
    /// bound is above 180 (hues there are 0..=179; a bound of 180 is accepted as "to the end")
    /// and that every box matches some hue.
    pub fn validate(&self) -> Result<(), VisionError> {
        if self.ranges.is_empty() || self.ranges.len() > MAX_RANGES {
            return Err(VisionError::RangeCount {
                count: self.ranges.len(),
                max: MAX_RANGES,
            });
        }
        for r in &self.ranges {
            check_hue(r, &r.to_string(), self.hue_full)?;
        }
        Ok(())
    }

    /// The hue encoding as a [`HueScale`].
    pub fn scale(&self) -> HueScale {
        HueScale::from_full(self.hue_full)
    }

    /// Whether an HSV triple (in this spec's hue encoding) is in any box.
    pub fn contains_hsv(&self, hsv: [u8; 3]) -> bool {
        self.ranges.iter().any(|r| r.contains(hsv))
    }

    /// Whether an RGB colour, converted with [`crate::rgb_to_hsv`], is in any box.
    pub fn contains_rgb(&self, rgb: [u8; 3]) -> bool {
        self.contains_hsv(crate::rgb_to_hsv(rgb[0], rgb[1], rgb[2], self.scale()))
    }

    /// Per-channel bit masks: bit `k` of `h[x]` is set when hue `x` passes box `k`, likewise
    /// for S and V; a colour matches when `h[H] & s[S] & v[V] != 0`.
    pub(crate) fn channel_masks(&self) -> [[u64; 256]; 3] {
        let mut m = [[0u64; 256]; 3];
        for (k, r) in self.ranges.iter().take(MAX_RANGES).enumerate() {
            let bit = 1u64 << k;
            for x in 0..=255u8 {
                let h_ok = if r.wraps() {
                    x >= r.lo[0] || x <= r.hi[0]
                } else {
                    x >= r.lo[0] && x <= r.hi[0]
                };
                if h_ok {
                    m[0][x as usize] |= bit;
                }
                if x >= r.lo[1] && x <= r.hi[1] {
                    m[1][x as usize] |= bit;
                }
                if x >= r.lo[2] && x <= r.hi[2] {
                    m[2][x as usize] |= bit;
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_errors_name_the_field() {
        // Expected messages: the documented format of VisionError::BadRange.
        let e = "1,2:3,4,5".parse::<HsvRange>().unwrap_err().to_string();
        assert!(e.contains("\"1,2:3,4,5\"") && e.contains("low"), "{e}");
        let e = "1,2,3:4,x,5".parse::<HsvRange>().unwrap_err().to_string();
        assert!(e.contains("high S"), "{e}");
        let e = "1,2,300:4,5,6".parse::<HsvRange>().unwrap_err().to_string();
        assert!(e.contains("low V") && e.contains("300"), "{e}");
        let e = "1,9,3:4,5,6".parse::<HsvRange>().unwrap_err().to_string();
        assert!(e.contains("low S") && e.contains("empty"), "{e}");
        let e = "1,2,3".parse::<HsvRange>().unwrap_err().to_string();
        assert!(e.contains("format"), "{e}");
        assert_eq!(
            " 10, 20 ,30:40,50,60".parse::<HsvRange>().unwrap(),
            HsvRange::new([10, 20, 30], [40, 50, 60])
        );
    }

    #[test]
    fn issue12_item9_hue_above_180_is_refused() {
        // OpenCV's 8-bit HSV (COLOR_BGR2HSV) gives H in 0..=179 (H = hue°/2), so a bound above
        // 180 can never be reached: refused, naming the text and the field. On the full scale
        // (COLOR_BGR2HSV_FULL, H in 0..=255) the same text is valid.
        for (text, field) in [
            ("190,100,100:200,255,255", "low H"),
            ("10,100,100:181,255,255", "high H"),
            ("170,100,100:255,255,255", "high H"),
        ] {
            let e = ColorSpec::parse(&[text], false).unwrap_err();
            let VisionError::BadRange {
                text: t, field: f, ..
            } = &e
            else {
                panic!("{e:?}");
            };
            assert_eq!((t.as_str(), f.as_str()), (text, field));
            assert!(e.to_string().contains("above 180"), "{e}");
            assert!(ColorSpec::parse(&[text], true).is_ok());
        }
        // A box that is only hue 180 matches nothing on the half scale.
        let e = ColorSpec::parse(&["180,0,0:180,255,255"], false).unwrap_err();
        assert!(e.to_string().contains("matches no hue"), "{e}");
        // 180 as an upper bound ("to the end") and wrapped reds stay valid.
        for ok in [
            "170,100,100:180,255,255",
            "180,100,100:10,255,255",
            "0,0,0:179,255,255",
        ] {
            ColorSpec::parse(&[ok], false).unwrap();
        }
        // A spec built without parsing (e.g. deserialised) is checked by validate.
        let spec = ColorSpec::single(HsvRange::new([200, 0, 0], [210, 255, 255]));
        assert!(spec.validate().is_err());
        assert!(crate::Segmenter::with_options(spec, Default::default()).is_err());
    }

    #[test]
    fn display_round_trips() {
        let r = HsvRange::new([170, 1, 2], [10, 250, 255]);
        assert_eq!(r.to_string().parse::<HsvRange>().unwrap(), r);
    }

    #[test]
    fn channel_masks_agree_with_contains() {
        // Reference: HsvRange::contains, the direct reading of inRange semantics.
        let spec = ColorSpec::parse(&["170,50,60:10,200,255", "20,0,0:30,255,100"], false).unwrap();
        let m = spec.channel_masks();
        for h in 0..=255u8 {
            for s in (0..=255u8).step_by(3) {
                for v in (0..=255u8).step_by(5) {
                    let fast = m[0][h as usize] & m[1][s as usize] & m[2][v as usize] != 0;
                    assert_eq!(fast, spec.contains_hsv([h, s, v]), "{h} {s} {v}");
                }
            }
        }
    }
}
