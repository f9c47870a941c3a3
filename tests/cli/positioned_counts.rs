//! A positioned file mapped held and in bounded memory must say the same of it: found by the
//! attack on main (a file whose second half lies 1 km off).

use crate::support::cmd::{json, run_no_color as run};
use crate::support::tmp::tmp;

/// Seen on main: `grid FILE --bounded` of a file whose second half lies 1 km off said "the grid
/// is 1.0 % filled: its 2016 points spread over …" of a file of 2541 points (it counted the
/// sub-cells it folded them into); held said 2541. Both say the file's points.
#[test]
fn a_mostly_empty_grid_counts_the_files_points_held_and_bounded() {
    let d = tmp();
    let path = d.path().join("two_surveys.csv");
    let mut csv = String::from("x,y,value_nt,line\n");
    let (lines, per_line) = (21, 121);
    for l in 0..lines {
        for k in 0..per_line {
            let y = if l % 2 == 0 { k } else { per_line - 1 - k } as f64 * 0.1;
            let far_m = if l >= lines / 2 { 1000.0 } else { 0.0 };
            let x = l as f64 * 0.5 + far_m;
            let v = 50000.0 + (x * 0.7).sin() * 3.0 + (y * 1.3).cos() * 2.0;
            csv.push_str(&format!("{x},{y},{v},{}\n", l + 1));
        }
    }
    std::fs::write(&path, csv).unwrap();
    let n = lines * per_line;
    for how in ["--in-memory", "--bounded"] {
        let o = run(&["grid", &path.display().to_string(), how, "--json"]);
        assert!(
            o.status.success(),
            "{how}: {}",
            crate::support::cmd::text(&o)
        );
        let r = json(&o);
        let said = r["warnings"].to_string();
        assert!(
            said.contains(&format!("filled: its {n} points spread over")),
            "{how}: {said}"
        );
    }
}
