//! One recording given twice, or a column named twice. Seen on main: `calibrate s.csv s.csv`
//! (also through a hard link) fitted "2 files" of double the samples; `evaluate --strategies
//! s.csv s.csv` gave "means over 2 spins"; a header `t,x,y,z,x` (or `mx` twice) read the first
//! and said nothing. Each is now refused, naming the file or the column.

use crate::support::site::{Site, s, stderr};

#[test]
fn the_same_spin_twice_or_through_a_hard_link_is_refused_naming_it() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let link = site.path("link.csv");
    std::fs::hard_link(&spin, &link).unwrap();
    let cal = site.path("cal.toml");
    for second in [&spin, &link] {
        let o = site.run(&[
            "calibrate",
            s(&spin),
            s(second),
            "--sensor",
            "mag649",
            "-o",
            s(&cal),
        ]);
        assert!(!o.status.success(), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("given twice") && stderr(&o).contains(s(second)),
            "{}",
            stderr(&o)
        );
        assert!(!cal.exists());
        let o = site.run(&[
            "evaluate",
            "--strategies",
            s(&spin),
            s(second),
            "--sensor",
            "mag649",
        ]);
        assert!(!o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("given twice"), "{}", stderr(&o));
    }
}

#[test]
fn a_column_that_is_read_named_twice_is_refused_naming_it() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let text = std::fs::read_to_string(&spin).unwrap();
    let mut lines = text.lines();
    lines.next();
    let rows: Vec<&str> = lines.collect();
    let cal = site.path("cal.toml");
    for (header, extra, column) in [("t,x,y,z,x", ",1", "'x'"), ("t,mx,my,mz,mx", ",1", "'mx'")] {
        let p = site.path("twice.csv");
        let body: Vec<String> = rows.iter().map(|r| format!("{r}{extra}")).collect();
        std::fs::write(&p, format!("{header}\n{}\n", body.join("\n"))).unwrap();
        let o = site.run(&["calibrate", s(&p), "--sensor", "mag649", "-o", s(&cal)]);
        assert!(!o.status.success(), "{header}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(column) && e.contains("named twice"),
            "{header}: {e}"
        );
    }
}
