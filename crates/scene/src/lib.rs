//! # sightline-scene: synthetic stereo scenes with ground truth
//!
//! A deterministic renderer of a shaded coloured sphere (the target) in front of a textured
//! backdrop, seen through a calibrated stereo rig mounted on a camera head. It exists to close
//! the tracking loop on images whose truth is known exactly.
//!
//! ## Conventions
//! - **Frames.** The base frame is the head's base (e3 up = the PTU's pan axis). A camera frame
//!   has x = image right, y = image down, z = optical axis. A [`CameraPose`] maps camera →
//!   base: `p_base = center + base_from_camera · p_cam`. For the PTU preset at θ = 0 the camera
//!   frame coincides with the base frame (optical axis e3, image x along e1, image y along e2).
//! - **Rig.** The **right** camera is the chain's camera and the reference camera; the left
//!   camera sits where the stereo calibration puts it, with OpenCV's convention
//!   `X_right = R·X_left + T` (so the left centre is `T` in the right frame).
//! - **Pixels.** Pixel centres at integer coordinates (OpenCV). Each camera's per-pixel
//!   undistorted rays are computed once ([`RayMap`]), so lens distortion is applied exactly.
//! - **Units.** Metres, radians (degrees only in file keys ending in `_deg`), 8-bit colour.
//! - **Determinism.** Rendering is a pure function of the pose, the target and the frame index
//!   (which seeds the noise stream).
//!
//! ## Pipeline per pixel
//! ray (camera frame) → backdrop colour (ray–sphere intersection with the backdrop sphere
//! around the base origin, texture by longitude/latitude) → if the ray is near the target,
//! exact ray–sphere intersection, Lambert + ambient shading, edge coverage blend → optional
//! Gaussian blur → optional Gaussian noise → 8-bit.

mod background;
mod error;
mod raymap;
mod render;
mod spec;

pub use background::{Backdrop, Background, Lighting};
pub use error::{Result, SceneError, toml_one_line};
pub use raymap::RayMap;
pub use render::{
    CameraPose, RENDER_BYTES_PER_PIXEL, RENDER_MEMORY_BUDGET, Sensor, Side, Sphere, StereoRenderer,
    render_memory_estimate,
};
pub use spec::{
    BackgroundSpec, LightingSpec, Occlusion, PathSpec, SceneSpec, SensorSpec, TargetSpec,
};
