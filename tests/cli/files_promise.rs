//! What fluxmap promises about a user's files (issue 10, cases 1–3): an output never replaces a
//! FIFO, a device or a symlink's link, and an output that is one of the inputs is refused with
//! the input left byte for byte as it was. Every case here destroyed something before.

use crate::support::site::{NOBODY_UID, Site, fluxmap_as_nobody, make_fifo, s, stderr};
use std::os::unix::fs::{FileTypeExt, PermissionsExt, symlink};
use std::path::Path;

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
    make_fifo(&fifo);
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
    assert_refused_saying(site, args, kept, &["same file as the input"]);
}

/// Runs `args`; the run must fail saying one of `why`, and leave `kept` byte-identical.
fn assert_refused_saying(site: &Site, args: &[&str], kept: &Path, why: &[&str]) {
    let before = std::fs::read(kept).unwrap();
    let o = site.run(args);
    let err = stderr(&o);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(why.iter().any(|w| err.contains(w)), "{args:?}: {err}");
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

/// Runs `args`; the run must fail, say the output is one of its inputs (a file of an input
/// session, a log it reads), and leave `kept` byte-identical.
fn assert_input_kept(site: &Site, args: &[&str], kept: &Path) {
    let why = ["same file as the input", "an input of this run"];
    assert_refused_saying(site, args, kept, &why);
}

/// Seen (an attacker, on main): `map SESSION --grid-out SESSION/samples.csv` printed "wrote …",
/// exit 0, and a 125 MB recording became a 22 KB grid; the same with --png, --points-out,
/// --targets-out, with `grid SESSION`, and for events.csv and session.toml (a resume then
/// broke). A session named as the input protects every file in it, whatever the spelling.
#[test]
fn no_output_replaces_a_file_of_the_session_it_maps() {
    let site = Site::new();
    let dir = site.path("day");
    crate::support::gnss_session::write_small_still_session(&dir, None);
    let alias = site.path("alias.csv");
    symlink(dir.join("samples.csv"), &alias).unwrap();
    let d = s(&dir);
    for (flag, file) in [
        ("--grid-out", "samples.csv"),
        ("--png", "events.csv"),
        ("--targets-out", "session.toml"),
        ("--points-out", "samples.csv"),
    ] {
        let out = dir.join(file);
        let args = ["map", d, "--uncalibrated", flag, s(&out)];
        assert_input_kept(&site, &args, &out);
    }
    let samples = dir.join("samples.csv");
    assert_input_kept(
        &site,
        &["map", d, "--uncalibrated", "--grid-out", s(&alias)],
        &samples,
    );
    let events = dir.join("events.csv");
    assert_input_kept(&site, &["grid", d, "--grid-out", s(&events)], &events);
    // A new file in the session's directory is not one of its inputs: it may be written.
    let fresh = dir.join("office.asc");
    site.ok(&["map", d, "--uncalibrated", "--grid-out", s(&fresh)]);
    assert!(fresh.is_file());
}

/// Seen: `map survey.csv … --gnss walk.nmea --targets-out walk.nmea` read the log, then
/// replaced it with the targets; `--grid-out walk.nmea` the same.
#[test]
fn the_gnss_log_a_map_reads_is_an_input() {
    let site = Site::new();
    let (survey, log) = crate::support::gnss::simulate_survey_with_gnss(&site.path(""), "rtk", 3);
    let plan: Vec<&str> = crate::support::gnss::CLI_PLAN.split_whitespace().collect();
    for flag in ["--targets-out", "--grid-out"] {
        let mut args = vec!["map", s(&survey), "--uncalibrated", "--gnss", s(&log)];
        args.extend(&plan);
        args.extend([flag, s(&log)]);
        assert_input_kept(&site, &args, &log);
    }
}

/// Seen: `simulate survey -o y.csv --gnss-out y.csv` wrote the NMEA, then the samples over
/// it; `--truth L --gnss-out L` lost the truth. Both exit 0.
#[test]
fn simulate_s_gnss_log_is_an_output_of_its_own() {
    let site = Site::new();
    let y = site.path("y.csv");
    let l = site.path("l.csv");
    let base = ["simulate", "survey", "--sensor", "generic", "--strips", "2"];
    for more in [
        vec!["-o", s(&y), "--gnss-out", s(&y)],
        vec!["-o", s(&y), "--truth", s(&l), "--gnss-out", s(&l)],
    ] {
        let mut args = base.to_vec();
        args.extend(more);
        let o = site.run(&args);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(
            stderr(&o).contains("same file as the output"),
            "{}",
            stderr(&o)
        );
        assert!(!y.exists() && !l.exists(), "a refused run wrote a file");
    }
}

/// Seen: `record --resume s1 --source file:s1/samples.csv` read its own rows back as it
/// appended them: the session grew from 8,995 to 468,550 rows of itself, times going back.
#[test]
fn record_never_replays_a_session_s_own_file_into_it() {
    let site = Site::new();
    let dir = site.path("s1");
    crate::support::gnss_session::write_small_still_session(&dir, None);
    let samples = dir.join("samples.csv");
    let source = format!("file:{}", samples.display());
    let before = std::fs::read(&samples).unwrap();
    let o = site.run(&["record", "--resume", s(&dir), "--source", &source]);
    assert!(!o.status.success(), "the replay into itself ran");
    assert!(
        stderr(&o).contains("read its own rows back"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(&samples).unwrap(),
        before,
        "samples.csv changed"
    );
}

/// Seen (an attacker, on main): `apply … -o live/samples.csv` while `record` wrote that session
/// said "corrected 2000 samples … into live/samples.csv", exit 0; the recorder went on writing
/// to the file it had open, no longer in the directory, and the whole recording was lost.
/// `simulate -o live/rejects.csv` the same. A session's own files (and the names it records
/// into, even before they exist) are never the output of another command.
#[test]
fn no_command_writes_over_a_session_s_recording() {
    let site = Site::new();
    let dir = site.path("live");
    crate::support::gnss_session::write_small_still_session(&dir, None);
    let (spin, cal) = site.spin_and_calibration();
    for name in ["samples.csv", "events.csv", "session.toml"] {
        let out = dir.join(name);
        let args = site.apply_args(&cal, &spin, &out);
        assert_refused_saying(&site, &args, &out, &["the recording of the session"]);
    }
    let rejects = dir.join("rejects.csv");
    let _ = std::fs::remove_file(&rejects);
    let o = site.run(&short_spin_to(s(&rejects), &[]));
    assert!(
        !o.status.success(),
        "simulate wrote the session's rejects.csv"
    );
    assert!(
        stderr(&o).contains("the recording of the session"),
        "{}",
        stderr(&o)
    );
    assert!(
        !rejects.exists(),
        "a refused run made {}",
        rejects.display()
    );
    // Another name in the session's directory is the user's to write.
    site.ok(&site.apply_args(&cal, &spin, &dir.join("corrected.csv")));
}

/// Seen (an attacker, as user nobody): `apply … -o ro.csv` replaced nobody's own 0444 file,
/// where the shell's `>>` was refused "Permission denied"; in a world-writable directory it
/// replaced root's 0444 file, the new one owned by nobody. A file the user may not write, or
/// whose owner could not be kept, is not replaced.
#[test]
fn a_file_the_user_may_not_write_is_not_replaced() {
    use std::os::unix::fs::{MetadataExt, chown};
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let shared = site.path("shared");
    std::fs::create_dir(&shared).unwrap();
    for (dir, mode) in [(site.dir.path(), 0o755), (shared.as_path(), 0o777)] {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(mode)).unwrap();
    }
    let write_kept = |name: &str, mode: u32, owner: Option<u32>| {
        let p = shared.join(name);
        std::fs::write(&p, b"keep\n").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
        chown(&p, owner, owner).unwrap();
        p
    };
    let own_read_only = write_kept("ro.csv", 0o444, Some(NOBODY_UID));
    let roots_read_only = write_kept("theirs.csv", 0o444, None);
    let roots_writable = write_kept("shared.csv", 0o666, None);
    for (kept, why) in [
        (&own_read_only, "not writable by this user"),
        (&roots_read_only, "not writable by this user"),
        (&roots_writable, "belongs to another user"),
    ] {
        let args = site.apply_args(&cal, &spin, kept);
        let Some(o) = fluxmap_as_nobody(&shared.join("data"), &args) else {
            println!("cannot run as another user here: the permission case is not tried");
            return;
        };
        assert!(!o.status.success(), "{}: replaced", kept.display());
        assert!(
            stderr(&o).contains(why),
            "{}: {}",
            kept.display(),
            stderr(&o)
        );
        assert_eq!(std::fs::read(kept).unwrap(), b"keep\n");
    }
    // Nobody's own writable file is nobody's to replace.
    let own = write_kept("mine.csv", 0o644, Some(NOBODY_UID));
    let o = fluxmap_as_nobody(&shared.join("data"), &site.apply_args(&cal, &spin, &own)).unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::metadata(&own).unwrap().uid(), NOBODY_UID);
}
