//! sightline-vision (work in progress).
