//! sightline-scene (work in progress).
