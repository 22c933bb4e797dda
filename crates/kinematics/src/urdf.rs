//! Chains from URDF robot descriptions (via `urdf-rs`).
//!
//! The path from the base link down to the tip link is followed joint by joint:
//! - `fixed` joints fold into the chain (their origin transform is composed in);
//! - `revolute` and `continuous` joints become rotor joints: the joint frame is the parent
//!   frame moved by the origin (`xyz`, then `rpy` = fixed-axis roll about x, pitch about y,
//!   yaw about z, i.e. `R = Rz(yaw) Ry(pitch) Rx(roll)`), and the joint turns by `+θ`
//!   about `axis` expressed in that frame; its home axis and point are recorded in the base frame;
//! - any other type on the path (`prismatic`, `floating`, `planar`, `spherical`) is an error
//!   that names the joint. Mimic tags are ignored (such a joint is an independent DOF).
//!
//! The camera frame is the tip link frame, turned by the shortest-arc rotation that takes
//! its +z onto the user's optical axis (given in the tip frame; +z, the ROS optical-frame
//! convention x right / y down / z forward, is the identity). The camera centre is the origin
//! of the tip frame. Limits: revolute joints take `lower`/`upper`/`velocity` from `<limit>`;
//! continuous joints have no position limit; a missing or non-positive velocity means none.

use crate::chain::{Chain, RevoluteJoint};
use crate::{JointLimits, KinematicsError};
use nalgebra::Vector3;
use sightline_ga::Rotor;
use std::path::Path;

impl Chain {
    /// Loads the chain from `base` to `tip` in a URDF file; `optical_axis` is the camera's
    /// optical axis in the tip frame (`Vector3::z()` for a ROS optical frame).
    ///
    /// Errors: the file cannot be read ([`KinematicsError::Io`]) or parsed, plus those of
    /// [`Chain::from_urdf_str`].
    pub fn from_urdf_file(
        path: &Path,
        base: &str,
        tip: &str,
        optical_axis: Vector3<f64>,
    ) -> Result<Chain, KinematicsError> {
        let xml = std::fs::read_to_string(path).map_err(|e| KinematicsError::Io {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        from_urdf(&xml, &path.display().to_string(), base, tip, optical_axis)
    }

    /// Loads the chain from `base` to `tip` in a URDF document (see the module docs).
    ///
    /// Errors: [`KinematicsError::UrdfParse`], [`KinematicsError::UnknownLink`] (either link),
    /// [`KinematicsError::NotBelow`], [`KinematicsError::UnsupportedJoint`],
    /// [`KinematicsError::BadAxis`], [`KinematicsError::NonFinitePosition`],
    /// [`KinematicsError::BadLimits`], [`KinematicsError::BadOpticalAxis`].
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_kinematics::Chain;
    /// let xml = r#"<robot name="r">
    ///   <link name="base"/><link name="head"/><link name="cam"/>
    ///   <joint name="pan" type="continuous"><parent link="base"/><child link="head"/>
    ///     <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/></joint>
    ///   <joint name="mount" type="fixed"><parent link="head"/><child link="cam"/>
    ///     <origin xyz="0.1 0 0"/></joint>
    /// </robot>"#;
    /// let chain = Chain::from_urdf_str(xml, "base", "cam", Vector3::z()).unwrap();
    /// assert_eq!(chain.joint_names(), ["pan"]);
    /// let f = chain.forward(&[std::f64::consts::FRAC_PI_2]).unwrap();
    /// assert!((f.camera_center - Vector3::new(0.0, 0.1, 0.5)).norm() < 1e-15);
    /// ```
    pub fn from_urdf_str(
        xml: &str,
        base: &str,
        tip: &str,
        optical_axis: Vector3<f64>,
    ) -> Result<Chain, KinematicsError> {
        from_urdf(xml, "<string>", base, tip, optical_axis)
    }
}

fn joint_kind(t: &urdf_rs::JointType) -> &'static str {
    use urdf_rs::JointType::*;
    match t {
        Revolute => "revolute",
        Continuous => "continuous",
        Prismatic => "prismatic",
        Fixed => "fixed",
        Floating => "floating",
        Planar => "planar",
        Spherical => "spherical",
    }
}

fn vec3(v: &urdf_rs::Vec3) -> Vector3<f64> {
    Vector3::new(v.0[0], v.0[1], v.0[2])
}

/// `Rz(yaw) Ry(pitch) Rx(roll)` as a rotor.
fn rpy_rotor(rpy: &Vector3<f64>) -> Rotor {
    Rotor::from_unit_axis_angle(&Vector3::z(), rpy.z)
        * Rotor::from_unit_axis_angle(&Vector3::y(), rpy.y)
        * Rotor::from_unit_axis_angle(&Vector3::x(), rpy.x)
}

fn from_urdf(
    xml: &str,
    source_name: &str,
    base: &str,
    tip: &str,
    optical_axis: Vector3<f64>,
) -> Result<Chain, KinematicsError> {
    let robot = urdf_rs::read_from_string(xml).map_err(|e| KinematicsError::UrdfParse {
        source_name: source_name.to_owned(),
        message: e.to_string().replace('\n', " "),
    })?;
    let has_link = |name: &str| {
        robot.links.iter().any(|l| l.name == name)
            || robot
                .joints
                .iter()
                .any(|j| j.parent.link == name || j.child.link == name)
    };
    for link in [base, tip] {
        if !has_link(link) {
            return Err(KinematicsError::UnknownLink {
                link: link.to_owned(),
                robot: robot.name.clone(),
            });
        }
    }
    let Some(optical) = crate::chain::unit(&optical_axis) else {
        return Err(KinematicsError::BadOpticalAxis {
            axis: [optical_axis.x, optical_axis.y, optical_axis.z],
        });
    };
    // Walk up from the tip to the base.
    let mut path = Vec::new();
    let mut cur = tip;
    while cur != base {
        let Some(j) = robot.joints.iter().find(|j| j.child.link == cur) else {
            return Err(KinematicsError::NotBelow {
                base: base.to_owned(),
                tip: tip.to_owned(),
            });
        };
        if path.len() > robot.joints.len() {
            // A cycle in a malformed file.
            return Err(KinematicsError::NotBelow {
                base: base.to_owned(),
                tip: tip.to_owned(),
            });
        }
        path.push(j);
        cur = &j.parent.link;
    }
    path.reverse();

    // Accumulated home transform base_from_link: x ↦ rot x ~rot + pos.
    let mut rot = Rotor::identity();
    let mut pos = Vector3::zeros();
    let mut joints = Vec::new();
    for j in path {
        let xyz = vec3(&j.origin.xyz);
        let rpy = vec3(&j.origin.rpy);
        for (what, v) in [("origin xyz", &xyz), ("origin rpy", &rpy)] {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(KinematicsError::NonFinitePosition {
                    joint: j.name.clone(),
                    what,
                    value: [v.x, v.y, v.z],
                });
            }
        }
        pos += rot.rotate(&xyz);
        rot = (rot * rpy_rotor(&rpy)).normalize();
        use urdf_rs::JointType::*;
        match j.joint_type {
            Fixed => {}
            Revolute | Continuous => {
                let axis = vec3(&j.axis.xyz);
                let Some(unit_axis) = crate::chain::unit(&axis) else {
                    return Err(KinematicsError::BadAxis {
                        joint: j.name.clone(),
                        axis: [axis.x, axis.y, axis.z],
                    });
                };
                let velocity = if j.limit.velocity > 0.0 {
                    j.limit.velocity
                } else {
                    f64::INFINITY
                };
                let limits = if j.joint_type == Continuous {
                    JointLimits {
                        lower: f64::NEG_INFINITY,
                        upper: f64::INFINITY,
                        max_velocity: velocity,
                    }
                } else {
                    JointLimits {
                        lower: j.limit.lower,
                        upper: j.limit.upper,
                        max_velocity: velocity,
                    }
                };
                joints.push(RevoluteJoint {
                    name: j.name.clone(),
                    axis: rot.rotate(&unit_axis),
                    point: pos,
                    limits,
                });
            }
            ref other => {
                return Err(KinematicsError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: joint_kind(other),
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                });
            }
        }
    }
    // Origins that are each finite can still add up to infinity.
    if !pos.iter().all(|c| c.is_finite()) {
        return Err(KinematicsError::NonFinitePosition {
            joint: "<camera>".into(),
            what: "camera centre",
            value: [pos.x, pos.y, pos.z],
        });
    }
    let tip_from_camera = Rotor::rotation_between(&Vector3::z(), &optical).ok_or(
        KinematicsError::BadOpticalAxis {
            axis: [optical_axis.x, optical_axis.y, optical_axis.z],
        },
    )?;
    Chain::from_parts(joints, rot * tip_from_camera, pos)
}
