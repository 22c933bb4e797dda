//! sightline-control (work in progress).
