//! Robot descriptions (URDF): our own reader with urdfdom's rules, and chains from them.
//!
//! ## What is read
//! Only what kinematics needs: `<robot name version>`, each `<link name>`, and each
//! `<joint name type>` with its first `<origin xyz rpy>`, `<parent link>`, `<child link>`,
//! `<axis xyz>`, `<limit lower upper effort velocity>` and `<mimic joint multiplier offset>`.
//! Everything else (visuals, collisions, inertials, materials and textures, transmissions,
//! `<gazebo>`, `<safety_controller>`, `<calibration>`, `<dynamics>`, any other element) is
//! ignored, so a file with, say, `<texture/>` without `filename` inside a material loads.
//!
//! ## urdfdom's rules (ROS's reference parser, `urdf_parser/src/{model,joint,pose}.cpp`)
//! | item | rule |
//! |---|---|
//! | `<robot>` | the root element; `name` required; `version`, if given, is `1.0` |
//! | links | at least one; names unique (a `<link>` without `name` is the link `""`, as in urdfdom) |
//! | joints | `name` and `type` required, names unique; `type` is one of `revolute continuous prismatic fixed floating planar` |
//! | `<origin>` | missing: identity; `xyz`, `rpy` each default to `0 0 0`; exactly three numbers |
//! | `rpy` | fixed axes, roll about x, then pitch about y, then yaw about z: `R = Rz(yaw) Ry(pitch) Rx(roll)` |
//! | `<axis>` | read for all types but `fixed` and `floating`; missing: `(1, 0, 0)`; present without `xyz`: `(0, 0, 0)` |
//! | `<limit>` | required for `revolute` and `prismatic`; `effort` and `velocity` required; `lower`, `upper` default to 0 |
//! | `<mimic>` | `joint` required; `multiplier` 1 and `offset` 0 by default |
//! | tree | every joint names a declared parent and child link; exactly one root link |
//! | numbers | as C's `istream >> double`: no `nan`, `inf`, hexadecimal or overflow (`1e400`) |
//!
//! Where we are more lenient than urdfdom (we accept, it refuses): the ignored elements are not
//! checked; tabs and line breaks between the numbers of a vector are accepted (XML normalises
//! them to spaces); trailing spaces around a number are accepted. Where we are stricter (we
//! refuse, it accepts): documents that are not well-formed XML, which tinyxml2 tolerates
//! (several top-level elements, an undefined entity such as `&foo;`, a raw `<` inside an
//! attribute), and documents nested deeper than [`MAX_XML_DEPTH`]; every description package we
//! tried is well-formed and nests less than 10 deep. Namespace prefixes that are
//! used but never declared (e.g. `xacro:` left over by a tool) are accepted like tinyxml2 does;
//! elements with a prefix (`<xacro:link>`) are not URDF elements, as in urdfdom.
//!
//! Bad input never panics: a document nested deeper than [`MAX_XML_DEPTH`] elements, a value
//! that is not a number, a missing required attribute, duplicate names and an invalid tree are
//! typed errors naming the file, the element, the field and the value.
//!
//! ## From a robot to a chain
//! [`Robot::chain`] follows the joints from the tip link up to the base link:
//! - `fixed` joints fold into the chain (their origin transform is composed in);
//! - `revolute` and `continuous` joints become rotor joints: the joint frame is the parent frame
//!   moved by the origin (`xyz`, then `rpy`), and the joint turns by `+θ` about `axis` expressed
//!   in that frame; its home axis and point are recorded in the base frame;
//! - any other type on the path (`prismatic`, `floating`, `planar`) is an error naming the joint.
//!
//! The camera frame is the tip link frame turned by the shortest-arc rotation that takes its +z
//! onto the user's optical axis (given in the tip frame; +z, the ROS optical-frame convention
//! x right / y down / z forward, is the identity). The camera centre is the tip frame's origin.
//! Limits: revolute joints take `lower`/`upper`/`velocity` from `<limit>`; continuous joints have
//! no position limit. A velocity `≤ 0` (real files write `velocity="0"` for "not given") or a
//! continuous joint without `<limit>` means no velocity limit: the chain still loads and
//! [`UrdfChain::warnings`] names those joints, once. Mimic tags on the path are reported the
//! same way (such a joint is an independent degree of freedom of the chain).

mod chain;
mod read;

use crate::{Chain, KinematicsError};
use nalgebra::Vector3;
use std::path::Path;

/// The deepest element nesting a URDF may have: 256, libxml2's default limit
/// (`xmlParserMaxDepth`; XmlLite's default is the same). Real descriptions nest about 6 deep
/// (`robot/link/visual/geometry/mesh`); deeper documents are refused before any recursion.
pub const MAX_XML_DEPTH: usize = 256;

/// A `<link>`: only its name matters to kinematics.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The `name` attribute (`""` when missing, as in urdfdom).
    pub name: String,
    /// 1-based line of the element in the file.
    pub line: u32,
}

/// The `type` of a joint (urdfdom's six).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    /// Turns about `axis` within `[lower, upper]`.
    Revolute,
    /// Turns about `axis` without position limits.
    Continuous,
    /// Slides along `axis`.
    Prismatic,
    /// Does not move.
    Fixed,
    /// Six degrees of freedom.
    Floating,
    /// Moves in the plane normal to `axis`.
    Planar,
}

impl JointType {
    /// The name used in URDF (`"revolute"`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
            JointType::Floating => "floating",
            JointType::Planar => "planar",
        }
    }
}

/// `<limit>`: all values finite (rad or m, rad/s or m/s, N·m or N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// `lower` (default 0).
    pub lower: f64,
    /// `upper` (default 0).
    pub upper: f64,
    /// `effort` (required).
    pub effort: f64,
    /// `velocity` (required; `≤ 0` is read as "no velocity limit" by [`Robot::chain`]).
    pub velocity: f64,
}

/// `<mimic>`: the joint follows `multiplier · θ_joint + offset`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mimic {
    /// The joint mimicked.
    pub joint: String,
    /// Default 1.
    pub multiplier: f64,
    /// Default 0.
    pub offset: f64,
}

/// A `<joint>` with everything kinematics reads from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The `name` attribute.
    pub name: String,
    /// The `type` attribute.
    pub kind: JointType,
    /// `<parent link>` (`""` when missing; [`Robot::parse`] refuses that).
    pub parent: String,
    /// `<child link>` (likewise).
    pub child: String,
    /// `<origin xyz>`: the joint frame's position in the parent link frame (m).
    pub origin_xyz: [f64; 3],
    /// `<origin rpy>`: its orientation, fixed-axis roll, pitch, yaw (rad).
    pub origin_rpy: [f64; 3],
    /// `<axis xyz>` in the joint frame, as written (not normalised); see the module docs for the
    /// defaults. `[0, 0, 0]` for fixed and floating joints.
    pub axis: [f64; 3],
    /// `<limit>`, if given.
    pub limit: Option<Limit>,
    /// `<mimic>`, if given.
    pub mimic: Option<Mimic>,
    /// 1-based line of the element in the file.
    pub line: u32,
}

/// A robot description as kinematics needs it (see the module docs for what is read).
///
/// Invariants (checked by [`Robot::parse`]): link names and joint names are unique, every joint's
/// parent and child are declared links, there is exactly one root link, every number is finite.
///
/// ```
/// use sightline_kinematics::urdf::{JointType, Robot};
/// let xml = r#"<robot name="r">
///   <material name="grey"><texture/><color rgba="0.5 0.5 0.5 1"/></material>
///   <link name="base"/><link name="head"/>
///   <joint name="pan" type="revolute"><parent link="base"/><child link="head"/>
///     <limit effort="1" velocity="0" lower="-1" upper="1"/></joint>
/// </robot>"#;
/// let robot = Robot::parse(xml, "head.urdf").unwrap();
/// assert_eq!(robot.root, "base");
/// let pan = robot.joint("pan").unwrap();
/// assert_eq!((pan.kind, pan.axis), (JointType::Revolute, [1.0, 0.0, 0.0])); // urdfdom's default axis
/// // Duplicate names are errors that name the file, the name and both lines.
/// let twice = xml.replace(r#"<link name="head"/>"#, "<link name=\"head\"/>\n<link name=\"head\"/>");
/// let e = Robot::parse(&twice, "head.urdf").unwrap_err();
/// assert_eq!(e.to_string(), "head.urdf: two links are named `head` (lines 3 and 4)");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// `<robot name>`.
    pub name: String,
    /// The file it was read from (or the label given to [`Robot::parse`]); names it in errors.
    pub source: String,
    /// The links, in file order.
    pub links: Vec<Link>,
    /// The joints, in file order.
    pub joints: Vec<Joint>,
    /// The root link (the one link that is no joint's child).
    pub root: String,
}

impl Robot {
    /// Reads a URDF file.
    ///
    /// Errors: [`KinematicsError::Io`], then those of [`Robot::parse`] (labelled with the path).
    pub fn read(path: &Path) -> Result<Robot, KinematicsError> {
        let bytes = std::fs::read(path).map_err(|e| KinematicsError::Io {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Robot::parse_bytes(&bytes, &path.display().to_string())
    }

    /// Parses URDF bytes (UTF-8); `source` labels errors.
    ///
    /// Errors: [`KinematicsError::UrdfParse`] for bytes that are not UTF-8, then those of
    /// [`Robot::parse`].
    pub fn parse_bytes(bytes: &[u8], source: &str) -> Result<Robot, KinematicsError> {
        let text = std::str::from_utf8(bytes).map_err(|e| KinematicsError::UrdfParse {
            source_name: source.to_owned(),
            message: format!("not UTF-8 text ({e})"),
        })?;
        read::parse(text, source)
    }

    /// Parses a URDF document; `source` (a file name, or e.g. `<string>`) labels errors.
    ///
    /// Errors: [`KinematicsError::UrdfParse`] (not XML), [`KinematicsError::UrdfTooDeep`],
    /// [`KinematicsError::UrdfMissing`], [`KinematicsError::UrdfValue`],
    /// [`KinematicsError::UrdfDuplicate`], [`KinematicsError::UrdfStructure`]. Never panics.
    pub fn parse(xml: &str, source: &str) -> Result<Robot, KinematicsError> {
        read::parse(xml, source)
    }

    /// The link named `name`.
    pub fn link(&self, name: &str) -> Option<&Link> {
        self.links.iter().find(|l| l.name == name)
    }

    /// The joint named `name`.
    pub fn joint(&self, name: &str) -> Option<&Joint> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// The chain from link `base` down to link `tip`; `optical_axis` is the camera's optical
    /// axis in the tip frame (`Vector3::z()` for a ROS optical frame). See the module docs.
    ///
    /// Errors: [`KinematicsError::UnknownLink`] (either link), [`KinematicsError::NotBelow`],
    /// [`KinematicsError::UnsupportedJoint`], [`KinematicsError::UrdfValue`] (a zero axis or
    /// `lower > upper` on the path), [`KinematicsError::UrdfStructure`] (a link on the path that
    /// is the child of two joints, a camera centre that overflows),
    /// [`KinematicsError::BadOpticalAxis`].
    pub fn chain(
        &self,
        base: &str,
        tip: &str,
        optical_axis: Vector3<f64>,
    ) -> Result<UrdfChain, KinematicsError> {
        chain::build(self, base, tip, optical_axis)
    }
}

/// Something a loaded chain should tell its user once, but that does not stop it loading.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum UrdfWarning {
    /// Joints on the chain without a usable velocity limit (`velocity ≤ 0`, the real-file
    /// convention for "not given", or a continuous joint without `<limit>`): they are unlimited
    /// (`max_velocity = ∞`). One warning lists them all.
    NoVelocityLimit {
        /// The file.
        file: String,
        /// Each joint with its `velocity` value (`None`: no `<limit>`).
        joints: Vec<(String, Option<f64>)>,
    },
    /// A revolute joint on the chain whose `<limit>` has `lower = upper` (urdfdom's default 0
    /// when neither is given): the joint cannot move within its limits.
    NoPositionRange {
        /// The file.
        file: String,
        /// The joint.
        joint: String,
        /// Its only allowed position (rad).
        position: f64,
    },
    /// A joint on the chain has `<mimic>`: the chain treats it as an independent joint; command
    /// it as `multiplier · θ_mimicked + offset` to follow the tag.
    Mimic {
        /// The file.
        file: String,
        /// The joint with the tag.
        joint: String,
        /// The joint it mimics.
        mimicked: String,
        /// `multiplier`.
        multiplier: f64,
        /// `offset`.
        offset: f64,
    },
}

impl std::fmt::Display for UrdfWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UrdfWarning::NoVelocityLimit { file, joints } => {
                write!(f, "{file}: no usable velocity limit on ")?;
                for (i, (name, v)) in joints.iter().enumerate() {
                    let sep = if i == 0 { "" } else { ", " };
                    match v {
                        Some(v) => write!(f, "{sep}`{name}` (velocity = {v})")?,
                        None => write!(f, "{sep}`{name}` (no <limit>)")?,
                    }
                }
                write!(f, ": treated as unlimited")
            }
            UrdfWarning::NoPositionRange {
                file,
                joint,
                position,
            } => write!(
                f,
                "{file}: revolute joint `{joint}` has lower = upper = {position}: it cannot move within its limits"
            ),
            UrdfWarning::Mimic {
                file,
                joint,
                mimicked,
                multiplier,
                offset,
            } => write!(
                f,
                "{file}: joint `{joint}` mimics `{mimicked}` (θ = {multiplier}·θ_{mimicked} + {offset}): loaded as an independent joint"
            ),
        }
    }
}

/// A chain loaded from a URDF, with what its user should be told about it.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfChain {
    /// The chain.
    pub chain: Chain,
    /// Warnings: first one [`UrdfWarning::NoVelocityLimit`] for all joints it concerns, then
    /// the per-joint ones, base → tip. Empty for a fully specified chain.
    pub warnings: Vec<UrdfWarning>,
}

impl Chain {
    /// Loads the chain from `base` to `tip` in a URDF file; `optical_axis` is the camera's optical
    /// axis in the tip frame (`Vector3::z()` for a ROS optical frame). The warnings are dropped:
    /// use [`Robot::read`] + [`Robot::chain`] to show them.
    ///
    /// Errors: those of [`Robot::read`] and [`Robot::chain`].
    pub fn from_urdf_file(
        path: &Path,
        base: &str,
        tip: &str,
        optical_axis: Vector3<f64>,
    ) -> Result<Chain, KinematicsError> {
        Ok(Robot::read(path)?.chain(base, tip, optical_axis)?.chain)
    }

    /// Loads the chain from `base` to `tip` in a URDF document (errors say `<string>`; see
    /// [`Chain::from_urdf_file`]).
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
        Ok(Robot::parse(xml, "<string>")?
            .chain(base, tip, optical_axis)?
            .chain)
    }
}
