//! `fluxmap tui` refuses bad arguments with a reason before it touches the terminal.

use std::process::Command;

fn fluxmap(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fluxmap"))
        .args(args)
        .output()
        .expect("run fluxmap");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_arguments_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let (ok, err) = fluxmap(&["tui", "--source", "bogus:x", "--data-dir", d]);
    assert!(!ok && err.contains("bogus"), "{err}");
    let (ok, err) = fluxmap(&["tui", "--sensor", "mag999", "--data-dir", d]);
    assert!(
        !ok && err.contains("mag999") && err.contains("mag649"),
        "{err}"
    );
    let (ok, err) = fluxmap(&["--speed-up", "0", "--data-dir", d]);
    assert!(!ok && err.contains("--speed-up"), "{err}");
    let missing = dir.path().join("nope.toml");
    let (ok, err) = fluxmap(&[
        "tui",
        "--calibration",
        missing.to_str().unwrap(),
        "--data-dir",
        d,
    ]);
    assert!(!ok && err.contains("nope.toml"), "{err}");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "matrix = 3\n").unwrap();
    let (ok, err) = fluxmap(&[
        "tui",
        "--calibration",
        bad.to_str().unwrap(),
        "--data-dir",
        d,
    ]);
    assert!(!ok && err.contains("bad.toml"), "{err}");
}

#[test]
fn no_subcommand_takes_the_tui_options() {
    let out = Command::new(env!("CARGO_BIN_EXE_fluxmap"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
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
    let (ok, _) = fluxmap(&["--speed-up", "30", "calibrate"]);
    assert!(!ok);
}
