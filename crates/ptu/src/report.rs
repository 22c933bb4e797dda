//! What the `sightline ptu` commands print: a joint state as a CSV row or a JSON sample, a
//! command's result as one JSON object or one line of text, and [`UnitInfo`] as text.
//!
//! Units are in the names: `t_s` (seconds on the head's time base), `*_rad`, `*_rad_s`.
//! Numbers are printed with every digit (Rust's shortest round-trip form), so a CSV or JSON
//! value read back is the `f64` the driver produced. A rate the head does not measure is an
//! empty CSV field and `null` in JSON.
//!
//! ```
//! use sightline_head::JointState;
//! use sightline_ptu::report::{csv_row, CSV_HEADER};
//! assert_eq!(CSV_HEADER, "t_s,pan_rad,tilt_rad,pan_rate_rad_s,tilt_rate_rad_s");
//! let s = JointState { theta: vec![0.1, -0.25], theta_dot: None, t: 0.5 };
//! assert_eq!(csv_row(&s), "0.5,0.1,-0.25,,");
//! let s = JointState { theta: vec![0.1, -0.25], theta_dot: Some(vec![0.2, 0.0]), t: 1.0 };
//! assert_eq!(csv_row(&s), "1,0.1,-0.25,0.2,0");
//! ```

use std::fmt;
use std::io::Write;

use sightline_head::JointState;

use crate::open::UnitInfo;

/// Header of the CSV `sightline ptu watch` prints (joint 0 = pan, joint 1 = tilt).
pub const CSV_HEADER: &str = "t_s,pan_rad,tilt_rad,pan_rate_rad_s,tilt_rate_rad_s";

/// One joint state as a CSV row matching [`CSV_HEADER`] (no line end). Joints beyond the two
/// of a pan-tilt unit are not printed; a missing joint is an empty field.
pub fn csv_row(s: &JointState) -> String {
    let field = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    let rate = |j: usize| s.theta_dot.as_ref().and_then(|d| d.get(j).copied());
    format!(
        "{},{},{},{},{}",
        s.t,
        field(s.theta.first().copied()),
        field(s.theta.get(1).copied()),
        field(rate(0)),
        field(rate(1)),
    )
}

/// Writes the CSV of a run as its samples arrive: the header first, then one flushed row per
/// sample (so that a pipe sees every sample when it is taken). The first write error is kept
/// and returned by [`CsvStream::finish`]; rows after it are dropped.
///
/// ```
/// use sightline_head::JointState;
/// use sightline_ptu::report::CsvStream;
/// let mut out = Vec::new();
/// let mut csv = CsvStream::new(&mut out);
/// csv.push(&JointState { theta: vec![0.0, 0.5], theta_dot: None, t: 0.25 });
/// csv.finish().unwrap();
/// assert_eq!(String::from_utf8(out).unwrap(),
///     "t_s,pan_rad,tilt_rad,pan_rate_rad_s,tilt_rate_rad_s\n0.25,0,0.5,,\n");
/// ```
#[derive(Debug)]
pub struct CsvStream<W: Write> {
    out: W,
    error: Option<std::io::Error>,
}

impl<W: Write> CsvStream<W> {
    /// Start a CSV on `out` (the header is written now).
    pub fn new(mut out: W) -> CsvStream<W> {
        let error = writeln!(out, "{CSV_HEADER}")
            .and_then(|()| out.flush())
            .err();
        CsvStream { out, error }
    }

    /// One sample.
    pub fn push(&mut self, s: &JointState) {
        if self.error.is_none() {
            let out = &mut self.out;
            self.error = writeln!(out, "{}", csv_row(s))
                .and_then(|()| out.flush())
                .err();
        }
    }

    /// The first write error, if any.
    pub fn finish(self) -> std::io::Result<()> {
        self.error.map_or(Ok(()), Err)
    }
}

/// One joint state, serialised with the unit-suffixed names of [`CSV_HEADER`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Time of the sample (s, on the head's time base).
    pub t_s: f64,
    /// Pan angle (rad).
    pub pan_rad: f64,
    /// Tilt angle (rad).
    pub tilt_rad: f64,
    /// Pan rate as measured (rad/s), if the head reports it.
    pub pan_rate_rad_s: Option<f64>,
    /// Tilt rate as measured (rad/s), if the head reports it.
    pub tilt_rate_rad_s: Option<f64>,
}

impl From<&JointState> for Sample {
    fn from(s: &JointState) -> Sample {
        let th = |j: usize| s.theta.get(j).copied().unwrap_or(f64::NAN);
        let rate = |j: usize| s.theta_dot.as_ref().and_then(|d| d.get(j).copied());
        Sample {
            t_s: s.t,
            pan_rad: th(0),
            tilt_rad: th(1),
            pan_rate_rad_s: rate(0),
            tilt_rate_rad_s: rate(1),
        }
    }
}

/// The result of a `sightline ptu` motion command (`goto`, `jog`, `halt`, `home`, `watch`):
/// what was asked, the state afterwards, and for `jog` / `watch` every sample. Fields that do
/// not apply to the command are left out of the JSON.
///
/// ```
/// use sightline_head::JointState;
/// use sightline_ptu::report::CommandReport;
/// let mut r = CommandReport::new("emu:flir", "goto");
/// r.target_rad = Some([0.5, -0.25]);
/// r.waited = Some(true);
/// r.state = Some((&JointState { theta: vec![0.5, -0.25], theta_dot: None, t: 1.5 }).into());
/// assert_eq!(r.to_string(),
///     "emu:flir: goto pan 0.5 rad, tilt -0.25 rad, done; now pan 0.5 rad, tilt -0.25 rad at t 1.5 s");
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CommandReport {
    /// Device string.
    pub device: String,
    /// `goto`, `jog`, `halt`, `home` or `watch`.
    pub command: String,
    /// Goto target (pan, tilt; rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_rad: Option<[f64; 2]>,
    /// Goto speed (rad/s), when one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_rad_s: Option<f64>,
    /// Whether the command waited for the move to finish.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waited: Option<bool>,
    /// Jog rates (pan, tilt; rad/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rates_rad_s: Option<[f64; 2]>,
    /// Sample rate of `jog` / `watch` (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Duration asked for (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// True when the run was cut short by a stop request (Ctrl-C).
    pub interrupted: bool,
    /// The state when the command finished.
    pub state: Option<Sample>,
    /// Every sample of a `jog` or `watch`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub samples: Vec<Sample>,
}

impl CommandReport {
    /// A report of `command` on `device` with nothing filled in yet.
    pub fn new(device: &str, command: &str) -> CommandReport {
        CommandReport {
            device: device.to_owned(),
            command: command.to_owned(),
            target_rad: None,
            speed_rad_s: None,
            waited: None,
            rates_rad_s: None,
            rate_hz: None,
            seconds: None,
            interrupted: false,
            state: None,
            samples: Vec::new(),
        }
    }
}

/// One line: the device, the command and what it asked for, then the state afterwards.
impl fmt::Display for CommandReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.device, self.command)?;
        if let Some([p, t]) = self.target_rad {
            write!(f, " pan {p} rad, tilt {t} rad")?;
        }
        if let Some(v) = self.speed_rad_s {
            write!(f, " at {v} rad/s")?;
        }
        if let Some(w) = self.waited {
            f.write_str(if w { ", done" } else { ", started" })?;
        }
        if let Some([p, t]) = self.rates_rad_s {
            write!(f, " pan {p} rad/s, tilt {t} rad/s")?;
        }
        if let Some(s) = self.seconds {
            write!(f, " for {s} s")?;
        }
        if !self.samples.is_empty() {
            write!(f, ", {} samples", self.samples.len())?;
        }
        if self.interrupted {
            f.write_str(", interrupted")?;
        }
        if self.command == "jog" {
            f.write_str(", halted")?;
        }
        if let Some(s) = &self.state {
            write!(
                f,
                "; now pan {} rad, tilt {} rad at t {} s",
                s.pan_rad, s.tilt_rad, s.t_s
            )?;
        }
        Ok(())
    }
}

/// Several lines: the unit, then one line per joint with position, limits, resolution, speed
/// bounds and acceleration (rad, rad/s, rad/s²; `inf` where the unit has no bound).
impl fmt::Display for UnitInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let or_unknown = |v: &Option<String>| v.clone().unwrap_or_else(|| "unknown".into());
        writeln!(f, "device    {}", self.device)?;
        writeln!(f, "protocol  {}", self.protocol)?;
        writeln!(f, "model     {}", or_unknown(&self.model))?;
        write!(f, "firmware  {}", or_unknown(&self.firmware))?;
        for j in &self.joints {
            write!(
                f,
                "\n{:<9} position {} rad, limits [{}, {}] rad, resolution {} rad, speed {}..{} \
                 rad/s, acceleration {} rad/s^2",
                j.name,
                j.position,
                j.limits.lower,
                j.limits.upper,
                j.resolution,
                j.min_speed,
                j.limits.max_velocity,
                j.max_acceleration,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_round_trip_every_digit() {
        // Expected: Rust's shortest round-trip formatting; parsing the field gives the same f64.
        let x = std::f64::consts::PI / 3.0;
        let s = JointState {
            theta: vec![x, -x],
            theta_dot: Some(vec![1e-17, f64::MIN_POSITIVE]),
            t: 0.1 + 0.2,
        };
        let row = csv_row(&s);
        let fields: Vec<f64> = row.split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(fields, [0.1 + 0.2, x, -x, 1e-17, f64::MIN_POSITIVE]);
        assert_eq!(CSV_HEADER.split(',').count(), fields.len());
    }

    #[test]
    fn a_jog_report_says_it_halted() {
        // Expected: the Display format documented on CommandReport.
        let mut r = CommandReport::new("tcp://127.0.0.1:4000", "jog");
        r.rates_rad_s = Some([0.1, 0.0]);
        r.seconds = Some(2.0);
        r.interrupted = true;
        let s = JointState {
            theta: vec![0.1, 0.0],
            theta_dot: None,
            t: 1.0,
        };
        r.samples = vec![Sample::from(&s)];
        r.state = r.samples.last().copied();
        assert_eq!(
            r.to_string(),
            "tcp://127.0.0.1:4000: jog pan 0.1 rad/s, tilt 0 rad/s for 2 s, 1 samples, \
             interrupted, halted; now pan 0.1 rad, tilt 0 rad at t 1 s"
        );
    }
}
