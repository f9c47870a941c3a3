//! `map --gnss` as a surveyor runs it: a simulated walk with its receiver's NMEA log (RTK-like,
//! autonomous), and logs that are missing, corrupted or without a fix.

use crate::support::cmd::{assert_fails_saying, json, run_no_color as run, text};
use crate::support::gnss::{CLI_DIPOLES, CLI_PLAN, plan_xy_of, simulate_survey_with_gnss};
use std::path::{Path, PathBuf};

/// `map SURVEY --gnss LOG --json` (uncalibrated: the simulated sensor is near perfect).
fn map_by_gnss(survey: &Path, log: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> = vec!["map".into(), survey.display().to_string()];
    args.extend(["--uncalibrated", "--gnss"].map(String::from));
    args.push(log.display().to_string());
    args.extend(CLI_PLAN.split_whitespace().map(String::from));
    args.extend(extra.iter().map(|s| s.to_string()));
    run(&args)
}

/// The targets of a `--json` report, each in the plan's metres with its depth and σ.
fn gnss_targets(report: &serde_json::Value) -> Vec<(f64, f64, f64, f64, f64)> {
    let g = &report["gnss"];
    let plain = report["targets"].as_array().expect("targets");
    let placed = g["targets"].as_array().expect("gnss.targets");
    assert_eq!(plain.len(), placed.len());
    placed
        .iter()
        .zip(plain)
        .map(|(p, t)| {
            let (x, y) = plan_xy_of(
                p["easting_m"].as_f64().unwrap(),
                p["northing_m"].as_f64().unwrap(),
            );
            (
                x,
                y,
                t["depth_m"].as_f64().unwrap_or(f64::NAN),
                p["position_sigma_m"].as_f64().unwrap(),
                p["sigma_x_m"].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

fn nearest(
    targets: &[(f64, f64, f64, f64, f64)],
    x: f64,
    y: f64,
) -> (f64, (f64, f64, f64, f64, f64)) {
    targets
        .iter()
        .map(|t| ((t.0 - x).hypot(t.1 - y), *t))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("a target")
}

#[test]
fn rtk_gnss_places_the_three_dipoles_within_a_decimetre() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "rtk", 11);
    let o = map_by_gnss(&survey, &log, &["--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    let g = &r["gnss"];
    assert_eq!(g["strips"].as_str().unwrap(), "G".repeat(21), "{g}");
    assert_eq!(g["positions_limit"], false);
    assert_eq!(g["nmea"]["bad_checksum"], 0);
    assert_eq!(g["frame"]["epsg"], 32633);
    let targets = gnss_targets(&r);
    for (x, y, depth, _) in CLI_DIPOLES {
        let (err, t) = nearest(&targets, x, y);
        let depth_err = (t.2 - depth).abs() / depth;
        eprintln!(
            "cli rtk: dipole ({x}, {y}) depth {depth}: found {err:.3} m away, depth {:.3} m ({:.1} %), σ {:.3} m",
            t.2,
            100.0 * depth_err,
            t.3
        );
        assert!(err <= 0.1, "{t:?}");
        assert!(depth_err <= 0.15, "{t:?}");
        assert!(t.3 < 0.05, "{t:?}");
    }
}

/// Seen: what the positioning did (strips by GNSS, the frame, each target placed) was printed
/// as `warning:` lines, beside the warnings a surveyor must heed.
#[test]
fn what_the_positioning_did_is_told_plainly_and_warnings_stay_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "autonomous", 11);
    let o = map_by_gnss(&survey, &log, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    let line_of = |what: &str| {
        out.lines()
            .find(|l| l.contains(what))
            .unwrap_or_else(|| panic!("no line with {what}: {out}"))
    };
    for told in [
        "positions: ",
        "positioning per strip",
        "GNSS frame: UTM",
        "target 1: at",
    ] {
        assert!(!line_of(told).starts_with("warning:"), "{}", line_of(told));
    }
    assert!(line_of("the positions limit this map").starts_with("warning:"));
    let r = json(&map_by_gnss(&survey, &log, &["--json"]));
    let warnings = r["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .all(|w| !w.as_str().unwrap().starts_with("target ")),
        "{warnings:?}"
    );
}

#[test]
fn autonomous_gnss_is_said_to_limit_the_map_and_its_sigma_is_carried() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "autonomous", 11);
    let o = map_by_gnss(&survey, &log, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("the positions limit this map"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("PPPPPPPPPPPPPPPPPPPPP"), "{}", text(&o));
    let r = json(&map_by_gnss(&survey, &log, &["--json"]));
    assert_eq!(r["gnss"]["positions_limit"], true);
    let targets = gnss_targets(&r);
    assert_eq!(targets.len(), 3, "{targets:?}");
    for (x, y, _, _) in CLI_DIPOLES {
        let (err, t) = nearest(&targets, x, y);
        eprintln!(
            "cli autonomous: dipole ({x}, {y}): found {err:.2} m away, position σ {:.2} m, σx {:.2} m",
            t.3, t.4
        );
        // Each target carries the receiver's 1.5 m (GST's σ to the millimetre), and is where
        // that σ allows.
        assert!((t.3 - 1.5).abs() < 0.01, "{t:?}");
        assert!(t.4 >= t.3 / 2f64.sqrt() - 1e-9, "{t:?}");
        assert!(err <= 3.0 * 1.5, "{t:?}");
    }
}

#[test]
fn a_missing_log_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, _) = simulate_survey_with_gnss(dir.path(), "rtk", 3);
    let o = map_by_gnss(&survey, &dir.path().join("nowhere.nmea"), &[]);
    assert_fails_saying(&o, "nowhere.nmea");
    assert_fails_saying(&o, "--gnss");
}

#[test]
fn bad_checksums_are_counted_left_out_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "rtk", 4);
    let text_log = std::fs::read_to_string(&log).unwrap();
    // Every 50th GGA gets one digit changed: its checksum no longer holds.
    let mut broken = String::new();
    let mut n_broken = 0;
    for (i, line) in text_log.lines().enumerate() {
        if line.starts_with("$GNGGA") && i % 50 == 0 {
            broken.push_str(&line.replacen(",N,", ",S,", 1));
            n_broken += 1;
        } else {
            broken.push_str(line);
        }
        broken.push_str("\r\n");
    }
    broken.push_str("garbage from a loose cable\r\n");
    let bad = dir.path().join("broken.nmea");
    std::fs::write(&bad, broken).unwrap();
    let o = map_by_gnss(&survey, &bad, &["--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["gnss"]["nmea"]["bad_checksum"], n_broken);
    assert_eq!(r["gnss"]["nmea"]["other_rejects"], 1);
    let note = format!(
        "{} NMEA line(s) rejected and left out ({n_broken} bad checksum, 1 other)",
        n_broken + 1
    );
    let warned = r["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains(&note));
    assert!(warned, "{note}: {}", r["warnings"]);
    // The fixes that held still position every strip.
    assert_eq!(r["gnss"]["strips"].as_str().unwrap(), "G".repeat(21));
}

#[test]
fn a_log_without_a_fix_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "rtk", 5);
    // The receiver before its first fix: GGA quality 0, RMC status V.
    let nofix: String = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .filter_map(|l| {
            let body = l.strip_prefix('$')?.rsplit_once('*')?.0;
            let f: Vec<&str> = body.split(',').collect();
            let body = match f[0] {
                "GNGGA" => format!("GNGGA,{},,,,,0,00,99.9,,M,,M,,", f[1]),
                "GNRMC" => format!("GNRMC,{},V,,,,,,,010126,,,N", f[1]),
                _ => return None,
            };
            Some(fluxmap::io::gnss::nmea::with_checksum(&body) + "\r\n")
        })
        .collect();
    let none = dir.path().join("nofix.nmea");
    std::fs::write(&none, nofix).unwrap();
    let o = map_by_gnss(&survey, &none, &[]);
    assert_fails_saying(&o, "nofix.nmea");
    assert_fails_saying(&o, "no GNSS fix");
    // A file that is no NMEA at all says what its lines were.
    let junk = dir.path().join("junk.nmea");
    std::fs::write(&junk, "hello\nworld\n").unwrap();
    let o = map_by_gnss(&survey, &junk, &[]);
    assert_fails_saying(&o, "junk.nmea");
    assert_fails_saying(&o, "2 other lines rejected");
}

/// The plan of [`three_strips_by_rtk`]'s walk.
const THREE_STRIPS: [&str; 6] = ["--strips", "3", "--spacing", "1", "--length", "20"];

/// Three 20 m strips 1 m apart walked over `target` (`x,y,depth,moment`), simulated into
/// `walk.csv` with a 5 Hz RTK receiver's log `walk.nmea` in `dir`.
fn three_strips_by_rtk(dir: &Path, target: &str) -> (PathBuf, PathBuf) {
    let survey = dir.join("walk.csv");
    let log = dir.join("walk.nmea");
    let mut sim = vec!["simulate", "survey", "--sensor", "mag649", "-o"];
    sim.push(survey.to_str().unwrap());
    sim.extend(THREE_STRIPS);
    sim.extend(["--target", target, "--gnss-out", log.to_str().unwrap()]);
    sim.extend(["--gnss-grade", "rtk", "--gnss-rate", "5"]);
    sim.extend(["--origin-latlon", "59.8586,17.6389"]);
    let o = run(&sim);
    assert!(o.status.success(), "{}", text(&o));
    (survey, log)
}

/// Seen (a new user's three strips of a ten-strip walk, placed by RTK GNSS): a source beyond
/// the last strip, seen only on its flank, was listed as a target 0.8 m past the grid's edge.
/// It is left out, and the report says so.
#[test]
fn a_target_fitted_beyond_the_last_strip_is_left_out_and_said() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = three_strips_by_rtk(dir.path(), "3.0,6,0.6,3.0");
    let plan = THREE_STRIPS;
    let mut map = vec!["map", survey.to_str().unwrap(), "--uncalibrated"];
    map.extend(plan);
    map.extend(["--speed", "1", "--gnss", log.to_str().unwrap(), "--json"]);
    let o = run(&map);
    assert!(o.status.success(), "{}", text(&o));
    let report = json(&o);
    let g = &report["grid"];
    let cell = g["cell_m"].as_f64().expect("the grid's cell");
    let right = g["x0_m"].as_f64().expect("the grid's origin") + g["nx"].as_f64().unwrap() * cell;
    for t in report["targets"].as_array().expect("a target list") {
        let x = t["x"].as_f64().expect("a target x");
        assert!(
            x <= right + cell,
            "a target beyond the grid's edge {right:.2} m: {t}"
        );
    }
    assert!(
        text(&o).contains("outside the surveyed area were left out"),
        "{}",
        text(&o)
    );
}

/// Seen (a new user's four-strip TUI walk with the simulated receiver, mapped from the CLI): a
/// source the pace map and the GNSS map both fit beyond the walked area was warned of twice,
/// the pace map's warning left beside the GNSS map's, held and bounded alike. It is said once.
#[test]
fn a_target_left_out_is_warned_of_once() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = three_strips_by_rtk(dir.path(), "2.5,6,0.6,3.0");
    let plan = THREE_STRIPS;
    for path in ["--in-memory", "--bounded"] {
        let mut map = vec!["map", survey.to_str().unwrap(), "--uncalibrated", path];
        map.extend(plan);
        map.extend(["--speed", "1", "--gnss", log.to_str().unwrap(), "--json"]);
        let o = run(&map);
        assert!(o.status.success(), "{path}: {}", text(&o));
        let report = json(&o);
        let warnings = report["warnings"].as_array().expect("a warning list");
        let outside: Vec<_> = warnings
            .iter()
            .filter(|w| {
                w.as_str()
                    .is_some_and(|w| w.contains("outside the surveyed area"))
            })
            .collect();
        assert_eq!(outside.len(), 1, "{path}: {warnings:?}");
    }
}

/// Seen: `map --gnss FIFO` with nothing writing to the FIFO sat silent. A FIFO is taken (a
/// log piped from `gpspipe -r` or `zcat`), and while it waits for its writer it says so.
#[test]
fn a_gnss_fifo_without_a_writer_says_it_waits() {
    use std::io::{BufRead, Write};
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "rtk", 11);
    let fifo = dir.path().join("gnss.fifo");
    crate::support::site::make_fifo(&fifo);
    let mut args: Vec<String> = vec!["map".into(), survey.display().to_string()];
    args.extend(["--uncalibrated", "--json", "--gnss"].map(String::from));
    args.push(fifo.display().to_string());
    args.extend(CLI_PLAN.split_whitespace().map(String::from));
    let mut child = crate::support::cmd::fluxmap(&args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let said = rx.recv_timeout(std::time::Duration::from_secs(15));
    let waiting = format!("waiting for a writer on {}", fifo.display());
    let said = match said {
        Ok(l) => l,
        Err(_) => {
            // Nothing said: open the FIFO for writing so the run ends, then fail.
            drop(std::fs::OpenOptions::new().write(true).open(&fifo));
            let _ = child.wait();
            panic!("map --gnss FIFO said nothing while waiting for a writer");
        }
    };
    assert!(said.contains(&waiting), "{said}");
    let mut w = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    w.write_all(&std::fs::read(&log).unwrap()).unwrap();
    drop(w);
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success());
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(gnss_targets(&report).len(), CLI_DIPOLES.len());
}

#[test]
fn a_log_that_ends_before_the_strips_is_refused_saying_when_the_fixes_were() {
    let dir = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(dir.path(), "rtk", 7);
    // A log cut short (a torn file, a receiver unplugged): its first 2 s only, before strip 1.
    let text = std::fs::read_to_string(&log).unwrap();
    let short: String = text
        .lines()
        .take_while(|l| !l.contains(",000002."))
        .map(|l| format!("{l}\n"))
        .collect();
    let cut = dir.path().join("cut.nmea");
    std::fs::write(&cut, short).unwrap();
    // It said "the recording has no samples with finite time and field".
    let o = map_by_gnss(&survey, &cut, &[]);
    assert_fails_saying(
        &o,
        "cut.nmea: no strip has a fix along it (the fixes cover t 0.0–1.8 s",
    );
}
