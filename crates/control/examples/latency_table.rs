//! Print every number of docs/latency.md (delay margins, misalignment tolerances, gain sets,
//! best gains, the issue's first-model claims) and, with `--peer FILE`, write the cases that
//! `scripts/latency_roots.py` re-derives independently.
//!
//! ```text
//! cargo run -p sightline-control --example latency_table
//! cargo run -p sightline-control --example latency_table -- --peer /tmp/latency_cases.csv
//! ```

use sightline_control::*;
use std::io::Write;

fn dismc(g: f64) -> LoopLaw {
    LoopLaw::Dismc(DismcParams {
        g,
        ..Default::default()
    })
}

fn edge(e: Edge) -> String {
    match e {
        Edge::At { at, .. } => format!("{at:.4}"),
        Edge::Beyond { limit } => format!("≥ {limit:.4}"),
    }
}

fn edge_s(e: Edge, t: f64) -> String {
    match e {
        Edge::At { at, .. } => format!("{:.1}", at * t * 1e3),
        Edge::Beyond { limit } => format!("≥ {:.1}", limit * t * 1e3),
    }
}

fn laws() -> Vec<(&'static str, LoopLaw)> {
    vec![
        ("dismc G = -1.0", dismc(-1.0)),
        ("dismc G = -0.5 (paper)", dismc(-0.5)),
        ("dismc G = -0.3", dismc(-0.3)),
        ("dismc G = -0.1", dismc(-0.1)),
        (
            "dismc G = -0.5, literal reading",
            LoopLaw::Dismc(DismcParams {
                reading: Reading::LiteralOutput,
                ..Default::default()
            }),
        ),
        (
            "xu-abidi G = -0.5",
            LoopLaw::Dismc(DismcParams {
                variant: DismcVariant::XuAbidi,
                ..Default::default()
            }),
        ),
        (
            "dismc PI core G = -0.5 (no d̂)",
            LoopLaw::DismcPiCore {
                g: -0.5,
                k: None,
                reading: Reading::Error,
            },
        ),
        (
            "pid 15/0.5/1 paper placement",
            LoopLaw::Pid(PidParams::default()),
        ),
        (
            "pid 15/0.5/1 textbook placement",
            LoopLaw::Pid(PidParams {
                placement: PidPlacement::Textbook,
                ..Default::default()
            }),
        ),
        (
            "smc q = 2, eps = 0.3, layer 0.1",
            LoopLaw::Smc(SmcParams {
                q: 2.0,
                eps: 0.3,
                boundary_layer: Some(0.1),
            }),
        ),
        (
            "smc q = 2 (linear part)",
            LoopLaw::Smc(SmcParams::default()),
        ),
    ]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let peer = args
        .iter()
        .position(|a| a == "--peer")
        .and_then(|i| args.get(i + 1).cloned());
    for t in [0.22, 0.1] {
        println!("\n## T = {t} s\n");
        println!("### Delay margin (pure latency) and misalignment tolerance (fresh y)\n");
        println!(
            "| law | ρ at τ = 0 | delay margin τ/T | ms | crossing Hz | pose older, τ = 0: δ/T | ms | \
             one fresh pose for y and A_d: τ/T |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for (name, law) in laws() {
            let rho0 = analyse(&law, Timing::ZERO, t)?.spectral_radius;
            match delay_margin(&law, t) {
                Ok(m) => {
                    let mis = misalignment_tolerance(&law, t, 0.0)?;
                    let fresh = stability_edge(&law, t, 16.0, |x| Timing::misaligned(x, -x))?;
                    println!(
                        "| {name} | {rho0:.4} | {} | {} | {:.3} | {} | {} | {} |",
                        edge(m.edge),
                        edge_s(m.edge, t),
                        m.crossing_hz().unwrap_or(f64::NAN),
                        edge(mis.older),
                        edge_s(mis.older, t),
                        edge(fresh)
                    );
                }
                Err(e) => {
                    println!("| {name} | {rho0:.4} | unstable at τ = 0 | | | | | |  <!-- {e} -->")
                }
            }
        }
        println!("\n### Misalignment tolerance of either sign at a latency (fresh y), DISMC\n");
        println!("| G | τ/T | pose older: δ/T | ms | pose newer: |δ|/T | ms |");
        println!("|---|---|---|---|---|---|");
        for g in [-0.5, -0.3, -0.1] {
            for tau in [0.0, 0.25, 0.5, 1.0, 2.0] {
                let m = misalignment_tolerance(&dismc(g), t, tau)?;
                let newer = match m.newer {
                    Edge::Beyond { limit } => format!("stable up to the causal limit {limit}"),
                    e => edge(e),
                };
                println!(
                    "| {g} | {tau} | {} | {} | {newer} | {} |",
                    edge(m.older),
                    edge_s(m.older, t),
                    edge_s(m.newer, t)
                );
            }
        }
        println!("\n### Admissible G and best G (DISMC, pure latency)\n");
        println!("| τ/T | ms | stable G | best G | its ρ | ρ of G = -0.5 |");
        println!("|---|---|---|---|---|---|");
        for tau in [0.0, 0.1, 0.25, 0.5, 0.6, 0.75, 0.9, 0.95, 1.0] {
            let timing = Timing::pure_latency(tau);
            let set = admissible_gains(&dismc(-0.5), timing, t, None)?;
            let iv: Vec<String> = set
                .intervals
                .iter()
                .map(|(a, b)| format!("({a:.4}, {b:.1e})"))
                .collect();
            let best = match best_gain(&dismc(-0.5), timing, t, None) {
                Ok(b) => format!("{:.4} | {:.4}", b.gain, b.spectral_radius),
                Err(_) => "none | –".into(),
            };
            let rho = analyse(&dismc(-0.5), timing, t)?.spectral_radius;
            println!(
                "| {tau} | {:.1} | {}{} | {best} | {rho:.4} |",
                tau * t * 1e3,
                if iv.is_empty() {
                    "none".into()
                } else {
                    iv.join(" ∪ ")
                },
                if set.exact { " (exact)" } else { "" }
            );
        }
        println!("\n### Best G for a pose misaligned by δ (fresh y, τ = 0.5 T)\n");
        println!("| δ/T | stable G | best G | its ρ |");
        println!("|---|---|---|---|");
        for d in [-0.5, -0.25, 0.0, 0.05, 0.1, 0.15] {
            let timing = Timing::misaligned(0.5, d);
            let set = admissible_gains(&dismc(-0.5), timing, t, None)?;
            let iv: Vec<String> = set
                .intervals
                .iter()
                .map(|(a, b)| format!("({a:.4}, {b:.1e})"))
                .collect();
            let best = match best_gain(&dismc(-0.5), timing, t, None) {
                Ok(b) => format!("{:.4} | {:.4}", b.gain, b.spectral_radius),
                Err(_) => "none | –".into(),
            };
            println!(
                "| {d} | {} | {best} |",
                if iv.is_empty() {
                    "none".into()
                } else {
                    iv.join(" ∪ ")
                }
            );
        }
        println!("\n### Delay margin against G (DISMC)\n");
        println!("| G | ρ at τ = 0 | delay margin τ/T | pose older δ/T (τ = 0) |");
        println!("|---|---|---|---|");
        for g in [-1.1, -1.0, -0.8, -0.5, -0.3, -0.2, -0.1, -0.05, -0.01] {
            let law = dismc(g);
            if let (Ok(m), Ok(mis)) = (delay_margin(&law, t), misalignment_tolerance(&law, t, 0.0))
            {
                println!(
                    "| {g} | {:.4} | {} | {} |",
                    m.spectral_radius_at_zero,
                    edge(m.edge),
                    edge(mis.older)
                );
            }
        }
    }
    println!("\n## Issue 14's first model (PI core, fresh y, τ = 0, T = 0.22 s)\n");
    let core = |g| LoopLaw::DismcPiCore {
        g,
        k: None,
        reading: Reading::Error,
    };
    let a = analyse(&core(-0.5), Timing::misaligned(0.0, 0.2), 0.22)?;
    println!("ρ(G = -0.5, pose 0.2 T older) = {:.4}", a.spectral_radius);
    for g in [-0.5, -0.3, -0.1] {
        let m = misalignment_tolerance(&core(g), 0.22, 0.0)?;
        println!(
            "G = {g}: PI core tolerates a pose {} T older",
            edge(m.older)
        );
    }
    if let Some(path) = peer {
        write_peer(&path)?;
        println!("\nwrote {path}");
    }
    Ok(())
}

/// One line per case: law spec, T, latency, misalignment, output age, ρ, then the monic
/// characteristic polynomial's coefficients (ascending) and the removed origin roots.
fn write_peer(path: &str) -> Result<(), Box<dyn std::error::Error>> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "law,sample_time,latency,misalignment,output_age,spectral_radius,origin_roots,coeffs"
    )?;
    let specs: Vec<(String, LoopLaw)> = vec![
        ("dismc:-0.5:e".into(), dismc(-0.5)),
        ("dismc:-0.1:e".into(), dismc(-0.1)),
        ("dismc:-1.0:e".into(), dismc(-1.0)),
        (
            "dismc:-0.5:literal".into(),
            LoopLaw::Dismc(DismcParams {
                reading: Reading::LiteralOutput,
                ..Default::default()
            }),
        ),
        (
            "xu-abidi:-0.5:e".into(),
            LoopLaw::Dismc(DismcParams {
                variant: DismcVariant::XuAbidi,
                ..Default::default()
            }),
        ),
        (
            "pi-core:-0.5:e".into(),
            LoopLaw::DismcPiCore {
                g: -0.5,
                k: None,
                reading: Reading::Error,
            },
        ),
        (
            "pid-paper:15:0.5:1".into(),
            LoopLaw::Pid(PidParams::default()),
        ),
        (
            "pid-textbook:15:0.5:1".into(),
            LoopLaw::Pid(PidParams {
                placement: PidPlacement::Textbook,
                ..Default::default()
            }),
        ),
        (
            "smc:2:0.3:0.1".into(),
            LoopLaw::Smc(SmcParams {
                q: 2.0,
                eps: 0.3,
                boundary_layer: Some(0.1),
            }),
        ),
    ];
    let timings = [
        Timing::ZERO,
        Timing::pure_latency(0.3),
        Timing::pure_latency(0.664),
        Timing::pure_latency(1.0),
        Timing::pure_latency(2.7),
        Timing::misaligned(0.0, 0.08),
        Timing::misaligned(0.0, 0.2),
        Timing::misaligned(0.5, -0.3),
        Timing::misaligned(1.3, 0.45),
        Timing::misaligned(2.0, -2.0),
        Timing {
            latency: 0.7,
            misalignment: 0.25,
            output_age: 0.4,
        },
    ];
    for t in [0.22, 0.1] {
        for (spec, law) in &specs {
            for timing in timings {
                let a = analyse(law, timing, t)?;
                let c: Vec<String> = a
                    .char_poly
                    .poly
                    .coeffs()
                    .iter()
                    .map(|x| format!("{x:e}"))
                    .collect();
                writeln!(
                    f,
                    "{spec},{t},{},{},{},{:e},{},{}",
                    timing.latency,
                    timing.misalignment,
                    timing.output_age,
                    a.spectral_radius,
                    a.char_poly.origin_roots,
                    c.join(" ")
                )?;
            }
        }
    }
    Ok(())
}
