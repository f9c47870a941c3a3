//! `fluxmap tui` (not built yet).

#[derive(Debug, Default, clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("'fluxmap tui' is not built yet")
}
