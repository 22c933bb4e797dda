//! `sightline calibrate` (owner: calibration).
use anyhow::bail;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_a: Args) -> anyhow::Result<()> {
    bail!("`calibrate` is not built yet")
}
