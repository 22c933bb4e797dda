//! Scenarios on an emulated pan-tilt unit: `head = "emu:flir"` (or `"emu:dynamixel"`) in a
//! scenario file runs the loop through the real driver and the emulator's protocol bytes
//! (`sightline-ptu`) on simulated time, instead of the ideal plant.
//!
//! What changes against the ideal plant is what the unit really does: positions are whole
//! counts of the unit (a D46 position is 185.1428 arc-s), speeds are bounded by the unit
//! (`PU`), and speed changes ramp at the unit's acceleration (`PA`). The loop is told that
//! acceleration (`Head::max_acceleration`, which the loop's per-step bounds use) so that each
//! command stays within what the unit can reach within one sample.
//!
//! A run:
//! 1. opens the emulated unit (a fresh one, as powered up) and sees it through the default
//!    FLIR mount on the paper's PTU chain ([`Mount::flir_ptu`]: pan `θ₁ = π/2 + pan`, tilt
//!    `θ₂ = π/2 − tilt`, so the unit's zero looks along +e₁ and its positive tilt is up; the
//!    paper's θ₀ = (π/2, π/3) is pan 0, tilt +30° on the unit). A Dynamixel head file is
//!    expected to set the same convention (0 rad level, positive tilt up);
//! 2. moves it to `θ₀` in position mode and waits (a unit starts where it is, not at `θ₀`);
//! 3. runs the loop from there for `steps` samples.
//!
//! Keys that only a simulated plant has are refused with a head: a disturbance (a unit has its
//! own), `plant = "paper-literal"`, `position_limits`/`velocity_limits = false` (the unit's
//! limits always apply), a URDF chain (the mount is the PTU's).

use sightline_head::{Mount, Mounted};
use sightline_ptu::open::{OpenOptions, PtuHead, open};

use sightline_kinematics::Chain;

use crate::clock::SimulatedClock;
use crate::closed_loop::ClosedLoop;
use crate::spec::{
    ChainSpec, ControllerSpec, DisturbanceSpec, LoopSpec, ResolvedLoop, build_controller,
};
use crate::{PlantKind, Scenario, SimError, Trace};

/// The heads a scenario can name (emulated units on simulated time).
pub const SCENARIO_HEADS: [&str; 2] = ["emu:flir", "emu:dynamixel"];

/// An emulated unit seen through the FLIR mount on the PTU chain.
pub type ScenarioHead = Mounted<Box<dyn PtuHead>>;

fn bad(message: String) -> SimError {
    SimError::Scenario {
        key: "head".into(),
        message,
    }
}

/// Check that the loop fields `spec` (of a scenario or a scene file) can run on `head` (see
/// the [module docs](self)). Errors name the key.
///
/// ```
/// use sightline_sim::{on_head::check_head, DisturbanceSpec, Scenario};
/// let mut spec = Scenario::paper().spec.run;
/// let e = check_head("tcp://10.0.0.2:4000", &spec).unwrap_err().to_string();
/// assert!(e.starts_with("key `head`: `tcp://10.0.0.2:4000`: a scenario runs on \
///     simulated time"), "{e}");
/// // The paper's experiment has the paper's γ_k and no joint limits: a unit has neither.
/// assert!(check_head("emu:flir", &spec).unwrap_err().to_string().contains("disturbance"));
/// spec.disturbance = DisturbanceSpec::None;
/// spec.position_limits = true;
/// spec.velocity_limits = true;
/// assert!(check_head("emu:flir", &spec).is_ok());
/// ```
pub fn check_head(head: &str, spec: &LoopSpec) -> Result<(), SimError> {
    if !SCENARIO_HEADS.contains(&head) {
        return Err(bad(format!(
            "`{head}`: a scenario runs on simulated time, so its head is an emulated unit \
             (emu:flir, emu:dynamixel); a real unit is driven live"
        )));
    }
    let refuse = |what: &str| {
        Err(bad(format!(
            "`{head}` cannot honour {what}: a unit has its own limits and dynamics"
        )))
    };
    if spec.disturbance != DisturbanceSpec::None {
        return refuse("a simulated disturbance; set disturbance = \"none\"");
    }
    if spec.plant != PlantKind::Physical {
        return refuse("plant = \"paper-literal\"");
    }
    if !(spec.position_limits && spec.velocity_limits) {
        return refuse("position_limits or velocity_limits = false");
    }
    if spec.chain != ChainSpec::Ptu {
        return refuse("a URDF chain; use chain = \"ptu\"");
    }
    if let Some(m) = &spec.mount
        && m.dof() != 2
    {
        return Err(SimError::Scenario {
            key: "mount".into(),
            message: format!("has {} axes, the PTU chain has 2 (pan, tilt)", m.dof()),
        });
    }
    Ok(())
}

/// Open `device` (one of [`SCENARIO_HEADS`]), see it through `mount`, move it to `theta0`
/// (chain angles) and wait. Errors name the device (`θ₀` outside the unit's limits, e.g.).
pub fn open_head(device: &str, mount: Mount, theta0: &[f64]) -> Result<ScenarioHead, SimError> {
    let mut unit = open(device, &OpenOptions::default()).map_err(|e| match e {
        sightline_ptu::PtuError::Head(h) => SimError::Head(h),
        other => bad(other.to_string()),
    })?;
    let start = mount
        .to_unit(theta0)
        .map_err(|e| bad(format!("theta0: {e}")))?;
    unit.goto(&start, None, true)?;
    Ok(Mounted::new(unit, mount)?)
}

/// The loop of controller `c` on a freshly opened `device` at `resolved.theta0`, with the
/// loop fields of `spec` (noise, delay, the controller's speed cap); the loop bounds each
/// command by the unit's acceleration.
/// What a scenario or a scene file naming a `head` runs.
pub fn closed_loop_on_head(
    spec: &LoopSpec,
    resolved: &ResolvedLoop,
    chain: &Chain,
    c: &ControllerSpec,
    device: &str,
) -> Result<ClosedLoop<ScenarioHead>, SimError> {
    let controller = build_controller(c, spec.sample_time)?;
    let mount = spec.mount.clone().unwrap_or_else(Mount::flir_ptu);
    let head = open_head(device, mount, &resolved.theta0)?;
    let drive = spec.loop_options(resolved, c).drive();
    ClosedLoop::with_head(head, chain.clone(), controller, drive)
}

/// Run controller `c` of `scenario` on `device` (what [`Scenario::run_controller`] does when
/// the scenario names a head).
pub fn run_on_head(
    scenario: &Scenario,
    c: &ControllerSpec,
    device: &str,
) -> Result<Trace, SimError> {
    let lp = closed_loop_on_head(
        &scenario.spec.run,
        scenario.resolved(),
        scenario.chain(),
        c,
        device,
    )?;
    let out = lp.run(
        &mut scenario.reference_source(),
        scenario.spec.run.steps,
        &mut SimulatedClock,
        None,
    )?;
    Ok(out.trace)
}
