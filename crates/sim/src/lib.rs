//! sightline-sim (work in progress).
