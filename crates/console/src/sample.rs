//! What the control thread publishes once per step: [`Sample`], and its JSON form.

use serde::Serialize;

/// The most joints a [`Sample`] carries. [`crate::Console::start`] refuses a configuration with
/// more, so a loop that fills [`Joints`] from its own chain never truncates.
pub const MAX_JOINTS: usize = 8;

/// Joint values (angles in rad or rates in rad/s), stored inline so that a [`Sample`] is `Copy`
/// and publishing it never allocates.
///
/// Invariant: `len() <= MAX_JOINTS`; [`Joints::from_slice`] keeps the first `MAX_JOINTS`
/// values.
///
/// ```
/// use sightline_console::Joints;
/// let j = Joints::from_slice(&[0.5, -1.0]);
/// assert_eq!(j.as_slice(), &[0.5, -1.0]);
/// assert_eq!(Joints::default().len(), 0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Joints {
    len: u8,
    values: [f64; MAX_JOINTS],
}

impl Joints {
    /// The first `MAX_JOINTS` values of `values`.
    pub fn from_slice(values: &[f64]) -> Joints {
        let n = values.len().min(MAX_JOINTS);
        let mut out = Joints {
            len: n as u8,
            values: [0.0; MAX_JOINTS],
        };
        out.values[..n].copy_from_slice(&values[..n]);
        out
    }

    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len as usize]
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// How the reference of the step was obtained; the same states, names and codes as the
/// tracker's `ref_mode` trace column (`sightline_track::RefMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetState {
    /// A fresh measurement (code 0): the target is seen.
    Track,
    /// Lost: the last measurement is held (code 1).
    Hold,
    /// Lost: the reference is extrapolated at constant velocity (code 2).
    Predict,
    /// Lost: the head is stopped (code 3).
    Stop,
    /// No measurement yet at all (code 4).
    #[default]
    NoTarget,
}

impl TargetState {
    /// Whether the target counts as lost (every state but [`TargetState::Track`]).
    pub fn is_lost(self) -> bool {
        self != TargetState::Track
    }

    /// The numeric code of the trace's `ref_mode` column.
    pub fn code(self) -> u8 {
        match self {
            TargetState::Track => 0,
            TargetState::Hold => 1,
            TargetState::Predict => 2,
            TargetState::Stop => 3,
            TargetState::NoTarget => 4,
        }
    }
}

/// The loop's deadline statistics so far (the real-time runner's `RealtimeStats`, running).
/// Times in seconds; zero when the loop does not run on the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Deadlines {
    /// Steps whose work finished after the next step's deadline.
    pub missed: u64,
    /// Start lateness of this step (wake-up − deadline), s.
    pub lateness_s: f64,
    /// Largest start lateness so far, s.
    pub max_lateness_s: f64,
    /// Work time of the previous step (acquire → command sent), s.
    pub work_s: f64,
    /// Largest work time so far, s.
    pub max_work_s: f64,
}

/// One control step as the console shows it. Built by the loop, published with
/// [`crate::Publisher::publish`]; `Copy`, fixed size, so publishing is a copy into a slot.
///
/// Units: angles rad, rates rad/s, times s, the pointing error in degrees; vectors in the
/// chain's base frame. Non-finite numbers are sent as JSON `null`, never as `NaN`.
///
/// ```
/// use sightline_console::{Joints, Sample, TargetState};
/// let a = [0.0, 0.0, 1.0];
/// let a_d = [0.0, (1f64).to_radians().sin(), (1f64).to_radians().cos()];
/// let s = Sample {
///     k: 3,
///     t: 0.3,
///     theta: Joints::from_slice(&[0.1, 0.2]),
///     error_deg: Sample::pointing_error_deg(a, a_d),
///     a,
///     a_d,
///     target: TargetState::Track,
///     ..Sample::default()
/// };
/// assert!((s.error_deg - 1.0).abs() < 1e-9);
/// assert!(!s.target.is_lost());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Step index k.
    pub k: u64,
    /// Time of the step, `t = kT` on the loop's time axis (s).
    pub t: f64,
    /// Joint angles θ_k (rad).
    pub theta: Joints,
    /// Joint-rate command u_k (rad/s) as sent to the head.
    pub u: Joints,
    /// Optical axis A(θ_k), unit vector, base frame.
    pub a: [f64; 3],
    /// Reference A_d used at this step, unit vector, base frame.
    pub a_d: [f64; 3],
    /// Pointing error: the angle between `a` and `a_d` (deg), or the true error where the loop
    /// knows it.
    pub error_deg: f64,
    /// Lost-target state.
    pub target: TargetState,
    /// Consecutive lost samples.
    pub lost_frames: u32,
    /// Index of the running controller in [`crate::ConsoleConfig::controllers`].
    pub controller: usize,
    /// The running law's scalar gain, in the sense of `sightline_control::LoopLaw::gain`
    /// (DISMC: `G`; PID: the factor on all three gains; SMC: `q`).
    pub gain: f64,
    /// Sliding variable s_k (DISMC family, SMC), base frame.
    pub s: Option<[f64; 3]>,
    /// Integral state z_k (DISMC family), base frame.
    pub z: Option<[f64; 3]>,
    /// Whether the head is halted (by the console, Ctrl-C or a safety stop).
    pub halted: bool,
    /// Deadline statistics so far.
    pub deadlines: Deadlines,
    /// Camera frames dropped so far (pairing, stale frames, decode failures).
    pub frame_drops: u64,
    /// Measured latency τ from the image's exposure to the command's onset (s), when the loop
    /// measures it.
    pub latency_s: Option<f64>,
}

impl Sample {
    /// The angle between two directions (deg), `atan2(|a × b|, a · b)` (accurate at 0° and
    /// 180°; the vectors need not be unit length). `NaN` if either is zero or non-finite.
    ///
    /// ```
    /// use sightline_console::Sample;
    /// assert_eq!(Sample::pointing_error_deg([1.0, 0.0, 0.0], [0.0, 2.0, 0.0]), 90.0);
    /// assert_eq!(Sample::pointing_error_deg([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]), 0.0);
    /// ```
    pub fn pointing_error_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
        let c = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let cross = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let na = a.iter().map(|x| x * x).sum::<f64>();
        let nb = b.iter().map(|x| x * x).sum::<f64>();
        if na == 0.0 || nb == 0.0 || !(cross.is_finite() && dot.is_finite()) {
            return f64::NAN;
        }
        cross.atan2(dot).to_degrees()
    }
}

/// What the server adds to a sample: names and numbers the console knows, the loop does not.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Resolved<'a> {
    pub seq: u64,
    pub sample_time: f64,
    pub controller: &'a str,
    pub gain_bound: Option<(f64, f64)>,
    pub gain_bound_exact: bool,
    pub delay_margin_s: Option<f64>,
}

/// Seconds → milliseconds, `None` for non-finite values (so JSON never sees NaN).
fn ms(x: f64) -> Option<f64> {
    x.is_finite().then_some(x * 1e3)
}

/// `Some(x)` if finite.
fn fin(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

#[derive(Serialize)]
struct DeadlinesJson {
    missed: u64,
    lateness_ms: Option<f64>,
    max_lateness_ms: Option<f64>,
    work_ms: Option<f64>,
    max_work_ms: Option<f64>,
}

/// The JSON of one sample (the `data` of an SSE event; `/api/state`'s top level). Field names
/// carry their units; see `docs/console.md`.
#[derive(Serialize)]
pub(crate) struct SampleJson<'a> {
    seq: u64,
    k: u64,
    t_s: Option<f64>,
    sample_time_s: f64,
    theta_rad: Vec<Option<f64>>,
    u_rad_s: Vec<Option<f64>>,
    a: [Option<f64>; 3],
    a_d: [Option<f64>; 3],
    error_deg: Option<f64>,
    lost: bool,
    target: TargetState,
    lost_frames: u32,
    controller: &'a str,
    gain: Option<f64>,
    gain_bound: Option<[f64; 2]>,
    gain_bound_exact: bool,
    s: Option<[Option<f64>; 3]>,
    z: Option<[Option<f64>; 3]>,
    halted: bool,
    deadlines: DeadlinesJson,
    frame_drops: u64,
    latency_ms: Option<f64>,
    delay_margin_ms: Option<f64>,
    latency_within_margin: Option<bool>,
}

fn v3(v: [f64; 3]) -> [Option<f64>; 3] {
    v.map(fin)
}

impl<'a> SampleJson<'a> {
    pub(crate) fn new(s: &Sample, r: Resolved<'a>) -> SampleJson<'a> {
        let latency_ms = s.latency_s.and_then(ms);
        let delay_margin_ms = r.delay_margin_s.and_then(ms);
        SampleJson {
            seq: r.seq,
            k: s.k,
            t_s: fin(s.t),
            sample_time_s: r.sample_time,
            theta_rad: s.theta.as_slice().iter().copied().map(fin).collect(),
            u_rad_s: s.u.as_slice().iter().copied().map(fin).collect(),
            a: v3(s.a),
            a_d: v3(s.a_d),
            error_deg: fin(s.error_deg),
            lost: s.target.is_lost(),
            target: s.target,
            lost_frames: s.lost_frames,
            controller: r.controller,
            gain: fin(s.gain),
            gain_bound: r.gain_bound.map(|(lo, hi)| [lo, hi]),
            gain_bound_exact: r.gain_bound_exact,
            s: s.s.map(v3),
            z: s.z.map(v3),
            halted: s.halted,
            deadlines: DeadlinesJson {
                missed: s.deadlines.missed,
                lateness_ms: ms(s.deadlines.lateness_s),
                max_lateness_ms: ms(s.deadlines.max_lateness_s),
                work_ms: ms(s.deadlines.work_s),
                max_work_ms: ms(s.deadlines.max_work_s),
            },
            frame_drops: s.frame_drops,
            latency_ms,
            delay_margin_ms,
            latency_within_margin: latency_ms.zip(delay_margin_ms).map(|(l, m)| l < m),
        }
    }

    /// As a JSON value (to add the `/api/state` extras).
    pub(crate) fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}
