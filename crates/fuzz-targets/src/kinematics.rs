//! Target of `sightline-kinematics`: URDF robot descriptions.

use nalgebra::Vector3;
use sightline_kinematics::urdf::Robot;

use crate::check_error;

const FILE: &str = "fuzz.urdf";

/// The most links a chain is built to from the root (bounds the work per input).
const MAX_CHAINS: usize = 8;

/// URDF ([`Robot::parse_bytes`], then [`Robot::chain`] from the root to links of the tree and
/// [`sightline_kinematics::Chain::forward`] at mid-range).
///
/// Properties: errors are one line naming the file; an accepted robot keeps the invariants
/// [`Robot`] documents (unique link and joint names, declared parents and children, one root
/// that is no joint's child, finite numbers); a chain that loads gives a finite forward
/// kinematics with a unit optical axis.
pub fn urdf(data: &[u8]) {
    let robot = match Robot::parse_bytes(data, FILE) {
        Ok(r) => r,
        Err(e) => return check_error(&e, FILE),
    };
    let mut names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    names.sort_unstable();
    assert!(
        names.windows(2).all(|w| w[0] != w[1]),
        "duplicate link names"
    );
    let mut joints: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
    joints.sort_unstable();
    assert!(
        joints.windows(2).all(|w| w[0] != w[1]),
        "duplicate joint names"
    );
    assert!(robot.link(&robot.root).is_some(), "root is a declared link");
    for j in &robot.joints {
        assert!(robot.link(&j.parent).is_some() && robot.link(&j.child).is_some());
        assert_ne!(j.child, robot.root, "the root is no joint's child");
        let numbers = j.origin_xyz.iter().chain(&j.origin_rpy).chain(&j.axis);
        let limit = j
            .limit
            .iter()
            .flat_map(|l| [l.lower, l.upper, l.effort, l.velocity]);
        let mimic = j.mimic.iter().flat_map(|m| [m.multiplier, m.offset]);
        for v in numbers.copied().chain(limit).chain(mimic) {
            assert!(v.is_finite(), "joint `{}` carries {v}", j.name);
        }
    }
    for tip in robot.links.iter().take(MAX_CHAINS) {
        let loaded = match robot.chain(&robot.root, &tip.name, Vector3::z()) {
            Ok(c) => c,
            Err(e) => {
                check_error(&e, FILE);
                continue;
            }
        };
        let chain = &loaded.chain;
        let theta: Vec<f64> = chain
            .limits()
            .iter()
            .map(|l| {
                let mid = 0.5 * l.lower + 0.5 * l.upper;
                if mid.is_finite() { mid } else { 0.0 }
            })
            .collect();
        let f = match chain.forward(&theta) {
            Ok(f) => f,
            Err(e) => panic!("forward kinematics of a loaded chain at {theta:?}: {e}"),
        };
        assert!(
            f.a.iter()
                .chain(f.camera_center.iter())
                .all(|x| x.is_finite()),
            "non-finite forward kinematics {f:?}"
        );
        assert!((f.a.norm() - 1.0).abs() < 1e-9, "optical axis {:?}", f.a);
    }
}
