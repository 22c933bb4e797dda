//! The numbers quoted in `docs/control.md`: the paper scenario with all five controllers on
//! both plants, and the DISMC sweeps.
//!
//! `cargo run --release -p sightline-sim --example paper_table`

use sightline_sim::*;

const CONTROLLERS: &str = r#"
[[controller]]
kind = "dismc"
[[controller]]
kind = "pid"
[[controller]]
kind = "smc"
[[controller]]
kind = "xu-abidi"
[[controller]]
kind = "dismc-tangent"
"#;

#[derive(serde::Deserialize)]
struct Controllers {
    controller: Vec<ControllerSpec>,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.2}")).unwrap_or_else(|| "—".into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut spec = Scenario::paper().spec;
    spec.run.controller = toml::from_str::<Controllers>(CONTROLLERS)?.controller;
    for plant in [PlantKind::Physical, PlantKind::PaperLiteral] {
        let mut sp = spec.clone();
        sp.run.plant = plant;
        let sc = Scenario::from_spec(sp, std::path::Path::new("."))?;
        println!("\nplant = {}", plant.as_str());
        println!(
            "| controller | overshoot % | peak ratio | rms last third | IAE | max abs u (rad/s) | TV u | Δu sign changes | angle rms last third (°) | angle ts 5° (s) | diverged |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
        for t in sc.run()? {
            let m = metrics(&t);
            println!(
                "| {} | {:.1} | {:.2} | {:.4} | {:.3} | {:.2} | {:.2} | {} | {:.2} | {} | {} |",
                t.label,
                m.overshoot_pct,
                m.peak_ratio,
                m.rms_last_third,
                m.iae,
                m.max_abs_u,
                m.tv_u,
                m.du_sign_changes,
                m.angle_rms_last_third_deg,
                opt(m.angle_ts_5deg_s),
                if m.diverged {
                    format!("k = {}", t.rows.len() - 1)
                } else {
                    "no".into()
                }
            );
        }
    }

    let grid = SweepGrid::paper_default();
    let pts = sweep(&grid, &|_| {});
    let conv: Vec<&SweepPoint> = pts.iter().filter(|p| p.converged).collect();
    println!(
        "\nregulation sweep (SweepGrid::paper_default, T = 0.22 s): {} of {} converged, G in [{:.2}, {:.2}]; Theorem 1: ({:.4}, 0)",
        conv.len(),
        pts.len(),
        conv.first().map(|p| p.g).unwrap_or(f64::NAN),
        conv.last().map(|p| p.g).unwrap_or(f64::NAN),
        control::theorem1_bounds(PAPER.sample_time).map_or(f64::NAN, |b| b.0)
    );
    for p in pts.iter().filter(|p| p.converged != p.inside_theorem1) {
        println!(
            "  inside but not converged: G = {:.2}, rho = {:.3}, rms = {:.4}",
            p.g, p.spectral_radius, p.rms_last_third
        );
    }
    for tol in [0.1, 0.5] {
        let mut g = SweepGrid::new(Scenario::paper());
        g.tolerance = tol;
        let pts = sweep(&g, &|_| {});
        let conv: Vec<f64> = pts.iter().filter(|p| p.converged).map(|p| p.g).collect();
        println!(
            "disturbed paper sweep, tolerance {tol}: {} converged{}",
            conv.len(),
            match (conv.first(), conv.last()) {
                (Some(a), Some(b)) => format!(", G in [{a:.2}, {b:.2}]"),
                _ => String::new(),
            }
        );
    }
    Ok(())
}
