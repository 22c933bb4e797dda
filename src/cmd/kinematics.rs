//! `sightline kinematics` (owner: kinematics).
use anyhow::bail;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_a: Args) -> anyhow::Result<()> {
    bail!("`kinematics` is not built yet")
}
