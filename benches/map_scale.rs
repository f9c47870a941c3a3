//! `fluxmap map` on a 10 M and a 30 M sample survey, run as a surveyor runs it (the release
//! binary, a child process): wall, CPU (user + sys) and maximum RSS of the bounded path (the
//! default for such files) and of the in-memory one (`--in-memory`), the targets each found and
//! how far apart they lie. Then the live map's work per finished strip at strip 10 and at strip
//! 1000. Goals (issue 15): the 30 M map ≤ 400 MB and ≤ 3× the 10 M one's wall time; the same
//! targets within 0.05 m.
//!
//! Then a positioned survey (a Geometrics-style export, 200 lines × 200 m) at 1× and at 5× the
//! point density (10 and 50 fiducials a metre), mapped whole (`--in-memory`) and in bounded
//! memory (`--bounded`): the bounded RSS follows the map's area, not the file's length.
//!
//! The bounded maps of both sizes then run in turn for `MAP_SCALE_ROUNDS` rounds (5): the
//! ratio is printed best against best and median against median, by wall and by CPU.
//!
//! Run: `nice cargo bench --bench map_scale` (needs ≈ 3 GB free in /tmp; the surveys are
//! deleted after). `MAP_SCALE_ONLY_LIVE=1` runs the live part alone;
//! `MAP_SCALE_ONLY=positioned` the positioned part alone, `MAP_SCALE_ONLY=files` the recording
//! files alone.

use fluxmap::survey::live_map::LiveMap;
use fluxmap::survey::pipeline::{MapOptions, SurveyPoint};
use fluxmap::survey::plan::Plan;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_fluxmap");

/// A simulated survey: strips × 100 m, 1 m apart, at `rate_hz`.
struct Survey {
    name: &'static str,
    strips: usize,
    rate_hz: f64,
}

const TARGETS: [&str; 3] = ["20,30,0.8,3", "50,70,0.6,2", "80,40,1.0,5"];

/// What one child run cost and found.
struct Run {
    wall_s: f64,
    cpu_s: f64,
    max_rss_mb: f64,
    samples: u64,
    targets: Vec<(f64, f64)>,
}

fn simulate(s: &Survey, path: &Path) {
    let mut c = Command::new("nice");
    c.arg(BIN)
        .args(["simulate", "survey", "--sensor", "generic"]);
    c.args(["--rate", &s.rate_hz.to_string()]);
    c.args([
        "--strips",
        &s.strips.to_string(),
        "--length",
        "100",
        "--spacing",
        "1",
    ]);
    for t in TARGETS {
        c.args(["--target", t]);
    }
    c.arg("-o").arg(path);
    let t0 = Instant::now();
    let o = c.output().expect("simulate runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mb = std::fs::metadata(path).map_or(0, |m| m.len()) as f64 / 1e6;
    println!(
        "{}: simulated {mb:.0} MB in {:.1} s ({})",
        s.name,
        t0.elapsed().as_secs_f64(),
        String::from_utf8_lossy(&o.stderr).trim()
    );
}

/// `fluxmap map` under `/usr/bin/time`, with `extra` arguments.
fn map(s: &Survey, path: &Path, extra: &str, dir: &Path) -> Run {
    let times = dir.join("time.txt");
    let mut c = Command::new("/usr/bin/time");
    c.args(["-f", "%e %U %S %M", "-o"]).arg(&times).arg(BIN);
    c.arg("map").arg(path);
    c.args([
        "--strips",
        &s.strips.to_string(),
        "--spacing",
        "1",
        "--speed",
        "1",
    ]);
    c.args(["--length", "100", "--uncalibrated", "--json"]);
    c.args(extra.split_whitespace());
    let o = c.output().expect("map runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = std::fs::read_to_string(&times).unwrap_or_default();
    let f: Vec<f64> = t
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json report");
    let targets = report["targets"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|t| Some((t["x"].as_f64()?, t["y"].as_f64()?)))
                .collect()
        })
        .unwrap_or_default();
    Run {
        wall_s: f.first().copied().unwrap_or(f64::NAN),
        cpu_s: f.get(1).copied().unwrap_or(f64::NAN) + f.get(2).copied().unwrap_or(f64::NAN),
        max_rss_mb: f.get(3).copied().unwrap_or(f64::NAN) / 1024.0,
        samples: report["samples"].as_u64().unwrap_or(0),
        targets,
    }
}

fn print_run(name: &str, how: &str, r: &Run) {
    println!(
        "{name} {how:>9}: {} samples, wall {:6.2} s, CPU {:6.2} s, max RSS {:7.1} MB, {} targets",
        r.samples,
        r.wall_s,
        r.cpu_s,
        r.max_rss_mb,
        r.targets.len()
    );
}

/// The largest distance from a target of `a` to its nearest in `b`, m.
fn worst_move_m(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter()
        .map(|(x, y)| {
            b.iter()
                .map(|(u, v)| (u - x).hypot(v - y))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

fn free_tmp_gb() -> f64 {
    let o = Command::new("df").args(["-Pk", "/tmp"]).output();
    o.ok()
        .and_then(|o| {
            let t = String::from_utf8_lossy(&o.stdout).to_string();
            let line = t.lines().nth(1)?.to_string();
            line.split_whitespace().nth(3)?.parse::<f64>().ok()
        })
        .map_or(0.0, |kb| kb / 1e6)
}

/// Rounds of the two bounded maps run in turn (`MAP_SCALE_ROUNDS`, 5 unless said): a slow
/// spell of the shared machine falls on both sizes, and the best and median of each are
/// compared, so the ratio is not one run's luck.
fn rounds() -> usize {
    std::env::var("MAP_SCALE_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(5)
        .max(1)
}

/// The best and the median (the upper middle) of some figures.
fn best_and_median(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn files() {
    let free = free_tmp_gb();
    println!("/tmp has {free:.1} GB free");
    if free < 4.0 {
        println!("skipped: the surveys need ≈ 3 GB in /tmp");
        return;
    }
    let dir = tempfile::Builder::new()
        .prefix("map_scale")
        .tempdir_in("/tmp")
        .expect("a temp dir");
    let surveys = [
        Survey {
            name: "10 M",
            strips: 100,
            rate_hz: 1000.0,
        },
        Survey {
            name: "30 M",
            strips: 150,
            rate_hz: 2000.0,
        },
    ];
    let paths: Vec<PathBuf> = surveys
        .iter()
        .map(|s| dir.path().join(format!("survey_{}.csv", s.strips)))
        .collect();
    for (s, path) in surveys.iter().zip(&paths) {
        simulate(s, path);
    }
    // Bounded and in memory once each: the same targets either way.
    let mut samples = Vec::new();
    for (s, path) in surveys.iter().zip(&paths) {
        let bounded = map(s, path, "", dir.path());
        print_run(s.name, "bounded", &bounded);
        let exact = map(s, path, "--in-memory", dir.path());
        print_run(s.name, "in memory", &exact);
        let worst = worst_move_m(&bounded.targets, &exact.targets)
            .max(worst_move_m(&exact.targets, &bounded.targets));
        println!(
            "{} bounded vs in memory: {} vs {} targets, worst move {worst:.4} m ({})",
            s.name,
            bounded.targets.len(),
            exact.targets.len(),
            if bounded.targets.len() == exact.targets.len() && worst <= 0.05 {
                "same"
            } else {
                "DIFFERENT"
            }
        );
        samples.push(bounded.samples as f64);
    }
    // Then the bounded maps in turn, round by round.
    let n = rounds();
    let mut runs: [Vec<Run>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..n {
        for (k, (s, path)) in surveys.iter().zip(&paths).enumerate() {
            runs[k].push(map(s, path, "", dir.path()));
        }
    }
    let figure = |k: usize, f: fn(&Run) -> f64| best_and_median(runs[k].iter().map(f).collect());
    for (k, s) in surveys.iter().enumerate() {
        let (wb, wm) = figure(k, |r| r.wall_s);
        let (cb, cm) = figure(k, |r| r.cpu_s);
        let rss = runs[k].iter().map(|r| r.max_rss_mb).fold(0.0, f64::max);
        println!(
            "{} bounded, {n} rounds in turn: wall best {wb:.2} s median {wm:.2} s, CPU best {cb:.2} s median {cm:.2} s, max RSS up to {rss:.1} MB",
            s.name
        );
    }
    let ratio = |f: fn(&Run) -> f64| {
        let (b0, m0) = figure(0, f);
        let (b1, m1) = figure(1, f);
        (b1 / b0, m1 / m0)
    };
    let ((wall_best, wall_median), (cpu_best, cpu_median)) =
        (ratio(|r| r.wall_s), ratio(|r| r.cpu_s));
    let worst_rss = runs[1].iter().map(|r| r.max_rss_mb).fold(0.0, f64::max);
    println!(
        "30 M / 10 M bounded ({:.2}× the samples): wall {wall_best:.2}× best against best, {wall_median:.2}× median against median; CPU {cpu_best:.2}× / {cpu_median:.2}× (goal ≤ 3×: {}); 30 M max RSS {worst_rss:.0} MB (goal ≤ 400 MB: {})",
        samples[1] / samples[0],
        if wall_best <= 3.0 && wall_median <= 3.0 {
            "met"
        } else {
            "NOT met"
        },
        if worst_rss <= 400.0 { "met" } else { "NOT met" }
    );
}

/// Strip `s`: 100 m of bins every 0.1 m (jittered), a bump every 50 strips.
fn strip(s: usize) -> Vec<SurveyPoint> {
    (0..1000)
        .map(|k| {
            let jitter = 0.002 * ((k * 31 + s * 17) % 13) as f64;
            let (x, y) = (s as f64, 0.05 + 0.1 * k as f64 + jitter);
            let dx = x - (50 * (s / 50) + 25) as f64;
            let r2 = dx * dx + (y - 50.0).powi(2);
            SurveyPoint {
                x_m: x,
                y_m: y,
                value_nt: 200.0 * (-r2 / 2.0).exp() + 0.1 * ((k * 7 + s * 13) % 11) as f64,
                strip: s,
                t: 0.0,
            }
        })
        .collect()
}

fn live() {
    let strips = 1001;
    let o = MapOptions {
        plan: Plan {
            strips,
            spacing_m: 1.0,
            length_m: Some(100.0),
            speed_m_s: 1.0,
            rate_hz: 10.0,
            ..Plan::default()
        },
        ..MapOptions::default()
    };
    let mut map = LiveMap::new(o);
    // Strips 10 and 1000 with the nine before each: one strip's time is noise on a shared
    // machine.
    let mut at: Vec<(usize, fluxmap::survey::live_map::UpdateCost, f64)> = Vec::new();
    let mut spent = 0.0;
    for s in 0..strips {
        let pts = strip(s);
        let t0 = Instant::now();
        let cost = map.add_strip(s, pts);
        spent += t0.elapsed().as_secs_f64();
        if s % 10 == 0 {
            if s == 10 || s == 1000 {
                at.push((s, cost, spent / 10.0));
            }
            spent = 0.0;
        }
    }
    for (s, cost, dt) in &at {
        println!(
            "live map, strip {s:4}: {} points and {} cells touched, {:.2} ms a strip (mean of strips {}–{s})",
            cost.points,
            cost.cells,
            1e3 * dt,
            s - 9
        );
    }
    println!(
        "live map: {} targets over {strips} strips, the points of {} strips held",
        map.targets().len(),
        map.strips_held()
    );
}

/// `fluxmap` with `args` under `/usr/bin/time`: wall, CPU, max RSS (MB) and the JSON report.
fn timed_json(args: &[String], dir: &Path) -> (f64, f64, f64, serde_json::Value) {
    let times = dir.join("time.txt");
    let o = Command::new("/usr/bin/time")
        .args(["-f", "%e %U %S %M", "-o"])
        .arg(&times)
        .arg(BIN)
        .args(args)
        .output()
        .expect("fluxmap runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = std::fs::read_to_string(&times).unwrap_or_default();
    let f: Vec<f64> = t
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let at = |i: usize| f.get(i).copied().unwrap_or(f64::NAN);
    let report = serde_json::from_slice(&o.stdout).unwrap_or_default();
    (at(0), at(1) + at(2), at(3) / 1024.0, report)
}

fn positioned_targets(report: &serde_json::Value) -> Vec<(f64, f64)> {
    report["targets"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|t| Some((t["x"].as_f64()?, t["y"].as_f64()?)))
                .collect()
        })
        .unwrap_or_default()
}

/// The same positioned site at 1× and 5× the point density, whole and bounded.
fn positioned() {
    let dir = tempfile::Builder::new()
        .prefix("map_scale_positioned")
        .tempdir_in("/tmp")
        .expect("a temp dir");
    let mut bounded_rss = Vec::new();
    for (density, rate) in [("1x", "10"), ("5x", "50")] {
        let path = dir.path().join(format!("site_{density}.dat"));
        let mut sim: Vec<String> = "simulate survey --sensor generic --positioned geometrics --field 45460 --strips 200 --spacing 1 --length 200 --sensor-height 0.8 --seed 1 --stagger 0.2 --target 50,60,1,2 --target 140,120,1.2,4 --target 90,170,0.8,1 --rate"
            .split_whitespace()
            .map(String::from)
            .collect();
        sim.extend([rate.to_string(), "-o".into(), path.display().to_string()]);
        let o = Command::new(BIN)
            .args(&sim)
            .output()
            .expect("simulate runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mb = std::fs::metadata(&path).map_or(0, |m| m.len()) as f64 / 1e6;
        let mut found = Vec::new();
        for mode in ["--in-memory", "--bounded"] {
            let args: Vec<String> = [
                "map",
                &path.display().to_string(),
                "--sensor-height",
                "0.8",
                "--json",
                mode,
            ]
            .map(String::from)
            .to_vec();
            let (wall, cpu, rss, report) = timed_json(&args, dir.path());
            let targets = positioned_targets(&report);
            println!(
                "positioned {density} ({mb:.0} MB, {} points) {mode:>11}: wall {wall:6.2} s, CPU {cpu:6.2} s, max RSS {rss:7.1} MB, {} targets",
                report["samples"],
                targets.len()
            );
            if mode == "--bounded" {
                bounded_rss.push(rss);
            }
            found.push(targets);
        }
        let worst = worst_move_m(&found[0], &found[1]).max(worst_move_m(&found[1], &found[0]));
        println!(
            "positioned {density} bounded vs in memory: {} vs {} targets, worst move {worst:.4} m ({})",
            found[1].len(),
            found[0].len(),
            if found[0].len() == found[1].len() && worst <= 0.05 {
                "same"
            } else {
                "DIFFERENT"
            }
        );
        let _ = std::fs::remove_file(&path);
    }
    println!(
        "positioned bounded max RSS 5× / 1× density: {:.2}× (memory follows the area, not the file)",
        bounded_rss[1] / bounded_rss[0]
    );
}

fn main() {
    let only = std::env::var("MAP_SCALE_ONLY").unwrap_or_default();
    if only == "positioned" {
        positioned();
        return;
    }
    if only == "files" {
        files();
        return;
    }
    if std::env::var_os("MAP_SCALE_ONLY_LIVE").is_none() {
        files();
        positioned();
    }
    live();
}
