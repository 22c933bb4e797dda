//! sightline-report (work in progress).
