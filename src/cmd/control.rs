//! `sightline paper | simulate | sweep` (owner: control/sim).
use anyhow::bail;

#[derive(clap::Args)]
pub struct PaperArgs {}
#[derive(clap::Args)]
pub struct SimulateArgs {}
#[derive(clap::Args)]
pub struct SweepArgs {}

pub fn paper(_a: PaperArgs) -> anyhow::Result<()> {
    bail!("`paper` is not built yet")
}
pub fn simulate(_a: SimulateArgs) -> anyhow::Result<()> {
    bail!("`simulate` is not built yet")
}
pub fn sweep(_a: SweepArgs) -> anyhow::Result<()> {
    bail!("`sweep` is not built yet")
}
