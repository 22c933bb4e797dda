//! Property tests: no law ever writes a non-finite command or leaves its bounds.

use nalgebra::{Dyn, Matrix3xX, OMatrix, U3, Vector3};
use proptest::prelude::*;
use sightline_control::*;

fn controllers(t: f64) -> Vec<Box<dyn Controller>> {
    let d = |variant, reading| DismcParams {
        variant,
        reading,
        ..DismcParams::default()
    };
    vec![
        Box::new(Dismc::new(d(DismcVariant::Paper, Reading::Error), t).unwrap()),
        Box::new(Dismc::new(d(DismcVariant::Paper, Reading::LiteralOutput), t).unwrap()),
        Box::new(Dismc::new(d(DismcVariant::XuAbidi, Reading::Error), t).unwrap()),
        Box::new(Dismc::new(d(DismcVariant::Tangent, Reading::Error), t).unwrap()),
        Box::new(Pid::new(PidParams::default()).unwrap()),
        Box::new(
            Pid::new(PidParams {
                placement: PidPlacement::Textbook,
                bumpless: true,
                ..PidParams::default()
            })
            .unwrap(),
        ),
        Box::new(Smc::new(SmcParams::default(), t).unwrap()),
        Box::new(
            Smc::new(
                SmcParams {
                    boundary_layer: Some(0.05),
                    ..SmcParams::default()
                },
                t,
            )
            .unwrap(),
        ),
    ]
}

fn v3() -> impl Strategy<Value = Vector3<f64>> {
    (-1e3..1e3f64, -1e3..1e3f64, -1e3..1e3f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Random finite inputs over several steps (including hold and bounds): every command is
    /// finite and inside its bounds; the constructors' invariants hold (no panic).
    #[test]
    fn commands_are_finite_and_bounded(
        steps in proptest::collection::vec((v3(), v3(), proptest::collection::vec(-1e6..1e6f64, 6), any::<bool>(), 0.0..10.0f64), 1..8),
        t in 0.01..1.0f64,
    ) {
        for mut c in controllers(t) {
            for (e, ad, jv, hold, vmax) in &steps {
                let j = Matrix3xX::from_column_slice(&jv[..6]);
                let p = OMatrix::<f64, Dyn, U3>::from_fn(2, |r, col| j[(col, r)] * 1e-3);
                let bounds = [VelocityBound::symmetric(*vmax); 2];
                let mut input = StepInput::new(*e, e + ad, *ad, j.columns(0, 2), p.rows(0, 2), t);
                input.hold = *hold;
                input.bounds = &bounds;
                let mut u = [f64::NAN; 2];
                match c.step(&input, &mut u) {
                    Ok(()) => {
                        for x in u {
                            prop_assert!(x.is_finite() && x.abs() <= *vmax, "{:?}: {x}", c.kind());
                        }
                    }
                    Err(err) => {
                        prop_assert_eq!(u, [0.0, 0.0], "{:?}: {}", c.kind(), err);
                    }
                }
            }
        }
    }

    /// NaN or inf anywhere in the input: a typed error and u = 0.
    #[test]
    fn non_finite_inputs_are_rejected(which in 0usize..5, bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let t = 0.22;
        let mut e = Vector3::new(0.01, 0.02, -0.03);
        let mut ad = Vector3::new(0.8, 0.1, 0.59).normalize();
        let mut j = Matrix3xX::from_column_slice(&[0.0, 0.866, 0.0, 0.5, 0.0, -0.866]);
        let mut p = OMatrix::<f64, Dyn, U3>::from_fn(2, |r, c| j[(c, r)]);
        let mut tt = t;
        match which {
            0 => e.y = bad,
            1 => ad.z = bad,
            2 => j[(1, 1)] = bad,
            3 => p[(0, 2)] = bad,
            _ => tt = bad,
        }
        for mut c in controllers(t) {
            let input = StepInput::new(e, e + ad, ad, j.columns(0, 2), p.rows(0, 2), tt);
            let mut u = [7.0; 2];
            let r = c.step(&input, &mut u);
            prop_assert!(r.is_err(), "{:?}", c.kind());
            prop_assert_eq!(u, [0.0, 0.0]);
        }
    }
}
