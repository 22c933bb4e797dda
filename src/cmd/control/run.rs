//! `sightline paper` and `sightline simulate`: one scenario, every output of the paper's report.

use std::path::Path;

use anyhow::bail;
use sightline_report::analysed_laws;
use sightline_report::paper::{
    OutputOptions, Run, build_outputs, claims_brief_table, claims_of, metrics_table, output_names,
};
use sightline_sim::Scenario;

use super::{PaperArgs, SimulateArgs, check_out, emit, load_scenario};
use crate::cmd::{commit_outputs, plan_outputs};

/// `sightline paper --out DIR [--plant physical|paper-literal]`.
pub fn paper(a: PaperArgs) -> anyhow::Result<()> {
    check_out(&a.out)?;
    let scenario = Scenario::paper().with_plant(a.plant);
    run_and_write(
        &scenario,
        "DISMC vs PID: the paper's experiment",
        format!("sightline paper --plant {}", a.plant.as_str()),
        &a.out,
    )
}

/// `sightline simulate SCENARIO.toml --out DIR`.
pub fn simulate(a: SimulateArgs) -> anyhow::Result<()> {
    check_out(&a.out)?;
    let mut scenario = load_scenario(&a.scenario)?;
    if let Some(p) = a.plant {
        scenario = scenario.with_plant(p);
    }
    run_and_write(
        &scenario,
        &format!("Scenario {}", a.scenario.display()),
        format!("sightline simulate {}", a.scenario.display()),
        &a.out,
    )
}

/// Runs every controller of `scenario`, writes the report's files into `out` (all or none) and
/// prints the metrics, divergences, claims and latency margins.
fn run_and_write(
    scenario: &Scenario,
    title: &str,
    subtitle: String,
    out: &Path,
) -> anyhow::Result<()> {
    // Every output path (and every label) is checked before the run.
    let labels: Vec<String> = scenario
        .spec
        .run
        .controller
        .iter()
        .map(|c| c.label())
        .collect();
    let mut set = plan_outputs(out, &output_names(&labels)?)?;
    let traces = scenario.run()?;
    if traces.is_empty() {
        bail!("the scenario has no [[controller]]");
    }
    let runs: Vec<Run> = traces.into_iter().map(Run::new).collect();
    let opts = OutputOptions {
        title: title.to_string(),
        subtitle,
        scenario_toml: scenario.to_toml_string(),
        laws: analysed_laws(&scenario.spec.run.controller),
    };
    let staged = build_outputs(&runs, &opts)?;
    staged.stage_into(&mut set, out)?;
    let written = commit_outputs(set, format_args!("writing outputs to {}", out.display()))?;
    print_summary(&runs, &opts, scenario.spec.run.sample_time);
    emitln!("wrote {} files to {}", written.len(), out.display());
    Ok(())
}

/// The terminal summary of a run: metrics, divergences, the claims and the latency margins.
fn print_summary(runs: &[Run], opts: &OutputOptions, t: f64) {
    let refs: Vec<&Run> = runs.iter().collect();
    emit(&metrics_table(&refs).to_text());
    for r in runs {
        if r.trace.diverged {
            emitln!(
                "note: `{}` diverged at k = {}",
                r.trace.label,
                r.trace.rows.len().saturating_sub(1)
            );
        }
    }
    if let Some((claims, _, _)) = claims_of(&refs) {
        emit("\n");
        emit(&claims_brief_table(&claims).to_text());
    }
    if let Ok(table) = sightline_report::margins_table(&opts.laws, t) {
        emitln!("\nlatency margins at T = {t} s (sightline_control::latency; report.html)");
        emit(&table.to_text());
    }
}
