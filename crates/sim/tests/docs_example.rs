//! The library example of docs/control.md, kept compiling and running (the files go to a
//! temporary folder instead of the working directory). Expected values: the trace shapes the
//! issue states (46 rows for 45 steps) and the step-by-step run equal to `Scenario::run`.

use sightline_sim::{
    ClosedLoop, ControllerSpec, PlantKind, Scenario, StepMode, build_controller, metrics,
};

#[test]
fn docs_control_md_example() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::temp_dir().join(format!("sightline-docs-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    // The paper's experiment: one trace per [[controller]] (DISMC, PID).
    let traces = Scenario::paper().run()?;
    for t in &traces {
        t.write_csv(std::fs::File::create(
            dir.join(format!("trace_{}.csv", t.label)),
        )?)?;
        println!("{}: {:?}", t.label, metrics(t));
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("trace_dismc.csv"))?
            .lines()
            .count(),
        47
    );

    // Step by step, with a reference from anywhere (e.g. the vision pipeline).
    let sc = Scenario::paper();
    let ctrl = build_controller(&ControllerSpec::paper_dismc(), 0.22)?;
    let mut lp = ClosedLoop::new(
        sc.chain().clone(),
        PlantKind::Physical,
        ctrl,
        sc.loop_options("dismc"),
    )?;
    for k in 0..45 {
        let a_d = sc
            .reference()
            .direction(k, 0.22, &lp.camera_center())
            .unwrap();
        let row = lp.step(a_d, StepMode::Track)?; // Hold = target lost, Stop = u = 0
        let _ = row.angle_error_deg;
    }
    let a_d = sc
        .reference()
        .direction(45, 0.22, &lp.camera_center())
        .unwrap();
    let trace = lp.finish(a_d); // row k = 45, no u
    assert_eq!(trace.rows, traces[0].rows);
    Ok(())
}
