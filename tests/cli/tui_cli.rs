//! `fluxmap tui` refuses bad arguments with a reason before it touches the terminal.

use crate::support::cmd::{argv, run, stderr, stdout};
use std::ffi::OsStr;

/// Whether fluxmap with `args` succeeded, and what it wrote to stderr.
fn fluxmap<S: AsRef<OsStr>>(args: &[S]) -> (bool, String) {
    let out = run(args);
    (out.status.success(), stderr(&out))
}

#[test]
fn bad_arguments_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let (ok, err) = fluxmap(&argv!["tui --source bogus:x --data-dir", d]);
    assert!(!ok && err.contains("bogus"), "{err}");
    let (ok, err) = fluxmap(&argv!["tui --sensor mag999 --data-dir", d]);
    assert!(
        !ok && err.contains("mag999") && err.contains("mag649"),
        "{err}"
    );
    let (ok, err) = fluxmap(&argv!["--speed-up 0 --data-dir", d]);
    assert!(!ok && err.contains("--speed-up"), "{err}");
    let missing = dir.path().join("nope.toml");
    let (ok, err) = fluxmap(&argv!["tui --calibration", missing, "--data-dir", d]);
    assert!(!ok && err.contains("nope.toml"), "{err}");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "matrix = 3\n").unwrap();
    let (ok, err) = fluxmap(&argv!["tui --calibration", bad, "--data-dir", d]);
    assert!(!ok && err.contains("bad.toml"), "{err}");
}

#[test]
fn no_subcommand_takes_the_tui_options() {
    let help = stdout(&run(&["--help"]));
    for opt in [
        "--source",
        "--sensor",
        "--calibration",
        "--data-dir",
        "--speed-up",
    ] {
        assert!(help.contains(opt), "fluxmap --help lacks {opt}");
    }
    // A subcommand after tui options is refused rather than silently mixed.
    let (ok, _) = fluxmap(&argv!["--speed-up 30 calibrate"]);
    assert!(!ok);
}
