//! Stability of the nominal tangent loop when the controller sees the world late (latency) or
//! through a head pose from the wrong instant (pose/image misalignment).
//!
//! ## The loop and its instants
//! Per axis of the tangent plane (nominal: no disturbance, a target at rest `q`, `J J⁺ = I` on
//! the tangent plane) the head's pointing coordinate `p(t)` integrates the task velocity `v`
//! that the joints are commanded, held constant over each sample (zero-order hold):
//! `ṗ(t) = v_k` for `t ∈ [kT, (k+1)T)`. Hence `p_{k+1} = p_k + T v_k` (the integrator plant
//! `e_{k+1} = e_k + T v_k`, `e = p − q`) and, between samples, `p` is linear in time:
//!
//! `p(kT − σ) = p_{k−d} − α T v_{k−d−1}` for an age `σ = (d + α) T`, `d ∈ ℕ`, `α ∈ [0, 1)`.
//!
//! The command `v_k` acts from `t_k = kT`. It is computed from
//! - an **image exposed at `t_img = kT − τ`**, `τ = (d + α) T` the [`Timing::latency`];
//! - a reference `A_d` made from that image with the **head pose of `t_pose = t_img − δ`**
//!   ([`Timing::misalignment`] `δ`; `δ > 0`: the pose is older than the image, `δ < 0`: newer;
//!   causality needs `t_pose ≤ t_k`, i.e. `τ + δ ≥ 0`). The camera measures the target relative
//!   to the head at `t_img`, `q − p(t_img)`; rotating it into the base frame with the pose of
//!   `t_pose` gives, per axis, `A_d = q + p(t_pose) − p(t_img)`: when the pose is older than the
//!   image, the head's own motion during `δ` shows up as target motion;
//! - the output `y = p(t_y)` from the **head pose of `t_y = kT − τ_y`** ([`Timing::output_age`]);
//! - and the error `e = y − A_d` (eq. 10).
//!
//! Two presets name the cases of issue 14. [`Timing::pure_latency`]`(τ)`: `τ_y = τ`, `δ = 0`,
//! the error is the image's own error, `τ` old (`e = p(t_img) − q`, also what a loop gets for
//! the error whenever `y` and `A_d` use one and the same pose reading). [`Timing::misaligned`]`(τ,
//! δ)`: `y` read fresh at `t_k` (`τ_y = 0`) and `A_d` from the image with a pose `δ` older; with
//! `δ = 0` this loop does not see the latency at all (`e = p(t_k) − q`) and Theorem 1 holds as
//! printed, for every `τ`.
//!
//! ## The characteristic polynomial
//! The pulse transfer function from `v` to `p(kT − σ)` is the modified z-transform of the
//! zero-order-held integrator (`m = 1 − α`; Jury's modified z-transform, see Franklin, Powell &
//! Workman, *Digital Control of Dynamic Systems*, 3rd ed., on the modified z-transform; the same
//! as the augmented-state sampling of a system with time delay in Åström & Wittenmark,
//! *Computer-Controlled Systems*, 3rd ed., Ch. 2):
//!
//! `P_σ(z) = T((1 − α) z + α) / (z^{d+1} (z − 1))`.
//!
//! Every law is a linear difference equation `a_v(z) V = b_e(z) E + b_r(z) A_d` (per axis, see
//! [`LoopLaw`]); with `Y = P_{τ_y} V`, `A_d = (P_{τ+δ} − P_τ) V`, `E = Y − A_d` and the common
//! denominator `z^D (z − 1)`, `D = 1 + max d` over the three ages,
//!
//! `χ(z) = a_v(z) z^D (z − 1) − T [b_e(z) N_y(z) + (b_r(z) − b_e(z)) N_a(z)]`,
//!
//! `N_σ = ((1 − α) z + α) z^{D−d−1}`, `N_y = N_{τ_y}`, `N_a = N_{τ+δ} − N_τ`. It is the
//! characteristic polynomial of the explicit augmented state `(p_k, v_{k−1}, …, v_{k−D},
//! controller states)` up to roots at `z = 0`, which [`char_poly`] removes (they are exact zero
//! coefficients: delay-line states and the `z/z` of `α = 0`). At `τ = δ = τ_y = 0` the DISMC
//! polynomial is Theorem 1's `z² − (1 + G) z + G(1 − T)`. The crate's tests check `χ` against a
//! sample-level simulation of the real controllers on the held integrator, and
//! `scripts/latency_roots.py` against the eigenvalues of the augmented state matrix built
//! independently in numpy.
//!
//! ## Example
//! ```
//! use sightline_control::{DismcParams, LoopLaw, Timing, analyse, delay_margin};
//! let law = LoopLaw::Dismc(DismcParams::default()); // the paper's G = −0.5, e-reading
//! // τ = 0: Theorem 1's loop, eigenvalues 0.9227 and −0.4227 at T = 0.22 s.
//! let a = analyse(&law, Timing::ZERO, 0.22).unwrap();
//! assert!((a.spectral_radius - 0.9227).abs() < 5e-5 && a.stable);
//! // The paper's gain tolerates about two thirds of a sample of pure latency: 0.664 T.
//! let m = delay_margin(&law, 0.22).unwrap();
//! assert!((m.samples - 0.6640).abs() < 1e-4);
//! assert!((m.seconds - m.samples * 0.22).abs() < 1e-15);
//! ```

use crate::poly::{padd, pmul, pscale, zpow};
use crate::{
    DismcParams, DismcVariant, LatencyError, PidParams, PidPlacement, Poly, Reading, SmcParams,
    stability_bounds,
};
use nalgebra::Complex;

/// Largest age (latency, pose age, output age) accepted, in samples.
pub const MAX_AGE_SAMPLES: f64 = 64.0;

/// Grid step of the margin searches (samples): a stable window narrower than this beyond the
/// first edge cannot change a margin, an unstable window narrower than this before it could be
/// missed (none was found for the laws here; the closed forms agree).
pub const MARGIN_GRID_SAMPLES: f64 = 1.0 / 64.0;

/// Width to which margin and gain edges are bisected (samples, resp. gain units).
pub const EDGE_TOLERANCE: f64 = 1e-10;

/// How far [`delay_margin`] and [`misalignment_tolerance`] search (samples).
pub const DEFAULT_SEARCH_SAMPLES: f64 = 16.0;

/// Grid points of [`admissible_gains`] before the edges are bisected.
pub const GAIN_GRID_POINTS: usize = 2000;

/// When the controller's inputs were taken, relative to the command's onset `t_k = kT`, in
/// samples of `T` (see the module docs for the per-axis model).
///
/// Invariants (checked by [`Timing::validate`]): all fields finite; `0 ≤ latency`,
/// `0 ≤ output_age`, `0 ≤ latency + misalignment` (the pose is not from the future), each age
/// `≤` [`MAX_AGE_SAMPLES`].
///
/// ```
/// use sightline_control::Timing;
/// let t = Timing::from_seconds(0.05, 0.011, 0.0, 0.22).unwrap(); // 50 ms image, pose 11 ms older
/// assert!((t.latency - 0.05 / 0.22).abs() < 1e-15 && (t.pose_age() - 0.061 / 0.22).abs() < 1e-15);
/// assert!(Timing::misaligned(0.1, -0.2).validate().is_err()); // pose from after t_k
/// assert_eq!(Timing::pure_latency(0.5).output_age, 0.5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timing {
    /// `τ/T`: age of the image (exposure) at the command's onset.
    pub latency: f64,
    /// `δ/T`: the pose that turns the image's direction into `A_d` is this much older than the
    /// image (`t_pose = t_img − δ`); negative: newer.
    pub misalignment: f64,
    /// `τ_y/T`: age of the head pose used for the output `y` in `e = y − A_d`.
    pub output_age: f64,
}

impl Timing {
    /// No latency, no misalignment: Theorem 1's loop.
    pub const ZERO: Timing = Timing {
        latency: 0.0,
        misalignment: 0.0,
        output_age: 0.0,
    };

    /// Pure latency `τ/T = samples`: `y` and `A_d` both from the image's instant (the whole
    /// error is `τ` old).
    pub fn pure_latency(samples: f64) -> Timing {
        Timing {
            latency: samples,
            misalignment: 0.0,
            output_age: samples,
        }
    }

    /// A fresh output (`τ_y = 0`) and `A_d` from an image `latency` samples old with a pose
    /// `misalignment` samples older than the image (negative: newer).
    pub fn misaligned(latency: f64, misalignment: f64) -> Timing {
        Timing {
            latency,
            misalignment,
            output_age: 0.0,
        }
    }

    /// The same from seconds: `latency_s = τ`, `misalignment_s = δ`, `output_age_s = τ_y`,
    /// divided by the sample time `T`.
    pub fn from_seconds(
        latency_s: f64,
        misalignment_s: f64,
        output_age_s: f64,
        sample_time: f64,
    ) -> Result<Timing, LatencyError> {
        check_sample_time(sample_time)?;
        let t = Timing {
            latency: latency_s / sample_time,
            misalignment: misalignment_s / sample_time,
            output_age: output_age_s / sample_time,
        };
        t.validate()?;
        Ok(t)
    }

    /// `(τ + δ)/T`: age of the pose used for `A_d`.
    pub fn pose_age(&self) -> f64 {
        self.latency + self.misalignment
    }

    /// Check the invariants.
    pub fn validate(&self) -> Result<(), LatencyError> {
        let bad = |field, value, reason| {
            Err(LatencyError::InvalidTiming {
                field,
                value,
                reason,
            })
        };
        for (field, v) in [
            ("latency", self.latency),
            ("misalignment", self.misalignment),
            ("output_age", self.output_age),
        ] {
            if !v.is_finite() {
                return bad(field, v, "must be finite");
            }
        }
        if !(0.0..=MAX_AGE_SAMPLES).contains(&self.latency) {
            return bad("latency", self.latency, "must be in [0, 64] samples");
        }
        if !(0.0..=MAX_AGE_SAMPLES).contains(&self.output_age) {
            return bad("output_age", self.output_age, "must be in [0, 64] samples");
        }
        if self.pose_age() < 0.0 {
            return bad(
                "misalignment",
                self.misalignment,
                "must be >= -latency (the pose cannot be newer than the command's onset)",
            );
        }
        if self.pose_age() > MAX_AGE_SAMPLES {
            return bad(
                "misalignment",
                self.misalignment,
                "latency + misalignment must be <= 64 samples",
            );
        }
        Ok(())
    }

    /// One line: `latency 0.5 samples (0.11 s), pose 0.2 samples (0.044 s) older than the image,
    /// output 0 samples old`.
    pub fn describe(&self, sample_time: f64) -> String {
        let (rel, m) = if self.misalignment >= 0.0 {
            ("older", self.misalignment)
        } else {
            ("newer", -self.misalignment)
        };
        format!(
            "latency {} samples ({} s), pose {m} samples ({} s) {rel} than the image, output {} \
             samples ({} s) old",
            self.latency,
            self.latency * sample_time,
            m * sample_time,
            self.output_age,
            self.output_age * sample_time
        )
    }
}

/// A control law as seen by the linear analysis: one axis of the nominal tangent loop.
///
/// The per-axis difference equations `a_v(z) V = b_e(z) E + b_r(z) A_d` (`E`: the error the
/// law sees, `A_d`: the reference it sees, `V`: its task-space velocity `J u`):
///
/// | law | `a_v` | `b_e` | `b_r` |
/// |---|---|---|---|
/// | DISMC, paper estimate `d̂_k = A_{d,k} − A_{d,k−1}` (also [`DismcVariant::Tangent`], identical per axis) | `T z(z−1)` | `−c z(z−1) + TG z` | `(z−1)²` |
/// | DISMC, Xu–Abidi `d̂_k = e_{k−1} + T v_{k−1} − e_k` | `T (z−1)²` | `−c z(z−1) + TG z − (z−1)²` | `0` |
/// | DISMC's PI core without feed-forward (`d̂ = 0`; [`LoopLaw::DismcPiCore`]) | `T z(z−1)` | `−c z(z−1) + TG z` | `0` |
/// | PID, paper placement | `z(z−1)` | `−[Kp T z² + (Ki/T)(z−1)² + Kd z(z−1)]` | `0` |
/// | PID, textbook placement | `z(z−1)` | `−[Kp z(z−1) + Ki T z² + (Kd/T)(z−1)²]` | `0` |
/// | SMC, `v = −λ e + d̂/T` | `T z` | `−λ T z` | `z − 1` |
///
/// with `c = x + K − TG` where `x = 1` for the e-reading and `x = 0` for the literal reading
/// (`x₂ = y = A` is radial, `J⁺A = 0`: the term has no tangent component), `K` as given or
/// Theorem 1's `(T − 1)G`; the SMC's `λ = q + ε/φ` with a boundary layer `φ` (linearised inside
/// the layer, `|e| < φ`), `λ = q` without one (the sign term is a bounded relay the linear loop
/// does not describe). The PID's `bumpless` and DISMC's `allow_unproven_gains` change only
/// initial conditions and checks, not the loop.
///
/// The **scalar gain** ([`LoopLaw::gain`], [`LoopLaw::with_gain`]) that [`admissible_gains`],
/// [`best_gain`] and [`sweep`] vary: `G` for DISMC (with `K` following Theorem 1 unless fixed),
/// a factor `κ` on all three PID gains (the given gains are `κ = 1`), `q` for SMC.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum LoopLaw {
    /// The DISMC family (paper, Xu–Abidi, tangent), either reading.
    Dismc(DismcParams),
    /// DISMC's PI core alone, `v_k = −(1/T)(x e_k + z_k + (K − TG) e_k)` with `d̂ ≡ 0`: the law
    /// with its reference-rate feed-forward switched off (equivalently, a loop whose `d̂` is fed
    /// the true, unmisaligned reference). Not a controller of this crate; it is the "first
    /// model" of issue 14, kept to check that model's claims.
    DismcPiCore {
        /// `G`.
        g: f64,
        /// `K`; `None` = `(T − 1)G`.
        k: Option<f64>,
        /// Reading of `x₂`.
        reading: Reading,
    },
    /// The velocity-form PID, either placement.
    Pid(PidParams),
    /// Classic discrete SMC.
    Smc(SmcParams),
}

impl From<DismcParams> for LoopLaw {
    fn from(p: DismcParams) -> LoopLaw {
        LoopLaw::Dismc(p)
    }
}
impl From<PidParams> for LoopLaw {
    fn from(p: PidParams) -> LoopLaw {
        LoopLaw::Pid(p)
    }
}
impl From<SmcParams> for LoopLaw {
    fn from(p: SmcParams) -> LoopLaw {
        LoopLaw::Smc(p)
    }
}

impl LoopLaw {
    /// The scalar gain (see the type docs): `G`, `1` for a PID, `q`.
    pub fn gain(&self) -> f64 {
        match self {
            LoopLaw::Dismc(p) => p.g,
            LoopLaw::DismcPiCore { g, .. } => *g,
            LoopLaw::Pid(_) => 1.0,
            LoopLaw::Smc(p) => p.q,
        }
    }

    /// The law with the scalar gain set to `x` (PID: every gain multiplied by `x`).
    pub fn with_gain(&self, x: f64) -> LoopLaw {
        match *self {
            LoopLaw::Dismc(p) => LoopLaw::Dismc(DismcParams { g: x, ..p }),
            LoopLaw::DismcPiCore { k, reading, .. } => LoopLaw::DismcPiCore { g: x, k, reading },
            LoopLaw::Pid(p) => LoopLaw::Pid(PidParams {
                kp: p.kp * x,
                ki: p.ki * x,
                kd: p.kd * x,
                ..p
            }),
            LoopLaw::Smc(p) => LoopLaw::Smc(SmcParams { q: x, ..p }),
        }
    }

    /// The name of the scalar gain (`g`, `pid gain factor`, `q`).
    pub fn gain_name(&self) -> &'static str {
        match self {
            LoopLaw::Dismc(_) | LoopLaw::DismcPiCore { .. } => "g",
            LoopLaw::Pid(_) => "pid gain factor",
            LoopLaw::Smc(_) => "q",
        }
    }

    /// A search range for the scalar gain that contains every stable gain at `T` with no
    /// latency: DISMC `[−4/(2−T)·1.5, 0]` (wider than the literal reading's `−4/(2−T)`),
    /// PID `[0, 4]`, SMC `[0, 4/T]`; for `T ≥ 2` DISMC uses `[−4, 0]`.
    pub fn default_gain_range(&self, sample_time: f64) -> (f64, f64) {
        match self {
            LoopLaw::Dismc(_) | LoopLaw::DismcPiCore { .. } if sample_time < 2.0 => {
                (-6.0 / (2.0 - sample_time), 0.0)
            }
            LoopLaw::Dismc(_) | LoopLaw::DismcPiCore { .. } => (-4.0, 0.0),
            LoopLaw::Pid(_) => (0.0, 4.0),
            LoopLaw::Smc(_) => (0.0, 4.0 / sample_time),
        }
    }

    /// One line naming the law and its gains, e.g. `dismc (e-reading) g = -0.5`.
    pub fn describe(&self) -> String {
        match self {
            LoopLaw::Dismc(p) => {
                let name = match p.variant {
                    DismcVariant::Paper => "dismc",
                    DismcVariant::XuAbidi => "xu-abidi",
                    DismcVariant::Tangent => "dismc-tangent",
                };
                let reading = match p.reading {
                    Reading::Error => "e-reading",
                    Reading::LiteralOutput => "literal reading",
                };
                match p.k {
                    Some(k) => format!("{name} ({reading}) g = {}, k = {k}", p.g),
                    None => format!("{name} ({reading}) g = {}", p.g),
                }
            }
            LoopLaw::DismcPiCore { g, k, reading } => {
                let reading = match reading {
                    Reading::Error => "e-reading",
                    Reading::LiteralOutput => "literal reading",
                };
                match k {
                    Some(k) => {
                        format!("dismc PI core, no feed-forward ({reading}) g = {g}, k = {k}")
                    }
                    None => format!("dismc PI core, no feed-forward ({reading}) g = {g}"),
                }
            }
            LoopLaw::Pid(p) => format!(
                "pid ({} placement) kp = {}, ki = {}, kd = {}",
                match p.placement {
                    PidPlacement::Paper => "paper",
                    PidPlacement::Textbook => "textbook",
                },
                p.kp,
                p.ki,
                p.kd
            ),
            LoopLaw::Smc(p) => match p.boundary_layer {
                Some(phi) => format!("smc q = {}, eps = {}, boundary layer {phi}", p.q, p.eps),
                None => format!("smc q = {}, eps = {} (linear part only)", p.q, p.eps),
            },
        }
    }

    /// Check the parameters (finite; SMC `ε ≥ 0`, `φ > 0`).
    pub fn validate(&self) -> Result<(), LatencyError> {
        let finite = |name, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(LatencyError::InvalidLaw {
                    name,
                    value: v,
                    reason: "must be finite",
                })
            }
        };
        match self {
            LoopLaw::Dismc(DismcParams { g, k, .. }) | LoopLaw::DismcPiCore { g, k, .. } => {
                finite("g", *g)?;
                if let Some(k) = k {
                    finite("k", *k)?;
                }
            }
            LoopLaw::Pid(p) => {
                finite("kp", p.kp)?;
                finite("ki", p.ki)?;
                finite("kd", p.kd)?;
            }
            LoopLaw::Smc(p) => {
                finite("q", p.q)?;
                if !(p.eps.is_finite() && p.eps >= 0.0) {
                    return Err(LatencyError::InvalidLaw {
                        name: "eps",
                        value: p.eps,
                        reason: "must be finite and >= 0",
                    });
                }
                if let Some(phi) = p.boundary_layer
                    && !(phi.is_finite() && phi > 0.0)
                {
                    return Err(LatencyError::InvalidLaw {
                        name: "boundary_layer",
                        value: phi,
                        reason: "must be finite and > 0",
                    });
                }
            }
        }
        Ok(())
    }

    /// `(a_v, b_e, b_r)` of the table above, ascending coefficients in `z`.
    fn difference_equation(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let zz1 = [0.0, -1.0, 1.0]; // z(z − 1)
        let z1sq = [1.0, -2.0, 1.0]; // (z − 1)²
        // −c z(z−1) + TG z, the DISMC core (type docs).
        let core = |g: f64, k: Option<f64>, reading: Reading| {
            let k = k.unwrap_or((t - 1.0) * g);
            let x = match reading {
                Reading::Error => 1.0,
                Reading::LiteralOutput => 0.0,
            };
            padd(&pscale(&zz1, -(x + k - t * g)), &[0.0, t * g], 1.0)
        };
        match *self {
            LoopLaw::Dismc(p) => {
                let core = core(p.g, p.k, p.reading);
                match p.variant {
                    DismcVariant::Paper | DismcVariant::Tangent => {
                        (pscale(&zz1, t), core, z1sq.to_vec())
                    }
                    DismcVariant::XuAbidi => {
                        (pscale(&z1sq, t), padd(&core, &z1sq, -1.0), Vec::new())
                    }
                }
            }
            LoopLaw::DismcPiCore { g, k, reading } => {
                (pscale(&zz1, t), core(g, k, reading), Vec::new())
            }
            LoopLaw::Pid(p) => {
                let z2 = [0.0, 0.0, 1.0];
                let (w2, w1, w0) = match p.placement {
                    // coefficient of z², of (z−1)², of z(z−1)
                    PidPlacement::Paper => (p.kp * t, p.ki / t, p.kd),
                    PidPlacement::Textbook => (p.ki * t, p.kd / t, p.kp),
                };
                let b = padd(&padd(&pscale(&z2, w2), &z1sq, w1), &zz1, w0);
                (zz1.to_vec(), pscale(&b, -1.0), Vec::new())
            }
            LoopLaw::Smc(p) => {
                let lambda = p.q + p.boundary_layer.map_or(0.0, |phi| p.eps / phi);
                (vec![0.0, t], vec![0.0, -lambda * t], vec![-1.0, 1.0])
            }
        }
    }
}

/// The closed loop's characteristic polynomial with its context.
#[derive(Debug, Clone, PartialEq)]
pub struct CharPoly {
    /// `χ(z)` with the roots at the origin removed, made monic.
    pub poly: Poly,
    /// How many roots at `z = 0` were removed.
    pub origin_roots: usize,
    /// The law.
    pub law: LoopLaw,
    /// The timing.
    pub timing: Timing,
    /// Sample time `T` (s).
    pub sample_time: f64,
}

/// The loop's roots and stability at one timing.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopAnalysis {
    /// The characteristic polynomial.
    pub char_poly: CharPoly,
    /// Its roots (without the removed origin roots), decreasing modulus.
    pub roots: Vec<Complex<f64>>,
    /// `max |root|` (the loop's error shrinks like `ρᵏ`).
    pub spectral_radius: f64,
    /// `ρ < 1`.
    pub stable: bool,
}

impl LoopAnalysis {
    /// The dominant root (largest modulus), `None` for a loop without roots.
    pub fn dominant_root(&self) -> Option<Complex<f64>> {
        self.roots.first().copied()
    }
}

fn check_sample_time(t: f64) -> Result<(), LatencyError> {
    if t.is_finite() && t > 0.0 {
        Ok(())
    } else {
        Err(LatencyError::InvalidSampleTime { value: t })
    }
}

/// `N_σ = ((1 − α) z + α) z^{D−d−1}` for `σ = d + α` samples.
fn age_numerator(sigma: f64, big_d: usize) -> Vec<f64> {
    let d = sigma.floor();
    let alpha = sigma - d;
    let shift = big_d - d as usize - 1;
    let mut v = vec![0.0; shift + 2];
    v[shift] = alpha;
    v[shift + 1] = 1.0 - alpha;
    v
}

/// The characteristic polynomial `χ(z)` of the nominal per-axis loop (module docs).
///
/// ```
/// use sightline_control::{DismcParams, LoopLaw, Timing, char_poly};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// // τ = 0: Theorem 1's z² − (1+G) z + G(1−T) = z² − 0.5 z − 0.39.
/// let c = char_poly(&law, Timing::ZERO, 0.22).unwrap();
/// let p = c.poly.coeffs();
/// assert_eq!(p.len(), 3);
/// assert!((p[1] + 0.5).abs() < 1e-15 && (p[0] + 0.39).abs() < 1e-15);
/// // τ = 0.5 T: one more root, z³ + …
/// assert_eq!(char_poly(&law, Timing::pure_latency(0.5), 0.22).unwrap().poly.degree(), Some(3));
/// ```
pub fn char_poly(
    law: &LoopLaw,
    timing: Timing,
    sample_time: f64,
) -> Result<CharPoly, LatencyError> {
    check_sample_time(sample_time)?;
    timing.validate()?;
    law.validate()?;
    let t = sample_time;
    let ages = [timing.output_age, timing.latency, timing.pose_age()];
    let big_d = ages.iter().map(|a| a.floor() as usize).max().unwrap_or(0) + 1;
    let n_y = age_numerator(timing.output_age, big_d);
    let n_a = padd(
        &age_numerator(timing.pose_age(), big_d),
        &age_numerator(timing.latency, big_d),
        -1.0,
    );
    let (a_v, b_e, b_r) = law.difference_equation(t);
    let left = pmul(&pmul(&a_v, &zpow(big_d)), &[-1.0, 1.0]);
    let fb = padd(&pmul(&b_e, &n_y), &pmul(&padd(&b_r, &b_e, -1.0), &n_a), 1.0);
    let chi = padd(&left, &fb, -t);
    let (poly, origin_roots) = Poly::new(chi)?.deflate_origin();
    Ok(CharPoly {
        poly: poly.monic(),
        origin_roots,
        law: *law,
        timing,
        sample_time,
    })
}

/// Roots, spectral radius and stability of the loop at `timing`.
pub fn analyse(
    law: &LoopLaw,
    timing: Timing,
    sample_time: f64,
) -> Result<LoopAnalysis, LatencyError> {
    let char_poly = char_poly(law, timing, sample_time)?;
    let roots = char_poly.poly.roots()?;
    let spectral_radius = roots.iter().map(|r| r.norm()).fold(0.0, f64::max);
    Ok(LoopAnalysis {
        char_poly,
        roots,
        spectral_radius,
        stable: spectral_radius < 1.0,
    })
}

/// `Ok(analysis)` if the loop is stable at `timing`, otherwise
/// [`LatencyError::UnstableAtTiming`] carrying the spectral radius and the law's pure-latency
/// delay margin: the check a live loop makes once it has measured its latency.
///
/// ```
/// use sightline_control::{DismcParams, LatencyError, LoopLaw, Timing, check_timing};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// assert!(check_timing(&law, Timing::pure_latency(0.5), 0.22).is_ok());
/// match check_timing(&law, Timing::pure_latency(0.8), 0.22) {
///     Err(LatencyError::UnstableAtTiming { spectral_radius, delay_margin_samples, .. }) => {
///         assert!(spectral_radius > 1.0);
///         assert!((delay_margin_samples.unwrap() - 0.6640).abs() < 1e-4);
///     }
///     other => panic!("{other:?}"),
/// }
/// ```
pub fn check_timing(
    law: &LoopLaw,
    timing: Timing,
    sample_time: f64,
) -> Result<LoopAnalysis, LatencyError> {
    let a = analyse(law, timing, sample_time)?;
    if a.stable {
        return Ok(a);
    }
    Err(LatencyError::UnstableAtTiming {
        law: law.describe(),
        sample_time,
        timing: timing.describe(sample_time),
        latency_samples: timing.latency,
        misalignment_samples: timing.misalignment,
        spectral_radius: a.spectral_radius,
        delay_margin_samples: delay_margin(law, sample_time)
            .ok()
            .and_then(|m| match m.edge {
                Edge::At { .. } => Some(m.samples),
                Edge::Beyond { .. } => None,
            }),
    })
}

/// Where a one-parameter search found the stability edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Edge {
    /// The loop is stable on `[0, at)` and unstable just beyond; `crossing` is the dominant root
    /// just beyond the edge (its argument `ω` is the oscillation the loop starts with,
    /// `ω/(2πT)` Hz; `ω = 0`: a real root through `+1`, `ω = π`: through `−1`).
    At {
        /// The edge (samples).
        at: f64,
        /// The dominant root just beyond the edge.
        crossing: Complex<f64>,
    },
    /// Stable over the whole searched range `[0, limit]`.
    Beyond {
        /// The end of the search (samples).
        limit: f64,
    },
}

/// The delay margin of a law: the largest pure latency that keeps it stable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayMargin {
    /// The margin `τ_max/T` (samples); the search limit if [`Edge::Beyond`].
    pub samples: f64,
    /// `τ_max` in seconds.
    pub seconds: f64,
    /// The edge found.
    pub edge: Edge,
    /// Spectral radius without latency.
    pub spectral_radius_at_zero: f64,
    /// Sample time (s).
    pub sample_time: f64,
}

impl DelayMargin {
    /// Frequency (Hz) of the mode that goes unstable at the edge, `arg(crossing)/(2πT)`.
    pub fn crossing_hz(&self) -> Option<f64> {
        match self.edge {
            Edge::At { crossing, .. } => {
                Some(crossing.arg().abs() / (2.0 * std::f64::consts::PI * self.sample_time))
            }
            Edge::Beyond { .. } => None,
        }
    }
}

/// Scan `x ∈ [0, limit]` on [`MARGIN_GRID_SAMPLES`] steps for the first `x` where
/// `timing_of(x)` is unstable, then bisect to [`EDGE_TOLERANCE`].
fn find_edge(
    law: &LoopLaw,
    sample_time: f64,
    limit: f64,
    timing_of: &dyn Fn(f64) -> Timing,
) -> Result<Edge, LatencyError> {
    let steps = (limit / MARGIN_GRID_SAMPLES).ceil() as usize;
    let mut prev = 0.0;
    for i in 1..=steps {
        let x = (i as f64 * MARGIN_GRID_SAMPLES).min(limit);
        let a = analyse(law, timing_of(x), sample_time)?;
        if !a.stable {
            let (mut lo, mut hi) = (prev, x);
            let mut crossing = a.dominant_root().unwrap_or_default();
            while hi - lo > EDGE_TOLERANCE {
                let mid = 0.5 * (lo + hi);
                let m = analyse(law, timing_of(mid), sample_time)?;
                if m.stable {
                    lo = mid;
                } else {
                    hi = mid;
                    crossing = m.dominant_root().unwrap_or_default();
                }
            }
            return Ok(Edge::At {
                at: 0.5 * (lo + hi),
                crossing,
            });
        }
        prev = x;
    }
    Ok(Edge::Beyond { limit })
}

fn stable_at_zero(
    law: &LoopLaw,
    timing: Timing,
    sample_time: f64,
) -> Result<LoopAnalysis, LatencyError> {
    let a = analyse(law, timing, sample_time)?;
    if !a.stable {
        return Err(LatencyError::UnstableWithoutLatency {
            law: law.describe(),
            sample_time,
            spectral_radius: a.spectral_radius,
        });
    }
    Ok(a)
}

/// The delay margin (pure latency, [`Timing::pure_latency`]) of `law` at `T`, searched up to
/// [`DEFAULT_SEARCH_SAMPLES`]: cheap enough (a few hundred small root computations) for a live
/// loop to call once it has measured its latency.
pub fn delay_margin(law: &LoopLaw, sample_time: f64) -> Result<DelayMargin, LatencyError> {
    delay_margin_up_to(law, sample_time, DEFAULT_SEARCH_SAMPLES)
}

/// [`delay_margin`] with the search limit `max_samples` (≤ [`MAX_AGE_SAMPLES`]).
pub fn delay_margin_up_to(
    law: &LoopLaw,
    sample_time: f64,
    max_samples: f64,
) -> Result<DelayMargin, LatencyError> {
    check_limit("latency", max_samples)?;
    let zero = stable_at_zero(law, Timing::ZERO, sample_time)?;
    let edge = find_edge(law, sample_time, max_samples, &Timing::pure_latency)?;
    let samples = match edge {
        Edge::At { at, .. } => at,
        Edge::Beyond { limit } => limit,
    };
    Ok(DelayMargin {
        samples,
        seconds: samples * sample_time,
        edge,
        spectral_radius_at_zero: zero.spectral_radius,
        sample_time,
    })
}

fn check_limit(name: &'static str, max: f64) -> Result<(), LatencyError> {
    if max.is_finite() && max > 0.0 && max <= MAX_AGE_SAMPLES {
        Ok(())
    } else {
        Err(LatencyError::InvalidRange {
            name,
            lo: 0.0,
            hi: max,
            reason: "the search limit must be in (0, 64] samples",
        })
    }
}

/// The first edge along any one-parameter family of timings: the smallest `x ∈ (0, limit]`
/// (samples) at which `timing_of(x)` is unstable, scanned on [`MARGIN_GRID_SAMPLES`] and
/// bisected to [`EDGE_TOLERANCE`]. `timing_of(0)` must be stable
/// ([`LatencyError::UnstableWithoutLatency`] otherwise). [`delay_margin`] is this along
/// [`Timing::pure_latency`].
///
/// ```
/// use sightline_control::{DismcParams, Edge, LoopLaw, Timing, stability_edge};
/// // One fresh pose reading used for both y and A_d while the image is x samples old.
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let e = stability_edge(&law, 0.22, 4.0, |x| Timing::misaligned(x, -x)).unwrap();
/// assert!(matches!(e, Edge::At { at, .. } if at > 0.1 && at < 1.0));
/// ```
pub fn stability_edge(
    law: &LoopLaw,
    sample_time: f64,
    limit: f64,
    timing_of: impl Fn(f64) -> Timing,
) -> Result<Edge, LatencyError> {
    check_limit("timing", limit)?;
    stable_at_zero(law, timing_of(0.0), sample_time)?;
    find_edge(law, sample_time, limit, &timing_of)
}

/// The exact delay margin of DISMC (paper or tangent variant, or its PI core; e-reading,
/// `K = (T−1)G`) when it is below one sample: `Some(α*)` with `α* ∈ (0, 1)`, `None` if the loop
/// is unstable at `τ = 0` or stays stable for every `τ < T`.
///
/// For `d = 0` the pure-latency polynomial is the cubic (module docs, `a = 1 − G`,
/// `b = 1 − G(1−T)`)
/// `z³ + ((1−α)a − 2) z² + (1 + αa − (1−α)b) z − αb`,
/// whose coefficients are affine in `α`. Jury's conditions for a monic cubic
/// (`P(1) > 0`, `−P(−1) > 0`, `|c₀| < 1`, `1 − c₀² > |c₁ − c₀c₂|`) change sign only at the roots
/// of linear or quadratic equations in `α`; the margin is the first of those roots at which the
/// test fails (closed form; [`delay_margin`] agrees to its bisection tolerance).
///
/// ```
/// use sightline_control::{DismcParams, LoopLaw, delay_margin, latency::dismc_delay_margin_exact};
/// let exact = dismc_delay_margin_exact(-0.5, 0.22).unwrap();
/// let m = delay_margin(&LoopLaw::Dismc(DismcParams::default()), 0.22).unwrap();
/// assert!((exact - m.samples).abs() < 1e-9);
/// ```
pub fn dismc_delay_margin_exact(g: f64, sample_time: f64) -> Option<f64> {
    if !(g.is_finite() && sample_time.is_finite() && sample_time > 0.0) {
        return None;
    }
    let (a, b) = (1.0 - g, 1.0 - g * (1.0 - sample_time));
    // c_i(α) = p_i + q_i α.
    let c2 = (a - 2.0, -a);
    let c1 = (1.0 - b, a + b);
    let c0 = (0.0, -b);
    let at = |c: (f64, f64), x: f64| c.0 + c.1 * x;
    let jury = |x: f64| {
        let (k2, k1, k0) = (at(c2, x), at(c1, x), at(c0, x));
        1.0 + k2 + k1 + k0 > 0.0
            && 1.0 - k2 + k1 - k0 > 0.0
            && k0.abs() < 1.0
            && 1.0 - k0 * k0 > (k1 - k0 * k2).abs()
    };
    if !crate::PerAxisLoop::theorem1(g, sample_time).is_stable() {
        return None;
    }
    let mut cand: Vec<f64> = Vec::new();
    let mut linear = |p: f64, q: f64| {
        if q != 0.0 {
            cand.push(-p / q);
        }
    };
    linear(1.0 + c2.0 + c1.0 + c0.0, c2.1 + c1.1 + c0.1);
    linear(1.0 - c2.0 + c1.0 - c0.0, -c2.1 + c1.1 - c0.1);
    linear(c0.0 - 1.0, c0.1);
    linear(c0.0 + 1.0, c0.1);
    // 1 − c₀² ∓ (c₁ − c₀c₂) = 0: quadratics r0 + r1 α + r2 α².
    for sgn in [1.0, -1.0] {
        let r0 = 1.0 - c0.0 * c0.0 - sgn * (c1.0 - c0.0 * c2.0);
        let r1 = -2.0 * c0.0 * c0.1 - sgn * (c1.1 - c0.0 * c2.1 - c0.1 * c2.0);
        let r2 = -c0.1 * c0.1 + sgn * c0.1 * c2.1;
        if r2.abs() < 1e-300 {
            if r1 != 0.0 {
                cand.push(-r0 / r1);
            }
            continue;
        }
        let disc = r1 * r1 - 4.0 * r2 * r0;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            let q = -0.5 * (r1 + if r1 >= 0.0 { sq } else { -sq });
            if q != 0.0 {
                cand.push(q / r2);
                cand.push(r0 / q);
            }
        }
    }
    cand.retain(|x| *x > 0.0 && *x < 1.0);
    cand.sort_by(f64::total_cmp);
    cand.into_iter()
        .find(|&x| jury(x * (1.0 - 1e-12)) && !jury(x * (1.0 + 1e-12)))
}

/// How much pose/image misalignment a law tolerates, either sign, at a given latency with a
/// fresh output ([`Timing::misaligned`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MisalignmentTolerance {
    /// The latency `τ/T` (samples) it was computed at.
    pub latency: f64,
    /// Largest `δ/T > 0` (pose older than the image) that keeps the loop stable.
    pub older: Edge,
    /// Largest `|δ|/T` with `δ < 0` (pose newer than the image) that keeps it stable; at most
    /// `τ/T` (a pose from after the command's onset does not exist): [`Edge::Beyond`] with
    /// `limit = τ/T` means stable up to that causal limit.
    pub newer: Edge,
    /// Sample time (s).
    pub sample_time: f64,
}

impl MisalignmentTolerance {
    /// `older` as a number of samples (the search limit if [`Edge::Beyond`]).
    pub fn older_samples(&self) -> f64 {
        edge_value(self.older)
    }
    /// `newer` as a number of samples (the causal limit `τ/T` if [`Edge::Beyond`]).
    pub fn newer_samples(&self) -> f64 {
        edge_value(self.newer)
    }
}

fn edge_value(e: Edge) -> f64 {
    match e {
        Edge::At { at, .. } => at,
        Edge::Beyond { limit } => limit,
    }
}

/// The misalignment tolerance of `law` at latency `latency` samples (fresh `y`, module docs):
/// the pose may be up to `older` samples older or `newer` samples newer than the image.
///
/// ```
/// use sightline_control::{DismcParams, Edge, LoopLaw, misalignment_tolerance};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let m = misalignment_tolerance(&law, 0.22, 0.25).unwrap();
/// assert!(m.older_samples() < 0.1); // a pose 0.1 T older than the image is already fatal …
/// assert!(matches!(m.newer, Edge::Beyond { limit } if limit == 0.25)); // … 0.25 T newer is not
/// ```
pub fn misalignment_tolerance(
    law: &LoopLaw,
    sample_time: f64,
    latency: f64,
) -> Result<MisalignmentTolerance, LatencyError> {
    Timing::misaligned(latency, 0.0).validate()?;
    stable_at_zero(law, Timing::misaligned(latency, 0.0), sample_time)?;
    let older_limit = (MAX_AGE_SAMPLES - latency).min(DEFAULT_SEARCH_SAMPLES);
    let older = if older_limit > 0.0 {
        find_edge(law, sample_time, older_limit, &|x| {
            Timing::misaligned(latency, x)
        })?
    } else {
        Edge::Beyond { limit: 0.0 }
    };
    let newer = if latency > 0.0 {
        find_edge(law, sample_time, latency, &|x| {
            Timing::misaligned(latency, -x)
        })?
    } else {
        Edge::Beyond { limit: 0.0 }
    };
    Ok(MisalignmentTolerance {
        latency,
        older,
        newer,
        sample_time,
    })
}

/// The set of stable scalar gains at one timing: a union of open intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct GainSet {
    /// Disjoint intervals `(lo, hi)`, increasing; an end equal to the searched range's end means
    /// the set may continue beyond it.
    pub intervals: Vec<(f64, f64)>,
    /// `true` when the set is a closed form (Theorem 1 / Jury at `τ = δ = τ_y = 0` for DISMC
    /// with `K = (T−1)G`), `false` when found on a grid of [`GAIN_GRID_POINTS`] points with
    /// edges bisected to [`EDGE_TOLERANCE`].
    pub exact: bool,
    /// The searched range.
    pub range: (f64, f64),
    /// The timing.
    pub timing: Timing,
}

impl GainSet {
    /// Whether `x` lies in the set.
    pub fn contains(&self, x: f64) -> bool {
        self.intervals.iter().any(|&(lo, hi)| x > lo && x < hi)
    }
}

fn rho_at(law: &LoopLaw, x: f64, timing: Timing, t: f64) -> Result<f64, LatencyError> {
    Ok(analyse(&law.with_gain(x), timing, t)?.spectral_radius)
}

fn check_range(name: &'static str, (lo, hi): (f64, f64)) -> Result<(), LatencyError> {
    if lo.is_finite() && hi.is_finite() && lo < hi {
        Ok(())
    } else {
        Err(LatencyError::InvalidRange {
            name,
            lo,
            hi,
            reason: "must be finite with lo < hi",
        })
    }
}

/// Closed forms of the DISMC gain set at `τ = δ = τ_y = 0` with `K = (T−1)G`: the e-reading's
/// [`stability_bounds`] (Theorem 1, exact for `T ≤ 4/3`) and the literal reading's
/// `−4/(2−T) < G < 0` for `T < 1` (Jury on `z² − (2+G) z + 1 + G(1−T)`), empty for `T ≥ 1`.
fn closed_form_gains(law: &LoopLaw, timing: Timing, t: f64) -> Option<Vec<(f64, f64)>> {
    let (k, reading) = match law {
        LoopLaw::Dismc(p) => (p.k, p.reading),
        LoopLaw::DismcPiCore { k, reading, .. } => (*k, *reading),
        _ => return None,
    };
    if timing != Timing::ZERO || k.is_some() {
        return None;
    }
    match reading {
        Reading::Error => Some(stability_bounds(t).map(|b| vec![b]).unwrap_or_default()),
        Reading::LiteralOutput if t < 1.0 => Some(vec![(-4.0 / (2.0 - t), 0.0)]),
        Reading::LiteralOutput => Some(Vec::new()),
    }
}

/// The stable set of the scalar gain ([`LoopLaw::gain`]) at `timing`, searched in `range`
/// (`None`: [`LoopLaw::default_gain_range`]). Exact at `τ = 0` for DISMC (see [`GainSet::exact`]);
/// at `τ = 0`, e-reading, it is Theorem 1's `2/(T−2) < G < 0` (for `T ≤ 4/3`).
///
/// ```
/// use sightline_control::{DismcParams, LoopLaw, Timing, admissible_gains};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let s = admissible_gains(&law, Timing::ZERO, 0.22, None).unwrap();
/// assert!(s.exact && s.intervals == vec![(2.0 / (0.22 - 2.0), 0.0)]);
/// let s = admissible_gains(&law, Timing::pure_latency(0.5), 0.22, None).unwrap();
/// assert!(!s.exact && s.intervals.len() == 1 && s.intervals[0].0 > 2.0 / (0.22 - 2.0));
/// ```
pub fn admissible_gains(
    law: &LoopLaw,
    timing: Timing,
    sample_time: f64,
    range: Option<(f64, f64)>,
) -> Result<GainSet, LatencyError> {
    check_sample_time(sample_time)?;
    timing.validate()?;
    law.validate()?;
    let range = range.unwrap_or_else(|| law.default_gain_range(sample_time));
    check_range("gains", range)?;
    if let Some(iv) = closed_form_gains(law, timing, sample_time) {
        let intervals = iv
            .into_iter()
            .filter_map(|(a, b)| {
                let (a, b) = (a.max(range.0), b.min(range.1));
                (a < b).then_some((a, b))
            })
            .collect();
        return Ok(GainSet {
            intervals,
            exact: true,
            range,
            timing,
        });
    }
    let n = GAIN_GRID_POINTS;
    let x_at = |i: usize| range.0 + (range.1 - range.0) * i as f64 / n as f64;
    let stable =
        |x: f64| -> Result<bool, LatencyError> { Ok(rho_at(law, x, timing, sample_time)? < 1.0) };
    // Bisect the edge between a stable and an unstable grid point.
    let bisect = |mut s: f64, mut u: f64| -> Result<f64, LatencyError> {
        while (u - s).abs() > EDGE_TOLERANCE * s.abs().max(1.0) {
            let m = 0.5 * (s + u);
            if stable(m)? {
                s = m;
            } else {
                u = m;
            }
        }
        Ok(0.5 * (s + u))
    };
    let mut intervals = Vec::new();
    let mut start: Option<f64> = None;
    let mut prev_stable = false;
    for i in 0..=n {
        let x = x_at(i);
        let s = stable(x)?;
        match (prev_stable, s) {
            (false, true) => start = Some(if i == 0 { x } else { bisect(x, x_at(i - 1))? }),
            (true, false) => {
                let end = bisect(x_at(i - 1), x)?;
                intervals.push((start.take().unwrap_or(range.0), end));
            }
            _ => {}
        }
        prev_stable = s;
    }
    if let Some(a) = start {
        intervals.push((a, range.1));
    }
    Ok(GainSet {
        intervals,
        exact: false,
        range,
        timing,
    })
}

/// The gain that minimises the spectral radius (maximises the stability radius `1 − ρ`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BestGain {
    /// The scalar gain.
    pub gain: f64,
    /// Its spectral radius.
    pub spectral_radius: f64,
    /// The timing.
    pub timing: Timing,
}

/// The scalar gain in `range` (`None`: the default range) with the smallest spectral radius at
/// `timing`: a grid of [`GAIN_GRID_POINTS`] points, then golden-section search between the
/// best point's neighbours to [`EDGE_TOLERANCE`]. Errors with [`LatencyError::NoStableGain`]
/// if even the best gain is unstable.
///
/// ```
/// use sightline_control::{DismcParams, LoopLaw, Timing, best_gain};
/// // τ = 0: G = −1 puts both roots at ±√(1−T), the smallest radius possible.
/// let b = best_gain(&LoopLaw::Dismc(DismcParams::default()), Timing::ZERO, 0.22, None).unwrap();
/// assert!((b.gain + 1.0).abs() < 1e-6 && (b.spectral_radius - 0.78f64.sqrt()).abs() < 1e-6);
/// ```
pub fn best_gain(
    law: &LoopLaw,
    timing: Timing,
    sample_time: f64,
    range: Option<(f64, f64)>,
) -> Result<BestGain, LatencyError> {
    check_sample_time(sample_time)?;
    timing.validate()?;
    law.validate()?;
    let range = range.unwrap_or_else(|| law.default_gain_range(sample_time));
    check_range("gains", range)?;
    let n = GAIN_GRID_POINTS;
    let x_at = |i: usize| range.0 + (range.1 - range.0) * i as f64 / n as f64;
    let f = |x: f64| rho_at(law, x, timing, sample_time);
    let mut best = (0usize, f64::INFINITY);
    for i in 0..=n {
        let r = f(x_at(i))?;
        if r < best.1 {
            best = (i, r);
        }
    }
    let (mut a, mut b) = (x_at(best.0.saturating_sub(1)), x_at((best.0 + 1).min(n)));
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while (b - a).abs() > EDGE_TOLERANCE {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = f(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = f(d)?;
        }
    }
    let x = 0.5 * (a + b);
    let (gain, spectral_radius) = match f(x)? {
        r if r <= best.1 => (x, r),
        _ => (x_at(best.0), best.1),
    };
    if spectral_radius >= 1.0 {
        return Err(LatencyError::NoStableGain {
            law: format!("{} ({})", law.describe(), law.gain_name()),
            sample_time,
            timing: timing.describe(sample_time),
            lo: range.0,
            hi: range.1,
        });
    }
    Ok(BestGain {
        gain,
        spectral_radius,
        timing,
    })
}

/// One point of a [`sweep`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SweepPoint {
    /// The scalar gain.
    pub gain: f64,
    /// The timing.
    pub timing: Timing,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// `ρ < 1`.
    pub stable: bool,
}

/// A grid over (gain, timing) for one sample time.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sweep {
    /// Sample time (s).
    pub sample_time: f64,
    /// The gains (columns).
    pub gains: Vec<f64>,
    /// The timings (rows).
    pub timings: Vec<Timing>,
    /// Row-major: `points[i * gains.len() + j]` is timing `i`, gain `j`.
    pub points: Vec<SweepPoint>,
}

impl Sweep {
    /// The point at timing `i`, gain `j`.
    pub fn at(&self, i: usize, j: usize) -> Option<&SweepPoint> {
        (i < self.timings.len() && j < self.gains.len())
            .then(|| &self.points[i * self.gains.len() + j])
    }
}

/// Spectral radius and stability of `law` for every (timing, gain) pair, e.g. over (G, τ) with
/// [`Timing::pure_latency`] or over (G, δ) with [`Timing::misaligned`].
///
/// ```
/// use sightline_control::{DismcParams, LoopLaw, Timing, sweep};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let taus: Vec<Timing> = [0.0, 0.5, 1.0].iter().map(|&t| Timing::pure_latency(t)).collect();
/// let s = sweep(&law, 0.22, &[-0.5, -0.1], &taus).unwrap();
/// assert!(s.at(0, 0).unwrap().stable && s.at(1, 0).unwrap().stable);
/// assert!(!s.at(2, 0).unwrap().stable); // a whole sample is too much for G = −0.5
/// ```
pub fn sweep(
    law: &LoopLaw,
    sample_time: f64,
    gains: &[f64],
    timings: &[Timing],
) -> Result<Sweep, LatencyError> {
    let mut points = Vec::with_capacity(gains.len() * timings.len());
    for &timing in timings {
        for &g in gains {
            let a = analyse(&law.with_gain(g), timing, sample_time)?;
            points.push(SweepPoint {
                gain: g,
                timing,
                spectral_radius: a.spectral_radius,
                stable: a.stable,
            });
        }
    }
    Ok(Sweep {
        sample_time,
        gains: gains.to_vec(),
        timings: timings.to_vec(),
        points,
    })
}
