//! The head seam: the simulated plants are `sightline_head::Head`s and the one loop driver runs
//! any head, simulated or on the wall clock.
//!
//! Expected values: the same physics computed two ways (the plant as a plain boxed `Head`
//! with its own kinematics, against the loop's fast path that shares its kinematics), the
//! trait's documented invariants (refusals, halts, time bases) and the plant equations of
//! `sightline-sim`'s crate docs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, check_rates};
use sightline_kinematics::Chain;
use sightline_sim::{
    ClosedLoop, ControllerSpec, Disturbance, DriveOptions, LoopState, PlantKind, ReferenceSource,
    Scenario, Setpoint, SimError, SimHead, SimulatedClock, WallClock, build_controller,
};

const T: f64 = 0.22;
const THETA0: [f64; 2] = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3];

fn dismc() -> Box<dyn sightline_control::Controller> {
    build_controller(&ControllerSpec::paper_dismc(), T).unwrap()
}

/// The paper scenario's run through `ClosedLoop::new` (the loop's fast path) equals, bit for
/// bit, the same plant built as a `SimHead`, boxed as `dyn Head` and driven through the trait
/// (`ClosedLoop::with_head`, the head evaluating its own kinematics): both plants, with the
/// paper's disturbance γ_k.
#[test]
fn a_boxed_sim_head_driven_through_the_trait_gives_the_same_trace() {
    for plant in [PlantKind::Physical, PlantKind::PaperLiteral] {
        let sc = Scenario::paper().with_plant(plant);
        let fast = sc.run_controller(&ControllerSpec::paper_dismc()).unwrap();

        let opts = sc.loop_options("dismc");
        let chain = sc.chain().clone();
        let head: Box<dyn Head + Send> = Box::new(
            SimHead::new(
                Arc::new(chain.clone()),
                plant,
                Disturbance::Paper,
                opts.theta0.clone(),
                opts.effective_limits(&chain),
            )
            .unwrap(),
        );
        let lp = ClosedLoop::with_head(head, chain, dismc(), opts.drive()).unwrap();
        let out = lp
            .run(&mut sc.reference_source(), 45, &mut SimulatedClock, None)
            .unwrap();
        let mut generic = out.trace;
        // `with_head` records the plant as physical (it cannot know the boxed head's model);
        // every number must agree.
        generic.plant = fast.plant;
        assert_eq!(generic, fast, "plant {plant:?}");
        assert!(!out.interrupted && out.realtime.is_none());
    }
}

/// The pitfall of the physical plant: the disturbance acts as θ += T(u + J⁺γ), which may move
/// a joint faster than its speed bound; the head checks the *command* u (check_rates), never
/// u + J⁺γ, so the run is not refused. A head with a 1 rad/s bound under the paper's γ, whose
/// tilt part is 2.675 rad/s at θ0 (control-analysis note): every command is within 1 rad/s, and
/// the first sample moves the tilt by T·2.675 rad.
#[test]
fn the_disturbance_may_exceed_the_speed_bound_the_command_may_not() {
    let sc = Scenario::paper();
    let opts = sc.loop_options("dismc");
    let chain = sc.chain().clone();
    let limits = vec![
        JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            max_velocity: 1.0,
        };
        2
    ];
    let head = SimHead::new(
        Arc::new(chain.clone()),
        PlantKind::Physical,
        Disturbance::Paper,
        opts.theta0.clone(),
        limits,
    )
    .unwrap();
    let lp = ClosedLoop::with_head(head, chain, dismc(), opts.drive()).unwrap();
    let trace = lp
        .run(&mut sc.reference_source(), 45, &mut SimulatedClock, None)
        .unwrap()
        .trace;
    assert_eq!(trace.rows.len(), 46);
    let commands = trace.rows.iter().filter_map(|r| r.u.as_ref());
    assert!(commands.flatten().all(|u| u.abs() <= 1.0));
    let tilt_rate = (trace.rows[1].theta[1] - trace.rows[0].theta[1]) / T;
    assert!(
        (tilt_rate - 2.675).abs() < 1e-3,
        "tilt moved at {tilt_rate} rad/s"
    );
}

/// A plain `Head::apply_rates` on a simulated head refuses a command above the speed bound, a
/// non-finite one and one of the wrong length, before anything moves (the trait's invariant).
#[test]
fn a_sim_head_refuses_bad_commands_before_moving() {
    let chain = Chain::ptu();
    let limits = chain.limits().to_vec();
    let mut head = SimHead::new(
        Arc::new(chain),
        PlantKind::Physical,
        Disturbance::Paper,
        THETA0.to_vec(),
        limits,
    )
    .unwrap();
    let mut s = JointState::default();
    for bad in [vec![5.5, 0.0], vec![f64::NAN, 0.0], vec![0.0]] {
        let err = head.apply_rates(&bad, T).unwrap_err();
        assert!(err.to_string().starts_with("sim:physical: "), "{err}");
        head.read_state(&mut s).unwrap();
        assert_eq!(s.theta, THETA0, "moved on {bad:?}");
        assert_eq!(head.samples(), 0);
    }
    assert!(head.apply_rates(&[0.0, 0.0], 0.0).is_err()); // dt must be > 0
    // A good command moves by T(u + J⁺γ_0) and advances simulated time by T.
    head.apply_rates(&[0.0, 0.0], T).unwrap();
    head.read_state(&mut s).unwrap();
    assert_eq!(head.time_base(), TimeBase::Simulated);
    assert!((s.t - T).abs() < 1e-15 && s.theta != THETA0);
    // The paper-literal plant reports its Euler state, a physical one nothing.
    assert_eq!(head.measured_axis(), None);
}

/// The paper-literal plant's output is its Euler state x₂ (eq. 9), reported through
/// `Head::measured_axis`, and the loop records it as `a`: after one sample
/// x₂_1 = x₂_0 + J_0 Δθ_0 + T γ_0 with x₂_0 = A(θ0) (Δθ = T u, no limits in the paper scenario).
#[test]
fn the_paper_literal_output_is_the_euler_state() {
    let sc = Scenario::paper().with_plant(PlantKind::PaperLiteral);
    let trace = sc.run_controller(&ControllerSpec::paper_dismc()).unwrap();
    let (r0, r1) = (&trace.rows[0], &trace.rows[1]);
    let f0 = Chain::ptu().forward(&r0.theta).unwrap();
    let u = r0.u.as_ref().unwrap();
    let gamma = Disturbance::Paper.gamma(0, T).unwrap();
    let dtheta = nalgebra::Vector2::new(r1.theta[0] - r0.theta[0], r1.theta[1] - r0.theta[1]);
    assert!((dtheta - nalgebra::Vector2::new(T * u[0], T * u[1])).norm() < 1e-15);
    let x2 = f0.a + &f0.jacobian * dtheta + gamma * T;
    assert!((r1.a - x2).norm() < 1e-12, "{} vs {x2}", r1.a);
    assert!(
        (r1.a.norm() - 1.0).abs() > 1e-3,
        "x₂ leaves the unit sphere"
    );
}

/// A head on the wall clock: it moves whether or not it is read, so the loop must pace it.
/// An integrator on `Instant`s, counting reads and halts.
struct WallHead {
    info: HeadInfo,
    limits: Vec<JointLimits>,
    epoch: Instant,
    since: Instant,
    theta: Vec<f64>,
    rates: Vec<f64>,
    reads: Arc<AtomicUsize>,
    halts: Arc<AtomicUsize>,
}

impl WallHead {
    fn new(reads: Arc<AtomicUsize>, halts: Arc<AtomicUsize>) -> WallHead {
        let now = Instant::now();
        WallHead {
            info: HeadInfo::new("test:wall", "integrator"),
            limits: Chain::ptu().limits().to_vec(),
            epoch: now,
            since: now,
            theta: THETA0.to_vec(),
            rates: vec![0.0; 2],
            reads,
            halts,
        }
    }

    fn integrate(&mut self) {
        let now = Instant::now();
        let dt = (now - self.since).as_secs_f64();
        for (th, u) in self.theta.iter_mut().zip(&self.rates) {
            *th += dt * u;
        }
        self.since = now;
    }
}

impl Head for WallHead {
    fn info(&self) -> &HeadInfo {
        &self.info
    }
    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }
    fn time_base(&self) -> TimeBase {
        TimeBase::Wall { epoch: self.epoch }
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.integrate();
        self.reads.fetch_add(1, Ordering::SeqCst);
        out.set(&self.theta, None, (self.since - self.epoch).as_secs_f64());
        Ok(())
    }
    fn apply_rates(&mut self, rates: &[f64], _dt: f64) -> Result<(), HeadError> {
        check_rates(&self.info.device, &self.limits, rates)?;
        self.integrate();
        self.rates.copy_from_slice(rates);
        Ok(())
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        self.integrate();
        self.rates.fill(0.0);
        self.halts.fetch_add(1, Ordering::SeqCst);
        Ok(())
    }
}

/// A constant reference that stops the run after `stop_at` samples.
struct Constant<'a> {
    a_d: Vector3<f64>,
    stop_at: usize,
    stop: &'a AtomicBool,
}

impl ReferenceSource for Constant<'_> {
    type Error = SimError;
    fn setpoint(&mut self, state: &LoopState) -> Result<Setpoint, SimError> {
        if state.k() + 1 == self.stop_at {
            self.stop.store(true, Ordering::SeqCst);
        }
        Ok(Setpoint::track(self.a_d))
    }
}

/// The loop driver on a wall-clock head: refused with simulated time; with a `WallClock` the
/// head is read at every sample instant (once at construction, then at k = 0..=4, the last
/// one when the stop flag is seen, for the final row), the
/// trace's `t` is the head's own sample time (increasing), the stop flag ends the run with
/// the rows so far, and the head is halted at the end. No timing assertion: only bookkeeping.
#[test]
fn a_wall_clock_head_is_paced_read_every_sample_and_halted() {
    let (reads, halts) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let head = WallHead::new(reads.clone(), halts.clone());
    let mut opts = DriveOptions::new(0.005);
    opts.label = "wall".into();
    let lp = ClosedLoop::with_head(head, Chain::ptu(), dismc_at(0.005), opts.clone()).unwrap();
    let stop = AtomicBool::new(false);
    let a_d = Vector3::new(0.8, 0.1, 0.5).normalize();
    let mut reference = Constant {
        a_d,
        stop_at: 4,
        stop: &stop,
    };
    let err = lp
        .run(&mut reference, 10, &mut SimulatedClock, None)
        .unwrap_err();
    assert!(matches!(err, SimError::Unpaced { .. }), "{err}");
    assert!(err.to_string().contains("test:wall"), "{err}");

    let head = WallHead::new(reads.clone(), halts.clone());
    reads.store(0, Ordering::SeqCst);
    let lp = ClosedLoop::with_head(head, Chain::ptu(), dismc_at(0.005), opts).unwrap();
    let mut clock = WallClock::new(0.005);
    let started = Instant::now();
    let out = lp.run(&mut reference, 10, &mut clock, Some(&stop)).unwrap();
    assert!(started.elapsed() < Duration::from_secs(10));
    assert!(out.interrupted);
    // Samples k = 0..=3 stepped (the flag is seen before sample 4), then the final row k = 4.
    assert_eq!(out.trace.rows.len(), 5);
    assert_eq!(reads.load(Ordering::SeqCst), 1 + 5);
    assert!(halts.load(Ordering::SeqCst) >= 1);
    assert!(out.trace.rows.windows(2).all(|w| w[1].t > w[0].t));
    assert_eq!(out.realtime.map(|r| r.steps), Some(4));
}

fn dismc_at(t: f64) -> Box<dyn sightline_control::Controller> {
    build_controller(&ControllerSpec::paper_dismc(), t).unwrap()
}

/// A head and a chain that disagree on the number of joints are refused, naming both.
#[test]
fn a_head_of_the_wrong_size_is_refused() {
    let head = WallHead::new(Arc::default(), Arc::default());
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/panda.urdf");
    let panda = Chain::from_urdf_file(
        std::path::Path::new(urdf),
        "panda_link0",
        "panda_link8",
        Vector3::z(),
    )
    .unwrap();
    let err = ClosedLoop::with_head(head, panda, dismc(), DriveOptions::new(T)).unwrap_err();
    assert_eq!(
        err.to_string().split(" (").next().unwrap(),
        "head test:wall has 2 joints but the chain has 7"
    );
}
