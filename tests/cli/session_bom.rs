//! A session's CSV files saved by a Windows editor start with a UTF-8 byte order mark. Seen on
//! main: "line 1: date 'date' is no date" (positions.csv) and "expected the header 't,x,y,z'"
//! (samples.csv, events.csv), though the README says a BOM is stripped. Each reader of a
//! session's files now takes its header without it: the map is the one of the clean files.

use crate::support::cmd::{json, run, text};
use crate::support::gnss_session::write_small_still_session;
use crate::support::gnss_walk::{WalkSpec, headless_walk, map_walk};
use std::path::Path;

/// Puts a BOM before each of the session's `names` that is there.
fn with_bom(dir: &Path, names: &[&str]) {
    for name in names {
        let p = dir.join(name);
        if let Ok(b) = std::fs::read(&p) {
            std::fs::write(&p, [b"\xEF\xBB\xBF".as_slice(), &b].concat()).unwrap();
        }
    }
}

#[test]
fn a_gnss_sessions_files_with_a_bom_map_as_without() {
    let root = tempfile::tempdir().unwrap();
    let dir = headless_walk(root.path(), &WalkSpec::rtk(3, 5.0));
    let clean = map_walk(&dir, &[]).report;
    with_bom(&dir, &["samples.csv", "positions.csv", "events.csv"]);
    assert_eq!(map_walk(&dir, &[]).report, clean);
}

#[test]
fn a_planned_sessions_samples_and_events_with_a_bom_map_as_without() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, None);
    let d = dir.display().to_string();
    let argv = ["map", &d, "--uncalibrated", "--json"];
    let o = run(&argv);
    assert!(o.status.success(), "{}", text(&o));
    let clean = json(&o);
    with_bom(&dir, &["samples.csv", "events.csv"]);
    let o = run(&argv);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&o), clean);
}
