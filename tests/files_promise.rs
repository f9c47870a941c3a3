//! What fluxmap promises about a user's files (issue 10, cases 1–3): an output never replaces a
//! FIFO, a device or a symlink's link, and an output that is one of the inputs is refused with
//! the input left byte for byte as it was. Every case here destroyed something before.

use std::os::unix::fs::{FileTypeExt, PermissionsExt, symlink};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fluxmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fluxmap"))
        .args(args)
        .env(
            "FLUXMAP_DATA",
            std::env::temp_dir().join("fluxmap-files-promise-data"),
        )
        .output()
        .expect("the fluxmap binary runs")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

fn mkfifo(p: &Path) {
    let made = Command::new("mkfifo").arg(p).status().expect("mkfifo runs");
    assert!(made.success());
}

/// A short simulated spin at `dir/name` (a regular file).
fn spin(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    let o = fluxmap(&[
        "simulate",
        "spin",
        "--sensor",
        "mag649",
        "--duration",
        "60",
        "--rate",
        "100",
        "--seed",
        "3",
        "-o",
        s(&p),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    p
}

#[test]
fn a_fifo_output_is_streamed_and_stays_a_fifo() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("samples.fifo");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let o = fluxmap(&[
        "simulate",
        "spin",
        "--sensor",
        "mag649",
        "--duration",
        "5",
        "--rate",
        "100",
        "-o",
        s(&fifo),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = String::from_utf8(reader.join().unwrap()).unwrap();
    assert!(
        got.starts_with("t,x,y,z\n"),
        "{}",
        &got[..got.len().min(80)]
    );
    assert!(
        got.lines().count() > 400,
        "the whole spin came through the pipe"
    );
    let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the FIFO was replaced by a file");
}

#[test]
fn an_output_through_a_symlink_writes_its_target_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("real.csv");
    std::fs::write(&target, b"old\n").unwrap();
    std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o600)).unwrap();
    let link = dir.path().join("out.csv");
    symlink(&target, &link).unwrap();
    let truth_target = dir.path().join("truth-real.csv");
    let truth_link = dir.path().join("truth.csv");
    symlink("truth-real.csv", &truth_link).unwrap(); // dangling until written
    let o = fluxmap(&[
        "simulate",
        "spin",
        "--sensor",
        "mag649",
        "--duration",
        "5",
        "--rate",
        "100",
        "-o",
        s(&link),
        "--truth",
        s(&truth_link),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (link, target) in [(&link, &target), (&truth_link, &truth_target)] {
        let meta = std::fs::symlink_metadata(link).unwrap();
        assert!(
            meta.file_type().is_symlink(),
            "{} is no longer a link",
            link.display()
        );
        let text = std::fs::read_to_string(target).unwrap();
        assert!(
            text.starts_with("t,"),
            "{}: {}",
            target.display(),
            &text[..text.len().min(40)]
        );
    }
    let mode = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "the replaced file kept its mode");
}

/// Runs `args`; the run must fail, name the refusal, and leave `kept` byte-identical.
fn assert_refused_and_kept(args: &[&str], kept: &Path) {
    let before = std::fs::read(kept).unwrap();
    let o = fluxmap(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(err.contains("same file as the input"), "{args:?}: {err}");
    assert_eq!(
        std::fs::read(kept).unwrap(),
        before,
        "{args:?} changed {}",
        kept.display()
    );
}

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let rec = spin(dir.path(), "spin.csv");
    let cal = dir.path().join("cal.toml");
    let o = fluxmap(&["calibrate", s(&rec), "--sensor", "mag649", "-o", s(&cal)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let alias = dir.path().join("alias.csv");
    symlink(&rec, &alias).unwrap();

    assert_refused_and_kept(
        &["calibrate", s(&rec), "--sensor", "mag649", "-o", s(&rec)],
        &rec,
    );
    assert_refused_and_kept(
        &["calibrate", s(&rec), "--sensor", "mag649", "-o", s(&alias)],
        &rec,
    );
    let apply = |out: &Path| {
        [
            "apply",
            "--calibration",
            s(&cal),
            s(&rec),
            "--sensor",
            "mag649",
            "-o",
            s(out),
        ]
        .map(str::to_string)
    };
    let a = apply(&rec);
    assert_refused_and_kept(&a.iter().map(String::as_str).collect::<Vec<_>>(), &rec);
    let a = apply(&cal);
    assert_refused_and_kept(&a.iter().map(String::as_str).collect::<Vec<_>>(), &cal);
    assert_refused_and_kept(
        &[
            "map",
            s(&rec),
            "--calibration",
            s(&cal),
            "--strips",
            "4",
            "--spacing",
            "1",
            "--speed",
            "1",
            "--grid-out",
            s(&rec),
        ],
        &rec,
    );
}
