//! `map` and `grid` never give a plausible-looking map the data cannot support without saying
//! so. Seen on main: a walk of a few decimetres gave a 1 × 1 or 5 × 7 grid and no word; a
//! headless walk mapped with `--strips N` said nothing of finding other than N lines; the held
//! (`--in-memory`) and the bounded (`--bounded`) map of one recording were a row apart at
//! their edge (a strip's short last bin folded into a sub-cell by the bounded map only).

use crate::support::cmd::{json, run_no_color as run, targets_xy, text};
use crate::support::esri::{EsriGrid, read_esri};
use crate::support::gnss_walk::{WalkSpec, headless_walk, map_walk};
use crate::support::tmp::{arg, tmp};

/// `fluxmap simulate survey` of `strips` strips `length_m` long, `spacing_m` apart, at
/// `rate_hz`, one target mid-site, to `name` in `dir`.
fn simulate(
    dir: &tempfile::TempDir,
    name: &str,
    strips: usize,
    spacing_m: f64,
    length_m: f64,
    rate_hz: f64,
) -> String {
    let mid = (0.5 * (strips as f64 - 1.0) * spacing_m, 0.5 * length_m);
    let out = arg(dir, name);
    let o = run(&[
        "simulate",
        "survey",
        "--sensor",
        "generic",
        "--rate",
        &rate_hz.to_string(),
        "--strips",
        &strips.to_string(),
        "--spacing",
        &spacing_m.to_string(),
        "--length",
        &length_m.to_string(),
        "--target",
        &format!("{},{},0.8,1.0", mid.0, mid.1),
        "--seed",
        "5",
        "-o",
        &out,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    out
}

/// `map FILE --uncalibrated --strips … --spacing … --speed 1` plus `extra`.
fn map_file(file: &str, strips: usize, spacing_m: f64, extra: &[&str]) -> std::process::Output {
    let mut a: Vec<String> = [
        "map",
        file,
        "--uncalibrated",
        "--speed",
        "1",
        "--strips",
        &strips.to_string(),
        "--spacing",
        &spacing_m.to_string(),
    ]
    .map(String::from)
    .to_vec();
    a.extend(extra.iter().map(|s| s.to_string()));
    run(&a)
}

#[test]
fn a_walk_of_a_few_decimetres_is_refused_or_said_to_be_small() {
    let dir = tmp();
    // One strip 0.4 m long: a walker who hardly moved.
    let file = simulate(&dir, "short.csv", 1, 0.2, 0.4, 100.0);
    let grid = arg(&dir, "short.asc");
    // Its strips stretched to the 0.4 m planned. Cells of 0.25 m: less than two of them
    // walked. No map, and no grid left behind.
    let o = map_file(
        &file,
        1,
        0.2,
        &["--length", "0.4", "--cell", "0.25", "--grid-out", &grid],
    );
    let said = text(&o);
    assert!(!o.status.success(), "{said}");
    assert!(said.contains("the walk covers only 0."), "{said}");
    assert!(said.contains("no map can be made from it"), "{said}");
    assert!(
        !std::path::Path::new(&grid).exists(),
        "a refused map wrote {grid}"
    );
    // At the plan's own 5 cm cells: a map, said to be small, once in the text and once in JSON.
    let o = map_file(&file, 1, 0.2, &["--length", "0.4"]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert_eq!(said.matches("the walk covers only").count(), 1, "{said}");
    assert!(said.contains("warning: the walk covers only"), "{said}");
    let r = json(&map_file(&file, 1, 0.2, &["--length", "0.4", "--json"]));
    let small: Vec<&str> = r["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains("the walk covers only"))
        .collect();
    assert_eq!(small.len(), 1, "{}", r["warnings"]);
    assert!(small[0].contains("a small map"), "{}", small[0]);
}

#[test]
fn a_survey_of_its_planned_size_says_nothing_of_its_size() {
    let dir = tmp();
    let file = simulate(&dir, "site.csv", 6, 0.5, 12.0, 100.0);
    let o = map_file(&file, 6, 0.5, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("covers only"), "{}", text(&o));
}

/// A headless walk mapped with `--strips N`: lines found off N are said, naming none when
/// none stands out; lines found as planned say nothing.
#[test]
fn lines_found_off_the_strips_planned_on_the_command_line_are_said() {
    let root = tmp();
    let spec = WalkSpec {
        spacing_m: 0.5,
        length_m: 12.0,
        ..WalkSpec::rtk(6, 10.0)
    };
    let dir = headless_walk(root.path(), &spec);
    let planned = map_walk(&dir, &["--strips", "6"]);
    assert_eq!(planned.lines, 6, "{}", planned.said);
    assert!(!planned.said.contains("the plan has"), "{}", planned.said);
    let off = map_walk(&dir, &["--strips", "7"]);
    let said = off.report["warnings"].to_string();
    assert_eq!(
        said.matches("6 lines found, the plan has 7").count(),
        1,
        "{said}"
    );
}

/// Two ESRI grids the same cell by cell: the same header, the same blank cells, and values
/// within `tol_nt`.
fn assert_same_grid(held: &EsriGrid, bounded: &EsriGrid, tol_nt: f64, what: &str) {
    assert_eq!(
        (held.ncols, held.nrows, held.cell_m),
        (bounded.ncols, bounded.nrows, bounded.cell_m),
        "{what}: shapes"
    );
    assert!(
        (held.xll_m - bounded.xll_m).abs() < 1e-9 && (held.yll_m - bounded.yll_m).abs() < 1e-9,
        "{what}: origins ({}, {}) and ({}, {})",
        held.xll_m,
        held.yll_m,
        bounded.xll_m,
        bounded.yll_m
    );
    for (j, (a, b)) in held.rows.iter().zip(&bounded.rows).enumerate() {
        for (i, (u, v)) in a.iter().zip(b).enumerate() {
            assert_eq!(
                u.is_nan(),
                v.is_nan(),
                "{what}: cell ({i}, row {j} from the north) {u} vs {v}"
            );
            if u.is_finite() {
                assert!(
                    (u - v).abs() <= tol_nt,
                    "{what}: cell ({i}, row {j}): {u} vs {v}"
                );
            }
        }
    }
}

/// The held and the bounded map of one recording, cell by cell: at 100 Hz the sketch both
/// segment is the recording, so the grids are the same to the digit (above it, see
/// [`held_and_bounded_grids_are_the_same_above_a_hundred_hertz`]).
#[test]
fn held_and_bounded_grids_agree_cell_by_cell_edge_rows_included() {
    let dir = tmp();
    let file = simulate(&dir, "w100.csv", 7, 0.5, 12.3, 100.0);
    for extra in [
        &["--length", "12.3"][..],
        &[],
        &["--cell", "0.3", "--length", "12.3"],
    ] {
        let grids: Vec<EsriGrid> = ["--in-memory", "--bounded"]
            .iter()
            .map(|path| {
                let g = arg(&dir, &format!("g{path}.asc"));
                let mut a = vec![*path, "--grid-out", &g];
                a.extend(extra);
                let o = map_file(&file, 7, 0.5, &a);
                assert!(o.status.success(), "{path}: {}", text(&o));
                read_esri(std::path::Path::new(&g))
            })
            .collect();
        assert_same_grid(&grids[0], &grids[1], 0.0, &format!("100 Hz {extra:?}"));
    }
}

/// `grid POINTS.csv` of points a few centimetres apart (a logger that stood still): refused,
/// as `map` refuses such a walk; at cells fine enough for them, a small map said once.
#[test]
fn grid_of_points_that_hardly_moved_is_refused() {
    let dir = tmp();
    let points = arg(&dir, "still.csv");
    let mut csv = String::from("x,y,value_nt\n");
    for k in 0..40 {
        let (x, y) = (0.01 * (k % 5) as f64, 0.01 * (k / 5) as f64);
        csv.push_str(&format!("{x},{y},{}\n", (k as f64).sin()));
    }
    std::fs::write(&points, csv).expect("the points");
    let o = run(&["grid", &points]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("no map can be made from it"),
        "{}",
        text(&o)
    );
    let o = run(&["grid", &points, "--cell", "0.01"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        text(&o).matches("the walk covers only").count(),
        1,
        "{}",
        text(&o)
    );
}

/// A positioned zig-zag of 21 strips 1.0 m long, 0.5 m apart, a few mm of jitter, 0.1 m
/// between points: the track's turns were judged only once a line ran over a metre, so two
/// pairs of strips went as one (19 lines, no word). 21 lines now; `--strips 22` says the
/// count is off.
#[test]
fn metre_strips_are_one_line_each_and_a_count_off_the_plan_is_said() {
    let dir = tmp();
    let points = arg(&dir, "metre.csv");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut noise = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01
    };
    let mut csv = String::from("x,y,value_nt\n");
    for l in 0..21 {
        for k in 0..=10 {
            let y = 0.1 * k as f64;
            let y = if l % 2 == 0 { y } else { 1.0 - y };
            let (x, y) = (0.5 * l as f64 + noise(), y + noise());
            csv.push_str(&format!("{x:.4},{y:.4},{:.3}\n", 3.0 * (x - 5.0).sin()));
        }
    }
    std::fs::write(&points, csv).expect("the points");
    let o = run(&["map", &points, "--strips", "21", "--cell", "0.1"]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(said.contains("231 points on 21 lines"), "{said}");
    assert!(!said.contains("the plan has"), "{said}");
    let o = run(&["map", &points, "--strips", "22", "--cell", "0.1"]);
    let said = text(&o);
    assert_eq!(
        said.matches("21 lines found, the plan has 22").count(),
        1,
        "{said}"
    );
}

/// The grid of `args` (a `map` or `grid` command line) written to `name` in `dir`, and the
/// run's JSON report.
fn grid_and_report(
    dir: &tempfile::TempDir,
    name: &str,
    args: &[&str],
) -> (EsriGrid, serde_json::Value) {
    let g = arg(dir, name);
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--grid-out", &g, "--json"]);
    let o = run(&a);
    assert!(o.status.success(), "{a:?}: {}", text(&o));
    (read_esri(std::path::Path::new(&g)), json(&o))
}

/// `grid POINTS.csv` of a clean walk's points (`map --points-out`), held and bounded: seen
/// 13 × 54 cells held against 13 × 53 bounded (41 × 49 against 41 × 47 on a larger walk), the
/// targets 0.003 m apart. The bounded read gridded the sub-cells it folded the points into,
/// whose means lie inside the walk's outermost points; the held read gridded every point.
/// Both now grid the same sub-cells: the same cells, the same values.
#[test]
fn grid_of_a_walks_points_is_the_same_held_and_bounded() {
    let dir = tmp();
    let file = simulate(&dir, "w100.csv", 7, 0.5, 12.3, 100.0);
    let points = arg(&dir, "points.csv");
    let o = map_file(&file, 7, 0.5, &["--points-out", &points]);
    assert!(o.status.success(), "{}", text(&o));
    for cell in ["0.25", "0.3", "0.1"] {
        let [(held, rh), (bounded, rb)] = ["--in-memory", "--bounded"].map(|how| {
            grid_and_report(
                &dir,
                &format!("g{how}.asc"),
                &["grid", &points, how, "--cell", cell],
            )
        });
        // The background is taken off before the fold held, after it bounded: the same to
        // a rounding (the ESRI text has 0.001 nT).
        assert_same_grid(&held, &bounded, 0.0011, &format!("grid --cell {cell}"));
        assert_eq!(rh["grid"]["nx"], rb["grid"]["nx"], "cell {cell}");
        assert_eq!(rh["grid"]["ny"], rb["grid"]["ny"], "cell {cell}");
        assert_eq!(
            rh["grid"]["filled_pct"], rb["grid"]["filled_pct"],
            "cell {cell}"
        );
        let (a, b) = (targets_xy(&rh), targets_xy(&rb));
        assert_eq!(a.len(), b.len(), "cell {cell}: {a:?} vs {b:?}");
        for (p, q) in a.iter().zip(&b) {
            // Held, the targets are still fitted on every point; bounded on the sub-cells.
            assert!(
                (p.0 - q.0).hypot(p.1 - q.1) <= 0.01,
                "cell {cell}: {a:?} vs {b:?}"
            );
        }
    }
}

/// The "n × m cells" of a small map's warning, from its text.
fn cells_said(warnings: &serde_json::Value) -> Option<(u64, u64)> {
    let w = warnings
        .as_array()?
        .iter()
        .filter_map(|w| w.as_str())
        .find(|w| w.contains("the walk covers only"))?;
    let inner = w.split('(').nth(1)?.split(" cells").next()?;
    let (a, b) = inner.split_once(" × ")?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

/// A small map's warning counts the grid's cells: seen "4 × 4 cells" said of a 5 × 5 grid
/// (the warning counted the walk's extent by its own rule, the grid reaches a tenth of a cell
/// past its outermost points).
#[test]
fn a_small_maps_warning_counts_the_cells_of_the_grid_made() {
    let dir = tmp();
    // Points 0.02 … 0.98 m on both axes: 0.96 m is 3.84 cells of 0.25 m, a 5 × 5 grid from
    // the origin (its first and last centres a tenth of a cell or less outside the points).
    for (name, lo, hi) in [
        ("a.csv", 0.02, 0.98),
        ("b.csv", 0.06, 0.97),
        ("c.csv", 0.0, 1.1),
    ] {
        let points = arg(&dir, name);
        let mut csv = String::from("x,y,value_nt\n");
        let n = 9;
        for j in 0..n {
            for i in 0..n {
                let f = |k: usize| lo + (hi - lo) * k as f64 / (n - 1) as f64;
                csv.push_str(&format!("{},{},{}\n", f(i), f(j), (i * j) as f64 * 0.1));
            }
        }
        std::fs::write(&points, csv).expect("the points");
        for how in ["--in-memory", "--bounded"] {
            let (g, r) = grid_and_report(&dir, "small.asc", &["grid", &points, how]);
            let said = cells_said(&r["warnings"])
                .unwrap_or_else(|| panic!("{name} {how}: no cells said: {}", r["warnings"]));
            assert_eq!(
                said,
                (g.ncols as u64, g.nrows as u64),
                "{name} {how}: {}",
                r["warnings"]
            );
        }
    }
    // `map` of a walk of a few decimetres (its warning said by the same rule).
    let file = simulate(&dir, "short.csv", 1, 0.2, 0.4, 100.0);
    for how in ["--in-memory", "--bounded"] {
        let g = arg(&dir, "short.asc");
        let o = map_file(
            &file,
            1,
            0.2,
            &["--length", "0.4", how, "--grid-out", &g, "--json"],
        );
        assert!(o.status.success(), "{}", text(&o));
        let r = json(&o);
        let grid = read_esri(std::path::Path::new(&g));
        let said = cells_said(&r["warnings"]).expect("a small map said");
        assert_eq!(said, (grid.ncols as u64, grid.nrows as u64), "map {how}");
    }
}

/// The held and the bounded map of one recording above 100 Hz: seen up to 2.6 nT apart next
/// to a 260 nT anomaly, as the bounded map found the strip ends on its 100 Hz sketch and the
/// held map on every sample. One rule for both: the same grid to the digit, the same targets.
#[test]
fn held_and_bounded_grids_are_the_same_above_a_hundred_hertz() {
    let dir = tmp();
    for rate in [1000.0, 3000.0] {
        let file = simulate(&dir, &format!("w{rate}.csv"), 7, 0.5, 12.3, rate);
        let [(held, rh), (bounded, rb)] = ["--in-memory", "--bounded"].map(|how| {
            grid_and_report(
                &dir,
                &format!("g{how}.asc"),
                &[
                    "map",
                    &file,
                    how,
                    "--uncalibrated",
                    "--speed",
                    "1",
                    "--strips",
                    "7",
                    "--spacing",
                    "0.5",
                ],
            )
        });
        assert_same_grid(&held, &bounded, 0.0, &format!("{rate} Hz"));
        assert_eq!(targets_xy(&rh), targets_xy(&rb), "{rate} Hz");
        assert!(!targets_xy(&rh).is_empty(), "{rate} Hz");
    }
}

/// Seen with a serial sensor unplugged for 4 s mid-strip: the strip had no samples for 4.2 m,
/// right over the target, and `map SESSION` (and the TUI's map) showed the grid "98 % filled"
/// and said nothing: the hole was filled in from the strips beside it. A hole along a strip
/// wider than the line spacing is now said, naming the strip and where along it; the same
/// walk whole says nothing.
#[test]
fn a_hole_along_a_strip_is_said_naming_the_strip_and_where() {
    assert!(holes_said(100.0, 1.0, false).is_empty());
    let said = holes_said(100.0, 1.0, true);
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].starts_with("strip 3 has no samples for 4.") && said[0].contains(" m along it"),
        "{}",
        said[0]
    );
}

/// Seen mapping a recording at 1 Hz with `--speed 1 --spacing 1`: every step between two
/// samples (1.0 m, a hair over the spacing) was a hole, 358 warnings of "no samples for 1.0 m"
/// burying the report. A sensor sampling sparser than the line spacing (2 Hz at 1 m/s over
/// strips 0.25 m apart) leaves steps wider than the spacing all along every strip: those are
/// its sampling, not holes. The same 4 s lost mid-strip is still said, once.
#[test]
fn a_sparse_sensor_s_steps_are_not_holes_but_a_loss_still_is() {
    let whole = holes_said(2.0, 0.25, false);
    assert!(
        whole.is_empty(),
        "{} said, first {:?}",
        whole.len(),
        whole.first()
    );
    let said = holes_said(2.0, 0.25, true);
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].starts_with("strip 3 has no samples for "),
        "{}",
        said[0]
    );
}

/// The hole warnings of `map SESSION` on five strips of 20 m walked at 1 m/s with 5 s turns,
/// sampled at `rate_hz` over strips `spacing_m` apart; `holed`: the sensor lost 8–12 s into
/// strip 3.
fn holes_said(rate_hz: f64, spacing_m: f64, holed: bool) -> Vec<String> {
    use crate::support::gnss_session::{PlannedWalk, write_planned_session};
    use fluxmap::sample::Sample;
    use fluxmap::survey::plan::Plan;
    let plan = Plan {
        strips: 5,
        spacing_m,
        length_m: Some(20.0),
        speed_m_s: 1.0,
        rate_hz,
        ..Plan::default()
    };
    let strips: Vec<(f64, f64)> = (0..5)
        .map(|k| (1.0 + 25.0 * k as f64, 21.0 + 25.0 * k as f64))
        .collect();
    let lost = (strips[2].0 + 8.0, strips[2].0 + 12.0);
    let walk: Vec<Sample> = (0..(127.0 * rate_hz) as usize)
        .map(|k| k as f64 / rate_hz)
        .filter(|t| !holed || *t < lost.0 || *t > lost.1)
        .map(|t| Sample::new(t, [20000.0, 1000.0, 43000.0 + (0.3 * t).sin()]))
        .collect();
    let root = tmp();
    let dir = root.path().join("walk");
    let walked = PlannedWalk {
        plan: &plan,
        strips: &strips,
        ends_name_starts: true,
    };
    write_planned_session(&dir, rate_hz, &walk, walked);
    let r = json(&run(&[
        "map",
        dir.to_str().unwrap(),
        "--uncalibrated",
        "--json",
    ]));
    r["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains("no samples for"))
        .map(String::from)
        .collect()
}
