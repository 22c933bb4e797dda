//! Pseudo-inverse and singular values on general 3×n matrices. Expected values: the four
//! Moore–Penrose conditions (definition), the damped least-squares normal equations, and
//! numpy 2.4.6 `np.linalg.svd` for the regression matrix below.

use nalgebra::{DMatrix, Matrix3, Matrix3xX};
use proptest::prelude::*;
use sightline_kinematics::{PinvMethod, min_singular_value, pseudo_inverse, singular_values};

/// An orientation Jacobian (random 3-joint chain found by proptest, rank 2) on which
/// nalgebra 0.35's dynamic `svd(true, true)` reconstructs J with an error of 5.7e-2.
const RANK2_J: [f64; 9] = [
    0.16038333755028053,
    -0.2366944859994317,
    0.6011668652971045,
    0.13386318849884402,
    -0.6681460758074611,
    0.6204485300959663,
    -0.2513787166970456,
    -0.6953088334179741,
    -0.6733159488402771,
];

/// Re-checked in review: nalgebra 0.35 `DMatrix::svd(true, true)`, `svd_unordered` and
/// `SVD::try_new(.., 1e-15, 1000)` all return σ = [1.149134686797, 0.987510615723, 4.9e-17]
/// (σ0 wrong in the 3rd digit; reconstruction error 5.7e-2) and `DMatrix::pseudo_inverse(1e-10)`
/// gives ‖J J⁺ J − J‖ = 2.8e-3, while the fixed-size `Matrix3::svd` is right. Not a misuse
/// (sorting or `compute_u = false` play no part): a bug in the dynamic code path.
#[test]
fn nalgebra_dyn_svd_rank_deficient() {
    let j = Matrix3xX::from_column_slice(&RANK2_J);
    // numpy 2.4.6: np.linalg.svd(J)[1] = [1.147722261168451, 0.987510615723223, 1.49e-16].
    let sv = singular_values(&j);
    assert!((sv[0] - 1.147722261168451).abs() < 1e-14, "{sv:?}");
    assert!((sv[1] - 0.987510615723223).abs() < 1e-14, "{sv:?}");
    assert!(sv[2] < 1e-15);
    assert!((min_singular_value(&j) - 0.987510615723223).abs() < 1e-14);
    // An independent implementation in-process: nalgebra's fixed-size 3×3 SVD.
    let fixed = Matrix3::from_column_slice(&RANK2_J).singular_values();
    let mut fixed: Vec<f64> = fixed.iter().copied().collect();
    fixed.sort_by(|a, b| b.total_cmp(a));
    for k in 0..2 {
        assert!((sv[k] - fixed[k]).abs() < 1e-14, "{sv:?} vs {fixed:?}");
    }
    let jp = pseudo_inverse(&j, PinvMethod::Svd);
    let jd = DMatrix::from_column_slice(3, 3, &RANK2_J);
    let jpd = DMatrix::from_column_slice(3, 3, jp.as_slice());
    assert!((&jd * &jpd * &jd - &jd).norm() < 1e-13);
    // numpy 2.4.6: np.linalg.pinv(J), column-major.
    const NUMPY_PINV: [f64; 9] = [
        0.11841039560970788,
        0.0839684952468751,
        -0.21926764896270104,
        -0.20515837203040788,
        -0.6416822779506277,
        -0.7444148315781501,
        0.4515082977457271,
        0.4453246260633683,
        -0.5525207569193501,
    ];
    for (got, want) in jp.as_slice().iter().zip(NUMPY_PINV) {
        assert!((got - want).abs() < 1e-13, "{got} vs numpy {want}");
    }
}

fn matrix() -> impl Strategy<Value = Matrix3xX<f64>> {
    (1usize..9).prop_flat_map(|n| {
        (proptest::collection::vec(-2.0..2.0f64, 3 * n), 0usize..3).prop_map(
            move |(v, deficiency)| {
                let mut j = Matrix3xX::from_column_slice(&v);
                // Make some matrices rank-deficient: project all columns onto a plane or a line.
                if deficiency > 0 {
                    let a = j.column(0).normalize();
                    let mut p = Matrix3::identity() - a * a.transpose();
                    if deficiency == 2 && n > 1 {
                        let b = (p * j.column(1)).normalize();
                        p = b * b.transpose();
                    }
                    j = p * j;
                }
                j
            },
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn moore_penrose_conditions(j in matrix()) {
        let sv = singular_values(&j);
        // Keep well-conditioned nonzero spectra (tiny non-truncated σ make the conditions ill-posed).
        prop_assume!(sv.iter().all(|&s| s < 1e-12 * sv[0] || s > 1e-3 * sv[0]));
        let jp = pseudo_inverse(&j, PinvMethod::Svd);
        let (jd, jpd) = (DMatrix::from_column_slice(3, j.ncols(), j.as_slice()), DMatrix::from_column_slice(j.ncols(), 3, jp.as_slice()));
        let scale = 1.0 + jd.norm() * jpd.norm();
        prop_assert!((&jd * &jpd * &jd - &jd).norm() < 1e-11 * scale * jd.norm());
        prop_assert!((&jpd * &jd * &jpd - &jpd).norm() < 1e-11 * scale * jpd.norm());
        let p = &jd * &jpd;
        let q = &jpd * &jd;
        prop_assert!((&p - p.transpose()).norm() < 1e-11 * scale);
        prop_assert!((&q - q.transpose()).norm() < 1e-11 * scale);
    }

    #[test]
    fn singular_values_match_gram_eigenvalues(j in matrix()) {
        // σ² are the eigenvalues of J Jᵀ (nalgebra's symmetric eigensolver, independent code).
        let sv = singular_values(&j);
        let mut ev: Vec<f64> = (j.clone() * j.transpose()).symmetric_eigenvalues().iter().copied().collect();
        ev.sort_by(|a, b| b.total_cmp(a));
        for (k, s) in sv.iter().enumerate() {
            prop_assert!((s * s - ev[k]).abs() < 1e-12 * (1.0 + ev[0]), "{:?} vs {:?}", sv, ev);
        }
        prop_assert!(sv.windows(2).all(|w| w[0] >= w[1]));
    }

    #[test]
    fn damped_matches_normal_equations(j in matrix(), lambda in 0.01..1.0f64) {
        // J⁺_λ = Jᵀ (J Jᵀ + λ² I)⁻¹ (definition of damped least squares).
        let expected = j.transpose() * (j.clone() * j.transpose() + Matrix3::identity() * lambda * lambda).try_inverse().unwrap();
        let got = pseudo_inverse(&j, PinvMethod::Damped { lambda });
        prop_assert!((got - expected).norm() < 1e-10 / (lambda * lambda));
    }
}

#[test]
fn extreme_magnitudes_stay_finite_and_scale_exactly() {
    // Closed form: σ(sJ) = s·σ(J) and (sJ)⁺ = J⁺/s for s > 0. Scales whose squares overflow or
    // underflow f64 (1e±200) must give the same answers, never NaN (the docs' promise).
    let j3 = Matrix3xX::from_column_slice(&[1.0, 2.0, 0.5, -0.3, 0.1, 0.9, 0.2, 0.2, 0.2]);
    let j2 = Matrix3xX::from_column_slice(&[1.0, 2.0, 0.5, -0.3, 0.1, 0.9]);
    for j in [j3, j2] {
        let sv = singular_values(&j);
        let p = pseudo_inverse(&j, PinvMethod::Svd);
        let pa = pseudo_inverse(&j, PinvMethod::Auto);
        for s in [1e-200, 1e-160, 1e160, 1e200, 1e300] {
            let js = &j * s;
            let svs = singular_values(&js);
            for (a, b) in sv.iter().zip(&svs) {
                assert!((a * s - b).abs() <= 1e-14 * b, "{s:e}: {svs:?} vs {sv:?}");
            }
            let ms = min_singular_value(&js);
            assert!(
                (ms - min_singular_value(&j) * s).abs() <= 1e-14 * ms,
                "{s:e}: {ms}"
            );
            let ps = pseudo_inverse(&js, PinvMethod::Svd);
            assert!(ps.iter().all(|v| v.is_finite()), "{s:e}");
            assert!((&ps * s - &p).norm() < 1e-13 * p.norm(), "{s:e}: {ps}");
            // Auto: σ ≫ ε, so no damping and the same Moore–Penrose inverse.
            let pas = pseudo_inverse(&js, PinvMethod::Auto);
            if s > 1.0 {
                assert!((&pas * s - &pa).norm() < 1e-13 * pa.norm(), "{s:e}: {pas}");
            } else {
                // σ ≪ ε: fully damped, J⁺ ≈ Jᵀ/λ² (tiny), finite.
                assert!(pas.iter().all(|v| v.is_finite()), "{s:e}");
            }
        }
    }
}
