//! `map SESSION` of a `record` session (no walk started, so no `[plan]`). Seen on main: "no
//! [plan]: no walk was started in this session" even with `--strips 4 --spacing 1 --speed 1`,
//! no hint, though the same flags on SESSION/samples.csv map it. The command line's plan is
//! now used; without one the refusal names the flags.

use crate::support::cmd::{json, record_text, run, stderr, targets_xy};
use crate::support::site::{Site, s};

#[test]
fn a_record_session_maps_by_the_command_lines_plan_or_says_to_give_one() {
    let site = Site::new();
    let survey = site.survey("survey.csv");
    let text = std::fs::read_to_string(&survey).unwrap();
    let (o, dir) = record_text(site.dir.path(), "replayed.csv", &text, "mag649", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let samples = dir.join("samples.csv");
    let plan = [
        "--uncalibrated",
        "--strips",
        "4",
        "--spacing",
        "1",
        "--speed",
        "1",
        "--length",
        "10",
        "--json",
    ];
    let of = |target: &std::path::Path, more: &[&str]| {
        let mut a = vec!["map", s(target)];
        a.extend_from_slice(more);
        run(&a)
    };
    let by_file = of(&samples, &plan);
    assert!(by_file.status.success(), "{}", stderr(&by_file));
    let by_session = of(&dir, &plan);
    assert!(by_session.status.success(), "{}", stderr(&by_session));
    assert_eq!(targets_xy(&json(&by_session)), targets_xy(&json(&by_file)));
    let o = of(&dir, &["--uncalibrated"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("--strips") && e.contains("--spacing") && e.contains("--speed"),
        "{e}"
    );
}
