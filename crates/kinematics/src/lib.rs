//! sightline-kinematics (work in progress).
