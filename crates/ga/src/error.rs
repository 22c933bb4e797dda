//! Typed errors of the crate.

/// Errors of the fallible constructors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GaError {
    /// The rotation axis has zero length or a non-finite component.
    #[error("rotation axis [{}, {}, {}] has zero length or a non-finite component", .axis[0], .axis[1], .axis[2])]
    BadAxis {
        /// The axis as given.
        axis: [f64; 3],
    },
    /// The rotation angle is not finite.
    #[error("rotation angle {angle} is not finite")]
    BadAngle {
        /// The angle as given (rad).
        angle: f64,
    },
}
