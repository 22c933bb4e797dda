//! Rendering cost of the paper's outputs.
//!
//! `cargo bench -p sightline-report --bench render`
use sightline_report::paper::{OutputOptions, Run, build_outputs, errors_controls_figure};
use sightline_sim::Scenario;

fn main() {
    divan::main();
}

fn paper_runs() -> Vec<Run> {
    Scenario::paper()
        .run()
        .expect("paper scenario runs")
        .into_iter()
        .map(Run::new)
        .collect()
}

/// Fig. 4 equivalent (4 panels, 2 × 45 samples × 5 series) to an SVG string.
#[divan::bench]
fn fig4_svg(b: divan::Bencher) {
    let runs = paper_runs();
    let refs: Vec<&Run> = runs.iter().collect();
    let fig = errors_controls_figure(&refs);
    b.bench(|| fig.to_svg_string().unwrap());
}

/// Fig. 4 equivalent rasterised (1040 × 900 px) and PNG-encoded.
#[divan::bench]
fn fig4_png(b: divan::Bencher) {
    let runs = paper_runs();
    let refs: Vec<&Run> = runs.iter().collect();
    let fig = errors_controls_figure(&refs);
    b.bench(|| fig.to_png_bytes().unwrap());
}

/// Every output of `sightline paper` in memory (CSV, JSON, 4 figures × SVG + PNG, HTML).
#[divan::bench(sample_count = 10)]
fn paper_outputs(b: divan::Bencher) {
    let runs = paper_runs();
    let opts = OutputOptions {
        title: "bench".into(),
        subtitle: String::new(),
        scenario_toml: Scenario::paper().to_toml_string(),
        laws: Vec::new(),
    };
    b.bench(|| build_outputs(&runs, &opts).unwrap());
}
