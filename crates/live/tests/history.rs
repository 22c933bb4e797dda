//! Head-state history and interpolation on synthetic states. Expected values: closed forms of
//! the motions the states sample (θ(t) linear, or piecewise linear between samples).

use std::time::{Duration, Instant};

use proptest::prelude::*;
use sightline_head::{JointState, TimeBase};
use sightline_live::{Beyond, HeadHistory, LiveError, Lookup};

fn state(theta: &[f64], rate: Option<&[f64]>, t: f64) -> JointState {
    let mut s = JointState::default();
    s.set(theta, rate, t);
    s
}

#[test]
fn constant_rate_motion_is_reproduced_exactly_between_samples() {
    // θ(t) = θ0 + ω t sampled every 0.1 s: linear interpolation is exact for it.
    let (th0, w) = ([0.3, -0.2], [0.5, -1.25]);
    let at = |t: f64| [th0[0] + w[0] * t, th0[1] + w[1] * t];
    let mut h = HeadHistory::new(16);
    for k in 0..10 {
        let t = 0.1 * k as f64;
        h.push(&state(&at(t), None, t)).unwrap();
    }
    for t in [0.0, 0.05, 0.123, 0.5, 0.8999] {
        let p = h.pose_at(t, Beyond::Clamp).unwrap();
        assert_eq!(p.lookup, Lookup::Interpolated);
        assert_eq!(p.gap_s, 0.0);
        for j in 0..2 {
            assert!((p.theta[j] - at(t)[j]).abs() < 1e-12, "t {t}");
        }
    }
    // Exactly on the last sample: that sample.
    let p = h.pose_at(0.9, Beyond::Clamp).unwrap();
    assert_eq!(p.lookup, Lookup::Interpolated);
    assert!((p.theta[0] - at(0.9)[0]).abs() < 1e-12);
    // Beyond it, extrapolation from the finite difference continues the line exactly.
    let p = h.pose_at(1.0, Beyond::Extrapolate).unwrap();
    assert_eq!(
        p.lookup,
        Lookup::Extrapolated {
            measured_rate: false
        }
    );
    assert!((p.theta[1] - at(1.0)[1]).abs() < 1e-12);
    assert!((p.gap_s - 0.1).abs() < 1e-12);
    // And before the first sample too.
    let p = h.pose_at(-0.2, Beyond::Extrapolate).unwrap();
    assert!((p.theta[0] - at(-0.2)[0]).abs() < 1e-12);
    assert!((p.gap_s - 0.2).abs() < 1e-12);
}

#[test]
fn measured_rates_are_preferred_for_extrapolation() {
    // The head reports θ̇ = (1, 0) at the last sample while the difference says (0.5, 0):
    // extrapolation uses the measured rate, and says so.
    let mut h = HeadHistory::new(4);
    h.push(&state(&[0.0, 0.0], Some(&[0.5, 0.0]), 0.0)).unwrap();
    h.push(&state(&[0.05, 0.0], Some(&[1.0, 0.0]), 0.1))
        .unwrap();
    let p = h.pose_at(0.3, Beyond::Extrapolate).unwrap();
    assert_eq!(
        p.lookup,
        Lookup::Extrapolated {
            measured_rate: true
        }
    );
    assert!((p.theta[0] - (0.05 + 1.0 * 0.2)).abs() < 1e-12);
    let c = h.pose_at(0.3, Beyond::Clamp).unwrap();
    assert_eq!(
        (c.lookup, c.theta.as_slice()),
        (Lookup::Clamped, &[0.05, 0.0][..])
    );
    // One sample without a rate: extrapolation falls back to clamping, flagged.
    let mut one = HeadHistory::new(4);
    one.push(&state(&[1.0], None, 5.0)).unwrap();
    let p = one.pose_at(5.5, Beyond::Extrapolate).unwrap();
    assert_eq!(
        (p.lookup, p.theta.as_slice(), p.gap_s),
        (Lookup::Clamped, &[1.0][..], 0.5)
    );
}

#[test]
fn the_ring_keeps_the_newest_samples() {
    let mut h = HeadHistory::new(3);
    for k in 0..5 {
        h.push(&state(&[k as f64], None, k as f64)).unwrap();
    }
    assert_eq!(h.len(), 3);
    assert_eq!(h.range(), Some((2.0, 4.0)));
    // t = 1 is now before the history: clamped to the oldest kept sample (θ = 2).
    let p = h.pose_at(1.0, Beyond::Clamp).unwrap();
    assert_eq!((p.lookup, p.theta[0], p.gap_s), (Lookup::Clamped, 2.0, 1.0));
    // A sample at the newest t replaces it.
    h.push(&state(&[40.0], None, 4.0)).unwrap();
    assert_eq!((h.len(), h.latest().unwrap().theta[0]), (3, 40.0));
}

#[test]
fn bad_states_are_refused_with_the_field_and_value() {
    // Expected messages: this crate's, one per rule.
    let mut h = HeadHistory::new(8);
    h.push(&state(&[0.0, 0.0], None, 1.0)).unwrap();
    let msg = |r: Result<(), LiveError>| r.unwrap_err().to_string();
    assert_eq!(
        msg(h.push(&state(&[0.0, f64::NAN], None, 2.0))),
        "head history: joint 1 theta = NaN at t = 2 s is not finite"
    );
    assert_eq!(
        msg(h.push(&state(&[0.0, 0.0], None, 0.5))),
        "head history: state time t = 0.5 s is before the newest sample's t = 1 s"
    );
    assert_eq!(
        msg(h.push(&state(&[0.0], None, 2.0))),
        "head history: state at t = 2 s has 1 joints, the history has 2"
    );
    assert_eq!(
        msg(h.push(&state(&[0.0, 0.0], Some(&[0.0, f64::INFINITY]), 2.0))),
        "head history: joint 1 theta_dot = inf at t = 2 s is not finite"
    );
    assert_eq!(
        msg(h.push(&state(&[0.0, 0.0], None, f64::INFINITY))),
        "head history: state time t = inf is not finite"
    );
    assert_eq!(h.len(), 1, "nothing refused was stored");
    let e = h.pose_at(f64::NAN, Beyond::Clamp).unwrap_err();
    assert_eq!(
        e.to_string(),
        "head history: look-up time t = NaN is not finite"
    );
    let e = HeadHistory::new(2).pose_at(0.0, Beyond::Clamp).unwrap_err();
    assert!(e.to_string().contains("no head state recorded yet"));
}

#[test]
fn capture_instants_are_placed_on_the_heads_wall_clock() {
    // A head on the wall clock from `epoch`; states at 1.0 s and 1.2 s; a frame captured at
    // epoch + 1.05 s sees the pose a quarter of the way.
    let epoch = Instant::now();
    let base = TimeBase::Wall { epoch };
    let mut h = HeadHistory::new(8);
    h.push(&state(&[0.0], None, 1.0)).unwrap();
    h.push(&state(&[0.4], None, 1.2)).unwrap();
    let p = h
        .pose_at_instant(epoch + Duration::from_millis(1050), base, Beyond::Clamp)
        .unwrap();
    assert!((p.theta[0] - 0.1).abs() < 1e-12);
    let e = h
        .pose_at_instant(epoch, TimeBase::Simulated, Beyond::Clamp)
        .unwrap_err();
    assert!(e.to_string().contains("simulated time"));
}

proptest! {
    /// Between any two samples, the interpolated θ lies on the segment joining them (convexity),
    /// and at a sample time it is that sample.
    #[test]
    fn interpolation_stays_on_the_segments(
        steps in prop::collection::vec((0.001f64..0.5, -1.0f64..1.0), 2..30),
        u in 0.0f64..1.0,
    ) {
        let mut h = HeadHistory::new(64);
        let (mut t, mut th) = (0.0, 0.0);
        let mut samples = Vec::new();
        for (dt, dth) in steps {
            h.push(&state(&[th], None, t)).unwrap();
            samples.push((t, th));
            t += dt;
            th += dth;
        }
        let k = ((samples.len() - 1) as f64 * u) as usize;
        let k = k.min(samples.len() - 2);
        let ((t0, a), (t1, b)) = (samples[k], samples[k + 1]);
        let tq = t0 + u * (t1 - t0);
        let p = h.pose_at(tq, Beyond::Clamp).unwrap();
        let expect = a + (tq - t0) / (t1 - t0) * (b - a);
        prop_assert!((p.theta[0] - expect).abs() < 1e-9);
        prop_assert_eq!(h.pose_at(t0, Beyond::Clamp).unwrap().theta[0], a);
    }
}
