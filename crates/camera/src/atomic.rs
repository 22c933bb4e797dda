//! Writing a file so that readers never see half of it (through `sightline-io`).

use std::path::Path;

use crate::CameraError;

/// Writes `bytes` to `path` as a one-file [`sightline_io::OutputSet`]: through a temporary file
/// in the same directory and a rename for a regular file (a reader never sees a half-written
/// file, an existing file is only replaced when complete), written through for a device, FIFO
/// or symlink (never replaced).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CameraError> {
    sightline_io::write_atomic(path, bytes).map_err(CameraError::from)
}
