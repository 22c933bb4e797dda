//! sightline-calib (work in progress).
