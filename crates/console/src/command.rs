//! Commands for the loop, and the validation of the POST bodies they come from.
//!
//! Every check happens here, at the HTTP edge, before anything is queued: a refused request
//! changes nothing.

use image::RgbImage;
use serde_json::{Map, Value};
use sightline_control::{GainSet, LoopLaw};
use sightline_vision::{ColorSpec, HsvRange, LearnParams, SampleRegion, learn_range};

use crate::ApiError;
use crate::config::{ConsoleConfig, interval_of};

/// What the console asks the loop to do; taken with [`crate::Publisher::poll`], once per
/// sample, and applied from the next step on.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Command {
    /// Stop the head (the halt hook has already run) and keep it stopped until
    /// [`Command::Resume`].
    Halt,
    /// Resume tracking after a halt.
    Resume,
    /// Switch to the configured controller `index` (named `name`).
    SetController {
        /// Index in [`ConsoleConfig::controllers`].
        index: usize,
        /// Its name.
        name: String,
    },
    /// Set the scalar gain of controller `index`; `law` is its configured law with that gain
    /// (`LoopLaw::with_gain`), ready to rebuild the controller from.
    SetGain {
        /// Index in [`ConsoleConfig::controllers`].
        index: usize,
        /// The new scalar gain (inside the controller's stable set at T).
        gain: f64,
        /// The configured law with the new gain.
        law: LoopLaw,
    },
    /// Segment with this colour from the next sample on.
    SetRange(ColorSpec),
}

/// Which camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The left camera.
    Left,
    /// The right camera (the reference camera of the rig).
    Right,
}

impl Side {
    /// `left` or `right`.
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// 0 for left, 1 for right.
    pub(crate) fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

/// A body as a JSON object; an empty body is `{}`.
pub(crate) fn parse_object(
    endpoint: &'static str,
    body: &[u8],
) -> Result<Map<String, Value>, ApiError> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Ok(Map::new());
    }
    match serde_json::from_slice::<Value>(body) {
        Ok(Value::Object(m)) => Ok(m),
        Ok(other) => Err(ApiError::BadBody {
            endpoint,
            reason: format!("the body must be a JSON object, got {}", one_line(&other)),
        }),
        Err(e) => Err(ApiError::BadBody {
            endpoint,
            reason: format!("the body is not valid JSON: {e}"),
        }),
    }
}

/// A JSON value as one line of text, shortened.
fn one_line(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 60 {
        let cut: String = s.chars().take(57).collect();
        format!("{cut}...")
    } else {
        s
    }
}

/// Refuse keys other than `allowed`.
pub(crate) fn check_keys(
    endpoint: &'static str,
    map: &Map<String, Value>,
    allowed: &[&str],
) -> Result<(), ApiError> {
    if let Some(k) = map.keys().find(|k| !allowed.contains(&k.as_str())) {
        let expected = if allowed.is_empty() {
            "no keys".to_string()
        } else {
            allowed
                .iter()
                .map(|a| format!("`{a}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(ApiError::BadBody {
            endpoint,
            reason: format!("unknown key `{}` (expected {expected})", k.escape_debug()),
        });
    }
    Ok(())
}

fn bad(
    endpoint: &'static str,
    field: &'static str,
    v: &Value,
    reason: impl Into<String>,
) -> ApiError {
    ApiError::BadField {
        endpoint,
        field,
        value: one_line(v),
        reason: reason.into(),
    }
}

fn string_field<'m>(
    endpoint: &'static str,
    map: &'m Map<String, Value>,
    field: &'static str,
) -> Result<Option<&'m str>, ApiError> {
    match map.get(field) {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(bad(endpoint, field, v, "must be a string")),
    }
}

fn number_field(
    endpoint: &'static str,
    map: &Map<String, Value>,
    field: &'static str,
    expected: &'static str,
) -> Result<f64, ApiError> {
    match map.get(field) {
        None => Err(ApiError::MissingField {
            endpoint,
            field,
            expected,
        }),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(bad(endpoint, field, v, "must be a finite number")),
        },
    }
}

/// The index of the controller named by `field`, or an error listing the configured ones.
fn controller_index(
    endpoint: &'static str,
    cfg: &ConsoleConfig,
    map: &Map<String, Value>,
    field: &'static str,
) -> Result<Option<usize>, ApiError> {
    let Some(name) = string_field(endpoint, map, field)? else {
        return Ok(None);
    };
    match cfg.controllers.iter().position(|c| c.name == name) {
        Some(i) => Ok(Some(i)),
        None => Err(bad(
            endpoint,
            field,
            &Value::String(name.into()),
            format!(
                "not a configured controller (configured: {})",
                cfg.controllers
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

/// `POST /api/controller` with `{"name": "pid"}`.
pub(crate) fn controller_command(
    cfg: &ConsoleConfig,
    map: &Map<String, Value>,
) -> Result<Command, ApiError> {
    const EP: &str = "/api/controller";
    check_keys(EP, map, &["name"])?;
    let index = controller_index(EP, cfg, map, "name")?.ok_or(ApiError::MissingField {
        endpoint: EP,
        field: "name",
        expected: "the name of a configured controller",
    })?;
    Ok(Command::SetController {
        index,
        name: cfg.controllers[index].name.clone(),
    })
}

/// A one-line description of a gain set (`(-1.1236, 0)`, `(a, b) ∪ (c, d)`, `empty`).
pub(crate) fn describe_set(set: &GainSet) -> String {
    if set.intervals.is_empty() {
        return "empty".into();
    }
    set.intervals
        .iter()
        .map(|(a, b)| format!("({}, {})", round6(*a), round6(*b)))
        .collect::<Vec<_>>()
        .join(" ∪ ")
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// `POST /api/gain` with `{"gain": -0.3}` (the running controller) or
/// `{"gain": -0.3, "controller": "dismc"}`. `running` is the controller of the latest sample.
pub(crate) fn gain_command(
    cfg: &ConsoleConfig,
    sets: &[Option<GainSet>],
    running: usize,
    map: &Map<String, Value>,
) -> Result<Command, ApiError> {
    const EP: &str = "/api/gain";
    check_keys(EP, map, &["gain", "controller"])?;
    let index = controller_index(EP, cfg, map, "controller")?.unwrap_or(running);
    let Some(info) = cfg.controllers.get(index) else {
        return Err(ApiError::BadBody {
            endpoint: EP,
            reason: format!("the running controller index {index} is not configured"),
        });
    };
    let gain = number_field(EP, map, "gain", "a number")?;
    let t = cfg.sample_time;
    let which = if matches!(info.law, LoopLaw::Dismc(_) | LoopLaw::DismcPiCore { .. }) {
        "Theorem 1: 2/(T-2) < g < 0, with Jury's correction for T > 4/3"
    } else {
        "the nominal loop without latency"
    };
    let Some(Some(set)) = sets.get(index) else {
        return Err(ApiError::BadField {
            endpoint: EP,
            field: "gain",
            value: gain.to_string(),
            reason: format!(
                "no stable gain is known for `{}` at T = {t} s; nothing changed",
                info.name
            ),
        });
    };
    if !set.contains(gain) {
        return Err(ApiError::BadField {
            endpoint: EP,
            field: "gain",
            value: gain.to_string(),
            reason: format!(
                "outside the stable set {} of `{}`'s {} at T = {t} s ({which})",
                describe_set(set),
                info.name,
                info.law.gain_name()
            ),
        });
    }
    Ok(Command::SetGain {
        index,
        gain,
        law: info.law.with_gain(gain),
    })
}

/// What `POST /api/range` asks for.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RangeRequest {
    /// Typed ranges.
    Ranges(ColorSpec),
    /// A click at pixel (x, y) of one camera's image (pixel centres at integers).
    Click {
        /// Which image.
        side: Side,
        /// Column (px).
        x: f64,
        /// Row (px).
        y: f64,
    },
}

/// `POST /api/range` with `{"side": "left", "x": 120.4, "y": 88.0}` or
/// `{"range": "H,S,V:H,S,V"}` (or a list of such, a union; optional `"hue_full": bool`).
pub(crate) fn range_request(
    cfg: &ConsoleConfig,
    map: &Map<String, Value>,
) -> Result<RangeRequest, ApiError> {
    const EP: &str = "/api/range";
    if let Some(v) = map.get("range") {
        check_keys(EP, map, &["range", "hue_full"])?;
        let texts: Vec<String> = match v {
            Value::String(s) => vec![s.clone()],
            Value::Array(items) => items
                .iter()
                .map(|i| i.as_str().map(str::to_owned))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| bad(EP, "range", v, "must be a string or a list of strings"))?,
            _ => {
                return Err(bad(
                    EP,
                    "range",
                    v,
                    "must be a string \"H,S,V:H,S,V\" or a list",
                ));
            }
        };
        let hue_full = match map.get("hue_full") {
            None => cfg.range.hue_full,
            Some(Value::Bool(b)) => *b,
            Some(o) => return Err(bad(EP, "hue_full", o, "must be true or false")),
        };
        let spec =
            ColorSpec::parse(&texts, hue_full).map_err(|e| bad(EP, "range", v, e.to_string()))?;
        return Ok(RangeRequest::Ranges(spec));
    }
    check_keys(EP, map, &["side", "x", "y"])?;
    let side = match string_field(EP, map, "side")? {
        Some("left") => Side::Left,
        Some("right") => Side::Right,
        Some(other) => {
            return Err(bad(
                EP,
                "side",
                &Value::String(other.into()),
                "must be \"left\" or \"right\"",
            ));
        }
        None => {
            return Err(ApiError::MissingField {
                endpoint: EP,
                field: "side",
                expected: "\"left\" or \"right\" with `x`, `y`, or `range`",
            });
        }
    };
    let x = number_field(EP, map, "x", "the clicked column in pixels")?;
    let y = number_field(EP, map, "y", "the clicked row in pixels")?;
    Ok(RangeRequest::Click { side, x, y })
}

/// Learn a range from the `(2r+1)²` patch around pixel `(x, y)` (clipped to the image).
/// Pixel centres are at integer coordinates, so the click must satisfy `−0.5 ≤ x < w − 0.5`
/// and `−0.5 ≤ y < h − 0.5`; it is rounded to the pixel it falls in.
pub(crate) fn learn_at(
    image: &RgbImage,
    side: Side,
    x: f64,
    y: f64,
    radius: u32,
    params: &LearnParams,
) -> Result<HsvRange, ApiError> {
    const EP: &str = "/api/range";
    let (w, h) = image.dimensions();
    let outside = |field: &'static str, v: f64, n: u32| ApiError::BadField {
        endpoint: EP,
        field,
        value: v.to_string(),
        reason: format!(
            "the click is outside the {} image ({w}x{h} px: -0.5 <= {field} < {})",
            side.as_str(),
            n as f64 - 0.5
        ),
    };
    if !(x >= -0.5 && x < w as f64 - 0.5) {
        return Err(outside("x", x, w));
    }
    if !(y >= -0.5 && y < h as f64 - 0.5) {
        return Err(outside("y", y, h));
    }
    let (xi, yi) = ((x + 0.5).floor() as u32, (y + 0.5).floor() as u32);
    let (x0, y0) = (xi.saturating_sub(radius), yi.saturating_sub(radius));
    let (x1, y1) = (
        xi.saturating_add(radius).min(w - 1),
        yi.saturating_add(radius).min(h - 1),
    );
    let rect = [x0, y0, x1 - x0 + 1, y1 - y0 + 1];
    learn_range(image.as_raw(), w, h, SampleRegion::Rect(rect), params).map_err(|e| {
        ApiError::BadBody {
            endpoint: EP,
            reason: format!(
                "cannot learn a range around ({x}, {y}) of the {} image: {e}",
                side.as_str()
            ),
        }
    })
}

/// The bound shown for controller `index`: the interval of its stable set containing its
/// configured gain.
pub(crate) fn shown_bound(
    cfg: &ConsoleConfig,
    sets: &[Option<GainSet>],
    index: usize,
) -> Option<(f64, f64)> {
    let set = sets.get(index)?.as_ref()?;
    interval_of(set, cfg.controllers.get(index)?.law.gain())
}
