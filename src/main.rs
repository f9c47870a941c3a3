use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = fluxmap::cli::Cli::parse();
    fluxmap::cli::run(cli)
}
