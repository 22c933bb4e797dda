//! Serial chains of revolute joints: forward kinematics (eqs. 2–3), Jacobians.

use crate::{JointLimits, KinematicsError};
use nalgebra::{Matrix3xX, Vector3};
use sightline_ga::Rotor;

/// One revolute joint of a [`Chain`], described at the home pose (θ = 0) in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RevoluteJoint {
    /// Joint name (unique names are recommended; not enforced).
    pub name: String,
    /// Home axis `L_{i,0}` (base frame, any non-zero length: normalised by [`Chain::new`]).
    /// Positive θ turns right-handedly about it.
    pub axis: Vector3<f64>,
    /// A point on the axis at the home pose (base frame, metres).
    pub point: Vector3<f64>,
    /// Position/velocity limits.
    pub limits: JointLimits,
}

/// The camera (tip) frame at the home pose θ = 0, in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraHome {
    /// Home optical axis `A_0` (camera +z; normalised inside).
    pub optical_axis: Vector3<f64>,
    /// Home image-x axis (camera +x, "image right"); only its part orthogonal to
    /// `optical_axis` is used. Camera +y ("image down") is `z × x`.
    pub image_x: Vector3<f64>,
    /// Home camera centre (base frame, metres).
    pub center: Vector3<f64>,
}

/// A serial chain of `n` revolute joints ending in a camera.
///
/// Forward kinematics follow the paper's eqs. (2)–(3) literally:
/// `R_i = exp(−½ I L_i θ_i)`, `L_1 = L_{1,0}`, `L_i = R_{i−1}…R_1 L_{i,0} ~R_1…~R_{i−1}`,
/// `A = R_n…R_1 A_0 ~R_1…~R_n`, and the rotor of the camera frame is
/// `base_from_camera = R_n…R_1 · home`. Each joint turns about the line through its
/// (current) point, so the camera centre moves correctly when the axes do not meet.
///
/// Joint order is base → tip. Angles in rad, lengths in metres, all outputs in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    names: Vec<String>,
    limits: Vec<JointLimits>,
    axes0: Vec<Vector3<f64>>,
    points0: Vec<Vector3<f64>>,
    a0: Vector3<f64>,
    home: Rotor,
    center0: Vector3<f64>,
    /// The unmodified PTU preset: evaluated with the paper's closed forms.
    ptu: bool,
}

/// The result of [`Chain::forward`]: everything in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Forward {
    /// Optical axis `A(θ)`, unit (up to rounding, ≈1e-15).
    pub a: Vector3<f64>,
    /// `J_A = ∂A/∂θ`, 3×n; column `i` is `L_i × A`.
    pub jacobian: Matrix3xX<f64>,
    /// Camera centre `O_c(θ)` (origin of the tip frame), metres.
    pub camera_center: Vector3<f64>,
    /// `∂O_c/∂θ`, 3×n, metres/rad; column `i` is `L_i × (O_c − q_i)`.
    pub center_jacobian: Matrix3xX<f64>,
    /// Rotates camera-frame vectors (x = image right, y = image down, z = optical axis)
    /// into the base frame; `base_from_camera.rotate(e3) == a`.
    pub base_from_camera: Rotor,
    /// Current joint axes `L_i` (unit).
    pub axes: Vec<Vector3<f64>>,
    /// Current points `q_i` on the joint axes (metres).
    pub points: Vec<Vector3<f64>>,
}

impl Forward {
    /// A zeroed result sized for `dof` joints (to pass to [`Chain::forward_into`]).
    pub fn zeros(dof: usize) -> Forward {
        Forward {
            a: Vector3::z(),
            jacobian: Matrix3xX::zeros(dof),
            camera_center: Vector3::zeros(),
            center_jacobian: Matrix3xX::zeros(dof),
            base_from_camera: Rotor::identity(),
            axes: vec![Vector3::zeros(); dof],
            points: vec![Vector3::zeros(); dof],
        }
    }

    fn resize(&mut self, dof: usize) {
        if self.jacobian.ncols() != dof {
            self.jacobian = Matrix3xX::zeros(dof);
        }
        if self.center_jacobian.ncols() != dof {
            self.center_jacobian = Matrix3xX::zeros(dof);
        }
        self.axes.resize(dof, Vector3::zeros());
        self.points.resize(dof, Vector3::zeros());
    }
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The rotor whose frame has columns `x`, `z × x`, `z` (both unit, orthogonal).
pub(crate) fn frame_rotor(x: &Vector3<f64>, z: &Vector3<f64>) -> Rotor {
    let y = z.cross(x);
    let m = nalgebra::Matrix3::from_columns(&[*x, y, *z]);
    Rotor::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
}

impl Chain {
    /// Builds a chain from its joints (base → tip) and home camera frame.
    ///
    /// Errors: a zero/non-finite joint axis ([`KinematicsError::BadAxis`]), a non-finite point
    /// ([`KinematicsError::NonFinitePosition`]), invalid limits, a zero/non-finite optical axis,
    /// or an image-x axis parallel to it.
    pub fn new(joints: Vec<RevoluteJoint>, camera: CameraHome) -> Result<Chain, KinematicsError> {
        let a0 = unit(&camera.optical_axis).ok_or(KinematicsError::BadOpticalAxis {
            axis: arr(&camera.optical_axis),
        })?;
        let x = camera.image_x - a0 * camera.image_x.dot(&a0);
        let bad_x = KinematicsError::BadImageAxis {
            axis: arr(&camera.image_x),
        };
        if !finite3(&camera.image_x) || x.norm() < 1e-9 * camera.image_x.norm().max(1e-300) {
            return Err(bad_x);
        }
        let x = unit(&x).ok_or(bad_x)?;
        if !finite3(&camera.center) {
            return Err(KinematicsError::NonFinitePosition {
                joint: "<camera>".into(),
                what: "camera centre",
                value: arr(&camera.center),
            });
        }
        let home = frame_rotor(&x, &a0);
        Self::from_parts(joints, home, camera.center)
    }

    /// Builds from joints and the home camera rotor (base_from_camera at θ = 0).
    pub(crate) fn from_parts(
        joints: Vec<RevoluteJoint>,
        home: Rotor,
        center0: Vector3<f64>,
    ) -> Result<Chain, KinematicsError> {
        let home = home.normalize();
        let n = joints.len();
        let mut chain = Chain {
            names: Vec::with_capacity(n),
            limits: Vec::with_capacity(n),
            axes0: Vec::with_capacity(n),
            points0: Vec::with_capacity(n),
            a0: home.rotate(&Vector3::z()),
            home,
            center0,
            ptu: false,
        };
        for j in joints {
            let axis = unit(&j.axis).ok_or_else(|| KinematicsError::BadAxis {
                joint: j.name.clone(),
                axis: arr(&j.axis),
            })?;
            if !finite3(&j.point) {
                return Err(KinematicsError::NonFinitePosition {
                    joint: j.name,
                    what: "point on axis",
                    value: arr(&j.point),
                });
            }
            j.limits.validate(&j.name)?;
            chain.names.push(j.name);
            chain.limits.push(j.limits);
            chain.axes0.push(axis);
            chain.points0.push(j.point);
        }
        Ok(chain)
    }

    /// The paper's pan-tilt unit (Section 4): `L_{1,0} = e3` (pan), `L_{2,0} = e1` (tilt),
    /// `A_0 = e3`, both axes through the base origin, camera centre at the origin, and at
    /// θ = 0 the camera frame equals the base frame (image x = e1, image y = e2).
    /// `A(θ) = [s1 s2, −c1 s2, c2]`. Joint names `["pan", "tilt"]`, limits
    /// [`crate::ptu::PAN_LIMITS`] and [`crate::ptu::TILT_LIMITS`].
    ///
    /// The preset evaluates `A` and `J_A` with the paper's closed forms (so they are the
    /// correctly rounded products of `sin`/`cos`, identical to [`crate::ptu::evaluate`]);
    /// a chain built with [`Chain::new`] from the same axes agrees to ~1e-16.
    ///
    /// ```
    /// use sightline_kinematics::Chain;
    /// let f = Chain::ptu().forward(&[0.4, 1.1]).unwrap();
    /// let (s1, c1, s2, c2) = (0.4f64.sin(), 0.4f64.cos(), 1.1f64.sin(), 1.1f64.cos());
    /// assert!((f.a - nalgebra::Vector3::new(s1 * s2, -c1 * s2, c2)).norm() < 1e-15);
    /// ```
    pub fn ptu() -> Chain {
        let joints = vec![
            RevoluteJoint {
                name: "pan".into(),
                axis: Vector3::z(),
                point: Vector3::zeros(),
                limits: crate::ptu::PAN_LIMITS,
            },
            RevoluteJoint {
                name: "tilt".into(),
                axis: Vector3::x(),
                point: Vector3::zeros(),
                limits: crate::ptu::TILT_LIMITS,
            },
        ];
        let mut chain = Chain::from_parts(joints, Rotor::identity(), Vector3::zeros())
            .expect("the PTU preset is valid");
        chain.ptu = true;
        chain
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.names.len()
    }

    /// Joint names, base → tip.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Joint limits, base → tip.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Home axes `L_{i,0}` (unit, base frame).
    pub fn home_axes(&self) -> &[Vector3<f64>] {
        &self.axes0
    }

    /// Home points on the axes (base frame, metres).
    pub fn home_points(&self) -> &[Vector3<f64>] {
        &self.points0
    }

    /// Home optical axis `A_0` (unit, base frame).
    pub fn home_optical_axis(&self) -> Vector3<f64> {
        self.a0
    }

    /// Home camera rotor (`base_from_camera` at θ = 0).
    pub fn home_camera(&self) -> Rotor {
        self.home
    }

    /// Home camera centre (base frame, metres).
    pub fn home_camera_center(&self) -> Vector3<f64> {
        self.center0
    }

    /// Replaces the joint limits (one per joint, base → tip), after validating them.
    pub fn with_limits(mut self, limits: Vec<JointLimits>) -> Result<Chain, KinematicsError> {
        if limits.len() != self.dof() {
            return Err(KinematicsError::LimitsLength {
                expected: self.dof(),
                got: limits.len(),
            });
        }
        for (l, name) in limits.iter().zip(&self.names) {
            l.validate(name)?;
        }
        self.limits = limits;
        Ok(self)
    }

    /// Checks θ's length and finiteness (the errors [`Chain::forward`] returns).
    pub fn check_theta(&self, theta: &[f64]) -> Result<(), KinematicsError> {
        if theta.len() != self.dof() {
            return Err(KinematicsError::ThetaLength {
                expected: self.dof(),
                got: theta.len(),
            });
        }
        if let Some((index, &value)) = theta.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(KinematicsError::NonFiniteTheta {
                index,
                joint: self.names[index].clone(),
                value,
            });
        }
        Ok(())
    }

    /// Checks θ against the position limits (forward kinematics itself does not).
    pub fn check_limits(&self, theta: &[f64]) -> Result<(), KinematicsError> {
        self.check_theta(theta)?;
        for ((&value, l), name) in theta.iter().zip(&self.limits).zip(&self.names) {
            if !l.contains(value) {
                return Err(KinematicsError::OutOfLimits {
                    joint: name.clone(),
                    value,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        Ok(())
    }

    /// Forward kinematics at θ (rad, base → tip). Allocates the result; see
    /// [`Chain::forward_into`] for the allocation-free form. Limits are not enforced.
    ///
    /// Errors: wrong length or non-finite θ.
    pub fn forward(&self, theta: &[f64]) -> Result<Forward, KinematicsError> {
        let mut out = Forward::zeros(self.dof());
        self.forward_into(theta, &mut out)?;
        Ok(out)
    }

    fn ptu_forward_into(&self, t1: f64, t2: f64, out: &mut Forward) {
        let (s1, c1) = t1.sin_cos();
        let j = crate::ptu::jacobian(t1, t2);
        out.a = crate::ptu::orientation(t1, t2);
        out.jacobian.copy_from(&j);
        out.camera_center = Vector3::zeros();
        out.center_jacobian.fill(0.0);
        out.axes[0] = Vector3::z();
        out.axes[1] = Vector3::new(c1, s1, 0.0);
        out.points[0] = Vector3::zeros();
        out.points[1] = Vector3::zeros();
        // R2 R1 with L2 = R1 e1 ~R1 equals R1(e3) R2(e1) (both home axes).
        out.base_from_camera = Rotor::from_unit_axis_angle(&Vector3::z(), t1)
            * Rotor::from_unit_axis_angle(&Vector3::x(), t2);
    }

    /// Forward kinematics into `out`; does not allocate when `out` is already sized for
    /// this chain (e.g. by [`Forward::zeros`]`(chain.dof())` or a previous call).
    /// On error `out` is left unchanged.
    pub fn forward_into(&self, theta: &[f64], out: &mut Forward) -> Result<(), KinematicsError> {
        self.check_theta(theta)?;
        let n = self.dof();
        out.resize(n);
        if self.ptu {
            self.ptu_forward_into(theta[0], theta[1], out);
            return Ok(());
        }
        // Accumulated rigid motion x ↦ P x ~P + t of joints 1..i−1.
        let mut p = Rotor::identity();
        let mut t = Vector3::zeros();
        let joints = self.axes0.iter().zip(&self.points0).zip(theta);
        let outs = out.axes.iter_mut().zip(out.points.iter_mut());
        for (((l0, p0), &th), (l_out, q_out)) in joints.zip(outs) {
            // P is unit to ~1 ulp (renormalised every step), so the unit sandwich is exact
            // to rounding.
            let l = p.rotate_unit(l0);
            let u = p.rotate_unit(p0);
            let q = u + t;
            let r = Rotor::from_unit_axis_angle(&l, th);
            // Turn the accumulated motion about the line (q, l): t ↦ R (t − q) + q = q − R u.
            t = q - r.rotate_unit(&u);
            p = renormalize(r * p);
            *l_out = l;
            *q_out = q;
        }
        let a = p.rotate_unit(&self.a0);
        let oc = p.rotate_unit(&self.center0) + t;
        let cols = out
            .jacobian
            .as_mut_slice()
            .chunks_exact_mut(3)
            .zip(out.center_jacobian.as_mut_slice().chunks_exact_mut(3));
        for ((ja, jc), (l, q)) in cols.zip(out.axes.iter().zip(&out.points)) {
            ja.copy_from_slice(l.cross(&a).as_slice());
            jc.copy_from_slice(l.cross(&(oc - q)).as_slice());
        }
        out.a = a;
        out.camera_center = oc;
        out.base_from_camera = p * self.home;
        Ok(())
    }
}

/// One Newton step towards |p| = 1 (no square root). Without it the rounding error of the
/// accumulated rotor roughly triples per joint, because each axis `L_i = P L_{i,0} ~P` inherits
/// `|P|²` and feeds it into the next rotor.
#[inline]
fn renormalize(p: Rotor) -> Rotor {
    let k = 1.5 - 0.5 * p.norm_squared();
    Rotor::new(p.scalar * k, p.bivector.scale(k))
}

/// `v / |v|` for a finite nonzero `v`, also when `|v|` itself would overflow (e.g. 1e308
/// components): `v` is first scaled by its largest absolute component.
pub(crate) fn unit(v: &Vector3<f64>) -> Option<Vector3<f64>> {
    if !finite3(v) {
        return None;
    }
    let m = v.amax();
    if m == 0.0 {
        return None;
    }
    let w = v / m;
    Some(w / w.norm())
}
