//! The chain from a base link to a tip link of a [`Robot`] (see the module docs of
//! [`crate::urdf`]).

use super::{Joint, JointType, Robot, UrdfChain, UrdfWarning};
use crate::chain::{Chain, RevoluteJoint};
use crate::{JointLimits, KinematicsError};
use nalgebra::Vector3;
use sightline_ga::Rotor;

/// `Rz(yaw) Ry(pitch) Rx(roll)` as a rotor.
fn rpy_rotor(rpy: &Vector3<f64>) -> Rotor {
    Rotor::from_unit_axis_angle(&Vector3::z(), rpy.z)
        * Rotor::from_unit_axis_angle(&Vector3::y(), rpy.y)
        * Rotor::from_unit_axis_angle(&Vector3::x(), rpy.x)
}

fn text3(v: &[f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// The joints from `base` down to `tip`, base first.
fn path<'r>(robot: &'r Robot, base: &str, tip: &str) -> Result<Vec<&'r Joint>, KinematicsError> {
    let not_below = || KinematicsError::NotBelow {
        file: robot.source.clone(),
        base: base.to_owned(),
        tip: tip.to_owned(),
    };
    let mut path = Vec::new();
    let mut cur = tip;
    while cur != base {
        let mut parents = robot.joints.iter().filter(|j| j.child == cur);
        let Some(j) = parents.next() else {
            return Err(not_below());
        };
        if let Some(other) = parents.next() {
            return Err(KinematicsError::UrdfStructure {
                file: robot.source.clone(),
                message: format!(
                    "link `{cur}` is the child of two joints, `{}` (line {}) and `{}` (line {}): the chain to it is ambiguous",
                    j.name, j.line, other.name, other.line
                ),
            });
        }
        if path.len() >= robot.joints.len() {
            // A cycle of joints above the tip that never reaches the base.
            return Err(not_below());
        }
        path.push(j);
        cur = &j.parent;
    }
    path.reverse();
    Ok(path)
}

pub(super) fn build(
    robot: &Robot,
    base: &str,
    tip: &str,
    optical_axis: Vector3<f64>,
) -> Result<UrdfChain, KinematicsError> {
    let file = &robot.source;
    for link in [base, tip] {
        if robot.link(link).is_none() {
            return Err(KinematicsError::UnknownLink {
                file: file.clone(),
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
    let value_error =
        |j: &Joint, field: &str, value: String, expected| KinematicsError::UrdfValue {
            file: file.clone(),
            element: format!("joint `{}`", j.name),
            field: field.to_owned(),
            value,
            expected,
        };

    // Accumulated home transform base_from_link: x ↦ rot x ~rot + pos.
    let mut rot = Rotor::identity();
    let mut pos = Vector3::zeros();
    let mut joints = Vec::new();
    let mut no_velocity = Vec::new();
    let mut warnings = Vec::new();
    for j in path(robot, base, tip)? {
        // Every number is finite (Robot::parse); their sum may still overflow (checked below).
        pos += rot.rotate(&Vector3::from(j.origin_xyz));
        rot = (rot * rpy_rotor(&Vector3::from(j.origin_rpy))).normalize();
        match j.kind {
            JointType::Fixed => continue,
            JointType::Revolute | JointType::Continuous => {}
            other => {
                return Err(KinematicsError::UnsupportedJoint {
                    file: file.clone(),
                    joint: j.name.clone(),
                    kind: other.as_str(),
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                });
            }
        }
        let Some(unit_axis) = crate::chain::unit(&Vector3::from(j.axis)) else {
            return Err(value_error(
                j,
                "<axis xyz>",
                text3(&j.axis),
                "a non-zero direction",
            ));
        };
        let velocity = match j.limit {
            Some(l) if l.velocity > 0.0 => l.velocity,
            other => {
                no_velocity.push((j.name.clone(), other.map(|l| l.velocity)));
                f64::INFINITY
            }
        };
        let limits = match (j.kind, j.limit) {
            (JointType::Revolute, Some(l)) => {
                if l.lower > l.upper {
                    return Err(value_error(
                        j,
                        "<limit lower upper>",
                        format!("{} {}", l.lower, l.upper),
                        "lower <= upper",
                    ));
                }
                if l.lower == l.upper {
                    warnings.push(UrdfWarning::NoPositionRange {
                        file: file.clone(),
                        joint: j.name.clone(),
                        position: l.lower,
                    });
                }
                JointLimits {
                    lower: l.lower,
                    upper: l.upper,
                    max_velocity: velocity,
                }
            }
            _ => JointLimits {
                max_velocity: velocity,
                ..JointLimits::unlimited()
            },
        };
        if let Some(m) = &j.mimic {
            warnings.push(UrdfWarning::Mimic {
                file: file.clone(),
                joint: j.name.clone(),
                mimicked: m.joint.clone(),
                multiplier: m.multiplier,
                offset: m.offset,
            });
        }
        joints.push(RevoluteJoint {
            name: j.name.clone(),
            axis: rot.rotate(&unit_axis),
            point: pos,
            limits,
        });
    }
    if !pos.iter().all(|c| c.is_finite()) {
        return Err(KinematicsError::UrdfStructure {
            file: file.clone(),
            message: format!(
                "the origins from `{base}` to `{tip}` add up to a camera centre [{}, {}, {}] that is not finite",
                pos.x, pos.y, pos.z
            ),
        });
    }
    if !no_velocity.is_empty() {
        warnings.insert(
            0,
            UrdfWarning::NoVelocityLimit {
                file: file.clone(),
                joints: no_velocity,
            },
        );
    }
    let tip_from_camera = Rotor::rotation_between(&Vector3::z(), &optical).ok_or(
        KinematicsError::BadOpticalAxis {
            axis: [optical_axis.x, optical_axis.y, optical_axis.z],
        },
    )?;
    let chain = Chain::from_parts(joints, rot * tip_from_camera, pos)?;
    Ok(UrdfChain { chain, warnings })
}
