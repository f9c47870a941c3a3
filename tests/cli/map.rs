//! `fluxmap map` and `fluxmap grid` run as a surveyor would, with good and bad input.

use crate::support::cmd::{argv, assert_fails_saying, json, run_no_color as run, text, words};
use crate::support::fixtures;
use crate::support::survey::{Walk, WalkOut};
use fluxmap::calib::{Calibration, Correction};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Output;

fn write_survey(path: &Path, out: &WalkOut, nan_rows: &[usize]) {
    let mut s = String::from("t,x,y,z,marker\n");
    let mut mk = out.markers.iter().peekable();
    for (i, smp) in out.samples.iter().enumerate() {
        let mut label = "";
        if let Some(m) = mk.peek()
            && m.index == i
        {
            label = if m.label.contains("start") {
                "strip_start"
            } else {
                "strip_end"
            };
            mk.next();
        }
        if nan_rows.contains(&i) {
            s.push_str(&format!(
                "{},NaN,{},{},{label}\n",
                smp.t, smp.raw[1], smp.raw[2]
            ));
        } else {
            s.push_str(&format!(
                "{:.5},{:.3},{:.3},{:.3},{label}\n",
                smp.t, smp.raw[0], smp.raw[1], smp.raw[2]
            ));
        }
    }
    std::fs::write(path, s).unwrap();
}

fn write_calibration(path: &Path, c: &Correction, field_nt: f64) {
    let cal = Calibration {
        sensor_model: "test".into(),
        sensor_serial: String::new(),
        created_utc: "2026-01-01T00:00:00Z".into(),
        method: "test".into(),
        normalize: "field".into(),
        ..fixtures::calibration("", "", c, field_nt)
    };
    std::fs::write(path, cal.to_toml_string().unwrap()).unwrap();
}

struct Fixture {
    dir: tempfile::TempDir,
    walk: Walk,
}

impl Fixture {
    fn new(walk: Walk, nan_rows: &[usize]) -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let out = walk.run();
        write_survey(&dir.path().join("survey.csv"), &out, nan_rows);
        write_calibration(&dir.path().join("cal.toml"), &out.correction, walk.field_nt);
        Fixture { dir, walk }
    }
    fn p(&self, name: &str) -> String {
        self.dir.path().join(name).display().to_string()
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn plan_args(&self) -> Vec<String> {
        vec![
            "--strips".into(),
            self.walk.strips.to_string(),
            "--spacing".into(),
            self.walk.spacing_m.to_string(),
            "--speed".into(),
            self.walk.speed_mps.to_string(),
            "--length".into(),
            self.walk.length_m.to_string(),
        ]
    }
    /// The words of `line`, a word `@name` standing for the file `name` of the fixture.
    fn args(&self, line: &str) -> Vec<OsString> {
        words(line)
            .into_iter()
            .map(|w| match w.strip_prefix('@') {
                Some(name) => self.path(name).into_os_string(),
                None => OsString::from(w),
            })
            .collect()
    }
    /// `fluxmap <line>` on the fixture's files.
    fn run(&self, line: &str) -> Output {
        run(&self.args(line))
    }
    /// `fluxmap map survey.csv <the walk's plan> <extra>`.
    fn map(&self, extra: &str) -> Output {
        let mut a = argv!["map", self.p("survey.csv")];
        a.extend(self.plan_args().into_iter().map(OsString::from));
        a.extend(self.args(extra));
        run(&a)
    }
}

fn read_targets(path: &Path) -> Vec<Vec<f64>> {
    let t = std::fs::read_to_string(path).unwrap();
    let mut lines = t.lines();
    assert_eq!(
        lines.next(),
        Some("x,y,amplitude_nt,depth_m,moment_am2,quality")
    );
    lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// How far the target nearest to (x, y) lies, m (∞ when there is none).
fn nearest_m(targets: &[Vec<f64>], x_m: f64, y_m: f64) -> f64 {
    targets
        .iter()
        .map(|t| (t[0] - x_m).hypot(t[1] - y_m))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn map_writes_grid_png_targets_and_points() {
    let f = Fixture::new(Walk::seeded(21), &[]);
    let o = f.map("--calibration @cal.toml --grid-out @map.asc --png @map.png --targets-out @targets.csv --points-out @pts.csv --ascii");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("21 strips found, 21 planned"), "{out}");
    assert!(out.contains('X') && out.contains("north up"), "{out}");
    let asc = std::fs::read_to_string(f.path("map.asc")).unwrap();
    assert!(asc.starts_with("ncols "), "{asc:.100}");
    assert!(asc.contains("NODATA_value -9999"));
    let png = std::fs::read(f.path("map.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let targets = read_targets(&f.path("targets.csv"));
    for d in &f.walk.dipoles {
        let best = nearest_m(&targets, d.x_m, d.y_m);
        assert!(
            best <= 0.25,
            "dipole at ({}, {}): nearest target {best} m\n{out}",
            d.x_m,
            d.y_m
        );
    }
    assert!(targets.len() <= 4, "{out}");
    let pts = std::fs::read_to_string(f.path("pts.csv")).unwrap();
    assert!(pts.starts_with("x,y,value_nt,strip,t\n"));

    // The points grid back with `fluxmap grid` to the same targets.
    let o = f.run("grid @pts.csv --x x --y y --value value_nt --cell 0.125 --grid-out @g.grd --format surfer --targets-out @t2.csv --json");
    let out2 = text(&o);
    assert!(o.status.success(), "{out2}");
    let v: serde_json::Value = json(&o);
    assert!(v["grid"]["nx"].as_u64().unwrap() > 10);
    assert!(
        std::fs::read_to_string(f.path("g.grd"))
            .unwrap()
            .starts_with("DSAA\n")
    );
    let t2 = read_targets(&f.path("t2.csv"));
    for d in &f.walk.dipoles {
        let best = nearest_m(&t2, d.x_m, d.y_m);
        assert!(best <= 0.25, "{out2}");
    }
}

#[test]
fn map_json_and_marker_segmentation() {
    let f = Fixture::new(Walk::seeded(22).with_strips(8), &[]);
    for seg in ["markers", "both"] {
        let o = f.map(&format!("--calibration @cal.toml --segment {seg} --json"));
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value = json(&o);
        assert_eq!(v["strips_found"], 8, "{seg}: {}", text(&o));
        assert_eq!(v["strips_planned"], 8);
    }
}

#[test]
fn fewer_strips_than_planned_still_maps_what_is_there() {
    let f = Fixture::new(
        Walk {
            walk_only: Some(12),
            seed: 23,
            ..Walk::default()
        },
        &[],
    );
    let o = f.map("--calibration @cal.toml --grid-out @m.asc --targets-out @t.csv");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("12 strips found but 21 planned"), "{out}");
    assert!(f.path("m.asc").exists());
    // The first two dipoles lie under the strips walked (x ≤ 5.5 m)…
    let t = read_targets(&f.path("t.csv"));
    let d = &f.walk.dipoles[0];
    assert!(
        t.iter().any(|t| (t[0] - d.x_m).hypot(t[1] - d.y_m) < 0.3),
        "{out}"
    );
}

/// Seen (a new user): a strip walked through an unplug and the turn after it took 28.9 s of a
/// 10 m plan at 1 m/s and swallowed the next; its samples were spread over the planned 10 m
/// and two false targets came out, the only warnings a hole and the next strip cut short.
#[test]
fn a_strip_far_longer_than_planned_is_said() {
    let f = Fixture::new(
        Walk {
            strips: 6,
            slow_strip: Some((2, 0.4)),
            seed: 25,
            ..Walk::default()
        },
        &[],
    );
    let o = f.map("--calibration @cal.toml --json");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    let said: Vec<String> = json(&o)["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect();
    let slow: Vec<&String> = said
        .iter()
        .filter(|w| w.contains("longer than planned"))
        .collect();
    assert_eq!(slow.len(), 1, "{said:#?}");
    assert!(slow[0].starts_with("strip 3 took 2."), "{}", slow[0]);
}

#[test]
fn a_strip_cut_short_is_reported_and_placed_by_pace() {
    let f = Fixture::new(
        Walk {
            strips: 6,
            walk_only: Some(6),
            last_strip_fraction: 0.5,
            seed: 24,
            ..Walk::default()
        },
        &[],
    );
    let o = f.map("--calibration @cal.toml --points-out @p.csv");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("strip 6 is cut short"), "{out}");
    // strip 6 walks down from y = 12 m: its points stay in 5.5..12 m
    let pts = std::fs::read_to_string(f.path("p.csv")).unwrap();
    let ys: Vec<f64> = pts
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(3) == Some("6"))
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(!ys.is_empty());
    let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(lo > 5.0 && lo < 6.5, "lowest y of the short strip {lo}");
}

#[test]
fn nan_rows_are_left_out_with_their_lines() {
    let f = Fixture::new(Walk::seeded(25).with_strips(6), &[100, 2000, 2001]);
    let o = f.map("--calibration @cal.toml --grid-out @m.asc");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains(":102:"), "line of the first NaN row: {out}");
    assert!(out.contains("6 strips found, 6 planned"), "{out}");
}

#[test]
fn missing_or_mismatched_calibration_is_clear() {
    let f = Fixture::new(Walk::seeded(26).with_strips(4), &[]);
    let o = f.map("--calibration @nope.toml");
    assert_fails_saying(&o, "nope.toml");
    let o = f.map("");
    assert_fails_saying(&o, "--calibration");
    // A calibration of another sensor: the field it expects is far from what it gives here.
    let wrong = Correction {
        matrix: [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]],
        offset_nt: [0.0; 3],
    };
    write_calibration(&f.path("wrong.toml"), &wrong, 50_000.0);
    let o = f.map("--calibration @wrong.toml --grid-out @m.asc");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("does not match"), "{out}");
    assert!(f.path("m.asc").exists());
    // A broken calibration file names the file and the problem.
    std::fs::write(f.path("broken.toml"), "matrix = 3\n").unwrap();
    let o = f.map("--calibration @broken.toml");
    assert_fails_saying(&o, "broken.toml");
}

#[test]
fn bad_files_and_arguments_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.csv");
    std::fs::write(&junk, "t,x,y,z\nfoo,bar,baz,qux\n").unwrap();
    let cal = dir.path().join("cal.toml");
    write_calibration(&cal, &Correction::IDENTITY, 50_000.0);
    let (j, c) = (junk.display().to_string(), cal.display().to_string());
    let o = run(&argv![
        "map",
        &j,
        "--calibration",
        &c,
        "--strips 3 --spacing 0.5 --speed 1"
    ]);
    assert_fails_saying(&o, "junk.csv");
    // A flat recording: no turns, so no strips — said so.
    let flat = dir.path().join("flat.csv");
    let mut s = String::from("t,x,y,z\n");
    for i in 0..2000 {
        s.push_str(&format!("{},20000,1000,45000\n", i as f64 * 0.01));
    }
    std::fs::write(&flat, s).unwrap();
    let fl = flat.display().to_string();
    let o = run(&argv![
        "map",
        &fl,
        "--calibration",
        &c,
        "--strips 3 --spacing 0.5 --speed 1"
    ]);
    assert_fails_saying(&o, "no strips found");
    // A bad plan names the field.
    let o = run(&argv![
        "map",
        &fl,
        "--calibration",
        &c,
        "--strips 3 --spacing=-1 --speed 1"
    ]);
    assert_fails_saying(&o, "spacing_m");
    // grid: a missing column lists the columns there are; rows with NaN are refused by line.
    let pts = dir.path().join("pts.csv");
    std::fs::write(&pts, "e,n,v\n0,0,1\n1,0,2\n0,1,NaN\n1,1,4\n0.5,0.5,2\n").unwrap();
    let p = pts.display().to_string();
    let o = run(&argv!["grid", &p, "--x east --y n --value v"]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("no column 'east'") && text(&o).contains("e, n, v"),
        "{}",
        text(&o)
    );
    let o = run(&argv![
        "grid",
        &p,
        "--x e --y n --value v --cell 0.1 --ascii"
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(":4:"), "{}", text(&o));
    let o = run(&argv!["grid", &p, "--x e --y n --value v --cell 0"]);
    assert_fails_saying(&o, "--cell");
}

#[test]
fn base_station_and_destagger_options() {
    let f = Fixture::new(
        Walk {
            strips: 8,
            diurnal: Some((15.0, 40.0)),
            sensor_ahead_m: 0.2,
            seed: 27,
            ..Walk::default()
        },
        &[],
    );
    let mut base = String::from("t,total\n");
    for (t, v) in f.walk.base_station(400.0) {
        base.push_str(&format!("{t},{v}\n"));
    }
    base.push_str("oops,1\n");
    std::fs::write(f.path("base.csv"), base).unwrap();
    let o = f.map("--calibration @cal.toml --base @base.csv --destagger --json");
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("base.csv:403"),
        "the refused base row by line: {}",
        text(&o)
    );
    let v: serde_json::Value = json(&o);
    let e = v["stagger_m"].as_f64().expect("a stagger");
    assert!((e + 0.2).abs() < 0.06, "{e}");
    let o = f.map("--calibration @cal.toml --base @missing.csv");
    assert_fails_saying(&o, "missing.csv");
}

/// The targets `map --json` reports, as (x, y).
fn json_targets(o: &Output) -> Vec<(f64, f64)> {
    json(o)["targets"]
        .as_array()
        .expect("targets")
        .iter()
        .map(|t| (t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap()))
        .collect()
}

#[test]
fn map_in_bounded_memory_finds_the_targets_it_finds_in_memory() {
    let w = Walk {
        rate_hz: 1000.0,
        ..Walk::seeded(23)
    };
    let f = Fixture::new(w, &[]);
    let exact = f.map("--calibration @cal.toml --json --in-memory");
    let bounded = f.map("--calibration @cal.toml --json --bounded");
    assert!(exact.status.success(), "{}", text(&exact));
    assert!(bounded.status.success(), "{}", text(&bounded));
    let (a, b) = (json_targets(&exact), json_targets(&bounded));
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    assert!(!a.is_empty());
    for (x, y) in &a {
        let d = b
            .iter()
            .map(|(u, v)| (u - x).hypot(v - y))
            .fold(f64::INFINITY, f64::min);
        assert!(d <= 0.05, "({x}, {y}) moved {d} m: {a:?} vs {b:?}");
    }
    assert_eq!(json(&exact)["samples"], json(&bounded)["samples"]);
}

#[test]
fn map_in_bounded_memory_hands_unsettled_times_to_the_in_memory_path() {
    let f = Fixture::new(Walk::seeded(24), &[]);
    // One wild stamp in the middle: the in-memory path leaves its row out by line.
    let text_in = std::fs::read_to_string(f.path("survey.csv")).unwrap();
    let mut lines: Vec<String> = text_in.lines().map(String::from).collect();
    let mid = lines.len() / 2;
    let fields: Vec<&str> = lines[mid].split(',').collect();
    let wild = format!("1e9,{}", fields[1..].join(","));
    lines[mid] = wild;
    std::fs::write(f.path("survey.csv"), lines.join("\n") + "\n").unwrap();
    let o = f.map("--calibration @cal.toml --bounded");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("read whole"), "{out}");
    assert!(out.contains(&format!("survey.csv:{}", mid + 1)), "{out}");
}

/// The bounded map judged the times by its first block's typical step: a recording whose
/// head (longer than the readers' first block) runs at half the rate of the rest, every other
/// row missing, had a stamp 1.5 steps back mapped without a word, where the in-memory map
/// (judging by the whole file's typical step) leaves that row out and names its line. The
/// bounded map is now judged by the whole file's step, and hands such a file to the in-memory
/// path.
#[test]
fn map_in_bounded_memory_judges_times_by_the_whole_files_step_not_its_first_blocks() {
    let rate_hz = 3000.0;
    let w = Walk {
        rate_hz,
        ..Walk::seeded(25)
    };
    let f = Fixture::new(w, &[]);
    let text_in = std::fs::read_to_string(f.path("survey.csv")).unwrap();
    let mut lines: Vec<String> = text_in.lines().map(String::from).collect();
    // The head's first 400,000 rows at every other row (≈ 7.5 MB at two steps apart): the
    // first block's step is two of the file's.
    assert!(lines.len() > 800_000, "{} rows", lines.len());
    let head: Vec<String> = lines[1..400_001].iter().step_by(2).cloned().collect();
    lines.splice(1..400_001, head);
    // Well past the head, one stamp 1.5 steps behind the row before it.
    let at = lines.len() * 3 / 4;
    let t_before: f64 = lines[at - 1].split(',').next().unwrap().parse().unwrap();
    let fields: Vec<&str> = lines[at].split(',').collect();
    lines[at] = format!("{},{}", t_before - 1.5 / rate_hz, fields[1..].join(","));
    std::fs::write(f.path("survey.csv"), lines.join("\n") + "\n").unwrap();
    let line = format!("survey.csv:{}", at + 1);
    let held = f.map("--calibration @cal.toml --in-memory");
    assert!(held.status.success(), "{}", text(&held));
    assert!(text(&held).contains(&line), "{}", text(&held));
    let o = f.map("--calibration @cal.toml --bounded");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("read whole"), "{out}");
    assert!(out.contains(&line), "{out}");
}

/// Seen: `map <(cat survey.csv)` (a pipe) or a FIFO lost the head of its input to the check
/// of its layout, then read the rest as a survey: "a file without a header needs 3 (x,y,z) or
/// 4 (t,x,y,z) columns, found 2", or, cut inside a row's first field, a survey without its
/// first 64 kB. It is refused, naming the input and why, before anything is read or written.
#[test]
fn a_fifo_as_the_survey_is_refused_before_anything_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("survey.fifo");
    crate::support::site::make_fifo(&fifo);
    let out = dir.path().join("m.png");
    let args = [
        "map",
        fifo.to_str().unwrap(),
        "--uncalibrated",
        "--strips",
        "4",
        "--spacing",
        "1",
        "--speed",
        "1",
        "--png",
        out.to_str().unwrap(),
    ];
    // Nobody writes to the FIFO: a run that opened it would wait there, not refuse.
    let limit = std::time::Duration::from_secs(30);
    for argv in [&args[..], &["grid", fifo.to_str().unwrap()]] {
        let o = crate::support::cmd::run_within(argv, limit)
            .unwrap_or_else(|| panic!("{argv:?} opened the FIFO and waited for a writer"));
        for why in ["survey.fifo", "pipe or FIFO", "save it to a file"] {
            assert_fails_saying(&o, why);
        }
        assert_eq!(text(&o).trim().lines().count(), 1, "{}", text(&o));
    }
    assert!(!out.exists());
}
