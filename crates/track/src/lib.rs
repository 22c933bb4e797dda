//! sightline-track (work in progress).
