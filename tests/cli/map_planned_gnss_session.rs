//! `map SESSION_DIR` / `grid SESSION_DIR` of a *planned* session with positions — the TUI's
//! day with a receiver (its own `positions.csv`), or a planned session given `--gnss FILE` —
//! held (`--in-memory`) and in two bounded passes (`--bounded`): the same samples, strips,
//! choice per strip (GNSS or pace), σ, warnings and refusals, the targets within 0.05 m.
//! The simulator's survey of three dipoles with its receiver is written as such a session (a
//! `[plan]`, the walk's start and each strip's events as the TUI logs them, the samples and the
//! fixes) with the library's writers. A recording given its receiver's log (`map FILE --gnss
//! LOG`) goes the same way.

use crate::support::cmd::{fluxmap, json, run_no_color as run, text};
use crate::support::gnss::{CLI_DIPOLES, CLI_PLAN, cli_plan, sim_frame, simulate_survey_with_gnss};
use crate::support::gnss_session::{PlannedWalk, survey_rows, write_gnss_session};
use fluxmap::io::gnss::read_nmea_log;
use fluxmap::io::session::GnssMeta;
use fluxmap::survey::gnss_track::{Fix, FixQuality};
use std::path::{Path, PathBuf};

/// The simulator's survey of [`CLI_DIPOLES`] with its `grade` receiver as a planned session
/// `name` under `root`: its fixes edited by `edit`, written to its own `positions.csv` when
/// `own_positions` (else only `[gnss]` names a receiver). Returns the session and the
/// receiver's NMEA log.
fn planned_session(
    root: &Path,
    name: &str,
    grade: &str,
    own_positions: bool,
    edit: impl FnOnce(&mut Vec<Fix>),
) -> (PathBuf, PathBuf) {
    planned_session_with(root, name, grade, own_positions, true, edit)
}

/// [`planned_session`], its strips' ends naming their starts (`ends_name_starts`: the strips
/// are then taken by their markers) or not (found again by the heading, on the bounded path
/// from its 100 Hz sketch).
fn planned_session_with(
    root: &Path,
    name: &str,
    grade: &str,
    own_positions: bool,
    ends_name_starts: bool,
    edit: impl FnOnce(&mut Vec<Fix>),
) -> (PathBuf, PathBuf) {
    let (survey, log) = simulate_survey_with_gnss(root, grade, 11);
    let (mut fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    edit(&mut fixes);
    let rows = survey_rows(&survey);
    assert_eq!(rows.strips.len(), 21, "the simulator's strips");
    let dir = root.join(name);
    let plan = cli_plan();
    write_gnss_session(
        &dir,
        250.0,
        &rows.samples,
        own_positions.then_some(&fixes[..]),
        GnssMeta::default(),
        Some(PlannedWalk {
            plan: &plan,
            strips: &rows.strips,
            ends_name_starts,
        }),
    );
    (dir, log)
}

/// The line a bounded map's first pass prints on stderr with `FLUXMAP_MAP_STAGES` set: how a
/// test knows the bounded path ran (the held one prints none).
const BOUNDED_STAGE: &str = "stage pass 1";

/// `command` of `dir` held or bounded (`how`), with `extra`; a bounded run is checked to have
/// taken the bounded path (`FLUXMAP_MAP_STAGES` set, its stage lines then left out of stderr).
fn remap(command: &str, dir: &Path, how: &str, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> = vec![command.into(), dir.display().to_string(), how.into()];
    if command == "map" {
        args.push("--uncalibrated".into());
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    if how != "--bounded" {
        return run(&args);
    }
    let mut o = fluxmap(&args)
        .env("NO_COLOR", "1")
        .env("FLUXMAP_MAP_STAGES", "1")
        .output()
        .expect("run fluxmap");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        stderr.contains(BOUNDED_STAGE),
        "{command} {how} {extra:?}: the bounded path did not run: {}",
        text(&o)
    );
    o.stderr = stderr
        .lines()
        .filter(|l| !l.starts_with("stage "))
        .map(|l| format!("{l}\n"))
        .collect::<String>()
        .into_bytes();
    o
}

/// `command` (`map` or `grid`) of `dir` with `extra`, held and bounded: the two JSON reports,
/// checked to say the same — samples, rows left out, strips, warnings and the GNSS branch's
/// choice per strip exactly; σ and the pace fit to the mm; as many targets, each within
/// 0.05 m of the held one's, its σ from the positions to the mm.
fn held_and_bounded_agree(
    command: &str,
    dir: &Path,
    extra: &[&str],
) -> (serde_json::Value, serde_json::Value) {
    let with = |how: &str| {
        let mut a = vec!["--json"];
        a.extend_from_slice(extra);
        let o = remap(command, dir, how, &a);
        assert!(o.status.success(), "{command} {how}: {}", text(&o));
        json(&o)
    };
    let (held, bounded) = (with("--in-memory"), with("--bounded"));
    for key in [
        "samples",
        "rows_left_out",
        "strips_found",
        "strips_planned",
        "warnings",
    ] {
        assert_eq!(held[key], bounded[key], "{command} {key}: held vs bounded");
    }
    let (hg, bg) = (&held["gnss"], &bounded["gnss"]);
    assert!(hg.is_object(), "{command}: positioned by GNSS: {held}");
    for key in [
        "file",
        "frame",
        "nmea",
        "fixes",
        "strips",
        "strips_by_gnss",
        "positions_limit",
    ] {
        assert_eq!(hg[key], bg[key], "{command} gnss.{key}: held vs bounded");
    }
    let close = |a: &serde_json::Value, b: &serde_json::Value, what: &str| {
        assert!(
            match (a.as_f64(), b.as_f64()) {
                (Some(a), Some(b)) => (a - b).abs() <= 1e-3,
                _ => a == b,
            },
            "{command} {what}: held {a}, bounded {b}"
        );
    };
    close(&hg["sigma_m"], &bg["sigma_m"], "gnss.sigma_m");
    close(
        &hg["pace_fit_rms_m"],
        &bg["pace_fit_rms_m"],
        "gnss.pace_fit_rms_m",
    );
    assert_eq!(held["grid"]["cell_m"], bounded["grid"]["cell_m"]);
    // Where the positions limit the map (σ over half a cell: autonomous fixes allowed), the
    // points placed by them scatter and cross; folded into sub-cells they move the grid's weak
    // peaks, where no dipole is fitted: those are said, not compared. Every other target is.
    let limited = hg["positions_limit"] == true;
    let compared = |r: &serde_json::Value| -> Vec<(serde_json::Value, serde_json::Value)> {
        let ts = r["targets"].as_array().unwrap();
        let sigmas = r["gnss"]["targets"].as_array().unwrap();
        ts.iter()
            .zip(sigmas)
            .filter(|(t, _)| !limited || t["depth_m"].is_f64())
            .map(|(t, s)| (t.clone(), s.clone()))
            .collect()
    };
    let (ht, bt) = (compared(&held), compared(&bounded));
    if limited {
        eprintln!(
            "{command}: positions limit the map; grid peaks without a fit: held {}, bounded {}",
            held["targets"].as_array().unwrap().len() - ht.len(),
            bounded["targets"].as_array().unwrap().len() - bt.len()
        );
    }
    assert_eq!(
        ht.len(),
        bt.len(),
        "{command} targets: held {}\nbounded {}",
        held["targets"],
        bounded["targets"]
    );
    let xy = |t: &serde_json::Value| (t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap());
    for (t, s) in &bt {
        let (x, y) = xy(t);
        let (d, k) = ht
            .iter()
            .enumerate()
            .map(|(k, h)| ((xy(&h.0).0 - x).hypot(xy(&h.0).1 - y), k))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        let hs = &ht[k].1;
        eprintln!(
            "{command}: bounded target ({x:.3}, {y:.3}) {d:.3} m from the held one, σ {} against {}",
            s["position_sigma_m"], hs["position_sigma_m"]
        );
        assert!(d <= 0.05, "{command}: {t} vs {}", ht[k].0);
        close(
            &s["position_sigma_m"],
            &hs["position_sigma_m"],
            "a target's position_sigma_m",
        );
    }
    (held, bounded)
}

#[test]
fn a_planned_session_with_its_own_positions_maps_the_same_held_and_bounded() {
    let root = tempfile::tempdir().unwrap();
    let (dir, _) = planned_session(root.path(), "rtk", "rtk", true, |_| {});
    for command in ["map", "grid"] {
        let (held, _) = held_and_bounded_agree(command, &dir, &[]);
        assert_eq!(held["strips_found"], 21, "{held}");
        assert_eq!(
            held["gnss"]["strips"].as_str().unwrap(),
            "G".repeat(21),
            "{held}"
        );
        if command == "map" {
            assert_eq!(
                held["targets"].as_array().unwrap().len(),
                CLI_DIPOLES.len(),
                "{held}"
            );
        }
    }
}

#[test]
fn a_planned_session_whose_strips_are_found_by_the_heading_maps_the_same_both_ways() {
    let root = tempfile::tempdir().unwrap();
    let (dir, _) = planned_session_with(root.path(), "heading", "rtk", true, false, |_| {});
    for command in ["map", "grid"] {
        let (held, _) = held_and_bounded_agree(command, &dir, &[]);
        assert_eq!(held["strips_found"], 21, "{held}");
    }
}

#[test]
fn dropouts_and_autonomous_stretches_put_the_same_strips_by_pace_both_ways() {
    let root = tempfile::tempdir().unwrap();
    let (dir, _) = planned_session(root.path(), "lost", "rtk", true, |fixes| {
        fixes.retain(|f| !(80.0..88.0).contains(&f.t));
        for f in fixes.iter_mut().filter(|f| (150.0..160.0).contains(&f.t)) {
            f.quality = FixQuality::Autonomous;
            f.sigma_m = Some(1.5);
        }
    });
    for command in ["map", "grid"] {
        let (held, _) = held_and_bounded_agree(command, &dir, &[]);
        let choice = held["gnss"]["strips"].as_str().unwrap();
        assert!(choice.matches('P').count() >= 2, "{command}: {choice}");
    }
    // Autonomous fixes throughout: every strip by pace, laid onto the track; and the same
    // fixes allowed by their σ: every strip by GNSS, the positions limiting the map.
    let (auto, _) = planned_session(root.path(), "auto", "autonomous", true, |_| {});
    let (held, _) = held_and_bounded_agree("map", &auto, &[]);
    assert_eq!(held["gnss"]["strips_by_gnss"], 0, "{held}");
    let (held, _) = held_and_bounded_agree("map", &auto, &["--gnss-max-sigma", "3"]);
    assert_eq!(held["gnss"]["positions_limit"], true, "{held}");
}

#[test]
fn a_planned_session_given_its_receivers_log_maps_the_same_held_and_bounded() {
    let root = tempfile::tempdir().unwrap();
    let (dir, log) = planned_session(root.path(), "no-positions", "rtk", false, |_| {});
    let (held, _) = held_and_bounded_agree("map", &dir, &["--gnss", log.to_str().unwrap()]);
    assert_eq!(held["gnss"]["strips_by_gnss"], 21, "{held}");
    // Without the log: a receiver named but no positions.csv, mapped by pace, said both ways.
    let with = |how: &str| {
        let o = remap("map", &dir, how, &["--json"]);
        assert!(o.status.success(), "{how}: {}", text(&o));
        json(&o)
    };
    let (held, bounded) = (with("--in-memory"), with("--bounded"));
    assert!(
        held["warnings"].to_string().contains("no positions.csv"),
        "{held}"
    );
    assert_eq!(held["warnings"], bounded["warnings"]);
    assert_eq!(held["targets"].as_array().unwrap().len(), 3, "{held}");
    assert_eq!(
        held["targets"].as_array().unwrap().len(),
        bounded["targets"].as_array().unwrap().len()
    );
}

#[test]
fn the_bounded_map_refuses_what_the_held_map_refuses() {
    let root = tempfile::tempdir().unwrap();
    // Fixes that end before the strips: no strip by GNSS nor by pace laid onto the track.
    let (dir, _) = planned_session(root.path(), "early", "rtk", true, |fixes| {
        fixes.retain(|f| f.t < 2.0);
    });
    let held = remap("map", &dir, "--in-memory", &[]);
    let bounded = remap("map", &dir, "--bounded", &[]);
    for o in [&held, &bounded] {
        assert!(!o.status.success(), "{}", text(o));
        assert!(
            text(o).contains("no strip has a fix along it"),
            "{}",
            text(o)
        );
    }
    assert_eq!(held.stderr, bounded.stderr);
    // A receiver that never had a fix.
    let (dir, _) = planned_session(root.path(), "never", "rtk", true, |fixes| {
        for f in fixes.iter_mut() {
            f.quality = FixQuality::Invalid;
        }
    });
    let held = remap("map", &dir, "--in-memory", &[]);
    let bounded = remap("map", &dir, "--bounded", &[]);
    assert!(!held.status.success(), "{}", text(&held));
    assert_eq!(held.stderr, bounded.stderr, "{}", text(&bounded));
}

#[test]
fn a_recording_given_its_receivers_log_maps_the_same_held_and_bounded() {
    let root = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 11);
    let mut extra = vec!["--gnss", log.to_str().unwrap()];
    extra.extend(CLI_PLAN.split_whitespace());
    let (held, _) = held_and_bounded_agree("map", &survey, &extra);
    assert_eq!(held["gnss"]["strips_by_gnss"], 21, "{held}");
    assert_eq!(
        held["targets"].as_array().unwrap().len(),
        CLI_DIPOLES.len(),
        "{held}"
    );
}

/// Seen on main: one fix 10 km off in a planned session's own positions.csv made `map` refuse
/// "grid too large". It is screened, held and bounded alike, counted once, and the targets are
/// the clean session's within 0.05 m.
#[test]
fn one_fix_ten_km_away_is_screened_the_same_held_and_bounded() {
    let root = tempfile::tempdir().unwrap();
    let (clean, _) = planned_session(root.path(), "clean", "rtk", true, |_| {});
    let (dir, _) = planned_session(root.path(), "jump", "rtk", true, |fixes| {
        let at = fixes.len() / 2;
        fixes[at] = crate::support::gnss::moved(&fixes[at], 7_000.0, 7_000.0);
    });
    let (want, _) = held_and_bounded_agree("map", &clean, &[]);
    let (held, bounded) = held_and_bounded_agree("map", &dir, &[]);
    for r in [&held, &bounded] {
        assert_eq!(r["gnss"]["screened"]["jumps"], 1, "{}", r["gnss"]);
        assert_eq!(r["gnss"]["screened"], held["gnss"]["screened"]);
        assert_eq!(r["gnss"]["strips"], want["gnss"]["strips"]);
        assert!(
            r["warnings"]
                .to_string()
                .contains("1 fix screened as a jump"),
            "{}",
            r["warnings"]
        );
        let (got, truth) = (
            crate::support::cmd::targets_xy(r),
            crate::support::cmd::targets_xy(&want),
        );
        assert_eq!(got.len(), truth.len(), "{got:?} vs {truth:?}");
        for p in &got {
            let d = truth
                .iter()
                .map(|q| (q.0 - p.0).hypot(q.1 - p.1))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= 0.05, "a target moved {d:.3} m: {got:?} vs {truth:?}");
        }
    }
}

/// Seen: the report of a planned session with its own positions said the strips were all
/// positioned by GNSS ("GGGG…") and then, of a strip cut short, "positioned by pace from its
/// start": both of one strip. The report now says per strip how it was positioned and why, the
/// cut-short strip by GNSS as it was, and a strip without fixes by pace with its reason.
#[test]
fn each_strip_is_said_positioned_as_it_was_and_why() {
    let root = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 11);
    let (mut fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    let rows = survey_rows(&survey);
    let mut strips = rows.strips.clone();
    // The last strip ended after 5 s of its 12 (a stretch walked after a pause): cut short.
    strips[20].1 = strips[20].0 + 5.0;
    // No fix along the ninth strip: by pace, laid onto the track.
    let (a, b) = strips[8];
    fixes.retain(|f| !(a - 0.5..b + 0.5).contains(&f.t));
    let dir = root.path().join("cut");
    let plan = cli_plan();
    write_gnss_session(
        &dir,
        250.0,
        &rows.samples,
        Some(&fixes),
        GnssMeta::default(),
        Some(PlannedWalk {
            plan: &plan,
            strips: &strips,
            ends_name_starts: true,
        }),
    );
    let o = remap("map", &dir, "--in-memory", &[]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    let choice = format!("{}P{}G", "G".repeat(8), "G".repeat(11));
    assert!(
        said.contains(&format!("(G: GNSS, P: pace): {choice}")),
        "{said}"
    );
    // The cut-short strip was placed by GNSS: never "by pace" of it.
    let of_21: Vec<&str> = said.lines().filter(|l| l.contains("strip 21 ")).collect();
    assert!(!of_21.is_empty(), "{said}");
    for l in &of_21 {
        assert!(!l.contains("by pace"), "{l}");
    }
    assert!(
        of_21
            .iter()
            .any(|l| l.contains("cut short") && l.contains("by GNSS")),
        "{of_21:?}"
    );
    // The strip by pace, with why.
    let of_9: Vec<&str> = said.lines().filter(|l| l.contains("strip 9 ")).collect();
    assert!(
        of_9.iter()
            .any(|l| l.contains("by pace") && l.contains("mappable fix")),
        "{said}"
    );
    // Held and bounded say the same, per strip in the JSON too.
    let (held, _) = held_and_bounded_agree("map", &dir, &[]);
    let per = held["gnss"]["per_strip"]
        .as_array()
        .expect("gnss.per_strip");
    assert_eq!(per.len(), 21, "{per:?}");
    assert_eq!(per[8]["by"], "pace", "{}", per[8]);
    assert_eq!(per[20]["by"], "gnss", "{}", per[20]);
    assert_eq!(per[20]["cut_short"], true, "{}", per[20]);
}

/// Seen: a session whose receiver died as the walk began (its fixes end 2 s into strip 1) was
/// mapped wholly by pace, laid onto that scrap of track, and the report said "GNSS σ 0.028 m" —
/// the dead receiver's figure, of fixes no strip was placed by. The position quality said is
/// now that of how each strip was placed: no GNSS σ without a strip by GNSS, the pace's fit
/// for the strips by pace, held and bounded alike.
#[test]
fn a_receiver_dead_before_the_walk_gives_no_gnss_sigma_to_a_map_by_pace() {
    let root = tempfile::tempdir().unwrap();
    let (survey, log) = simulate_survey_with_gnss(root.path(), "rtk", 11);
    let (mut fixes, _, _, _) =
        read_nmea_log(&std::fs::read_to_string(&log).unwrap(), Some(sim_frame()));
    let rows = survey_rows(&survey);
    let died_t = rows.strips[0].0 + 2.0;
    fixes.retain(|f| f.t < died_t);
    let dir = root.path().join("died");
    let plan = cli_plan();
    write_gnss_session(
        &dir,
        250.0,
        &rows.samples,
        Some(&fixes),
        GnssMeta::default(),
        Some(PlannedWalk {
            plan: &plan,
            strips: &rows.strips,
            ends_name_starts: true,
        }),
    );
    for how in ["--in-memory", "--bounded"] {
        let o = remap("map", &dir, how, &[]);
        let said = text(&o);
        assert!(o.status.success(), "{how}: {said}");
        assert!(said.contains(&"P".repeat(21)), "{how}: {said}");
        assert!(
            !said.contains("GNSS σ"),
            "{how}: the dead receiver's σ: {said}"
        );
        assert!(
            said.contains("no strip by GNSS: placed by pace, pace laid onto the track within"),
            "{how}: {said}"
        );
        let o = remap("map", &dir, how, &["--json"]);
        assert!(o.status.success(), "{how}: {}", text(&o));
        let r = json(&o);
        let g = &r["gnss"];
        assert_eq!(g["strips_by_gnss"], 0, "{how}: {g}");
        assert!(
            g["sigma_m"].is_null(),
            "{how}: gnss.sigma_m {}",
            g["sigma_m"]
        );
        assert_eq!(g["positions_limit"], false, "{how}: {g}");
        let rms = g["pace_fit_rms_m"].as_f64().expect("a pace fit");
        for s in g["per_strip"].as_array().unwrap() {
            assert_eq!(s["by"], "pace", "{how}: {s}");
            assert_eq!(s["sigma_m"].as_f64(), Some(rms), "{how}: {s}");
        }
    }
}
