//! A row of another field count than the header's is refused with its line and reason, by the
//! offline readers as the live decoder refuses a torn line. Seen on main: two lines a logger ran
//! together (`t,x,y,z` + `t,x,y,z` without the newline, or 5 fields under a 4-column header)
//! were used by `apply` and `evaluate` as a reading.

use crate::support::site::{Site, s, stderr};

#[test]
fn apply_and_evaluate_refuse_a_torn_row_by_line() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let text = std::fs::read_to_string(&spin).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let rows = lines.len() - 1;
    // Line 1000 runs into line 1001 (its newline lost); line 2000 has a fifth field.
    let run_together = format!("{}{}", lines[999], lines[1000]);
    let torn = site.with_line_at(&spin, "torn1.csv", 1000, &run_together);
    let torn = site.with_line_at(&torn, "torn.csv", 2000, &format!("{},7", lines[1999]));
    let out = site.path("out.csv");
    let o = site.ok(&site.apply_args(&cal, &torn, &out));
    let written = std::fs::read_to_string(&out).unwrap().lines().count() - 1;
    assert_eq!(written, rows - 2, "the two torn rows are not written");
    let o2 = site.ok(&["evaluate", s(&torn), "--calibration", s(&cal)]);
    for (what, e) in [("apply", stderr(&o)), ("evaluate", stderr(&o2))] {
        for line in [1000, 2000] {
            assert!(
                e.contains(&format!("torn.csv:{line}: ")) && e.contains("the header has 4"),
                "{what}: line {line}: {e}"
            );
        }
    }
}
