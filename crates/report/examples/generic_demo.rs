//! Renders a small two-panel figure to `target/report-demo/` (SVG + PNG), to eyeball the style.
//!
//! `cargo run -p sightline-report --example generic_demo`
use sightline_report::{Figure, Panel, RefLine, Series};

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
    println!("{}", dir.display());
    Ok(())
}
