//! sightline-camera (work in progress).
