//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong building or evaluating a chain. Each variant carries the
/// offending name and value so that a one-line message is enough to fix the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// A joint axis has zero length or a non-finite component.
    #[error("joint `{joint}`: axis [{}, {}, {}] has zero length or a non-finite component", .axis[0], .axis[1], .axis[2])]
    BadAxis {
        /// Joint name.
        joint: String,
        /// The axis as given.
        axis: [f64; 3],
    },
    /// A point on a joint axis (or another position) is not finite.
    #[error("joint `{joint}`: {what} [{}, {}, {}] has a non-finite component", .value[0], .value[1], .value[2])]
    NonFinitePosition {
        /// Joint name.
        joint: String,
        /// What the value is ("point on axis", "origin xyz", "origin rpy", "camera centre").
        what: &'static str,
        /// The value as given.
        value: [f64; 3],
    },
    /// The optical axis has zero length or a non-finite component.
    #[error("optical axis [{}, {}, {}] has zero length or a non-finite component", .axis[0], .axis[1], .axis[2])]
    BadOpticalAxis {
        /// The axis as given.
        axis: [f64; 3],
    },
    /// The image x axis is zero, non-finite or parallel to the optical axis.
    #[error("image x axis [{}, {}, {}] is zero, non-finite or parallel to the optical axis", .axis[0], .axis[1], .axis[2])]
    BadImageAxis {
        /// The axis as given.
        axis: [f64; 3],
    },
    /// θ has the wrong number of entries.
    #[error("theta: expected {expected} joint angles (one per joint), got {got}")]
    ThetaLength {
        /// Number of joints of the chain.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// An entry of θ is NaN or infinite.
    #[error("theta[{index}] (joint `{joint}`) = {value} is not finite")]
    NonFiniteTheta {
        /// Index into θ (base → tip).
        index: usize,
        /// Joint name.
        joint: String,
        /// The value.
        value: f64,
    },
    /// The number of joint limits does not match the number of joints.
    #[error("{got} joint limits given for a chain with {expected} joints")]
    LimitsLength {
        /// Number of joints of the chain.
        expected: usize,
        /// Number of limits given.
        got: usize,
    },
    /// Inconsistent joint limits (NaN, `lower > upper`, or a non-positive velocity).
    #[error(
        "joint `{joint}`: invalid limits lower = {lower}, upper = {upper}, max_velocity = {max_velocity}"
    )]
    BadLimits {
        /// Joint name.
        joint: String,
        /// Lower position limit (rad).
        lower: f64,
        /// Upper position limit (rad).
        upper: f64,
        /// Velocity limit (rad/s).
        max_velocity: f64,
    },
    /// A joint position is outside its limits (from [`crate::Chain::check_limits`]).
    #[error("joint `{joint}`: position {value:?} rad is outside [{lower}, {upper}]")]
    OutOfLimits {
        /// Joint name.
        joint: String,
        /// The position (rad).
        value: f64,
        /// Lower limit (rad).
        lower: f64,
        /// Upper limit (rad).
        upper: f64,
    },
    /// A link name that the robot does not have.
    #[error("{file}: link `{link}` not found in URDF robot `{robot}`")]
    UnknownLink {
        /// The URDF file (or the label given to the parser).
        file: String,
        /// The link asked for.
        link: String,
        /// The robot's name.
        robot: String,
    },
    /// The tip link is not a descendant of the base link.
    #[error("{file}: link `{tip}` is not below link `{base}` in the URDF tree")]
    NotBelow {
        /// The URDF file.
        file: String,
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A joint type other than revolute, continuous or fixed on the base → tip path.
    #[error(
        "{file}: joint `{joint}` on the path from `{base}` to `{tip}` is {kind}; only revolute, continuous and fixed joints are supported"
    )]
    UnsupportedJoint {
        /// The URDF file.
        file: String,
        /// Joint name.
        joint: String,
        /// Joint type (`prismatic`, `floating`, `planar`).
        kind: &'static str,
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A URDF file could not be read.
    #[error("cannot read URDF file `{}`: {message}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error message.
        message: String,
    },
    /// A URDF document is not XML (or not UTF-8).
    #[error("URDF `{source_name}` does not parse: {message}")]
    UrdfParse {
        /// The file name, or `<string>`.
        source_name: String,
        /// The XML parser's message, with line and column.
        message: String,
    },
    /// A URDF document nests elements deeper than [`crate::urdf::MAX_XML_DEPTH`] (refused
    /// before anything recursive can overflow the stack).
    #[error("{file}: URDF elements nest deeper than {limit} levels (at line {line})")]
    UrdfTooDeep {
        /// The file.
        file: String,
        /// The limit.
        limit: usize,
        /// 1-based line of the first element beyond it.
        line: u32,
    },
    /// A URDF attribute that is present but not acceptable (not a number, three numbers
    /// expected, an unknown joint type or version, a zero axis, `lower > upper`).
    #[error("{file}: {element}: {field} = \"{value}\": expected {expected}")]
    UrdfValue {
        /// The file.
        file: String,
        /// The element, e.g. ``joint `head_1_joint` ``.
        element: String,
        /// The field, e.g. `<origin xyz>`.
        field: String,
        /// The value as written.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
    /// A required URDF attribute or element is absent (urdfdom's rules, see [`crate::urdf`]).
    #[error("{file}: {element}: missing {field}")]
    UrdfMissing {
        /// The file.
        file: String,
        /// The element, e.g. ``joint `j` ``.
        element: String,
        /// What is missing, e.g. `<limit velocity>`.
        field: String,
    },
    /// Two links or two joints have the same name.
    #[error("{file}: two {kind}s are named `{name}` (lines {} and {})", .lines[0], .lines[1])]
    UrdfDuplicate {
        /// The file.
        file: String,
        /// `"link"` or `"joint"`.
        kind: &'static str,
        /// The name.
        name: String,
        /// 1-based lines of the two elements.
        lines: [u32; 2],
    },
    /// The links and joints of a URDF do not form one tree (an undeclared link, two roots, a
    /// cycle, a link with two parent joints on the requested path), or its origins overflow.
    #[error("{file}: {message}")]
    UrdfStructure {
        /// The file.
        file: String,
        /// What is wrong, naming the links and joints.
        message: String,
    },
}
