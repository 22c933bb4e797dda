//! One module per command family; each owns its clap `Args` and its `run` functions.
pub mod calibrate;
pub mod control;
pub mod kinematics;
pub mod locate;
pub mod track;
pub mod vision;
