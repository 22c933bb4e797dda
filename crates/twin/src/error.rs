//! Errors of the digital twin. Every message is one line naming the file, option or address
//! and the value involved.

use std::path::PathBuf;

/// What can go wrong setting up or steering the twin.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TwinError {
    /// A scene file that cannot be read or used (syntax, unknown key, a bad value, an unknown
    /// path preset, a backdrop too near). The message names the key.
    #[error("{file}: {message}")]
    Scene {
        /// The scene file (`data/scenes/demo.toml` for the embedded demo).
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An error of the scene renderer's own checks (its message names the file and key).
    #[error(transparent)]
    Render(#[from] sightline_scene::SceneError),
    /// The stereo rig file cannot be read or is invalid.
    #[error("{}: {source}", .file.display())]
    Rig {
        /// The rig file.
        file: PathBuf,
        /// What the calibration reader says.
        #[source]
        source: sightline_camera::CameraError,
    },
    /// A twin option out of its range.
    #[error("twin option `{field}` = {value}: {reason}")]
    Option {
        /// The option (a field of `TwinOptions`).
        field: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// An address that cannot be served (not loopback without permission, unresolvable).
    #[error("{what} address `{addr}`: {reason}")]
    Address {
        /// `"PTU"` or `"HTTP"`.
        what: &'static str,
        /// The address as given.
        addr: String,
        /// What is wrong.
        reason: String,
    },
    /// The cameras' HTTP server could not bind.
    #[error("HTTP address `{addr}`: {source}")]
    Http {
        /// The address.
        addr: String,
        /// The server's error.
        #[source]
        source: sightline_live::LiveError,
    },
    /// The PTU's TCP server could not bind (the message names the endpoint).
    #[error("PTU {0}")]
    Ptu(#[source] sightline_ptu::PtuError),
    /// A fault spec item that does not parse.
    #[error("fault spec item `{item}`: {reason}")]
    FaultSpec {
        /// The item as written.
        item: String,
        /// What is wrong.
        reason: String,
    },
    /// A pose the chain cannot evaluate (non-finite angles, wrong number of joints).
    #[error("chain: {0}")]
    Kinematics(#[from] sightline_kinematics::KinematicsError),
    /// A frame could not be encoded as JPEG.
    #[error("JPEG encoding of the {side} image: {message}")]
    Encode {
        /// `"left"` or `"right"`.
        side: &'static str,
        /// The encoder's message.
        message: String,
    },
    /// The twin has been stopped.
    #[error("the twin has been stopped")]
    Stopped,
}
