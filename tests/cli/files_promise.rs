//! What fluxmap promises about a user's files (issue 10, cases 1–3): an output never replaces a
//! FIFO, a device or a symlink's link, and an output that is one of the inputs is refused with
//! the input left byte for byte as it was. Every case here destroyed something before.

use crate::support::site::{Site, s, stderr};
use std::os::unix::fs::{FileTypeExt, PermissionsExt, symlink};
use std::path::Path;
use std::process::Command;

fn mkfifo(p: &Path) {
    let made = Command::new("mkfifo").arg(p).status().expect("mkfifo runs");
    assert!(made.success());
}

/// A 5 s spin's command line into `out`.
fn short_spin_to<'a>(out: &'a str, more: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "simulate",
        "spin",
        "--sensor",
        "mag649",
        "--duration",
        "5",
        "--rate",
        "100",
        "-o",
        out,
    ];
    args.extend_from_slice(more);
    args
}

#[test]
fn a_fifo_output_is_streamed_and_stays_a_fifo() {
    let site = Site::new();
    let fifo = site.path("samples.fifo");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    site.ok(&short_spin_to(s(&fifo), &[]));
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
    let site = Site::new();
    let target = site.path("real.csv");
    std::fs::write(&target, b"old\n").unwrap();
    std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o600)).unwrap();
    let link = site.path("out.csv");
    symlink(&target, &link).unwrap();
    let truth_target = site.path("truth-real.csv");
    let truth_link = site.path("truth.csv");
    symlink("truth-real.csv", &truth_link).unwrap(); // dangling until written
    site.ok(&short_spin_to(s(&link), &["--truth", s(&truth_link)]));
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
fn assert_refused_and_kept(site: &Site, args: &[&str], kept: &Path) {
    let before = std::fs::read(kept).unwrap();
    let o = site.run(args);
    let err = stderr(&o);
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
    let site = Site::new();
    let (rec, cal) = site.spin_and_calibration();
    let alias = site.path("alias.csv");
    symlink(&rec, &alias).unwrap();

    assert_refused_and_kept(
        &site,
        &["calibrate", s(&rec), "--sensor", "mag649", "-o", s(&rec)],
        &rec,
    );
    assert_refused_and_kept(
        &site,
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
    assert_refused_and_kept(
        &site,
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        &rec,
    );
    let a = apply(&cal);
    assert_refused_and_kept(
        &site,
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        &cal,
    );
    assert_refused_and_kept(
        &site,
        &site.map_args(&rec, &cal, &["--grid-out", s(&rec)]),
        &rec,
    );
}

/// Seen on main: `map … --grid-out g.asc --png DIR` (DIR an existing directory, or a link to
/// one) wrote g.asc, then failed on the PNG "is a directory, not a file": a refused run that
/// left an output behind. An output that is a directory is refused before anything is read or
/// written, as a missing directory is; the other outputs are not made.
#[test]
fn an_output_that_is_a_directory_refuses_the_run_before_any_output_is_written() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let survey = site.survey("survey.csv");
    let dir = site.path("a_dir");
    std::fs::create_dir(&dir).unwrap();
    let link = site.path("link_to_dir");
    symlink(&dir, &link).unwrap();
    for target in [&dir, &link] {
        let grid = site.path("g.asc");
        let targets = site.path("t.csv");
        let args = site.map_args(
            &survey,
            &cal,
            &[
                "--grid-out",
                s(&grid),
                "--targets-out",
                s(&targets),
                "--png",
                s(target),
            ],
        );
        let o = site.run(&args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?}: {err}");
        assert!(err.contains("is a directory"), "{err}");
        assert!(
            !grid.exists(),
            "{}: the grid was written by a refused run",
            target.display()
        );
        assert!(
            !targets.exists(),
            "{}: the targets were written",
            target.display()
        );
        assert!(!err.contains("wrote"), "{err}");
    }
}
