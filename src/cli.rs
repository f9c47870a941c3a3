//! Command-line front end: clap definitions and the headless subcommands.
//!
//! Each subcommand lives in `src/cli/<name>.rs` with its `Args` and a `run` function; this file
//! only dispatches. With no subcommand, fluxmap opens the TUI on its simulator.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Prints a line of a command's output on stdout. A closed stdout (`| head`, a terminal that
/// went away) is not the command's failure: the line is dropped and the work goes on (a profile
/// or a session is still written), so write errors are ignored rather than turned into a panic.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut out = $crate::cli::report_stream();
        let _ = writeln!(out, $($arg)*);
        let _ = out.flush();
    }};
}

/// As [`say!`], without the newline.
macro_rules! say_part {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut out = $crate::cli::report_stream();
        let _ = write!(out, $($arg)*);
        let _ = out.flush();
    }};
}

/// Set when a command's data goes to standard output (`-o -`): its report then goes to stderr.
static REPORT_TO_STDERR: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Sends the rest of this run's report to stderr.
pub fn report_to_stderr() {
    REPORT_TO_STDERR.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Where [`say!`] writes: stdout, or stderr once the data has taken stdout.
pub fn report_stream() -> Box<dyn std::io::Write> {
    if REPORT_TO_STDERR.load(std::sync::atomic::Ordering::Relaxed) {
        Box::new(std::io::stderr().lock())
    } else {
        Box::new(std::io::stdout().lock())
    }
}

pub mod apply;
pub mod calibrate;
mod calibrate_stream;
pub mod common;
pub mod evaluate;
mod evaluate_stream;
pub mod georef;
pub mod gnss_args;
pub mod grid;
mod judged;
pub mod map;
mod map_base;
mod map_bounded;
mod map_checks;
mod map_gnss_session;
mod map_spin;
mod map_stamps;
mod map_unplanned;
pub mod positioned;
pub mod profiles;
pub mod record;
pub mod record_gnss;
mod repeated_inputs;
pub mod session_input;
pub mod simulate;
mod spool;
mod stdin_input;
mod streamed;
pub mod study;
mod time_order;
pub mod tui;

#[derive(Debug, Parser)]
#[command(
    name = "fluxmap",
    version,
    about = "Calibrate a 3-axis fluxgate from a hand spin and map buried iron from a walked survey",
    long_about = "fluxmap turns a low-cost 3-axis fluxgate magnetometer into a survey instrument.\n\
                  With no subcommand it opens the guided field workflow on its built-in simulator.",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// With no subcommand, the options of `fluxmap tui`.
    #[command(flatten)]
    pub tui: tui::Args,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Fit a calibration from one or more hand spins and save it as a profile.
    Calibrate(calibrate::Args),
    /// Apply a calibration to a recording: writes t,x,y,z,total in corrected nT.
    Apply(apply::Args),
    /// Measure how well a calibration holds on recordings, or compare strategies.
    Evaluate(evaluate::Args),
    /// Simulate a sensor: a hand spin, a static hold or a walked survey.
    Simulate(simulate::Args),
    /// The hardware study: sweep bandwidth, averaging, rate and spin through the calibration.
    Study(study::Args),
    /// Turn a walked survey into an anomaly grid and a target list.
    Map(Box<map::Args>),
    /// Grid data that are already positioned (x, y, value columns).
    Grid(grid::Args),
    /// Record from a source into a session, headless.
    Record(record::Args),
    /// List or show sensor and calibration profiles.
    Profiles(profiles::Args),
    /// The guided field workflow in the terminal.
    Tui(tui::Args),
}

/// Runs the parsed command line; errors are printed with their causes and give exit code 1.
pub fn run(mut cli: Cli) -> ExitCode {
    // `-` among the input files: standard input where the command can read it, else refused in
    // words, before anything is opened.
    if let Some(command) = cli.command.as_mut()
        && let Err(e) = stdin_input::resolve_stdin_inputs(command)
    {
        eprintln!("fluxmap: {}", error_chain(&e));
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        None => tui::run(cli.tui),
        Some(Command::Calibrate(a)) => calibrate::run(a),
        Some(Command::Apply(a)) => apply::run(a),
        Some(Command::Evaluate(a)) => evaluate::run(a),
        Some(Command::Simulate(a)) => simulate::run(a),
        Some(Command::Study(a)) => study::run(a),
        Some(Command::Map(a)) => map::run(*a),
        Some(Command::Grid(a)) => grid::run(a),
        Some(Command::Record(a)) => record::run(a),
        Some(Command::Profiles(a)) => profiles::run(a),
        Some(Command::Tui(a)) => tui::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fluxmap: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes on one line, `a: b: c`, each said once: an error whose message
/// already ends with its cause's text (`{path}: {source}` next to a `source` field, as
/// thiserror and `io::Error` wrappers do) does not have the cause repeated after it, which
/// `{:#}` would (`No such file or directory (os error 2): No such file or directory (os
/// error 2)`).
pub fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::error_chain;

    #[derive(Debug, thiserror::Error)]
    #[error("{path}: {source}")]
    struct Wrapped {
        path: String,
        source: std::io::Error,
    }

    /// clap checks that no two arguments of a command share a long name only in debug builds
    /// (its `debug_assert` too), and the tests run in release: `map --help` listed `--rate`
    /// twice, with two meanings (its own and the input's), unseen. Checked here, every command.
    #[test]
    fn no_two_arguments_of_a_command_share_a_long_name() {
        use clap::CommandFactory;
        fn check(cmd: &clap::Command, path: &str) {
            let mut seen = std::collections::BTreeMap::new();
            for a in cmd.get_arguments() {
                if let Some(long) = a.get_long() {
                    let id = a.get_id().as_str().to_string();
                    if let Some(other) = seen.insert(long.to_string(), id.clone()) {
                        panic!("{path}: --{long} is both {other} and {id}");
                    }
                }
            }
            for sub in cmd.get_subcommands() {
                check(sub, &format!("{path} {}", sub.get_name()));
            }
        }
        check(&super::Cli::command(), "fluxmap");
    }

    #[test]
    fn each_cause_is_said_once() {
        let io = std::io::Error::from_raw_os_error(2);
        let e = anyhow::Error::new(Wrapped {
            path: "a.csv".into(),
            source: io,
        })
        .context("cannot read");
        let m = error_chain(&e);
        assert_eq!(m.matches("os error 2").count(), 1, "{m}");
        assert!(m.starts_with("cannot read: a.csv: "), "{m}");
        let plain = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_chain(&plain), "outer: inner");
    }
}
