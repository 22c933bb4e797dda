//! Scenario building blocks (serde types), one module per concept, embeddable in other TOML
//! files (scene files): the chain, the disturbance, the reference, the controllers, and the
//! loop fields every run file shares ([`LoopSpec`]).
//!
//! Every nested table denies unknown keys; a file made of several parts (a scenario, a scene)
//! checks its top-level keys explicitly ([`check_top_level_keys`]), since serde's `flatten`
//! cannot be combined with `deny_unknown_fields`. Errors name the key.

mod chain;
mod controller;
mod disturbance;
mod keys;
mod loop_spec;
mod reference;

use std::path::{Path, PathBuf};

pub use chain::{ChainSpec, UrdfChainSpec};
pub use controller::{
    CONTROLLER_KINDS, ControllerSpec, DismcSpec, PidSpec, SmcSpec, build_controller,
};
pub use disturbance::{Disturbance, DisturbanceSpec};
pub use keys::{check_top_level_keys, struct_fields};
pub use loop_spec::{LoopSpec, MAX_STEPS, NoiseSpec, ResolvedLoop};
pub use reference::{Reference, ReferenceSpec};

/// Resolve `p` against `base_dir` unless it is absolute.
pub(crate) fn resolve(base_dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base_dir.join(p)
    }
}
