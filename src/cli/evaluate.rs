//! `fluxmap evaluate` (not built yet).

#[derive(Debug, Default, clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("'fluxmap evaluate' is not built yet")
}
