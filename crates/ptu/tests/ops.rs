//! The command-line operations as library calls (info, goto, jog, halt, home, watch) on the
//! emulated heads. Expected values: the D46 figures of its manual and closed-form trapezoid
//! motion (2000 positions/s² ramps); the XM430 Velocity Limit of its e-manual.

use sightline_head::{Head, JointState};
use sightline_ptu::open::{OpenOptions, jog, open, watch};

const D46_RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;

#[test]
fn info_reports_radians_and_the_units_figures() {
    let mut head = open("emu:flir", &OpenOptions::default()).unwrap();
    let info = head.unit_info().unwrap();
    assert_eq!(info.device, "emu:flir");
    let pan = &info.joints[0];
    assert_eq!(pan.name, "pan");
    assert!((pan.resolution - D46_RAD).abs() < 1e-15);
    assert!((pan.limits.lower + 3090.0 * D46_RAD).abs() < 1e-12);
    assert!((pan.min_speed - 31.0 * D46_RAD).abs() < 1e-12);
    assert!((pan.max_acceleration - 2000.0 * D46_RAD).abs() < 1e-12);
    // The head seam reports the same ramp (PA = TA = 2000 positions/s² on a D46).
    let accel = head.max_acceleration().expect("a FLIR unit reports PA/TA");
    assert_eq!(
        accel,
        [pan.max_acceleration, info.joints[1].max_acceleration]
    );
    let mut dxl = open("emu:dynamixel", &OpenOptions::default()).unwrap();
    let info = dxl.unit_info().unwrap();
    // Velocity Limit 167 × 0.229 rpm × 2π/60.
    let vmax = 167.0 * 0.229 * std::f64::consts::TAU / 60.0;
    assert!((info.joints[1].limits.max_velocity - vmax).abs() < 1e-12);
    assert_eq!(info.joints[1].max_acceleration, f64::INFINITY);
}

#[test]
fn jog_records_every_sample_and_halts_at_the_end() {
    let mut head = open("emu:flir", &OpenOptions::default()).unwrap();
    let trace = jog(&mut *head, &[0.2, 0.0], 1.0, 0.1).unwrap();
    assert_eq!(trace.len(), 10);
    for (k, s) in trace.iter().enumerate() {
        assert!((s.t - 0.1 * (k + 1) as f64).abs() < 1e-9, "{k}: {}", s.t);
    }
    // 0.2 rad/s = 222.8 → 223 positions/s; after 1 s with a 223/2000 s ramp:
    // 223 − 223²/4000 = 210.6 → 211 positions.
    assert!(
        (trace[9].theta[0] - 211.0 * D46_RAD).abs() < 1e-12,
        "{}",
        trace[9].theta[0]
    );
    // Halted: the head decelerates (0.11 s at 2000 pos/s²) and stays.
    let after = watch(&mut *head, 10.0, 1.0).unwrap();
    assert_eq!(after.len(), 10);
    assert_eq!(after[9].theta, after[5].theta);
}

#[test]
fn goto_home_and_the_schedule_checks() {
    let mut head = open("emu:dynamixel", &OpenOptions::default()).unwrap();
    head.goto(&[0.3, 0.1], None, true).unwrap();
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    let r = std::f64::consts::TAU / 4096.0;
    // 0.3 rad = 195.6 → 196 counts; 0.1 = 65.2 → 65.
    assert!((s.theta[0] - 196.0 * r).abs() < 1e-12 && (s.theta[1] - 65.0 * r).abs() < 1e-12);
    head.home().unwrap();
    head.read_state(&mut s).unwrap();
    assert_eq!(s.theta, [0.0, 0.0]);
    let e = watch(&mut *head, 0.0, 1.0).unwrap_err().to_string();
    assert_eq!(
        e,
        "emu:dynamixel: duration 1 s at period inf s is not a valid schedule"
    );
    assert!(jog(&mut *head, &[0.1, 0.0], f64::NAN, 0.1).is_err());
}
