//! # sightline-kinematics: serial chains of rotor joints that carry a camera
//!
//! - [`Chain`]: n revolute joints (home axes `L_{i,0}`, a point on each axis, limits) and a
//!   home camera frame. [`Chain::forward`] evaluates the paper's eqs. (2)–(3) literally and
//!   returns the optical axis `A(θ)`, the analytic Jacobian `J_A = ∂A/∂θ` (column `i` is
//!   `L_i × A`), the camera centre `O_c(θ)` and its Jacobian, and the camera frame rotor.
//! - [`Chain::ptu`]: the paper's pan-tilt unit; [`ptu::evaluate`] is its fixed-size fast path.
//! - [`urdf::Robot`]: our own URDF reader with urdfdom's rules (reads links, joints, origins,
//!   axes, limits and mimic tags; ignores the rest), and [`urdf::Robot::chain`] /
//!   [`Chain::from_urdf_file`]: real heads from it (fixed joints folded, revolute and continuous
//!   joints become rotor joints), with [`UrdfWarning`]s for joints without a usable limit.
//! - [`pseudo_inverse`], [`min_singular_value`]: closed-form, SVD and damped least-squares
//!   pseudo-inverses; nothing returns NaN at a singularity (see [`pinv`] for the threshold).
//!
//! ## Conventions
//! Base frame `{e1, e2, e3}`, right-handed; angles in rad (positive = right-handed about the
//! joint's current axis), lengths in metres, velocities in rad/s. Joint order base → tip.
//! Camera frame: x = image right, y = image down, z = optical axis (forward);
//! `Forward::base_from_camera` rotates camera-frame vectors into the base frame.
//!
//! ```
//! use sightline_kinematics::{pseudo_inverse, Chain, PinvMethod};
//! let ptu = Chain::ptu();
//! let theta0 = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3];
//! let f = ptu.forward(&theta0).unwrap();
//! // A(θ) is unit and J_A's columns are orthogonal to it.
//! assert!((f.a.norm() - 1.0).abs() < 1e-15);
//! assert!((f.jacobian.transpose() * f.a).norm() < 1e-15);
//! let jp = pseudo_inverse(&f.jacobian, PinvMethod::Auto); // 2×3
//! assert!((jp * f.a).norm() < 1e-15); // J⁺ A = 0
//! ```

mod chain;
mod error;
mod limits;
pub mod pinv;
pub mod ptu;
mod scale;
mod svd3;
pub mod urdf;

pub use chain::{CameraHome, Chain, Forward, RevoluteJoint};
pub use error::KinematicsError;
pub use limits::JointLimits;
pub use pinv::{PinvMethod, min_singular_value, pseudo_inverse, singular_values};
pub use urdf::{UrdfChain, UrdfWarning};
