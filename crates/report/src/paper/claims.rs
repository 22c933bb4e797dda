//! The paper's claims: a verdict on each, computed from the metrics, and their tables.

use super::*;

/// Outcome of one claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The numbers support the claim.
    Holds,
    /// The numbers contradict the claim.
    DoesNotHold,
    /// The deciding metrics disagree with each other.
    Mixed,
    /// The numbers cannot decide (tie, nothing settled, no baseline).
    Undecided,
}

impl Verdict {
    /// Lower-case text for tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Mixed => "mixed",
            Verdict::Undecided => "undecided",
        }
    }
    fn css(self) -> &'static str {
        match self {
            Verdict::Holds => "ok",
            Verdict::DoesNotHold => "bad",
            Verdict::Mixed | Verdict::Undecided => "na",
        }
    }
}

/// One of the paper's claims (Section 4: DISMC against PID), decided from the metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// The claim in the paper's words.
    pub claim: &'static str,
    /// The metric(s) that decide it.
    pub metric: &'static str,
    /// The comparison made, e.g. "DISMC < PID".
    pub rule: &'static str,
    /// DISMC's value(s), formatted.
    pub dismc: String,
    /// The baseline's value(s) (PID; classic SMC for chattering when present).
    pub baseline: String,
    /// The outcome.
    pub verdict: Verdict,
    /// Anything that qualifies the verdict (divergence, ties, missing traces).
    pub note: String,
}

/// Chattering index: for each joint j, the number of sign reversals of Δu_{k,j} = u_{k+1,j} − u_{k,j}
/// (increments with |Δu| < 1e-12 skipped, as in `du_sign_changes`) divided by the N_u − 2
/// reversals possible with N_u commands; the maximum over joints. 1 means the command's
/// increment flips sign at every step (chattering), 0 a monotone command; 0 with fewer than 3
/// commands. (The maximum over joints keeps a saturated, constant joint from diluting a
/// chattering one.)
pub fn reversal_fraction(run: &Run) -> f64 {
    let us: Vec<&Vec<f64>> = run.trace.rows.iter().filter_map(|r| r.u.as_ref()).collect();
    let possible = us.len().saturating_sub(2);
    if possible == 0 {
        return 0.0;
    }
    let dof = run.trace.joint_names.len();
    (0..dof)
        .map(|j| {
            let mut last = 0.0f64;
            let mut changes = 0usize;
            for w in us.windows(2) {
                let du = w[1].get(j).copied().unwrap_or(0.0) - w[0].get(j).copied().unwrap_or(0.0);
                if du.abs() < 1e-12 || !du.is_finite() {
                    continue;
                }
                let sg = du.signum();
                if last != 0.0 && sg != last {
                    changes += 1;
                }
                last = sg;
            }
            changes as f64 / possible as f64
        })
        .fold(0.0, f64::max)
}

/// A command chatters when its increment reverses sign at half of the steps or more.
pub const CHATTER_FRACTION: f64 = 0.5;

/// Relative tolerance under which two metric values count as equal (a tie): values computed
/// from identical samples can differ in the last bits through a different summation order.
pub const TIE_RTOL: f64 = 1e-9;

fn lower(a: f64, b: f64) -> (Verdict, String) {
    if (a - b).abs() <= TIE_RTOL * a.abs().max(b.abs()) {
        (
            Verdict::Undecided,
            "equal within 1e-9 relative (a tie)".into(),
        )
    } else if a < b {
        (Verdict::Holds, String::new())
    } else {
        (Verdict::DoesNotHold, String::new())
    }
}

/// Decides each of the paper's six claims for `dismc` against `pid` (and `smc` for
/// chattering, when given). Rules (strict inequalities; values equal within [`TIE_RTOL`]
/// relative are a tie, "undecided"):
///
/// | claim | decided by | holds when |
/// |---|---|---|
/// | smoother | `tv_u` | DISMC < PID |
/// | less oscillatory | `du_sign_changes`, `peak_ratio` | DISMC < PID on sign changes and DISMC ≤ PID on peak ratio ("mixed" if only one) |
/// | lower overshoot | `overshoot_pct` | DISMC < PID |
/// | shorter settling | `ts5_s` (not settled = ∞); if neither settles, `angle_ts_5deg_s` | DISMC < PID |
/// | lower control magnitude | `max_abs_u` | DISMC < PID |
/// | no chattering | Δu reversal fraction ([`reversal_fraction`]) | DISMC's < [`CHATTER_FRACTION`], and, with an SMC run, DISMC's < SMC's |
///
/// A diverged DISMC run fails every claim; a diverged baseline (with DISMC bounded) makes every
/// claim hold, with a note.
pub fn paper_claims(dismc: &Run, pid: &Run, smc: Option<&Run>) -> Vec<Claim> {
    let (d, p) = (&dismc.metrics, &pid.metrics);
    let mut out = Vec::new();

    let (v, n) = lower(d.tv_u, p.tv_u);
    out.push(Claim {
        claim: "smoother convergence",
        metric: "tv_u (total variation of u)",
        rule: "DISMC < PID",
        dismc: fmt_num(Some(d.tv_u)),
        baseline: fmt_num(Some(p.tv_u)),
        verdict: v,
        note: n,
    });

    let du = d.du_sign_changes < p.du_sign_changes;
    let pk = d.peak_ratio <= p.peak_ratio;
    out.push(Claim {
        claim: "less oscillatory",
        metric: "du_sign_changes and peak_ratio",
        rule: "DISMC < PID (sign changes), DISMC ≤ PID (peak ratio)",
        dismc: format!("{}; {}", d.du_sign_changes, fmt_num(Some(d.peak_ratio))),
        baseline: format!("{}; {}", p.du_sign_changes, fmt_num(Some(p.peak_ratio))),
        verdict: match (du, pk) {
            (true, true) => Verdict::Holds,
            (false, false) => Verdict::DoesNotHold,
            _ => Verdict::Mixed,
        },
        note: match (du, pk) {
            (true, false) => "fewer sign changes but a higher peak".into(),
            (false, true) => "peak not higher but as many or more sign changes".into(),
            _ => String::new(),
        },
    });

    let (v, n) = lower(d.overshoot_pct, p.overshoot_pct);
    out.push(Claim {
        claim: "lower overshoot",
        metric: "overshoot_pct",
        rule: "DISMC < PID",
        dismc: format!("{} %", fmt_num(Some(d.overshoot_pct))),
        baseline: format!("{} %", fmt_num(Some(p.overshoot_pct))),
        verdict: v,
        note: n,
    });

    let settle = |v: Option<f64>| {
        v.map_or("not settled".to_string(), |x| {
            format!("{} s", fmt_num(Some(x)))
        })
    };
    let compare_settling = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (None, None) => None,
        (Some(_), None) => Some((Verdict::Holds, "PID does not settle".to_string())),
        (None, Some(_)) => Some((Verdict::DoesNotHold, "DISMC does not settle".to_string())),
        (Some(a), Some(b)) => Some(lower(a, b)),
    };
    let claim = match compare_settling(d.ts5_s, p.ts5_s) {
        Some((v, n)) => Claim {
            claim: "shorter settling time",
            metric: "ts5_s (5 % band of ‖e_0‖)",
            rule: "DISMC < PID (not settled counts as ∞)",
            dismc: settle(d.ts5_s),
            baseline: settle(p.ts5_s),
            verdict: v,
            note: n,
        },
        None => {
            let (v, n) = compare_settling(d.angle_ts_5deg_s, p.angle_ts_5deg_s).unwrap_or((
                Verdict::Undecided,
                "neither run settles in either band".to_string(),
            ));
            Claim {
                claim: "shorter settling time",
                metric: "angle_ts_5deg_s (5° pointing band): neither run stays in the 5 % band of ‖e_0‖ (ts5_s)",
                rule: "DISMC < PID (not settled counts as ∞)",
                dismc: settle(d.angle_ts_5deg_s),
                baseline: settle(p.angle_ts_5deg_s),
                verdict: v,
                note: n,
            }
        }
    };
    out.push(claim);

    let (v, n) = lower(d.max_abs_u, p.max_abs_u);
    out.push(Claim {
        claim: "lower control magnitude",
        metric: "max_abs_u",
        rule: "DISMC < PID",
        dismc: format!("{} rad/s", fmt_num(Some(d.max_abs_u))),
        baseline: format!("{} rad/s", fmt_num(Some(p.max_abs_u))),
        verdict: v,
        note: n,
    });

    let fd = reversal_fraction(dismc);
    let chatter = match smc {
        Some(s) => {
            let fs = reversal_fraction(s);
            let v = if fd < CHATTER_FRACTION && fd < fs {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            };
            Claim {
                claim: "no chattering (vs classic SMC)",
                metric: "Δu reversal fraction (max over joints of sign reversals / (N_u−2))",
                rule: "DISMC < 0.5 and DISMC < SMC",
                dismc: format!("{} ({} changes)", fmt_num(Some(fd)), d.du_sign_changes),
                baseline: format!(
                    "SMC {} ({} changes)",
                    fmt_num(Some(fs)),
                    s.metrics.du_sign_changes
                ),
                verdict: v,
                note: if fs >= CHATTER_FRACTION {
                    "the classic SMC command chatters".into()
                } else {
                    "the classic SMC run does not chatter either (boundary layer?)".into()
                },
            }
        }
        None => Claim {
            claim: "no chattering",
            metric: "Δu reversal fraction (max over joints of sign reversals / (N_u−2))",
            rule: "DISMC < 0.5",
            dismc: format!("{} ({} changes)", fmt_num(Some(fd)), d.du_sign_changes),
            baseline: format!("PID {}", fmt_num(Some(reversal_fraction(pid)))),
            verdict: if fd < CHATTER_FRACTION {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            note: "no classic SMC run in this scenario: absolute criterion only".into(),
        },
    };
    out.push(chatter);

    if d.diverged {
        for c in &mut out {
            c.verdict = Verdict::DoesNotHold;
            c.note = "DISMC diverged".into();
        }
    } else if p.diverged {
        for c in out.iter_mut().take(5) {
            c.verdict = Verdict::Holds;
            c.note = "PID diverged".into();
        }
    }
    out
}

/// The claims as a table (one row per claim, coloured by verdict in HTML).
pub fn claims_table(claims: &[Claim], baseline_name: &str) -> Table {
    let mut t = Table::new([
        "claim",
        "decided by",
        "rule",
        "DISMC",
        baseline_name,
        "verdict",
        "note",
    ]);
    for c in claims {
        t.row_with_class(
            [
                c.claim.to_string(),
                c.metric.to_string(),
                c.rule.to_string(),
                c.dismc.clone(),
                c.baseline.clone(),
                c.verdict.as_str().to_string(),
                c.note.clone(),
            ],
            c.verdict.css(),
        );
    }
    t
}

/// The claims in brief, for a terminal: claim, the metric that decides it (without its
/// parenthesised detail), the two values and the verdict. The report's full table is
/// [`claims_table`].
pub fn claims_brief_table(claims: &[Claim]) -> Table {
    let mut t = Table::new([
        "paper's claim",
        "decided by",
        "DISMC",
        "baseline",
        "verdict",
    ]);
    for c in claims {
        let metric = c.metric.split(" (").next().unwrap_or(c.metric);
        t.row([
            c.claim.to_string(),
            metric.to_string(),
            c.dismc.clone(),
            c.baseline.clone(),
            c.verdict.as_str().to_string(),
        ]);
    }
    t
}

/// Finds the run to compare as "DISMC" (first of kind `dismc`) and "PID" (first `pid`), and
/// the classic SMC run if any.
pub fn pick_claim_runs(runs: &[&Run]) -> Option<(usize, usize, Option<usize>)> {
    let find = |k: ControllerKind| runs.iter().position(|r| r.trace.kind == k);
    Some((
        find(ControllerKind::Dismc)?,
        find(ControllerKind::Pid)?,
        find(ControllerKind::Smc),
    ))
}

/// The claims of the runs DISMC and PID ([`pick_claim_runs`], [`paper_claims`]), or `None`
/// if the runs do not contain both.
pub fn claims_of(runs: &[&Run]) -> Option<(Vec<Claim>, usize, usize)> {
    let (d, p, s) = pick_claim_runs(runs)?;
    Some((paper_claims(runs[d], runs[p], s.map(|i| runs[i])), d, p))
}

/// The report section "The paper's claims in this run": `intro(claims, dismc, pid)` then the
/// [`claims_table`]; without both DISMC and PID the section says `absent` (or there is no
/// section if `absent` is `None`).
pub fn claims_section(
    runs: &[&Run],
    intro: impl Fn(&[Claim], &Run, &Run) -> String,
    absent: Option<&str>,
) -> Option<Section> {
    let sec = Section::new("The paper's claims in this run");
    match claims_of(runs) {
        Some((claims, d, p)) => Some(
            sec.paragraph(intro(&claims, runs[d], runs[p]))
                .table(claims_table(&claims, "baseline")),
        ),
        None => absent.map(|text| sec.paragraph(text)),
    }
}
