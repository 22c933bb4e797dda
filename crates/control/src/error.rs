//! Typed errors of the crate: controller construction and stepping ([`ControlError`]) and the
//! latency analysis ([`crate::latency`], [`crate::Poly`], [`LatencyError`]).

/// Errors of the loop analysis with latency and misalignment. Each names the field and value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LatencyError {
    /// A polynomial coefficient is NaN or infinite.
    #[error("polynomial coefficient c{index} = {value} is not finite")]
    NonFiniteCoefficient {
        /// Index of the coefficient (power of z).
        index: usize,
        /// The value.
        value: f64,
    },
    /// The polynomial is too large for the companion-matrix root finder.
    #[error("polynomial of degree {degree} exceeds the root finder's maximum degree {max}")]
    DegreeTooLarge {
        /// Degree of the polynomial.
        degree: usize,
        /// The largest accepted degree.
        max: usize,
    },
    /// The Schur iteration on the companion matrix did not converge.
    #[error("root finder did not converge on a polynomial of degree {degree}")]
    RootFinderFailed {
        /// Degree of the polynomial.
        degree: usize,
    },
    /// The sample time is not finite and positive.
    #[error("sample time T = {value} s is invalid: must be finite and > 0")]
    InvalidSampleTime {
        /// The value given (s).
        value: f64,
    },
    /// A timing field (in samples) is not finite or outside its domain.
    #[error("timing field `{field}` = {value} samples is invalid: {reason}")]
    InvalidTiming {
        /// `latency`, `misalignment` or `output_age`.
        field: &'static str,
        /// The value given (samples of T).
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A law parameter is not finite or outside its domain.
    #[error("control law parameter `{name}` = {value} is invalid: {reason}")]
    InvalidLaw {
        /// Parameter name as in scenario files (`g`, `k`, `kp`, `ki`, `kd`, `q`, `eps`,
        /// `boundary_layer`, `gain`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A search range is empty, reversed or not finite.
    #[error("range `{name}` = [{lo}, {hi}] is invalid: {reason}")]
    InvalidRange {
        /// Which range (`gains`, `latency`, `misalignment`).
        name: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A margin was asked of a loop that is already unstable without latency or misalignment.
    #[error(
        "{law} at T = {sample_time} s is unstable even without latency (spectral radius \
         {spectral_radius}); it has no delay margin"
    )]
    UnstableWithoutLatency {
        /// The law and its gains.
        law: String,
        /// Sample time (s).
        sample_time: f64,
        /// Spectral radius of the loop at τ = 0, δ = 0.
        spectral_radius: f64,
    },
    /// The loop is unstable at the given timing (what a live loop reports before refusing to
    /// start).
    #[error(
        "{law} at T = {sample_time} s is unstable with {timing}: spectral radius \
         {spectral_radius}; its delay margin is {}",
        margin_text(*delay_margin_samples, *sample_time)
    )]
    UnstableAtTiming {
        /// The law and its gains.
        law: String,
        /// Sample time (s).
        sample_time: f64,
        /// The timing, as text (latency, misalignment, output age in samples and seconds).
        timing: String,
        /// Latency τ/T (samples).
        latency_samples: f64,
        /// Misalignment δ/T (samples; > 0: pose older than the image).
        misalignment_samples: f64,
        /// Spectral radius at this timing (≥ 1).
        spectral_radius: f64,
        /// The law's pure-latency delay margin (samples), `None` if it could not be computed.
        delay_margin_samples: Option<f64>,
    },
    /// No gain in the searched range is stable at this timing.
    #[error("{law}: no gain in [{lo}, {hi}] is stable at T = {sample_time} s with {timing}")]
    NoStableGain {
        /// The law (its gain axis).
        law: String,
        /// Sample time (s).
        sample_time: f64,
        /// The timing, as text.
        timing: String,
        /// Lower end of the searched range.
        lo: f64,
        /// Upper end of the searched range.
        hi: f64,
    },
}

fn margin_text(samples: Option<f64>, sample_time: f64) -> String {
    match samples {
        Some(s) => format!("{s:.4} samples ({:.4} s)", s * sample_time),
        None => "unknown".to_string(),
    }
}

/// Errors of controller construction and stepping. Each carries the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// `G` (or `T`) violates Theorem 1: `2/(T−2) < G < 0` with `T < 2`.
    #[error("{}", theorem1_message(*g, *sample_time, *lower))]
    GainOutsideTheorem1 {
        /// The gain given.
        g: f64,
        /// The sample time (s).
        sample_time: f64,
        /// The lower bound `2/(T−2)` (−inf when `T ≥ 2`).
        lower: f64,
    },
    /// `G` satisfies Theorem 1's inequality but the nominal loop is unstable: for
    /// `4/3 < T < 2` the printed bound is not sufficient, Jury also needs `G > −1/(T−1)`.
    #[error(
        "DISMC gain g = {g} at T = {sample_time} s satisfies Theorem 1's 2/(T-2) < g < 0 but the \
         nominal loop is unstable: for T > 4/3 Jury's test also needs g > -1/(T-1) = {lower}; \
         set allow_unproven_gains = true to run it anyway"
    )]
    GainUnstable {
        /// The gain given.
        g: f64,
        /// The sample time (s).
        sample_time: f64,
        /// `−1/(T−1)`.
        lower: f64,
    },
    /// `K` differs from Theorem 1's `K = (T−1)G`.
    #[error(
        "DISMC gain k = {k} differs from Theorem 1's K = (T-1)G = {expected}; \
         set allow_unproven_gains = true to run it anyway"
    )]
    KOutsideTheorem1 {
        /// The K given.
        k: f64,
        /// `(T−1)G`.
        expected: f64,
    },
    /// A parameter is not finite or outside its domain.
    #[error("controller parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Parameter name as in scenario files.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// An input of the step is NaN or infinite.
    #[error("controller input `{what}` is not finite (value {value})")]
    NonFinite {
        /// Which input (`e`, `y`, `a_d`, `jacobian`, `pinv`, `sample_time`).
        what: &'static str,
        /// The first offending value.
        value: f64,
    },
    /// Sizes of `J`, `J⁺`, `u` or `bounds` do not agree.
    #[error("controller input sizes disagree: {what} has {got}, expected {expected}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// Size found.
        got: usize,
        /// Size expected.
        expected: usize,
    },
    /// The computed command was not finite (overflow); `u = 0` was written.
    #[error("controller produced a non-finite command for joint {joint}")]
    NonFiniteOutput {
        /// Joint index (0-based).
        joint: usize,
    },
}

fn theorem1_message(g: f64, sample_time: f64, lower: f64) -> String {
    if sample_time < 2.0 {
        format!(
            "DISMC gain g = {g} with sample time T = {sample_time} s is outside Theorem 1's bound \
             2/(T-2) < g < 0 (here {lower} < g < 0); set allow_unproven_gains = true to run it anyway"
        )
    } else {
        format!(
            "DISMC sample time T = {sample_time} s is outside Theorem 1, which needs T < 2 s \
             (then 2/(T-2) < g < 0); no gain, g = {g} included, is proven stable; \
             set allow_unproven_gains = true to run it anyway"
        )
    }
}
