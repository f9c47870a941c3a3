//! `map SESSION_DIR` on a session recorded headless with a receiver (`record --source …
//! --gnss …`): no `[plan]`, no strips, but `positions.csv`. The simulator's survey of three
//! dipoles (its receiver's NMEA beside it) is written as such a session — samples, fixes,
//! `[gnss]` — with the library's session and positions writers, as `record` writes them
//! (record's own simulated operator rests on the table: it walks only when the TUI asks).

use crate::support::cmd::{assert_fails_saying, json, run_no_color as run, text};
use crate::support::gnss::{CLI_DIPOLES, plan_xy_of, sim_frame, simulate_survey_with_gnss};
use crate::support::gnss_session::{survey_samples, write_gnss_session};
use fluxmap::io::gnss::read_nmea_log;
use fluxmap::io::session::GnssMeta;
use fluxmap::sample::Sample;
use fluxmap::survey::gnss_track::{Fix, FixQuality};
use std::path::{Path, PathBuf};

/// A headless session in `dir`: `samples` and `fixes` (their `t` on the samples' clock), the
/// receiver's `[gnss]` with its frame, no plan.
fn write_session(dir: &Path, samples: &[Sample], fixes: &[Fix]) {
    write_session_with(dir, samples, fixes, GnssMeta::default());
}

/// [`write_session`] with the receiver's antenna offset and latency of `receiver`.
fn write_session_with(dir: &Path, samples: &[Sample], fixes: &[Fix], receiver: GnssMeta) {
    write_gnss_session(dir, 250.0, samples, Some(fixes), receiver, None);
}

/// The simulator's survey of [`CLI_DIPOLES`] with its `grade` receiver, as a headless session.
fn gnss_session(root: &Path, grade: &str, seed: u64) -> PathBuf {
    let (survey, log) = simulate_survey_with_gnss(root, grade, seed);
    let (fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    let dir = root.join(format!("session-{grade}"));
    write_session(&dir, &survey_samples(&survey), &fixes);
    dir
}

/// The fixes of an antenna `behind_m` behind the sensor along the walk whose fixes come
/// `latency_s` late (the sensor's own fixes moved back along the walk, from their neighbours'
/// heading, and stamped later).
fn antenna_fixes(fixes: &[Fix], behind_m: f64, latency_s: f64) -> Vec<Fix> {
    let frame = sim_frame();
    (0..fixes.len())
        .map(|i| {
            let f = &fixes[i];
            // The fixes within 0.5 s either side (a dropout leaves one side).
            let (mut lo, mut hi) = (i, i);
            while lo > 0 && f.t - fixes[lo - 1].t <= 0.5 {
                lo -= 1;
            }
            while hi + 1 < fixes.len() && fixes[hi + 1].t - f.t <= 0.5 {
                hi += 1;
            }
            let (a, b) = (&fixes[lo], &fixes[hi]);
            let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
            let d = dx.hypot(dy);
            let (x, y) = if d > 0.05 {
                (f.x_m - behind_m * dx / d, f.y_m - behind_m * dy / d)
            } else {
                (f.x_m, f.y_m)
            };
            let (lat, lon) = frame.to_latlon(x, y);
            Fix {
                t: f.t + latency_s,
                lat_deg: lat,
                lon_deg: lon,
                x_m: x,
                y_m: y,
                ..*f
            }
        })
        .collect()
}

fn map_session(dir: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> = vec!["map".into(), dir.display().to_string()];
    args.push("--uncalibrated".into());
    args.extend(extra.iter().map(|s| s.to_string()));
    run(&args)
}

#[test]
fn a_headless_rtk_session_is_mapped_by_its_positions_and_turns() {
    let root = tempfile::tempdir().unwrap();
    let dir = gnss_session(root.path(), "rtk", 11);
    let grid = root.path().join("walk.asc");
    let gj = root.path().join("walk.geojson");
    let o = map_session(
        &dir,
        &[
            "--grid-out",
            grid.to_str().unwrap(),
            "--targets-geojson",
            gj.to_str().unwrap(),
        ],
    );
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    eprintln!("{said}");
    assert!(
        said.contains("lines found from the track's turns"),
        "{said}"
    );
    assert!(
        said.contains(&format!("{}; GNSS σ", "G".repeat(21))),
        "{said}"
    );
    assert!(root.path().join("walk.prj").is_file());
    let prj = std::fs::read_to_string(root.path().join("walk.prj")).unwrap();
    assert!(prj.contains("UTM zone 33N"), "{prj}");
    // `grid` maps it alike (the session names no calibration: the raw |B|, said).
    let g = run(&["grid", dir.to_str().unwrap()]);
    assert!(g.status.success(), "{}", text(&g));
    assert!(
        text(&g).contains("lines found from the track's turns"),
        "{}",
        text(&g)
    );
    assert!(text(&g).contains("no calibration"), "{}", text(&g));
    let r = json(&map_session(&dir, &["--json"]));
    assert_eq!(r["lines_from"], "the track's turns");
    assert_eq!(r["strips"].as_str().unwrap(), "G".repeat(21), "{r}");
    assert_eq!(r["frame"]["epsg"], 32633);
    assert_eq!(r["positions_limit"], false);
    let left = &r["left_out"];
    eprintln!("left out: {left}, mapped {}", r["mapped"]);
    assert!(left["off_line"].as_u64().unwrap() > 0, "{left}");
    let targets = r["targets"].as_array().unwrap();
    let sigmas = r["target_position_sigma_m"].as_array().unwrap();
    assert_eq!(targets.len(), 3, "{r}");
    for (x, y, depth, _) in CLI_DIPOLES {
        let (err, t, s) = targets
            .iter()
            .zip(sigmas)
            .map(|(t, s)| {
                let (tx, ty) = plan_xy_of(t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap());
                ((tx - x).hypot(ty - y), t, s.as_f64().unwrap())
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        let d = t["depth_m"].as_f64().unwrap_or(f64::NAN);
        eprintln!(
            "session rtk: dipole ({x}, {y}) depth {depth}: found {err:.3} m away, depth {d:.3} m ({:.1} %), σ {s:.3} m",
            100.0 * (d - depth).abs() / depth
        );
        assert!(err <= 0.1, "{t}");
        assert!((d - depth).abs() / depth <= 0.15, "{t}");
        assert!(s < 0.05, "{t}");
        assert!(
            t["lat"]
                .as_f64()
                .is_some_and(|l| (l - 59.8586).abs() < 0.001)
        );
    }
}

#[test]
fn fixes_lost_mid_walk_leave_their_samples_out_and_say_which_lines() {
    let root = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 5);
    let (mut fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    // 8 s without a fix on the walk's seventh line or so, and 10 s of autonomous fixes later.
    fixes.retain(|f| !(80.0..88.0).contains(&f.t));
    for f in fixes.iter_mut().filter(|f| (150.0..160.0).contains(&f.t)) {
        f.quality = FixQuality::Autonomous;
        f.sigma_m = Some(1.5);
    }
    let dir = root.path().join("session");
    write_session(&dir, &survey_samples(&survey), &fixes);
    let o = map_session(&dir, &[]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(said.contains("without a mappable fix, left out"), "{said}");
    let r = json(&map_session(&dir, &["--json"]));
    let left = &r["left_out"];
    eprintln!("left out: {left}; strips {}", r["strips"]);
    // 8 s at 250 Hz without a fix (less what fell in a turn), 10 s of fixes worse than 0.1 m.
    assert!(left["no_fix"].as_u64().unwrap() >= 1500, "{left}");
    assert!(left["not_mappable"].as_u64().unwrap() >= 2000, "{left}");
    assert!(r["strips"].as_str().unwrap().contains('g'), "{r}");
    // The dropout is named with the lines about it.
    let d = r["dropouts"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["samples"].as_u64().unwrap() >= 1500)
        .expect("the 8 s dropout");
    assert!(
        (79.5..81.0).contains(&d["from_s"].as_f64().unwrap()) && d["after_line"].is_u64(),
        "{d}"
    );
    assert!(said.contains("no fix 79."), "{said}");
    assert_eq!(r["targets"].as_array().unwrap().len(), 3, "{r}");
}

/// `n` samples at 250 Hz of a sensor held still.
fn steady_samples(n: usize) -> Vec<Sample> {
    (0..n)
        .map(|k| Sample {
            t: k as f64 / 250.0,
            raw: [20_000.0, 1_000.0, 45_000.0],
        })
        .collect()
}

/// `n` fixes at 5 Hz of a receiver standing at `(x, y)` m in the simulator's frame.
fn fixes_standing_at(
    n: usize,
    (x_m, y_m): (f64, f64),
    quality: FixQuality,
    hdop: Option<f64>,
    sigma_m: Option<f64>,
) -> Vec<Fix> {
    let (lat_deg, lon_deg) = sim_frame().to_latlon(x_m, y_m);
    (0..n)
        .map(|k| Fix {
            t: k as f64 * 0.2,
            utc_s: Some(k as f64 * 0.2),
            lat_deg,
            lon_deg,
            x_m,
            y_m,
            quality,
            hdop,
            sigma_m,
        })
        .collect()
}

#[test]
fn a_session_whose_receiver_never_had_a_fix_is_refused_naming_its_positions() {
    let root = tempfile::tempdir().unwrap();
    let samples = steady_samples(2500);
    let no_fix = fixes_standing_at(50, (0.0, 0.0), FixQuality::Invalid, None, None);
    for (name, fixes) in [("none", &no_fix[..]), ("empty", &[][..])] {
        let dir = root.path().join(name);
        write_session(&dir, &samples, fixes);
        let o = map_session(&dir, &[]);
        assert_fails_saying(&o, &dir.join("positions.csv").display().to_string());
        assert_fails_saying(&o, "no GNSS fix");
        assert_eq!(
            String::from_utf8_lossy(&o.stderr).trim().lines().count(),
            1,
            "{}",
            text(&o)
        );
    }
}

/// Where the dipoles were found, each (error m, depth m), nearest first, from a `--json` report.
fn found(r: &serde_json::Value) -> Vec<(f64, f64)> {
    let targets = r["targets"].as_array().expect("targets");
    CLI_DIPOLES
        .iter()
        .map(|&(x, y, _, _)| {
            targets
                .iter()
                .map(|t| {
                    let (tx, ty) = plan_xy_of(t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap());
                    (
                        (tx - x).hypot(ty - y),
                        t["depth_m"].as_f64().unwrap_or(f64::NAN),
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("a target")
        })
        .collect()
}

#[test]
fn the_recorded_antenna_offset_and_latency_carry_the_fixes_to_the_sensor() {
    let root = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 11);
    let (fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    let antenna = antenna_fixes(&fixes, 0.5, 0.3);
    let samples = survey_samples(&survey);
    let (told, untold) = (root.path().join("told"), root.path().join("untold"));
    let receiver = GnssMeta {
        antenna_offset_along_m: 0.5,
        latency_s: 0.3,
        ..GnssMeta::default()
    };
    write_session_with(&told, &samples, &antenna, receiver);
    write_session(&untold, &samples, &antenna);
    let o = map_session(&told, &["--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let with = found(&json(&o));
    let without = found(&json(&map_session(&untold, &["--json"])));
    eprintln!("antenna 0.5 m behind, 0.3 s late: told {with:?}, not told {without:?}");
    for ((err, _), (err_untold, _)) in with.iter().zip(&without) {
        assert!(*err <= 0.1, "{with:?}");
        assert!(*err_untold > 0.3, "{without:?}");
    }
}

#[test]
fn autonomous_fixes_alone_are_refused_in_one_line_unless_their_sigma_is_allowed() {
    let root = tempfile::tempdir().unwrap();
    let dir = gnss_session(root.path(), "autonomous", 11);
    let o = map_session(&dir, &[]);
    assert_fails_saying(&o, &dir.display().to_string());
    assert_fails_saying(&o, "too little of the walk is positioned");
    assert_fails_saying(&o, "--gnss-max-sigma");
    assert_eq!(String::from_utf8_lossy(&o.stderr).trim().lines().count(), 1);
    let o = map_session(&dir, &["--gnss-max-sigma", "3", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["positions_limit"], true, "{r}");
    let sigmas: Vec<f64> = r["target_position_sigma_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_f64().unwrap())
        .collect();
    eprintln!(
        "autonomous session: {} targets, σ {sigmas:?}, lines {}",
        sigmas.len(),
        r["strips"]
    );
    assert!(!sigmas.is_empty());
    assert!(sigmas.iter().all(|s| (s - 1.5).abs() < 0.01), "{sigmas:?}");
}

#[test]
fn a_session_with_a_receiver_but_no_positions_is_refused_naming_what_is_missing() {
    let root = tempfile::tempdir().unwrap();
    let dir = gnss_session(root.path(), "rtk", 13);
    std::fs::remove_file(dir.join("positions.csv")).unwrap();
    // It said "no [plan]: no walk was started in this session".
    let o = map_session(&dir, &[]);
    assert_fails_saying(
        &o,
        "no positions.csv to map the walk by though session.toml names a receiver ([gnss])",
    );
}

#[test]
fn a_positions_file_with_bytes_that_are_not_text_is_refused_naming_the_line() {
    let root = tempfile::tempdir().unwrap();
    let dir = gnss_session(root.path(), "rtk", 17);
    let p = dir.join("positions.csv");
    let text = std::fs::read(&p).unwrap();
    let mut damaged = text[..text.iter().position(|&b| b == b'\n').unwrap() + 1].to_vec();
    damaged.extend_from_slice(b"0.1,0.1,\xFF\xFE,garbage\n");
    damaged.extend_from_slice(&text[damaged.len() - 20..]);
    std::fs::write(&p, damaged).unwrap();
    // It said "stream did not contain valid UTF-8".
    let o = map_session(&dir, &[]);
    assert_fails_saying(&o, "positions.csv, line 2: bytes that are not UTF-8 text");
}

/// Maps `dir` held (`--in-memory`) and in two passes (`--bounded`) with `extra`, and checks
/// the two reports say the same: the walk's counts, lines and notes exactly; the spacing, the
/// grid's cell and σ to the mm; the targets' count, and each within 0.05 m of the held one's
/// (a target no dipole was fitted to lies on the grid's peak node: within one cell).
fn held_and_bounded_agree(dir: &Path, extra: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let with = |how: &str| {
        let mut a = vec![how, "--json"];
        a.extend_from_slice(extra);
        let o = map_session(dir, &a);
        assert!(o.status.success(), "{how}: {}", text(&o));
        json(&o)
    };
    let (held, bounded) = (with("--in-memory"), with("--bounded"));
    for key in [
        "samples",
        "lines_from",
        "strips",
        "lines",
        "mapped",
        "left_out",
        "dropouts",
        "frame",
        "crs",
        "positions_limit",
        "warnings",
        "diurnal_range_nt",
    ] {
        assert_eq!(held[key], bounded[key], "{key}: held vs bounded");
    }
    assert_eq!(
        held["background"]["absolute"],
        bounded["background"]["absolute"]
    );
    let close = |key: &str, tol: f64| {
        let (a, b) = (held[key].as_f64(), bounded[key].as_f64());
        assert!(
            matches!((a, b), (Some(a), Some(b)) if (a - b).abs() <= tol),
            "{key}: held {a:?}, bounded {b:?}"
        );
    };
    close("line_spacing_m", 1e-3);
    close("sigma_m", 1e-3);
    // From the sketches and the sub-cells: near, not equal (said, not checked).
    for key in ["spikes", "noise_sigma_nt", "threshold_nt"] {
        eprintln!("{key}: held {}, bounded {}", held[key], bounded[key]);
    }
    eprintln!(
        "background median: held {}, bounded {}",
        held["background"]["median"], bounded["background"]["median"]
    );
    let cell_m = held["grid"]["cell_m"].as_f64().unwrap();
    assert_eq!(held["grid"]["cell_m"], bounded["grid"]["cell_m"]);
    let (ht, bt) = (
        held["targets"].as_array().unwrap(),
        bounded["targets"].as_array().unwrap(),
    );
    assert_eq!(ht.len(), bt.len(), "targets: held {ht:?}\nbounded {bt:?}");
    let xy = |t: &serde_json::Value| (t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap());
    let (hs, bs) = (
        held["target_position_sigma_m"].as_array().unwrap(),
        bounded["target_position_sigma_m"].as_array().unwrap(),
    );
    for (t, s) in bt.iter().zip(bs) {
        let (x, y) = xy(t);
        let (d, k) = ht
            .iter()
            .enumerate()
            .map(|(k, h)| ((xy(h).0 - x).hypot(xy(h).1 - y), k))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        eprintln!(
            "bounded target ({x:.3}, {y:.3}) {d:.3} m from the held one, σ {s} against {}",
            hs[k]
        );
        let fitted = t["depth_m"].is_f64() && ht[k]["depth_m"].is_f64();
        let tol = if fitted { 0.05 } else { cell_m.max(0.05) };
        assert!(d <= tol + 1e-9, "{t} vs {}", ht[k]);
        assert!(
            (s.as_f64().unwrap() - hs[k].as_f64().unwrap()).abs() < 1e-3,
            "{s} vs {}",
            hs[k]
        );
    }
    (held, bounded)
}

#[test]
fn a_session_mapped_in_two_passes_says_what_the_held_map_says() {
    let root = tempfile::tempdir().unwrap();
    let dir = gnss_session(root.path(), "rtk", 11);
    let (held, _) = held_and_bounded_agree(&dir, &[]);
    assert_eq!(held["targets"].as_array().unwrap().len(), 3, "{held}");
    // `grid` (no levelling, no despiking) alike.
    for how in ["--in-memory", "--bounded"] {
        let g = run(&["grid", dir.to_str().unwrap(), how]);
        assert!(g.status.success(), "{how}: {}", text(&g));
        assert!(text(&g).contains("lines found from the track's turns"));
    }
    // Dropouts and autonomous stretches: the same left out, the same notes.
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 5);
    let (mut fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    fixes.retain(|f| !(80.0..88.0).contains(&f.t));
    for f in fixes.iter_mut().filter(|f| (150.0..160.0).contains(&f.t)) {
        f.quality = FixQuality::Autonomous;
        f.sigma_m = Some(1.5);
    }
    let lost = root.path().join("lost");
    write_session(&lost, &survey_samples(&survey), &fixes);
    let (held, _) = held_and_bounded_agree(&lost, &[]);
    assert!(!held["dropouts"].as_array().unwrap().is_empty(), "{held}");
    assert!(held["strips"].as_str().unwrap().contains('g'), "{held}");
    // Autonomous fixes allowed by their σ: the positions limit the map, both ways.
    let auto = gnss_session(root.path(), "autonomous", 11);
    let (held, _) = held_and_bounded_agree(&auto, &["--gnss-max-sigma", "3"]);
    assert_eq!(held["positions_limit"], true, "{held}");
}

#[test]
fn the_two_pass_map_refuses_what_the_held_map_refuses() {
    let root = tempfile::tempdir().unwrap();
    // Autonomous fixes without --gnss-max-sigma: too little positioned, in one line.
    let dir = gnss_session(root.path(), "autonomous", 11);
    let held = map_session(&dir, &["--in-memory"]);
    let bounded = map_session(&dir, &["--bounded"]);
    for o in [&held, &bounded] {
        assert_fails_saying(o, "too little of the walk is positioned");
        assert_fails_saying(o, "--gnss-max-sigma");
        assert_eq!(String::from_utf8_lossy(&o.stderr).trim().lines().count(), 1);
    }
    assert_eq!(held.stderr, bounded.stderr);
    // A walk that stands still: nothing on a line.
    let samples = steady_samples(5000);
    let standing = fixes_standing_at(100, (1.0, 1.0), FixQuality::RtkFixed, Some(0.7), Some(0.02));
    let still = root.path().join("still");
    write_session(&still, &samples, &standing);
    let held = map_session(&still, &["--in-memory"]);
    let bounded = map_session(&still, &["--bounded"]);
    assert_fails_saying(&bounded, "too little of the walk is positioned");
    assert_fails_saying(&bounded, "standing");
    assert_eq!(held.stderr, bounded.stderr, "{}", text(&bounded));
}

/// A stretch without a fix before the first line or after the last is said as such ("before
/// line 1", "after line 8"), never as "after line -".
#[test]
fn a_stretch_without_a_fix_at_either_end_names_only_the_line_beside_it() {
    use crate::support::cmd::{run, text};
    use crate::support::gnss_walk::{WalkSpec, headless_walk};
    let d = crate::support::tmp::tmp();
    let dir = headless_walk(d.path(), &WalkSpec::rtk(4, 5.0));
    let o = run(&[
        "map".to_string(),
        dir.display().to_string(),
        "--uncalibrated".into(),
    ]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(said.contains("  no fix "), "{said}");
    assert!(!said.contains("line -"), "{said}");
}

/// Seen: a headless session whose sensor sent nothing for 5 s mid-line (the receiver kept
/// giving fixes, so the walk's line went on) mapped 100 % filled and said nothing: the grid
/// filled the hole in from the lines beside it. A planned walk says such a hole ("strip 3 has
/// no samples for 4.2 m along it"); the walk by its positions says it too, by where (its ends'
/// eastings and northings) and when, and leaves its cells empty, held and bounded alike.
#[test]
fn a_sensor_lost_mid_line_is_a_hole_said_by_place_and_time_and_left_empty() {
    use crate::support::gnss_session::survey_rows;
    let root = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 11);
    let fixes = crate::support::gnss::log_fixes(&log);
    let rows = survey_rows(&survey);
    // 5 s lost on the eleventh strip, from 3.5 s after its start: the receiver goes on.
    let (a, _) = rows.strips[10];
    let lost = (a + 3.5, a + 8.5);
    let holed: Vec<Sample> = rows
        .samples
        .iter()
        .copied()
        .filter(|s| s.t < lost.0 || s.t > lost.1)
        .collect();
    let (whole, holey) = (root.path().join("whole"), root.path().join("holed"));
    write_session(&whole, &rows.samples, &fixes);
    write_session(&holey, &holed, &fixes);
    let holes_of = |r: &serde_json::Value| -> Vec<String> {
        r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|w| w.as_str())
            .filter(|w| w.contains("no samples for"))
            .map(String::from)
            .collect()
    };
    let filled = |r: &serde_json::Value| r["grid"]["filled_pct"].as_f64().unwrap();
    let (wh, _) = held_and_bounded_agree(&whole, &[]);
    assert!(holes_of(&wh).is_empty(), "{:?}", holes_of(&wh));
    let (held, bounded) = held_and_bounded_agree(&holey, &[]);
    for (how, r) in [("held", &held), ("bounded", &bounded)] {
        let said = holes_of(r);
        eprintln!(
            "{how}: {said:?}; {:.1} % filled, whole {:.1} %",
            filled(r),
            filled(&wh)
        );
        assert_eq!(said.len(), 1, "{how}: {said:?}");
        let s = &said[0];
        assert!(
            s.starts_with("line 11 has no samples for 4.")
                || s.starts_with("line 11 has no samples for 5."),
            "{s}"
        );
        // When: the stretch's times, to the tenth of a second.
        let when = format!("{:.1}–{:.1} s", lost.0, lost.1);
        assert!(
            s.contains(&when) || s.contains(&format!("{:.1}–", lost.0 - 0.1)),
            "{when}: {s}"
        );
        // Where: its ends' eastings and northings.
        assert!(s.contains(" E ") && s.contains(" N "), "{s}");
        // The map leaves it empty: about 5 m × 0.5 m of a 10.5 m × 12 m walk.
        assert!(
            filled(r) < filled(&wh) - 1.0,
            "{how}: {} vs {}",
            filled(r),
            filled(&wh)
        );
    }
}
