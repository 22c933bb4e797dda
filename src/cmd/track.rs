//! `sightline track | demo` (owner: tracking).
use anyhow::bail;

#[derive(clap::Args)]
pub struct TrackArgs {}
#[derive(clap::Args, Default)]
pub struct DemoArgs {}

pub fn track(_a: TrackArgs) -> anyhow::Result<()> {
    bail!("`track` is not built yet")
}
pub fn demo(_a: DemoArgs) -> anyhow::Result<()> {
    bail!("`demo` is not built yet")
}
