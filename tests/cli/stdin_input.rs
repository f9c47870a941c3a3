//! `-` as an input file was "-: No such file or directory" for every command. It is standard
//! input where the command reads that input once (calibrate, evaluate, apply: a pipe is read
//! whole), the file itself when stdin is redirected from one (`< FILE`, which any command can
//! read again), and refused in words naming `-` where a pipe would have to be read twice.

use crate::support::cmd::{Fed, output_fed};
use crate::support::site::profile_body;
use crate::support::site::{Site, fluxmap_command_in, s, stderr};
use std::path::Path;
use std::process::Output;

fn run_fed(site: &Site, args: &[&str], fed: Fed) -> Output {
    output_fed(fluxmap_command_in(&site.path("data"), args), fed)
}

fn assert_ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: {}", stderr(o));
}

fn assert_refused(o: &Output, what: &str, why: &str) {
    let said = stderr(o);
    assert!(!o.status.success(), "{what} should be refused");
    assert!(said.contains(why), "{what}: expected '{why}' in: {said}");
    assert!(!said.contains("No such file"), "{what}: {said}");
    assert_eq!(
        said.trim_end().lines().count(),
        1,
        "{what}: one line: {said}"
    );
}

#[test]
fn dash_is_standard_input_where_a_command_reads_its_input_once() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let bytes = std::fs::read(&spin).unwrap();
    for (name, fed) in [
        ("piped", Fed::Pipe(&bytes)),
        ("redirected", Fed::File(&spin)),
    ] {
        let out = site.path(&format!("{name}.toml"));
        let o = run_fed(
            &site,
            &["calibrate", "-", "--sensor", "mag649", "-o", s(&out)],
            fed,
        );
        assert_ok(&o, &format!("calibrate - ({name})"));
        assert_eq!(
            profile_body(&out),
            profile_body(&cal),
            "calibrate - ({name})"
        );
    }
    let want = site.path("want.csv");
    site.ok(&site.apply_args(&cal, &spin, &want));
    let got = site.path("got.csv");
    let o = run_fed(
        &site,
        &site.apply_args(&cal, Path::new("-"), &got),
        Fed::Pipe(&bytes),
    );
    assert_ok(&o, "apply -");
    assert_eq!(std::fs::read(&got).unwrap(), std::fs::read(&want).unwrap());
    let o = run_fed(
        &site,
        &[
            "evaluate",
            "--calibration",
            s(&cal),
            "--sensor",
            "mag649",
            "-",
        ],
        Fed::Pipe(&bytes),
    );
    assert_ok(&o, "evaluate -");
}

#[test]
fn dash_is_refused_in_words_where_a_pipe_would_be_read_twice() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let survey = site.survey("survey.csv");
    let bytes = std::fs::read(&survey).unwrap();
    let o = run_fed(
        &site,
        &site.map_args(Path::new("-"), &cal, &[]),
        Fed::Pipe(&bytes),
    );
    assert_refused(
        &o,
        "map -",
        "`-` (standard input) cannot be read twice: map reads a survey",
    );
    let o = run_fed(&site, &["grid", "-"], Fed::Pipe(&bytes));
    assert_refused(
        &o,
        "grid -",
        "`-` (standard input) cannot be read twice: grid",
    );
    let out = site.path("out.csv");
    let cal_bytes = std::fs::read(&cal).unwrap();
    let o = run_fed(
        &site,
        &site.apply_args(Path::new("-"), &spin, &out),
        Fed::Pipe(&cal_bytes),
    );
    assert_refused(
        &o,
        "apply --calibration -",
        "cannot be read twice: apply reads a calibration",
    );
    let o = run_fed(
        &site,
        &[
            "calibrate",
            "-",
            "-",
            "--sensor",
            "mag649",
            "-o",
            s(&site.path("c.toml")),
        ],
        Fed::Pipe(&bytes),
    );
    assert_refused(
        &o,
        "calibrate - -",
        "`-` (standard input) given twice to calibrate",
    );
    let o = run_fed(
        &site,
        &["record", "--source", "sim", "--resume", "-"],
        Fed::Pipe(b""),
    );
    assert_refused(
        &o,
        "record --resume -",
        "`-` (standard input) cannot be a session directory",
    );
    assert!(!site.path("out.csv").exists() && !site.path("c.toml").exists());
}

#[test]
fn dash_redirected_from_a_survey_is_that_survey() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let survey = site.survey("survey.csv");
    let by_name = site.ok(&site.map_args(&survey, &cal, &[]));
    let o = run_fed(
        &site,
        &site.map_args(Path::new("-"), &cal, &[]),
        Fed::File(&survey),
    );
    assert_ok(&o, "map - < survey.csv");
    let canonical = survey.canonicalize().unwrap();
    let said = String::from_utf8_lossy(&o.stdout).replace(s(&canonical), s(&survey));
    assert_eq!(said, String::from_utf8_lossy(&by_name.stdout));
}

/// Seen on main: lines without a time column on stdin (timed at the measured rate), then a
/// 10 s pause between `record … < pipe` and `record --resume DIR … < pipe`: samples.csv showed
/// the gap as 0.65 s and neither events.csv nor session.toml kept the wall time of it. The
/// resumed clock carries the outage, and the `resumed` event says how long it was.
#[test]
fn a_resume_carries_the_wall_time_of_the_outage() {
    use crate::support::cmd::record;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let data = tmp.path().join("data");
    let lines: String = (0..300)
        .map(|k| format!("{},1000,-40000\n", 20000 + k % 7))
        .collect();
    let mut first = record("-", "generic", &dir, &data);
    first.args(["--rate", "100", "--quiet"]);
    let o = output_fed(first, Fed::Pipe(lines.as_bytes()));
    assert!(o.status.success(), "{}", crate::support::cmd::text(&o));
    let before = crate::support::session::last_sample_t(&dir).unwrap();
    std::thread::sleep(std::time::Duration::from_secs(3));
    let mut again = crate::support::cmd::fluxmap(["record", "--resume"]);
    again
        .arg(&dir)
        .args(["--source", "-", "--quiet", "--data-dir"])
        .arg(&data);
    let o = output_fed(again, Fed::Pipe(lines.as_bytes()));
    assert!(o.status.success(), "{}", crate::support::cmd::text(&o));
    let t: Vec<f64> = fluxmap::io::session::read_session_samples(&dir)
        .unwrap()
        .samples
        .iter()
        .map(|s| s.t)
        .collect();
    assert_eq!(t.len(), 600);
    let gap = t[300] - before;
    assert!(
        gap > 2.9 && gap < 10.0,
        "the 3 s outage is {gap} s on the session's clock"
    );
    let resumed = crate::support::session::events(&dir)
        .into_iter()
        .find(|(_, kind, _)| kind == "resumed")
        .expect("a resumed event");
    let outage: f64 = resumed
        .2
        .split(|c: char| c.is_whitespace() || c == ';')
        .find_map(|w| w.strip_prefix("outage_s="))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no outage in {resumed:?}"));
    assert!(outage > 2.9 && outage < 10.0, "{outage}");
}

/// `record -` of `text` on stdin into a fresh session: the run and the session's samples.
fn record_stdin(text: &str) -> (Output, Vec<fluxmap::Sample>) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let mut cmd = crate::support::cmd::record("-", "generic", &dir, &tmp.path().join("data"));
    cmd.arg("--quiet");
    let o = output_fed(cmd, Fed::Pipe(text.as_bytes()));
    let samples = fluxmap::io::session::read_session_samples(&dir)
        .map(|s| s.samples)
        .unwrap_or_default();
    (o, samples)
}

/// Seen on main: `record` took the header `x,y,z,t` for the layout but stored the rows as
/// t,x,y,z (mx became the time, rounded: the value lost); `t,z,y,x` was rejected as malformed
/// and its rows read as t,x,y,z (x and z swapped silently); a header `x,y,z,t` in mid-stream
/// was noted "the layout from here on" and not applied. The header's order is applied by
/// name; a header that cannot be applied is refused with its lines, and the run fails.
#[test]
fn record_applies_the_column_order_its_header_names() {
    let rows = |order: &dyn Fn(f64, [f64; 3]) -> String, from: usize| -> String {
        (from..from + 50)
            .map(|k| {
                let t = k as f64 * 0.01;
                order(t, [20000.0 + k as f64, 1000.5, -40000.25])
            })
            .collect()
    };
    let xyzt = |t: f64, v: [f64; 3]| format!("{},{},{},{t:.2}\n", v[0], v[1], v[2]);
    let tzyx = |t: f64, v: [f64; 3]| format!("{t:.2},{},{},{}\n", v[2], v[1], v[0]);
    let txyz = |t: f64, v: [f64; 3]| format!("{t:.2},{},{},{}\n", v[0], v[1], v[2]);
    let check = |what: &str, samples: &[fluxmap::Sample], n: usize| {
        assert_eq!(samples.len(), n, "{what}");
        for (k, s) in samples.iter().enumerate() {
            assert!((s.t - k as f64 * 0.01).abs() < 1e-9, "{what}: {s:?}");
            assert_eq!(s.raw, [20000.0 + k as f64, 1000.5, -40000.25], "{what}");
        }
    };
    for (header, order) in [
        ("x,y,z,t", &xyzt as &dyn Fn(f64, [f64; 3]) -> String),
        ("t,z,y,x", &tzyx),
    ] {
        let (o, samples) = record_stdin(&format!("{header}\n{}", rows(order, 0)));
        assert!(
            o.status.success(),
            "{header}: {}",
            crate::support::cmd::text(&o)
        );
        check(header, &samples, 50);
    }
    let (o, samples) = record_stdin(&format!(
        "t,x,y,z\n{}x,y,z,t\n{}",
        rows(&txyz, 0),
        rows(&xyzt, 50)
    ));
    assert!(o.status.success(), "{}", crate::support::cmd::text(&o));
    check("a header in mid-stream", &samples, 100);
    let (o, samples) = record_stdin(&format!("x,y,z,temp\n{}", rows(&xyzt, 0)));
    assert!(!o.status.success(), "{}", crate::support::cmd::text(&o));
    assert!(samples.is_empty());
    assert!(
        crate::support::cmd::text(&o).contains("no line was a sample"),
        "{}",
        crate::support::cmd::text(&o)
    );
}
