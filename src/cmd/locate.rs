//! `sightline locate` (owner: camera/triangulation).
use anyhow::bail;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_a: Args) -> anyhow::Result<()> {
    bail!("`locate` is not built yet")
}
