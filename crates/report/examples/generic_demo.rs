//! Renders a small two-panel figure to `target/report-demo/` (SVG + PNG), to eyeball the style.
//!
//! `cargo run -p sightline-report --example generic_demo`
use sightline_report::{Figure, Panel, RefLine, Series, SweepCell, SweepOutcome, sweep_figure};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let t: Vec<f64> = (0..=45).map(|k| k as f64 * 0.22).collect();
    let mk = |f: &dyn Fn(f64) -> f64| t.iter().map(|&x| (x, f(x))).collect::<Vec<_>>();
    let fig = Figure::new("Demo: damped responses")
        .grid(1, 2)
        .size(1200, 460)
        .panel(
            Panel::new("Left")
                .x_label("t [s]")
                .y_label("e [-]")
                .series(Series::line("e_x", mk(&|x| (-x).exp() * (3.0 * x).cos())))
                .series(Series::line("e_y", mk(&|x| 0.5 * (-0.5 * x).exp())))
                .series(Series::dashed("ref", mk(&|_| 0.2)))
                .ref_line(RefLine::horizontal("±2 % band", 0.02)),
        )
        .panel(
            Panel::new("Right")
                .x_label("t [s]")
                .y_label("u [rad/s]")
                .series(Series::line_markers("u_1", mk(&|x| (2.0 * x).sin()))),
        )
        .share_y(&[0, 1]);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/report-demo");
    std::fs::create_dir_all(&dir)?;
    fig.write_svg(dir.join("demo.svg"))?;
    fig.write_png(dir.join("demo.png"))?;
    // A synthetic sweep: the per-axis loop's spectral radius decides the outcome.
    let mut cells = Vec::new();
    for ti in 0..6 {
        let t = 0.1 + 0.3 * ti as f64;
        for gi in 0..=40 {
            let g = -3.0 + 0.08 * gi as f64;
            let (a1, a0) = (-(1.0 + g), g * (1.0 - t));
            let disc = a1 * a1 - 4.0 * a0;
            let rho = if disc >= 0.0 {
                ((-a1).abs() + disc.sqrt()) / 2.0
            } else {
                a0.sqrt()
            };
            let fe = rho.powi(45);
            cells.push(SweepCell {
                g,
                sample_time: t,
                outcome: if rho < 0.9 {
                    SweepOutcome::Converged
                } else if rho < 1.0 {
                    SweepOutcome::Bounded
                } else {
                    SweepOutcome::Diverged
                },
                residual: fe,
            });
        }
    }
    let sw = sweep_figure(&cells);
    sw.write_png(dir.join("sweep.png"))?;
    println!("{}", dir.display());
    Ok(())
}
