//! A session directory after what happens to files in the field: its CSV files opened and
//! saved on Windows (CRLF line ends), its `samples.csv` a named pipe, a `record --source
//! file:` replay of a CSV with a header. The simulator's survey of three dipoles with its receiver is
//! written as sessions (planned without a receiver, planned with its own `positions.csv`,
//! headless) with the library's writers, as the TUI and `record` write them.

use crate::support::cmd::{run_no_color as run, run_within, text};
use crate::support::gnss::{cli_plan, sim_frame, simulate_survey_with_gnss};
use crate::support::gnss_session::{
    PlannedWalk, survey_rows, write_gnss_session, write_planned_session, write_small_still_session,
};
use crate::support::session::copy_session_with_crlf;
use fluxmap::io::gnss::read_nmea_log;
use fluxmap::io::session::GnssMeta;
use std::path::{Path, PathBuf};

/// The three kinds of session a map reads, written under `root` from one simulated survey:
/// planned by pace (no receiver), planned with its own `positions.csv`, headless (fixes, no
/// plan).
fn three_sessions(root: &Path) -> [PathBuf; 3] {
    let (survey, log) = simulate_survey_with_gnss(root, "rtk", 11);
    let (fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    let rows = survey_rows(&survey);
    let plan = cli_plan();
    let walk = || PlannedWalk {
        plan: &plan,
        strips: &rows.strips,
        ends_name_starts: true,
    };
    let dirs = ["by-pace", "planned-gnss", "headless"].map(|n| root.join(n));
    write_planned_session(&dirs[0], 250.0, &rows.samples, walk());
    write_gnss_session(
        &dirs[1],
        250.0,
        &rows.samples,
        Some(&fixes),
        GnssMeta::default(),
        Some(walk()),
    );
    write_gnss_session(
        &dirs[2],
        250.0,
        &rows.samples,
        Some(&fixes),
        GnssMeta::default(),
        None,
    );
    dirs
}

/// `command dir how --json` with its grid and PNG written into `out` (made): what it said
/// (its own paths written as `DIR` and `OUT`), the grid and the PNG.
fn outputs(command: &str, dir: &Path, how: &str, out: &Path) -> (String, Vec<u8>, Vec<u8>) {
    std::fs::create_dir_all(out).unwrap();
    let (grid, png) = (out.join("map.asc"), out.join("map.png"));
    let mut args: Vec<String> = vec![command.into(), dir.display().to_string(), how.into()];
    if command == "map" {
        args.push("--uncalibrated".into());
        args.extend(["--png".into(), png.display().to_string()]);
    }
    args.extend([
        "--json".into(),
        "--grid-out".into(),
        grid.display().to_string(),
    ]);
    let o = run(&args);
    let said = text(&o)
        .replace(&out.display().to_string(), "OUT")
        .replace(&dir.display().to_string(), "DIR");
    assert!(
        o.status.success(),
        "{command} {how} of {}: {said}",
        dir.display()
    );
    let png = std::fs::read(&png).unwrap_or_default();
    (said, std::fs::read(&grid).unwrap(), png)
}

/// Seen: a session whose `samples.csv` had been opened and saved on Windows (every line ending
/// in "\r\n") was refused by `map SESSION_DIR` ("line 1: expected the header 't,x,y,z'"),
/// although `calibrate FILE.csv` reads such a file. Every session reader takes CRLF as the
/// plain CSV reader does: the maps, held and bounded, of the three kinds of session are
/// bit-identical to those of the LF files.
#[test]
fn a_session_saved_with_crlf_line_ends_maps_as_the_lf_one() {
    let root = tempfile::tempdir().unwrap();
    for lf in three_sessions(root.path()) {
        let crlf = root.path().join(format!(
            "{}-crlf",
            lf.file_name().unwrap().to_string_lossy()
        ));
        copy_session_with_crlf(&lf, &crlf);
        let samples = std::fs::read(crlf.join("samples.csv")).unwrap();
        assert!(samples.starts_with(b"t,x,y,z\r\n"), "converted");
        for (command, how) in [
            ("map", "--in-memory"),
            ("map", "--bounded"),
            ("grid", "--in-memory"),
        ] {
            let a = outputs(command, &lf, how, &root.path().join("out-lf"));
            let b = outputs(command, &crlf, how, &root.path().join("out-crlf"));
            let what = format!("{command} {how} of {}", crlf.display());
            assert_eq!(a.0, b.0, "{what}: what it said");
            assert!(a.1 == b.1, "{what}: the grid differs");
            assert!(a.2 == b.2, "{what}: the PNG differs");
        }
    }
}

/// Seen: a session's `samples.csv` that was a named pipe (someone piping a session's samples
/// in) gave "Illegal seek"; with nobody writing to it, a run waited for a writer for ever. It
/// is refused in one line naming the file and why, before the pipe is opened, whether or not
/// something writes to it — by `map` (held and bounded), `grid` and `record --resume`.
#[test]
fn a_pipe_as_a_sessions_samples_is_refused_naming_it() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, None);
    let rows = std::fs::read(dir.join("samples.csv")).unwrap();
    std::fs::remove_file(dir.join("samples.csv")).unwrap();
    crate::support::site::make_fifo(&dir.join("samples.csv"));
    let d = dir.display().to_string();
    let data = root.path().join("data").display().to_string();
    let runs: [Vec<&str>; 4] = [
        vec!["map", &d, "--uncalibrated", "--in-memory"],
        vec!["map", &d, "--uncalibrated", "--bounded"],
        vec!["grid", &d],
        vec!["record", "--resume", &d, "--data-dir", &data, "--quiet"],
    ];
    let limit = std::time::Duration::from_secs(30);
    for writer in [false, true] {
        for argv in &runs {
            // A writer that holds the pipe open with the rows in it (as `cat samples.csv >
            // pipe` would): the "Illegal seek" case.
            let held = writer.then(|| {
                use std::io::Write;
                let mut f = std::fs::OpenOptions::new()
                    .read(true)
                    .write(true)
                    .open(dir.join("samples.csv"))
                    .unwrap();
                f.write_all(&rows[..rows.len().min(32 * 1024)]).unwrap();
                f
            });
            let o = run_within(argv, limit)
                .unwrap_or_else(|| panic!("{argv:?} (writer: {writer}) waited on the pipe"));
            drop(held);
            let said = text(&o);
            assert!(!o.status.success(), "{argv:?}: {said}");
            for why in ["samples.csv is a pipe", "regular file", "copy it first"] {
                assert!(said.contains(why), "{argv:?} (writer: {writer}): {said}");
            }
            assert!(
                !said.contains("os error") && !said.contains("Illegal seek"),
                "{argv:?}: {said}"
            );
            assert_eq!(said.trim().lines().count(), 1, "{argv:?}: {said}");
        }
    }
}

/// Seen: `record --source file:walk.csv` of a CSV whose first line is its header `t,x,y,z`
/// kept the header in `rejects.csv` as a line that is no sample ("1 lines kept in
/// rejects.csv"). The header is the file's layout, as the file readers take it: noted in
/// `session.toml` and in the summary, never a reject; every other line is still a sample or a
/// reject with its reason — a header-like line in the middle of the stream among them.
#[test]
fn a_replayed_csvs_header_is_noted_not_rejected() {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    let cases: [(&str, &str, usize, &[&str]); 3] = [
        (
            "plain",
            "t,x,y,z\n0,1,2,3\n0.01,1,2,3\n0.02,1,2,3\n",
            3,
            &[],
        ),
        (
            "windows",
            "t,x,y,z\r\n0,1,2,3\r\n0.01,1,2,3\r\n0.02,1,2,3\r\n",
            3,
            &[],
        ),
        (
            "with-bad-lines",
            "t,x,y,z\n0,1,2,3\n0.01,1,x,3\n0.02,1,2,3\nt,x,y,z\n0.03,1,2,3\n0.04,1,2,3\n",
            4,
            &["0.01,1,x,3", "t,x,y,z"],
        ),
    ];
    for (name, csv, samples, rejects) in cases {
        let input = root.path().join(format!("{name}.csv"));
        std::fs::write(&input, csv).unwrap();
        let dir = root.path().join(format!("session-{name}"));
        let o = crate::support::cmd::record(
            format!("file:{}", input.display()),
            "generic",
            &dir,
            &data,
        )
        .args(["--rate", "100"])
        .output()
        .unwrap();
        let said = text(&o);
        assert!(o.status.success(), "{name}: {said}");
        let kept = std::fs::read_to_string(dir.join("rejects.csv")).unwrap();
        let lines: Vec<&str> = kept.lines().skip(1).collect();
        assert_eq!(lines.len(), rejects.len(), "{name}: rejects.csv {kept}");
        for (line, want) in lines.iter().zip(rejects) {
            assert!(line.ends_with(&format!("\"{want}\"")), "{name}: {line}");
            assert!(!line.contains(",header (4 columns),"), "{name}: {line}");
        }
        let meta: fluxmap::io::session::SessionMeta =
            toml::from_str(&std::fs::read_to_string(dir.join("session.toml")).unwrap()).unwrap();
        assert_eq!(meta.counts.samples, samples as u64, "{name}");
        assert_eq!(meta.counts.rejects, rejects.len() as u64, "{name}");
        assert_eq!(meta.counts.headers, 1, "{name}: the header noted");
        assert_eq!(
            meta.counts.malformed,
            u64::from(name == "with-bad-lines"),
            "{name}"
        );
        assert!(
            said.contains("its header line read as the layout"),
            "{name}: {said}"
        );
    }
}

/// A session killed mid-walk in `dir`: samples at 100 Hz up to 10 s, and in `positions.csv`
/// the fixes (fsynced as they come, so later than the samples kept) up to `last_fix_t`, a torn
/// row after them.
fn killed_session_with_fixes(dir: &Path, last_fix_t: f64) {
    use fluxmap::io::session::{Session, SessionMeta};
    let meta = SessionMeta {
        created_utc: "2026-12-24T10:00:00Z".into(),
        sensor: "mag649".into(),
        source: "sim".into(),
        rate_hz: Some(100.0),
        ..SessionMeta::default()
    };
    let mut s = Session::create(dir, meta).unwrap();
    let samples: Vec<fluxmap::sample::Sample> = (0..=1000)
        .map(|k| fluxmap::sample::Sample::new(k as f64 * 0.01, [20000.0, 1000.0, 43000.0]))
        .collect();
    s.append(&samples).unwrap();
    s.close().unwrap();
    let row = |t: f64| format!("{t},1000.5,59.8,17.6,1.0,2.0,33V,rtk,0.8,0.02\n");
    let mut text = format!("{}\n", fluxmap::io::gnss::positions::HEADER);
    for t in [last_fix_t - 1.0, last_fix_t - 0.5, last_fix_t] {
        text.push_str(&row(t));
    }
    text.push_str(&format!("{},1000", last_fix_t + 0.5));
    std::fs::write(dir.join("positions.csv"), text).unwrap();
}

/// `record --resume` goes on after the last sample and the last whole fix (fixed last
/// session). Seen in the TUI's resume of the same session: its simulator went on one second
/// after the last sample kept, before the fixes the kill left (written at 10× speed-up, they ran
/// 1.5 s later), and an outside sensor's lines without time began again at 0 s, before
/// everything the session held. Both now go on after the last sample and the last whole fix.
#[test]
fn a_tui_resume_goes_on_after_the_last_sample_and_the_last_whole_fix() {
    use fluxmap::cli::tui::{Args, start_with};
    use fluxmap::io::source::SourceEvent;
    use fluxmap::tui::run::Feed;
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let lines = tmp.path().join("sensor.txt");
    let xyz: String = (0..50).map(|_| "20000,1000,43000\n").collect();
    std::fs::write(&lines, xyz).unwrap();
    let last_fix_t = 11.5;
    let mut early = Vec::new();
    for source in ["sim".to_string(), format!("file:{}", lines.display())] {
        let dir = tmp.path().join(format!("s-{}", source.len()));
        killed_session_with_fixes(&dir, last_fix_t);
        let args = Args {
            source: source.clone(),
            data_dir: Some(data.clone()),
            rate: Some(100.0),
            ..Args::default()
        };
        let profile = fluxmap::io::profiles::resolve_sensor(&args.sensor).unwrap();
        let started = start_with(&args, &profile, &data, Some(&dir)).unwrap();
        let mut first = Vec::new();
        match started.feed {
            Feed::Sim { mut sim, .. } => sim.advance_to(0.5, &mut first),
            Feed::Source { mut rx, handle } => {
                while let Some(event) = rx.blocking_recv() {
                    match event {
                        SourceEvent::Samples(batch) => first.extend(batch),
                        SourceEvent::Ended => break,
                        _ => {}
                    }
                }
                handle.join();
            }
        }
        let mut recorder = started.recorder;
        recorder.close().unwrap();
        assert!(!first.is_empty(), "{source}: no samples");
        if first[0].t <= last_fix_t {
            early.push(format!("{source}: at {} s", first[0].t));
        }
    }
    assert!(
        early.is_empty(),
        "the resumed clock began before the last whole fix at {last_fix_t} s: {early:?}"
    );
}
