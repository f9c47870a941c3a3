//! A day's survey on a small laptop: the release binary's `apply`, `calibrate` and `evaluate`
//! on simulated 10 M and 30 M-row recordings (3 kHz Mag-649 spins, ~0.7 and ~2.1 GB of CSV),
//! `map` on simulated surveys of as many samples (~0.7 and ~2.1 GB),
//! each run as a child under `/usr/bin/time -v`, and the size a simulated 3 kHz session grows
//! by in an hour (`record --source sim` for an hour of the simulator's time).
//!
//! `nice cargo bench --bench streaming` (FLUXMAP_BENCH_ROWS=2000000 for a short run; the files
//! go to a temporary directory under $TMPDIR, ~6 GB at the full size). Prints, per run: wall,
//! CPU (user + sys), maximum RSS, and for `apply` the MB/s written.
//! `FLUXMAP_BENCH_ONLY=calib` runs `calibrate` and `evaluate` alone (no `apply`, `map` or
//! session hour); `FLUXMAP_BENCH_WHOLE=1` adds their whole-file reads (`--in-memory`) beside
//! the streamed ones. `FLUXMAP_BENCH_ONLY=map` runs `map` alone (each size twice, the survey
//! simulated once); with `FLUXMAP_MAP_STAGES=1` as well, `map` prints the wall and CPU time of
//! each of its stages (pass 1, segmentation, pass 2, levelling/grid/targets, exports).
//! `FLUXMAP_BENCH_ONLY=gnss` runs `map SESSION_DIR` alone on a simulated hour's headless GNSS
//! session at 3 kHz (`simulate survey` with its receiver at 10 Hz, written as `record --gnss`
//! writes a session: samples, positions, `[gnss]`, no plan), bounded (the default) and
//! `--in-memory`, and says whether their targets agree (`FLUXMAP_BENCH_GNSS_STRIPS` for fewer
//! than 34 strips of 100 m). `FLUXMAP_BENCH_ONLY=gnss-planned` does the same for planned
//! sessions with their receiver's positions (the TUI's day with GNSS: a `[plan]`, its strips'
//! events, `positions.csv`): an hour and half an hour bounded, the half hour held too
//! (`FLUXMAP_MAP_STAGES=1` prints the bounded runs' stages).

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_fluxmap");
const RATE_HZ: f64 = 3000.0;

#[path = "support/timed.rs"]
mod timed;
use timed::Figures;

/// Runs fluxmap with `args` under `/usr/bin/time -v`; panics (naming the command) if it fails.
fn timed(args: &[&str]) -> Figures {
    let mut cmd = Command::new(BIN);
    cmd.args(args);
    let (f, out) = timed::under_time(&cmd);
    assert!(
        out.status.success(),
        "fluxmap {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    f
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temporary path")
}

fn print(what: &str, rows: usize, f: &Figures, extra: &str) {
    println!(
        "{what:<10} {:>4} M rows: wall {:>6.2} s  CPU {:>6.2} s  max RSS {:>7.1} MB{extra}",
        rows / 1_000_000,
        f.wall_s,
        f.cpu_s,
        f.max_rss_mb
    );
}

/// A simulated spin of `rows` rows at 3 kHz.
fn spin_file(dir: &Path, rows: usize) -> PathBuf {
    let p = dir.join(format!("spin_{rows}.csv"));
    let duration = format!("{}", rows as f64 / RATE_HZ);
    timed(&[
        "simulate",
        "spin",
        "--sensor",
        "mag649",
        "--rate",
        "3000",
        "--duration",
        &duration,
        "--seed",
        "7",
        "-o",
        s(&p),
    ]);
    p
}

/// `calibrate` and `evaluate` of `file`: streamed (the default) and, with `FLUXMAP_BENCH_WHOLE`
/// set, also read whole (`--in-memory`) beside it.
fn calibrate_and_evaluate(dir: &Path, file: &Path, rows: usize, mb_in: f64) -> PathBuf {
    let cal = dir.join("cal.toml");
    let whole = std::env::var_os("FLUXMAP_BENCH_WHOLE").is_some();
    for (mode, more) in [("", None), (" whole", Some("--in-memory"))] {
        if more.is_some() && !whole {
            continue;
        }
        let mut args = vec!["calibrate", s(file), "--sensor", "mag649", "-o", s(&cal)];
        args.extend(more);
        let f = timed(&args);
        print(
            &format!("calibrate{mode}"),
            rows,
            &f,
            &format!("  ({:.0} MB/s read)", mb_in / f.wall_s),
        );
        let mut args = vec![
            "evaluate",
            s(file),
            "--calibration",
            s(&cal),
            "--sensor",
            "mag649",
        ];
        args.extend(more);
        print(&format!("evaluate{mode}"), rows, &timed(&args), "");
    }
    cal
}

fn commands(dir: &Path, rows: usize) {
    let file = spin_file(dir, rows);
    let mb_in = std::fs::metadata(&file).map_or(0, |m| m.len()) as f64 / 1e6;
    println!("{} rows: {mb_in:.0} MB of CSV", rows);
    let cal = calibrate_and_evaluate(dir, &file, rows, mb_in);
    // FLUXMAP_BENCH_ONLY=calib: calibrate and evaluate alone (no apply, no session hour).
    if only_calib() {
        let _ = std::fs::remove_file(&file);
        return;
    }
    let out = dir.join("corrected.csv");
    let f = timed(&[
        "apply",
        "--calibration",
        s(&cal),
        s(&file),
        "--sensor",
        "mag649",
        "-o",
        s(&out),
    ]);
    let mb_out = std::fs::metadata(&out).map_or(0, |m| m.len()) as f64 / 1e6;
    print(
        "apply",
        rows,
        &f,
        &format!("  ({mb_out:.0} MB written, {:.0} MB/s)", mb_out / f.wall_s),
    );
    let _ = std::fs::remove_file(&out);
    let _ = std::fs::remove_file(&file);
}

/// `map` on a simulated survey of about `rows` samples (strips × 100 m, 1 m apart, at 1 kHz,
/// or 2 kHz from 15 M on, as `benches/map_scale.rs` walks them): the bounded path, the default
/// for a file this large.
fn map_survey(dir: &Path, rows: usize) {
    let rate_hz = if rows >= 15_000_000 { 2000.0 } else { 1000.0 };
    // A strip is 100 s at 1 m/s and its turn ≈ 4.6 s more.
    let strips = ((rows as f64 / (104.6 * rate_hz)).round() as usize).max(2);
    let file = dir.join(format!("survey_{rows}.csv"));
    let (rate, n) = (rate_hz.to_string(), strips.to_string());
    let common = ["--strips", n.as_str(), "--length", "100", "--spacing", "1"];
    let mut sim = vec!["simulate", "survey", "--sensor", "generic", "--rate", &rate];
    sim.extend(common);
    sim.extend([
        "--target",
        "20,30,0.8,3",
        "--target",
        "50,70,0.6,2",
        "-o",
        s(&file),
    ]);
    timed(&sim);
    let mb_in = std::fs::metadata(&file).map_or(0, |m| m.len()) as f64 / 1e6;
    let mut args = vec!["map", s(&file), "--speed", "1", "--uncalibrated", "--json"];
    args.extend(common);
    let runs = if only("map") { 2 } else { 1 };
    for _ in 0..runs {
        let f = timed(&args);
        print(
            "map",
            rows,
            &f,
            &format!("  ({strips} strips at {rate} Hz, {mb_in:.0} MB of CSV)"),
        );
        for line in &f.stages {
            println!("    {line}");
        }
    }
    let _ = std::fs::remove_file(&file);
}

/// An hour of the simulator at 3 kHz recorded into a session (sped up 60 times): its bytes.
fn session_hour(dir: &Path) {
    let session = dir.join("session");
    let f = timed(&[
        "record",
        "--source",
        "sim",
        "--sensor",
        "mag649",
        "--duration",
        "60",
        "--speed-up",
        "60",
        "--session-dir",
        s(&session),
        "--quiet",
    ]);
    let samples = std::fs::read_to_string(session.join("samples.csv")).unwrap_or_default();
    let rows = samples.lines().count().saturating_sub(1);
    let bytes = samples.len() as f64;
    let hours = rows as f64 / RATE_HZ / 3600.0;
    println!(
        "session   {rows} samples ({hours:.2} h at 3 kHz): {:.0} MB, {:.0} MB an hour, {:.1} bytes a sample (record: wall {:.1} s, CPU {:.1} s, max RSS {:.1} MB)",
        bytes / 1e6,
        bytes / 1e6 / hours,
        bytes / rows.max(1) as f64,
        f.wall_s,
        f.cpu_s,
        f.max_rss_mb
    );
}

/// The plan of the GNSS session's walk: strips × 100 m, 1 m apart, at 1 m/s (≈ 104.6 s a strip
/// with its turn: 34 strips are an hour).
const GNSS_PLAN: [&str; 6] = ["--length", "100", "--spacing", "1", "--speed", "1"];

/// An hour's walk at 3 kHz with a 10 Hz RTK receiver, simulated, written as a headless session
/// (`record --gnss`'s layout: `samples.csv`, `positions.csv`, `[gnss]` with its frame, no plan)
/// with the library's session and positions writers.
///
/// `planned`: as the TUI's day with a receiver writes it instead — the same, with a `[plan]`,
/// the walk's start and each strip's start and end events (from the simulator's markers).
fn gnss_session(dir: &Path, strips: usize, planned: bool) -> PathBuf {
    use fluxmap::io::gnss::positions::PositionsWriter;
    use fluxmap::io::session::{GnssMeta, Session, SessionMeta};
    let (survey, log) = (dir.join("gnss_walk.csv"), dir.join("gnss_walk.nmea"));
    let n = strips.to_string();
    let mut sim = vec![
        "simulate", "survey", "--sensor", "generic", "--rate", "3000",
    ];
    sim.extend(["--strips", &n]);
    sim.extend(GNSS_PLAN);
    if planned {
        sim.push("--markers");
    }
    sim.extend([
        "--target",
        "20,30,0.8,3",
        "--target",
        "14,70,0.6,2",
        "--pace-jitter",
        "0.05",
        "--gnss-rate",
        "5",
        "--gnss-out",
        s(&log),
        "-o",
        s(&survey),
    ]);
    let f = timed(&sim);
    println!(
        "gnss      simulated {strips} strips at 3 kHz: wall {:.1} s, CPU {:.1} s",
        f.wall_s, f.cpu_s
    );
    let frame = fluxmap::survey::geo::LocalFrame::about(59.8586, 17.6389).expect("a place");
    let nmea = std::fs::read_to_string(&log).expect("the simulated NMEA");
    let (fixes, _, _, _) = fluxmap::io::gnss::read_nmea_log(&nmea, Some(frame));
    drop(nmea);
    let session = dir.join("gnss_session");
    let meta = SessionMeta {
        created_utc: "2026-12-24T10:00:00Z".into(),
        sensor: "generic".into(),
        source: "sim".into(),
        rate_hz: Some(RATE_HZ),
        gnss: Some(GnssMeta {
            source: "sim".into(),
            ..GnssMeta::default()
        }),
        ..SessionMeta::default()
    };
    let mut w = Session::create(&session, meta).expect("a session");
    let text = std::io::BufReader::new(std::fs::File::open(&survey).expect("the survey"));
    let mut chunk = Vec::with_capacity(1 << 16);
    let mut walk = planned.then(|| PlannedEvents::new(strips));
    for line in std::io::BufRead::lines(text).skip(1) {
        let line = line.expect("the survey reads");
        let mut cols = line.split(',');
        let v: Vec<f64> = cols
            .by_ref()
            .take(4)
            .map(|x| x.parse().expect("a number"))
            .collect();
        if let Some(e) = &mut walk {
            e.see(&mut w, v[0], cols.next().unwrap_or(""));
        }
        chunk.push(fluxmap::sample::Sample::new(v[0], [v[1], v[2], v[3]]));
        if chunk.len() == chunk.capacity() {
            w.append(&chunk).expect("appended");
            chunk.clear();
        }
    }
    w.append(&chunk).expect("appended");
    let mut p = PositionsWriter::open(&session).expect("positions.csv");
    for x in &fixes {
        p.write(x, frame.zone, None).expect("a fix written");
    }
    p.sync().expect("positions.csv synced");
    if let Some(g) = w.meta_mut().gnss.as_mut() {
        g.fixes = fixes.len() as u64;
        g.note_frame(Some(frame));
    }
    if let Some(e) = walk {
        e.finish(&mut w);
    }
    w.close().expect("the session closed");
    let _ = std::fs::remove_file(&survey);
    let _ = std::fs::remove_file(&log);
    session
}

/// Whether two map reports' targets agree (the same count, each within 0.05 m of one of the
/// other's), said as the bench prints it: "2 and 2 targets, farthest 0.000 m apart: agree".
fn targets_agree(a: &serde_json::Value, b: &serde_json::Value) -> String {
    let xy = |t: &serde_json::Value| {
        (
            t["x"].as_f64().unwrap_or(f64::NAN),
            t["y"].as_f64().unwrap_or(f64::NAN),
        )
    };
    let (at, bt) = (
        a["targets"].as_array().cloned().unwrap_or_default(),
        b["targets"].as_array().cloned().unwrap_or_default(),
    );
    let worst = at
        .iter()
        .map(|t| {
            bt.iter()
                .map(|u| (xy(t).0 - xy(u).0).hypot(xy(t).1 - xy(u).1))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let verdict = if at.len() == bt.len() && worst <= 0.05 {
        "agree"
    } else {
        "DISAGREE"
    };
    format!(
        "{} and {} targets, farthest {worst:.3} m apart: {verdict}",
        at.len(),
        bt.len()
    )
}

/// `map SESSION --uncalibrated --json HOW` timed: its figures, its report and the samples it
/// mapped; panics if it fails.
fn map_session_json(session: &Path, how: &str) -> (Figures, serde_json::Value, usize) {
    let mut cmd = Command::new(BIN);
    cmd.args(["map", s(session), "--uncalibrated", "--json", how]);
    let (f, out) = timed::under_time(&cmd);
    assert!(
        out.status.success(),
        "map {how} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("map's report is JSON");
    let samples = r["samples"].as_u64().unwrap_or(0) as usize;
    (f, r, samples)
}

/// `map SESSION_DIR` on the simulated GNSS session, bounded and held: their figures and whether
/// their targets agree (the same count, each within 0.05 m).
fn map_gnss_session(dir: &Path) {
    let strips = std::env::var("FLUXMAP_BENCH_GNSS_STRIPS").map_or(34, |v| {
        v.parse().expect("FLUXMAP_BENCH_GNSS_STRIPS is a number")
    });
    let session = gnss_session(dir, strips, false);
    let mb = std::fs::metadata(session.join("samples.csv")).map_or(0, |m| m.len()) as f64 / 1e6;
    let fixes = std::fs::read_to_string(session.join("positions.csv"))
        .map_or(0, |t| t.lines().count().saturating_sub(1));
    let mut reports = Vec::new();
    for how in ["--bounded", "--in-memory"] {
        let (f, r, samples) = map_session_json(&session, how);
        print(
            &format!("gnss {}", how.trim_start_matches('-')),
            samples,
            &f,
            &format!(
                "  ({samples} samples, {:.2} h, {mb:.0} MB of CSV, {fixes} fixes; {} lines, {} targets)",
                samples as f64 / RATE_HZ / 3600.0,
                r["lines"].as_array().map_or(0, Vec::len),
                r["targets"].as_array().map_or(0, Vec::len)
            ),
        );
        reports.push(r);
    }
    let (b, h) = (&reports[0], &reports[1]);
    let agree = targets_agree(b, h);
    let same_walk = ["lines", "mapped", "left_out", "dropouts", "strips"]
        .iter()
        .all(|k| b[k] == h[k]);
    println!(
        "gnss      bounded vs held: {agree}; lines, left out and dropouts {}",
        if same_walk { "the same" } else { "DIFFER" }
    );
    let _ = std::fs::remove_dir_all(&session);
}

/// A planned walk's events as the TUI logs them, from the simulator's `strip_start` /
/// `strip_end` markers as the samples go by: the walk's start at the first sample, each strip's
/// start and its end naming its start as mapped (times as the session writes its samples').
struct PlannedEvents {
    strips: usize,
    started: bool,
    open: Option<f64>,
    done: usize,
    places: i32,
}

impl PlannedEvents {
    fn new(strips: usize) -> Self {
        let places = fluxmap::io::session::time_decimals(Some(RATE_HZ)) as i32;
        PlannedEvents {
            strips,
            started: false,
            open: None,
            done: 0,
            places,
        }
    }

    fn held(&self, t: f64) -> f64 {
        let f = 10f64.powi(self.places);
        (t * f).round() / f
    }

    fn see(&mut self, w: &mut fluxmap::io::session::Session, t: f64, marker: &str) {
        use fluxmap::event_kind::{EventKind, StripEndDetail};
        let t = self.held(t);
        if !self.started {
            self.started = true;
            w.event(t, EventKind::SurveyStart, "plan")
                .expect("an event");
        }
        if marker.contains("strip_start") {
            self.open = Some(t);
            let n = (self.done + 1).to_string();
            w.event(t, EventKind::StripStart, &n).expect("an event");
        }
        if marker.contains("strip_end")
            && let Some(a) = self.open.take()
        {
            self.done += 1;
            let end = StripEndDetail {
                strip: self.done,
                start_t_s: Some(a),
            };
            w.event(t, EventKind::StripEnd, &end.to_detail())
                .expect("an event");
        }
    }

    /// The plan in `session.toml` (`GNSS_PLAN` at 3 kHz).
    fn finish(self, w: &mut fluxmap::io::session::Session) {
        let plan = fluxmap::survey::plan::Plan {
            strips: self.strips,
            spacing_m: 1.0,
            length_m: Some(100.0),
            speed_m_s: 1.0,
            rate_hz: RATE_HZ,
            ..fluxmap::survey::plan::Plan::default()
        };
        let m = w.meta_mut();
        m.plan = Some(toml::Table::try_from(&plan).expect("a plan as TOML"));
        m.stage = Some(fluxmap::io::session::SessionStage {
            screen: "map".into(),
            segmentation: None,
            finished: true,
        });
    }
}

/// `map SESSION_DIR` on simulated planned sessions with their receiver's positions (the TUI's
/// day with GNSS) at 3 kHz: an hour (34 strips) and half an hour (17), bounded; the half hour
/// held too (`--in-memory`), and whether the two agree (`FLUXMAP_BENCH_GNSS_STRIPS` for one
/// size; `FLUXMAP_BENCH_HELD_UP_TO` strips, default 17, the largest mapped held as well).
fn map_planned_gnss_sessions(dir: &Path) {
    let sizes: Vec<usize> = match std::env::var("FLUXMAP_BENCH_GNSS_STRIPS") {
        Ok(v) => vec![v.parse().expect("FLUXMAP_BENCH_GNSS_STRIPS is a number")],
        Err(_) => vec![34, 17],
    };
    let held_up_to = std::env::var("FLUXMAP_BENCH_HELD_UP_TO").map_or(17, |v| {
        v.parse().expect("FLUXMAP_BENCH_HELD_UP_TO is a number")
    });
    for strips in sizes {
        let session = gnss_session(dir, strips, true);
        let mb = std::fs::metadata(session.join("samples.csv")).map_or(0, |m| m.len()) as f64 / 1e6;
        let hows: &[&str] = if strips <= held_up_to {
            &["--bounded", "--in-memory"]
        } else {
            &["--bounded"]
        };
        let mut reports = Vec::new();
        for how in hows {
            let (f, r, samples) = map_session_json(&session, how);
            print(
                &format!("planned {}", how.trim_start_matches('-')),
                samples,
                &f,
                &format!(
                    "  ({samples} samples, {:.2} h, {mb:.0} MB of CSV; {} strips found, by GNSS {}, {} targets)",
                    samples as f64 / RATE_HZ / 3600.0,
                    r["strips_found"],
                    r["gnss"]["strips_by_gnss"],
                    r["targets"].as_array().map_or(0, Vec::len)
                ),
            );
            for line in &f.stages {
                println!("          {line}");
            }
            reports.push(r);
        }
        if let [b, h] = &reports[..] {
            let agree = targets_agree(b, h);
            let same = ["samples", "strips_found", "rows_left_out"]
                .iter()
                .all(|k| b[k] == h[k])
                && b["gnss"]["strips"] == h["gnss"]["strips"];
            println!(
                "planned   bounded vs held: {agree}; samples, strips and their positioning {}",
                if same { "the same" } else { "DIFFER" }
            );
        }
        let _ = std::fs::remove_dir_all(&session);
    }
}

fn main() {
    // `cargo bench` passes --bench; a test run (`cargo test --benches`) is not one.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary directory");
    if only("gnss") {
        map_gnss_session(dir.path());
        return;
    }
    if only("gnss-planned") {
        map_planned_gnss_sessions(dir.path());
        return;
    }
    let rows: Vec<usize> = match std::env::var("FLUXMAP_BENCH_ROWS") {
        Ok(n) => vec![n.parse().expect("FLUXMAP_BENCH_ROWS is a number")],
        Err(_) => vec![10_000_000, 30_000_000],
    };
    for n in rows {
        if !only("map") {
            commands(dir.path(), n);
        }
        if !only("calib") {
            map_survey(dir.path(), n);
        }
    }
    if std::env::var_os("FLUXMAP_BENCH_ONLY").is_none() {
        session_hour(dir.path());
    }
}

/// True when `FLUXMAP_BENCH_ONLY` is `part`.
fn only(part: &str) -> bool {
    std::env::var("FLUXMAP_BENCH_ONLY").is_ok_and(|v| v == part)
}

fn only_calib() -> bool {
    only("calib")
}
