//! sightline-ga (work in progress).
