//! A small Levenberg–Marquardt bundle solver for board-based calibration.
//!
//! Unknowns: the intrinsics of one or two cameras (fx, fy, cx, cy, k1, k2, p1, p2, k3, each
//! free or fixed), one pose per view (board → first camera) and, for stereo, the rig transform
//! (first camera → second camera). Residuals are pixel reprojection errors through
//! [`CameraModel::project_with_jacobian`] (OpenCV's `projectPoints` model). Rotations are
//! updated multiplicatively, `R ← exp([δ]ₓ)·R`, so there is no Rodrigues singularity; the cost
//! function (and so its minimum) is the same as OpenCV's.
//!
//! Damping is Marquardt's, `(JᵀJ + λ·diag(JᵀJ))·δ = −Jᵀr`, λ starting at 1e-3 (as OpenCV's
//! `CvLevMarq`), divided by 10 on success and multiplied by 10 on failure. The normal equations
//! are accumulated observation by observation (each touches at most 2·9 + 12 unknowns).

use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix3, Rotation3, Vector3};
use sightline_camera::CameraModel;

/// A rigid transform `X_to = R·X_from + t` (rotation orthonormal, det +1; `t` in the unit of the
/// board's square size, metres in this project).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation `R`.
    pub rotation: Matrix3<f64>,
    /// Translation `t`.
    pub translation: Vector3<f64>,
}

impl Pose {
    /// The identity transform.
    pub fn identity() -> Self {
        Pose {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }
    /// Applies the transform to a point.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }
    /// The Rodrigues (axis·angle, radians) vector of the rotation, like `cv::Rodrigues`.
    pub fn rvec(&self) -> Vector3<f64> {
        Rotation3::from_matrix_unchecked(self.rotation).scaled_axis()
    }
    fn perturbed(&self, d: &[f64]) -> Pose {
        let w = Rotation3::new(Vector3::new(d[0], d[1], d[2]));
        Pose {
            rotation: w.into_inner() * self.rotation,
            translation: self.translation + Vector3::new(d[3], d[4], d[5]),
        }
    }
}

/// Index of the 9 calibrated intrinsics in [`CameraModel`]'s Jacobian columns
/// (fx, fy, cx, cy, k1, k2, p1, p2, k3).
pub(crate) const N_INTR: usize = 9;

/// How each intrinsic of a camera maps to the unknown vector: `Some((index, coefficient))`
/// means `value += coefficient·δ[index]` (used to tie fx = a·fy); `None` = fixed.
pub(crate) type IntrinsicMap = [Option<(usize, f64)>; N_INTR];

pub(crate) fn get_intr(c: &CameraModel) -> [f64; N_INTR] {
    let d = &c.distortion;
    [c.fx, c.fy, c.cx, c.cy, d.k1, d.k2, d.p1, d.p2, d.k3]
}

pub(crate) fn set_intr(c: &mut CameraModel, v: &[f64; N_INTR]) {
    c.fx = v[0];
    c.fy = v[1];
    c.cx = v[2];
    c.cy = v[3];
    c.distortion.k1 = v[4];
    c.distortion.k2 = v[5];
    c.distortion.p1 = v[6];
    c.distortion.p2 = v[7];
    c.distortion.k3 = v[8];
}

/// One view's observations: board points and the pixels where each camera saw them.
pub(crate) struct ViewObs<'a> {
    pub object: &'a [[f64; 3]],
    /// Pixels per camera (`[first]` for mono, `[left, right]` for stereo).
    pub image: Vec<&'a [[f64; 2]]>,
}

/// The state being optimised.
#[derive(Clone)]
pub(crate) struct State {
    pub cams: Vec<CameraModel>,
    pub poses: Vec<Pose>,
    /// First camera → second camera (stereo only).
    pub rig: Pose,
}

/// What is free.
pub(crate) struct Layout {
    pub intr: Vec<IntrinsicMap>,
    /// Base index of each view pose's 6 unknowns.
    pub pose: Vec<Option<usize>>,
    /// Base index of the rig's 6 unknowns.
    pub rig: Option<usize>,
    pub n: usize,
}

/// Sum of squared residuals and per (view, camera) sums and counts.
pub(crate) struct Errors {
    pub cost: f64,
    pub per_view: Vec<Vec<(f64, usize)>>,
}

fn cam_pose(state: &State, view: usize, cam: usize) -> Pose {
    let p = state.poses[view];
    if cam == 0 {
        p
    } else {
        Pose {
            rotation: state.rig.rotation * p.rotation,
            translation: state.rig.rotation * p.translation + state.rig.translation,
        }
    }
}

pub(crate) fn errors(state: &State, views: &[ViewObs]) -> Errors {
    let mut cost = 0.0;
    let mut per_view = Vec::with_capacity(views.len());
    for (v, obs) in views.iter().enumerate() {
        let mut pv = Vec::new();
        for (c, px) in obs.image.iter().enumerate() {
            let pose = cam_pose(state, v, c);
            let cam = &state.cams[c];
            let mut s = 0.0;
            for (o, m) in obs.object.iter().zip(px.iter()) {
                let xc = pose.apply(&Vector3::new(o[0], o[1], o[2]));
                let e = match cam.project(&xc) {
                    Some(p) => (p[0] - m[0]).powi(2) + (p[1] - m[1]).powi(2),
                    None => 1e12,
                };
                s += e;
            }
            cost += s;
            pv.push((s, px.len()));
        }
        per_view.push(pv);
    }
    Errors { cost, per_view }
}

fn normal_equations(
    state: &State,
    layout: &Layout,
    views: &[ViewObs],
) -> Option<(DMatrix<f64>, DVector<f64>)> {
    let n = layout.n;
    let mut h = DMatrix::<f64>::zeros(n, n);
    let mut g = DVector::<f64>::zeros(n);
    // Local Jacobian columns: (global index, d residual_u, d residual_v).
    let mut cols: Vec<(usize, f64, f64)> = Vec::with_capacity(32);
    for (v, obs) in views.iter().enumerate() {
        for (c, px) in obs.image.iter().enumerate() {
            let pose = cam_pose(state, v, c);
            let cam = &state.cams[c];
            let p0 = state.poses[v];
            for (o, m) in obs.object.iter().zip(px.iter()) {
                let xb = Vector3::new(o[0], o[1], o[2]);
                let xc = pose.apply(&xb);
                let jac = cam.project_with_jacobian(&xc)?;
                let r = [jac.pixel[0] - m[0], jac.pixel[1] - m[1]];
                cols.clear();
                for (j, map) in layout.intr[c].iter().enumerate() {
                    if let Some((gi, coef)) = map {
                        cols.push((
                            *gi,
                            coef * jac.d_intrinsics[(0, j)],
                            coef * jac.d_intrinsics[(1, j)],
                        ));
                    }
                }
                let dp: Matrix2x3<f64> = jac.d_point;
                // d xc / d pose_view: first camera: [-[R X]x | I]; second: R_s·[-[R X]x | I].
                let rx = p0.rotation * xb;
                let skew = -rx.cross_matrix();
                if let Some(base) = layout.pose[v] {
                    let (dr, dt) = if c == 0 {
                        (dp * skew, dp)
                    } else {
                        let rs = state.rig.rotation;
                        (dp * rs * skew, dp * rs)
                    };
                    for k in 0..3 {
                        cols.push((base + k, dr[(0, k)], dr[(1, k)]));
                        cols.push((base + 3 + k, dt[(0, k)], dt[(1, k)]));
                    }
                }
                if c == 1
                    && let Some(base) = layout.rig
                {
                    let xl = p0.apply(&xb);
                    let dr = dp * (-(state.rig.rotation * xl).cross_matrix());
                    for k in 0..3 {
                        cols.push((base + k, dr[(0, k)], dr[(1, k)]));
                        cols.push((base + 3 + k, dp[(0, k)], dp[(1, k)]));
                    }
                }
                // Upper triangle of Σ J_aᵀ J_b over all ordered pairs (a, b) with index_a ≤
                // index_b (pairs of distinct columns tied to the same unknown count twice).
                for &(ia, ua, va) in &cols {
                    g[ia] += ua * r[0] + va * r[1];
                    for &(ib, ub, vb) in &cols {
                        if ib >= ia {
                            h[(ia, ib)] += ua * ub + va * vb;
                        }
                    }
                }
            }
        }
    }
    for a in 0..n {
        for b in a + 1..n {
            h[(b, a)] = h[(a, b)];
        }
    }
    Some((h, g))
}

fn apply(state: &State, layout: &Layout, delta: &DVector<f64>) -> State {
    let mut s = state.clone();
    for (c, map) in layout.intr.iter().enumerate() {
        let mut v = get_intr(&s.cams[c]);
        for (j, m) in map.iter().enumerate() {
            if let Some((gi, coef)) = m {
                v[j] += coef * delta[*gi];
            }
        }
        set_intr(&mut s.cams[c], &v);
    }
    for (v, base) in layout.pose.iter().enumerate() {
        if let Some(b) = base {
            s.poses[v] = s.poses[v].perturbed(&delta.as_slice()[*b..b + 6]);
        }
    }
    if let Some(b) = layout.rig {
        s.rig = s.rig.perturbed(&delta.as_slice()[b..b + 6]);
    }
    s
}

/// Outcome of [`solve`].
pub(crate) struct Solution {
    pub state: State,
    pub iterations: usize,
}

/// Minimise the reprojection cost from `state`. Stops after `max_iter` accepted or rejected
/// steps, or when the relative cost decrease of an accepted step is below 1e-15 (or the step
/// is below 1e-12 relative to the unknowns' scale), or when λ exceeds 1e16.
pub(crate) fn solve(
    mut state: State,
    layout: &Layout,
    views: &[ViewObs],
    max_iter: usize,
) -> Option<Solution> {
    let mut lambda = 1e-3;
    let mut cost = errors(&state, views).cost;
    let mut iterations = 0;
    let mut need_eval = true;
    let mut he = (DMatrix::zeros(0, 0), DVector::zeros(0));
    while iterations < max_iter {
        iterations += 1;
        if need_eval {
            he = normal_equations(&state, layout, views)?;
            need_eval = false;
        }
        let (h, g) = &he;
        let mut a = h.clone();
        for i in 0..layout.n {
            let d = h[(i, i)];
            a[(i, i)] = d + lambda * d.max(1e-12);
        }
        let Some(chol) = a.cholesky() else {
            lambda *= 10.0;
            if lambda > 1e16 {
                break;
            }
            continue;
        };
        let delta = -chol.solve(g);
        let cand = apply(&state, layout, &delta);
        let c2 = errors(&cand, views).cost;
        if c2.is_finite() && c2 < cost {
            let rel = (cost - c2) / cost.max(f64::MIN_POSITIVE);
            state = cand;
            cost = c2;
            lambda = (lambda / 10.0).max(1e-15);
            need_eval = true;
            if rel < 1e-15 || delta.norm() < 1e-12 {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e16 {
                break;
            }
        }
    }
    Some(Solution { state, iterations })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sightline_camera::Distortion;

    /// The analytic gradient Jᵀr of the normal equations equals central finite differences of
    /// cost/2 along every unknown (intrinsics of both cameras incl. a tied fx = a·fy, view poses
    /// and the rig), through the multiplicative rotation update.
    #[test]
    fn gradient_matches_finite_differences() {
        let mut l = CameraModel::pinhole(530.0, 532.0, 330.0, 240.0, 640, 480);
        l.distortion = Distortion {
            k1: -0.25,
            k2: 0.07,
            p1: 1e-3,
            p2: -6e-4,
            k3: 0.05,
            ..Default::default()
        };
        let mut r = CameraModel::pinhole(536.0, 535.0, 325.0, 248.0, 640, 480);
        r.distortion = Distortion {
            k1: -0.3,
            k2: 0.15,
            p1: -8e-4,
            p2: 3e-4,
            k3: -0.06,
            ..Default::default()
        };
        let object: Vec<[f64; 3]> = (0..12)
            .map(|i| [(i % 4) as f64 * 0.03, (i / 4) as f64 * 0.03, 0.0])
            .collect();
        let pose = |a: f64| Pose {
            rotation: Rotation3::from_euler_angles(0.2 * a, -0.3 + 0.1 * a, 0.05).into_inner(),
            translation: Vector3::new(-0.05, -0.04, 0.4 + 0.05 * a),
        };
        let rig = Pose {
            rotation: Rotation3::from_euler_angles(0.01, -0.02, 0.005).into_inner(),
            translation: Vector3::new(-0.08, 0.001, 0.0005),
        };
        // Observed pixels: the projections, perturbed so that residuals are non-zero.
        let mut state = State {
            cams: vec![l, r],
            poses: vec![pose(0.0), pose(1.0)],
            rig,
        };
        let mut pix: Vec<Vec<Vec<[f64; 2]>>> = Vec::new();
        for v in 0..2 {
            let mut per_cam = Vec::new();
            for c in 0..2 {
                let p = cam_pose(&state, v, c);
                per_cam.push(
                    object
                        .iter()
                        .enumerate()
                        .map(|(k, o)| {
                            let q = state.cams[c]
                                .project(&p.apply(&Vector3::from(*o)))
                                .expect("visible");
                            [q[0] + 0.3 * (k as f64).sin(), q[1] - 0.2 * (k as f64).cos()]
                        })
                        .collect(),
                );
            }
            pix.push(per_cam);
        }
        let views: Vec<ViewObs> = pix
            .iter()
            .map(|pc| ViewObs {
                object: &object,
                image: vec![&pc[0], &pc[1]],
            })
            .collect();
        // Tie fx = 1.002·fy on the left camera; all else free.
        state.cams[0].fx = 1.002 * state.cams[0].fy;
        let mut intr_l: IntrinsicMap = [None; N_INTR];
        intr_l[0] = Some((0, 1.002));
        intr_l[1] = Some((0, 1.0));
        for (j, slot) in intr_l.iter_mut().enumerate().skip(2) {
            *slot = Some((j - 1, 1.0));
        }
        let mut intr_r: IntrinsicMap = [None; N_INTR];
        for (j, slot) in intr_r.iter_mut().enumerate() {
            *slot = Some((8 + j, 1.0));
        }
        let layout = Layout {
            intr: vec![intr_l, intr_r],
            pose: vec![Some(17), Some(23)],
            rig: Some(29),
            n: 35,
        };
        let (_, g) = normal_equations(&state, &layout, &views).expect("in front");
        for i in 0..layout.n {
            // Step sizes relative to the unknown's scale (pixels for f/c, unit for distortion).
            let h = if i < 3 || (8..12).contains(&i) {
                1e-4
            } else {
                1e-7
            };
            let mut d = DVector::zeros(layout.n);
            d[i] = h;
            let cp = errors(&apply(&state, &layout, &d), &views).cost;
            d[i] = -h;
            let cm = errors(&apply(&state, &layout, &d), &views).cost;
            let fd = (cp - cm) / (4.0 * h); // d(cost/2)/dx
            let tol = 1e-5 * (1.0 + g[i].abs());
            assert!(
                (fd - g[i]).abs() < tol,
                "unknown {i}: analytic {} vs finite difference {fd}",
                g[i]
            );
        }
    }
}
