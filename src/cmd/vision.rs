//! `sightline hsv | locate | bench` (owner: vision).
use anyhow::bail;

#[derive(clap::Args)]
pub struct HsvArgs {}
#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// Segmentation throughput on one image.
    Segment,
}

pub fn hsv(_a: HsvArgs) -> anyhow::Result<()> {
    bail!("`hsv` is not built yet")
}
pub fn bench(_a: BenchCommand) -> anyhow::Result<()> {
    bail!("`bench` is not built yet")
}
