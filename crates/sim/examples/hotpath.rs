//! A fixed workload for instruction counts (`valgrind --tool=callgrind`), old tree vs new:
//! `N` runs of the paper experiment and `M` closed-loop PTU steps, the same work as the
//! `closed_loop` benches but with a fixed iteration count (divan's adaptive counts would make
//! instruction totals incomparable).
//!
//! ```text
//! cargo build --release -p sightline-sim --example hotpath
//! valgrind --tool=callgrind --callgrind-out-file=cg.paper target/release/examples/hotpath paper 200
//! valgrind --tool=callgrind --callgrind-out-file=cg.step  target/release/examples/hotpath step 200000
//! ```
//! Divide the `Ir` total (minus the `… 0` run's, the start-up cost) by the count.
//! Uses only API that exists since before the head seam (issue 9), so it builds on both trees.

use std::hint::black_box;

use sightline_sim::{
    ClosedLoop, ControllerSpec, PlantKind, Scenario, StepMode, TargetPath, build_controller,
};

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "paper".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100);
    match what.as_str() {
        "paper" => {
            let sc = Scenario::paper();
            for _ in 0..n {
                black_box(sc.run().expect("the paper scenario runs"));
            }
        }
        "step" => {
            let sc = Scenario::paper();
            let ctrl = build_controller(&ControllerSpec::paper_dismc(), 0.22).expect("paper gains");
            let mut opts = sc.loop_options("bench");
            opts.record = false;
            opts.position_limits = true;
            opts.velocity_limits = true;
            let mut lp = ClosedLoop::new(sc.chain().clone(), PlantKind::Physical, ctrl, opts)
                .expect("a valid loop");
            let ad = TargetPath::DEFAULT.point(0.0).normalize();
            for _ in 0..n {
                let r = lp
                    .step(black_box(ad), StepMode::Track)
                    .expect("a bounded step");
                black_box(r.e);
            }
        }
        other => eprintln!("unknown workload {other:?} (expected paper or step)"),
    }
}
