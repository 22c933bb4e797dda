//! The live loop's latency: what each sample measures, the statistics of a run, and the check
//! of issue 14 (is the configured law stable at the latency measured over the first samples?).
//!
//! ## Which instant is which (per sample k, all on the head's time axis)
//! | instant | what |
//! |---|---|
//! | `t_img` | the right (reference) image's capture time (the frame's stamp) |
//! | `t_taken` | the pair is taken from the stereo input |
//! | `t_read` | the joint reading of the sample (start of the sample, before processing): `y` |
//! | `t_pose` | the pose that turns `V_s` into `A_d`: `t_img` ([`PoseMode::Capture`], interpolated), `t_read` ([`PoseMode::Processing`]) |
//! | `t_cmd` | the driver returned from sending the command (the command's onset, conservatively late by the reply time) |
//!
//! Columns and the analysis' [`Timing`]: frame age at use `t_taken − t_img`, processing time
//! (segmentation and triangulation of both images), command round trip (the driver call),
//! latency `τ = t_cmd − t_img`, misalignment `δ = t_img − t_pose` (> 0: the pose is older than
//! the image), output age `τ_y = t_cmd − t_read`; `Timing::from_seconds(τ, δ, τ_y, T)`.
//!
//! [`PoseMode::Capture`]: crate::PoseMode::Capture
//! [`PoseMode::Processing`]: crate::PoseMode::Processing

use serde::Serialize;
use sightline_control::{
    Edge, LatencyError, LoopLaw, Timing, check_timing, delay_margin, misalignment_tolerance,
};
use sightline_live::{Distribution, Summary};

use crate::error::RigError;

/// One sample's timing (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SampleTiming {
    /// `t_taken − t_img`.
    pub frame_age: f64,
    /// Segmentation and triangulation of the pair.
    pub processing: f64,
    /// The command's driver call.
    pub command: f64,
    /// `τ = t_cmd − t_img`.
    pub latency: f64,
    /// `δ = t_img − t_pose`.
    pub misalignment: f64,
    /// `τ_y = t_cmd − t_read`.
    pub output_age: f64,
}

impl SampleTiming {
    /// As the analysis' [`Timing`] at sample time `t` (negative ages, from clock jitter of a
    /// few µs, are taken as 0; a pose from after the command as the command's instant).
    pub fn timing(&self, t: f64) -> Result<Timing, LatencyError> {
        let tau = self.latency.max(0.0);
        let delta = self.misalignment.max(-tau);
        Timing::from_seconds(tau, delta, self.output_age.max(0.0), t)
    }
}

/// Distributions of a run's per-sample timing (ms).
#[derive(Debug, Clone, Default)]
pub(crate) struct LatencyStats {
    frame_age: Distribution,
    processing: Distribution,
    command: Distribution,
    latency: Distribution,
    misalignment: Distribution,
    output_age: Distribution,
    lateness: Distribution,
}

/// `LatencyStats` summarised (ms), for `live.json`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LatencySummary {
    /// Frame age at use.
    pub frame_age_ms: Summary,
    /// Processing time.
    pub processing_ms: Summary,
    /// Command round trip.
    pub command_ms: Summary,
    /// τ: image age at the command.
    pub latency_ms: Summary,
    /// δ: pose/image misalignment (> 0: pose older).
    pub misalignment_ms: Summary,
    /// τ_y: age of the joint reading at the command.
    pub output_age_ms: Summary,
    /// Start lateness of the samples (wake-up − deadline).
    pub lateness_ms: Summary,
}

impl LatencyStats {
    pub(crate) fn add(&mut self, s: &SampleTiming) {
        self.frame_age.add(s.frame_age * 1e3);
        self.processing.add(s.processing * 1e3);
        self.command.add(s.command * 1e3);
        self.latency.add(s.latency * 1e3);
        self.misalignment.add(s.misalignment * 1e3);
        self.output_age.add(s.output_age * 1e3);
    }

    pub(crate) fn add_lateness(&mut self, late_s: f64) {
        self.lateness.add(late_s * 1e3);
    }

    pub(crate) fn summary(&self) -> LatencySummary {
        LatencySummary {
            frame_age_ms: self.frame_age.summary(),
            processing_ms: self.processing.summary(),
            command_ms: self.command.summary(),
            latency_ms: self.latency.summary(),
            misalignment_ms: self.misalignment.summary(),
            output_age_ms: self.output_age.summary(),
            lateness_ms: self.lateness.summary(),
        }
    }
}

/// The outcome of the latency check.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Not run (disabled, or the run ended before enough samples).
    NotChecked,
    /// Stable at the measured timing.
    Stable,
    /// Unstable: the session refused to track.
    Refused,
    /// Unstable, and the caller insisted: tracked anyway, warned.
    Insisted,
}

/// The latency check's report (in `live.json` and the summary table).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatencyCheckReport {
    /// The law as analysed.
    pub law: String,
    /// Sample time (s).
    pub sample_time: f64,
    /// Samples measured.
    pub samples: usize,
    /// The representative timing: the sample at the 90th percentile of τ (nearest rank), in
    /// samples of T.
    pub timing: Option<Timing>,
    /// Its τ, δ, τ_y in ms.
    pub latency_ms: Option<f64>,
    /// δ (ms, > 0: pose older than the image).
    pub misalignment_ms: Option<f64>,
    /// τ_y (ms).
    pub output_age_ms: Option<f64>,
    /// Spectral radius of the loop at that timing.
    pub spectral_radius: Option<f64>,
    /// The law's pure-latency delay margin (ms) at T, when it has one below 16 samples.
    pub delay_margin_ms: Option<f64>,
    /// How much older than the image the pose may be at the measured τ, with a fresh `y` (ms;
    /// `None`: any age searched, up to 16 samples).
    pub pose_older_tolerance_ms: Option<f64>,
    /// How much newer than the image the pose may be at the measured τ, with a fresh `y` (ms;
    /// `None`: any pose up to the command's onset).
    pub pose_newer_tolerance_ms: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
}

impl LatencyCheckReport {
    pub(crate) fn not_checked(law: &LoopLaw, sample_time: f64) -> LatencyCheckReport {
        LatencyCheckReport {
            law: law.describe(),
            sample_time,
            samples: 0,
            timing: None,
            latency_ms: None,
            misalignment_ms: None,
            output_age_ms: None,
            spectral_radius: None,
            delay_margin_ms: margin_ms(law, sample_time),
            pose_older_tolerance_ms: None,
            pose_newer_tolerance_ms: None,
            verdict: Verdict::NotChecked,
        }
    }
}

fn margin_ms(law: &LoopLaw, t: f64) -> Option<f64> {
    delay_margin(law, t).ok().and_then(|m| match m.edge {
        Edge::At { .. } => Some(m.seconds * 1e3),
        Edge::Beyond { .. } => None,
    })
}

fn edge_ms(e: Edge, t: f64) -> Option<f64> {
    match e {
        Edge::At { at, .. } => Some(at * t * 1e3),
        Edge::Beyond { .. } => None,
    }
}

/// Check `law` at sample time `t` against the measured samples: the report, and the error to
/// stop with when the law is unstable there and `insist` is off.
pub(crate) fn check(
    law: &LoopLaw,
    t: f64,
    measured: &[SampleTiming],
    insist: bool,
) -> (LatencyCheckReport, Option<RigError>) {
    let mut report = LatencyCheckReport::not_checked(law, t);
    if measured.is_empty() {
        return (report, None);
    }
    let mut by_tau: Vec<&SampleTiming> = measured.iter().collect();
    by_tau.sort_by(|a, b| a.latency.total_cmp(&b.latency));
    let rank = ((0.9 * by_tau.len() as f64).ceil() as usize).clamp(1, by_tau.len()) - 1;
    let rep = *by_tau[rank];
    report.samples = measured.len();
    report.latency_ms = Some(rep.latency * 1e3);
    report.misalignment_ms = Some(rep.misalignment * 1e3);
    report.output_age_ms = Some(rep.output_age * 1e3);
    let timing = match rep.timing(t) {
        Ok(x) => x,
        Err(e) => return (report, Some(RigError::Latency(Box::new(e)))),
    };
    report.timing = Some(timing);
    if let Ok(tol) = misalignment_tolerance(law, t, timing.latency) {
        report.pose_older_tolerance_ms = edge_ms(tol.older, t);
        report.pose_newer_tolerance_ms = edge_ms(tol.newer, t);
    }
    match check_timing(law, timing, t) {
        Ok(a) => {
            report.spectral_radius = Some(a.spectral_radius);
            report.verdict = Verdict::Stable;
            (report, None)
        }
        Err(e @ LatencyError::UnstableAtTiming { .. }) => {
            if let LatencyError::UnstableAtTiming {
                spectral_radius, ..
            } = &e
            {
                report.spectral_radius = Some(*spectral_radius);
            }
            if insist {
                report.verdict = Verdict::Insisted;
                (report, None)
            } else {
                report.verdict = Verdict::Refused;
                let err = RigError::LatencyRefused {
                    samples: measured.len(),
                    tau_ms: rep.latency * 1e3,
                    delta_ms: rep.misalignment.abs() * 1e3,
                    relation: if rep.misalignment >= 0.0 {
                        "older"
                    } else {
                        "newer"
                    },
                    output_age_ms: rep.output_age * 1e3,
                    source: Box::new(e),
                };
                (report, Some(err))
            }
        }
        Err(e) => (report, Some(RigError::Latency(Box::new(e)))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sightline_control::DismcParams;

    fn sample(tau: f64, delta: f64, ty: f64) -> SampleTiming {
        SampleTiming {
            latency: tau,
            misalignment: delta,
            output_age: ty,
            ..SampleTiming::default()
        }
    }

    // Expected values: docs/latency.md (cargo run -p sightline-control --example
    // latency_table): the paper's G = −0.5 at T = 0.1 s tolerates a pure latency of 0.6661 T and,
    // with one fresh pose for y and A_d (δ = −τ), only 0.2781 T; with the pose at the image's
    // instant and a fresh y, any τ.
    #[test]
    fn the_check_follows_the_analysis_tables() {
        let law = LoopLaw::Dismc(DismcParams::default());
        let t = 0.1;
        // Pose at capture (δ = 0), y read 2 ms before the command: stable even at τ = 0.9 T.
        let ok: Vec<_> = (0..10).map(|_| sample(0.09, 0.0, 0.002)).collect();
        let (r, e) = check(&law, t, &ok, false);
        assert!(e.is_none() && r.verdict == Verdict::Stable, "{r:?}");
        assert!((r.delay_margin_ms.unwrap() - 66.61).abs() < 0.01);
        // The paper's single pose: δ = −(t_read − t_img) ≈ −τ; 0.35 T is past 0.2781 T.
        let bad: Vec<_> = (0..10).map(|_| sample(0.035, -0.034, 0.001)).collect();
        let (r, e) = check(&law, t, &bad, false);
        assert_eq!(r.verdict, Verdict::Refused);
        let msg = e.unwrap().to_string();
        assert!(
            msg.contains("image 35.0 ms old") && msg.contains("spectral radius"),
            "{msg}"
        );
        assert!(msg.contains("delay margin"), "{msg}");
        let (r, e) = check(&law, t, &bad, true);
        assert!(e.is_none() && r.verdict == Verdict::Insisted);
    }

    // Expected: nearest-rank 90th percentile of 1..=10 ms is the 9th value.
    #[test]
    fn the_representative_sample_is_the_90th_percentile_of_tau() {
        let law = LoopLaw::Dismc(DismcParams::default());
        let v: Vec<_> = (1..=10)
            .map(|i| sample(i as f64 * 1e-3, 0.0, 0.0))
            .collect();
        let (r, _) = check(&law, 0.1, &v, false);
        assert!((r.latency_ms.unwrap() - 9.0).abs() < 1e-9);
    }
}
