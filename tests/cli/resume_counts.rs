//! A resume's counts agree with the session's files: `samples.csv`'s rows, `rejects.csv`'s
//! rows by kind. Where `session.toml` says otherwise (a kill after its last write, a `[counts]`
//! table deleted), the files win and the disagreement is said, never silently.

use crate::support::cmd;
use fluxmap::io::session::{SAMPLES_FILE, Session, SessionMeta, SessionStage, read_session_events};
use fluxmap::sample::Sample;
use std::io::Write;
use std::path::Path;

/// What a resume says when `session.toml`'s counts were not the files'.
const SESSION_COUNTS_NOTE: &str = "counts from the files, not session.toml";

/// A session the TUI left at the walk screen, holding `n` samples by `session.toml`.
fn walk_session(dir: &Path, n: usize) {
    let meta = SessionMeta {
        created_utc: "2026-12-25T07:00:00Z".into(),
        sensor: "mag649".into(),
        source: "sim".into(),
        rate_hz: Some(1000.0),
        stage: Some(SessionStage {
            screen: "survey-setup".into(),
            ..SessionStage::default()
        }),
        ..SessionMeta::default()
    };
    let mut s = Session::create(dir, meta).unwrap();
    let samples: Vec<Sample> = (0..n)
        .map(|i| Sample::new(i as f64 / 1000.0, [20_000.0, -3_000.0, 43_000.0]))
        .collect();
    s.append(&samples).unwrap();
    s.close().unwrap();
}

/// Rows appended to `samples.csv` after `session.toml` was last written (what a kill -9
/// leaves: the writer had flushed them, the counts were not yet rewritten).
fn append_rows_behind_the_counts(dir: &Path, from: usize, n: usize) {
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(dir.join(SAMPLES_FILE))
        .unwrap();
    for i in from..from + n {
        writeln!(f, "{},20000,-3000,43000", i as f64 / 1000.0).unwrap();
    }
}

/// Seen in the field: after a kill -9 the resume offer said the sample count of
/// `session.toml`'s last write, not what `samples.csv` holds.
#[test]
fn the_resume_offer_counts_what_samples_csv_holds_after_a_kill() {
    let tmp = tempfile::tempdir().unwrap();
    let data = fluxmap::io::store::DataDir::at(tmp.path());
    let dir = data.sessions_dir().join("2026-12-25T07-00-00Z");
    walk_session(&dir, 100);
    append_rows_behind_the_counts(&dir, 100, 50);
    let offer = fluxmap::cli::session_input::session_offer(&data).expect("an offer");
    assert_eq!(offer.samples, 150);
    let question = fluxmap::tui::offer::Offer::Resume(offer).question();
    let body = question.body.join("\n");
    assert!(body.contains("150 samples"), "{body}");
    // The disagreement is said, with both figures.
    assert!(
        body.contains("session.toml") && body.contains("100") && body.contains("samples.csv"),
        "{body}"
    );
    // A session whose files agree with its counts says nothing more.
    let dir2 = data.sessions_dir().join("2026-12-25T08-00-00Z");
    walk_session(&dir2, 100);
    let offer = fluxmap::cli::session_input::session_offer(&data).expect("an offer");
    assert_eq!(offer.dir, dir2);
    let body = fluxmap::tui::offer::Offer::Resume(offer)
        .question()
        .body
        .join("\n");
    assert!(!body.contains("session.toml"), "{body}");
}

/// A file source's lines of every kind that is no sample, and how many of each.
const JUNK: &str = "oops\n1.5,2\n0.1,nan,1,1\n1,2,x,4\n0.2,1e12,1,1\n# a comment\n";
const MALFORMED: u64 = 2;
const PARTIAL: u64 = 1;
const NON_FINITE: u64 = 1;
const SATURATED: u64 = 1;

fn recorded_with_junk(tmp: &Path, dir: &Path) {
    let input = tmp.join("rec.csv");
    let mut text = String::from("t,x,y,z\n");
    for i in 0..200 {
        text.push_str(&format!("{},{}.5,-2.25,3\n", i as f64 / 100.0, i));
    }
    text.push_str(JUNK);
    std::fs::write(&input, text).unwrap();
    let out = cmd::record(
        format!("file:{}", input.display()),
        "mag649",
        dir,
        &tmp.join("data"),
    )
    .arg("--quiet")
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", cmd::text(&out));
    let c = SessionMeta::read(dir).unwrap().counts;
    assert_eq!(
        (c.malformed, c.partial, c.non_finite, c.saturated),
        (MALFORMED, PARTIAL, NON_FINITE, SATURATED),
        "{c:?}"
    );
}

/// `session.toml` with its `[counts]` table removed (by hand, by an editor, by a tool).
fn delete_counts(dir: &Path) {
    let path = dir.join("session.toml");
    let mut t: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert!(t.remove("counts").is_some());
    std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
}

/// The detail of the session's `resumed` events, joined.
fn resumed_details(dir: &Path) -> String {
    read_session_events(dir)
        .unwrap()
        .iter()
        .filter(|e| e.kind == Some(fluxmap::io::session::EventKind::Resumed))
        .map(|e| e.detail.clone())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Seen in the field: a session whose `[counts]` table was deleted undercounted its malformed
/// lines on `record --resume` (`rejects.csv` holds every one of them).
#[test]
fn a_record_resume_without_counts_counts_what_rejects_csv_holds() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    recorded_with_junk(tmp.path(), &dir);
    delete_counts(&dir);
    let more = tmp.path().join("more.csv");
    std::fs::write(&more, "t,x,y,z\n10,1,2,3\n10.01,1,2,3\n").unwrap();
    let out = cmd::fluxmap(["record", "--resume"])
        .arg(&dir)
        .arg("--source")
        .arg(format!("file:{}", more.display()))
        .arg("--data-dir")
        .arg(tmp.path().join("data"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", cmd::text(&out));
    let c = SessionMeta::read(&dir).unwrap().counts;
    assert_eq!(
        (c.samples, c.malformed, c.partial, c.non_finite, c.saturated),
        (202, MALFORMED, PARTIAL, NON_FINITE, SATURATED),
        "{c:?}"
    );
    let said = resumed_details(&dir);
    assert!(
        said.contains(SESSION_COUNTS_NOTE) && said.contains("malformed 0 → 2"),
        "{said}"
    );
}

/// The same through the TUI's resume: its recorder adds this run's source counts to the files'.
#[test]
fn a_tui_resume_without_counts_counts_what_rejects_csv_holds() {
    use fluxmap::tui::ports::Recorder;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    recorded_with_junk(tmp.path(), &dir);
    delete_counts(&dir);
    let mut opened = fluxmap::tui::plug::resume_session(&dir).unwrap();
    let run = fluxmap::tui::event::SourceStatus {
        malformed: 1,
        parse_errors: 1,
        ..Default::default()
    };
    // One more malformed line this run, kept in rejects.csv as the source keeps it.
    opened.rejects.reject(&[fluxmap::io::source::RejectedLine {
        arrival_s: 20.0,
        reason: "malformed line: field 1: not a number".into(),
        line: b"junk".to_vec(),
    }]);
    opened.recorder.note_counts(&run);
    opened.recorder.close().unwrap();
    let c = SessionMeta::read(&dir).unwrap().counts;
    assert_eq!(
        (c.samples, c.malformed, c.partial, c.non_finite, c.saturated),
        (200, MALFORMED + 1, PARTIAL, NON_FINITE, SATURATED),
        "{c:?}"
    );
    assert!(resumed_details(&dir).contains(SESSION_COUNTS_NOTE));
    // Resumed again, the counts agree with the files: nothing more is said.
    Session::resume(&dir).unwrap().close().unwrap();
    let said = resumed_details(&dir);
    assert_eq!(said.matches(SESSION_COUNTS_NOTE).count(), 1, "{said}");
}
