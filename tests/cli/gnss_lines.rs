//! The lines of a headless GNSS walk (`map SESSION_DIR`, `grid SESSION_DIR`) as the field sees
//! them. Seen: a 10 Hz RTK receiver cut 3 walked strips into 16 lines (at 1 m/s a fix is
//! 0.1 m from the last, and a few centimetres of noise and sway made steps look like they went
//! back; a 1 s dropout was a "jump" of 10 steps), the spacing came out ~1 mm and `grid`
//! refused; autonomous fixes gave 25 lines for 21 strips. Each row: one line per strip walked,
//! the strips' spacing within 10 %.

use crate::support::cmd::{run_no_color as run, text};
use crate::support::gnss_walk::{WalkSpec, headless_walk, map_walk};

/// A walk, what `map` must find, and what else it is given.
struct Row {
    spec: WalkSpec,
    /// The spacing measured must be within this share of the walked one (None: not judged).
    spacing_within: Option<f64>,
    extra: &'static [&'static str],
}

fn rtk(strips: usize, spacing_m: f64, length_m: f64, rate_hz: f64) -> Row {
    Row {
        spec: WalkSpec {
            spacing_m,
            length_m,
            ..WalkSpec::rtk(strips, rate_hz)
        },
        spacing_within: Some(0.1),
        extra: &[],
    }
}

fn check(row: &Row) {
    let root = tempfile::tempdir().unwrap();
    let s = &row.spec;
    let dir = headless_walk(root.path(), s);
    let w = map_walk(&dir, row.extra);
    eprintln!(
        "{}: {} lines for {} strips, spacing {:?} m (walked {} m); left out {}",
        s.name(),
        w.lines,
        s.strips,
        w.spacing_m,
        s.spacing_m,
        w.report["left_out"]
    );
    assert_eq!(w.lines, s.strips, "{}: {}", s.name(), w.report["strips"]);
    if let Some(share) = row.spacing_within {
        let got = w.spacing_m.unwrap_or(f64::NAN);
        assert!(
            (got - s.spacing_m).abs() <= share * s.spacing_m,
            "{}: lines {got} m apart, walked {} m",
            s.name(),
            s.spacing_m
        );
    }
}

#[test]
fn rtk_at_10_hz_three_strips_are_three_lines_and_grid_maps_them() {
    let row = rtk(3, 1.0, 20.0, 10.0);
    check(&row);
    // `grid` takes its cell from the measured spacing: a millimetre was refused.
    let root = tempfile::tempdir().unwrap();
    let dir = headless_walk(root.path(), &row.spec);
    let g = run(&["grid", dir.to_str().unwrap()]);
    assert!(g.status.success(), "{}", text(&g));
    assert!(text(&g).contains("3 lines found"), "{}", text(&g));
}

#[test]
fn rtk_at_5_hz_three_strips_are_three_lines() {
    check(&rtk(3, 1.0, 20.0, 5.0));
}

#[test]
fn rtk_at_10_hz_twenty_strips_are_twenty_lines() {
    check(&rtk(20, 0.5, 12.0, 10.0));
}

#[test]
fn rtk_at_5_hz_twenty_strips_are_twenty_lines() {
    check(&rtk(20, 0.5, 12.0, 5.0));
}

/// The simulator's autonomous grade (1.5 m, wandering over a minute), mapped by its fixes
/// (`--gnss-max-sigma 3`): its lines are the strips; their spacing is the wander's to judge,
/// not the splitter's (the across-track error moves by decimetres from strip to strip).
#[test]
fn autonomous_fixes_give_one_line_per_strip() {
    for rate_hz in [5.0, 1.0] {
        check(&Row {
            spec: WalkSpec {
                spacing_m: 0.5,
                length_m: 12.0,
                grade: "autonomous",
                sway_m: 0.0,
                ..WalkSpec::rtk(21, rate_hz)
            },
            spacing_within: None,
            extra: &["--gnss-max-sigma", "3"],
        });
    }
}

/// Seen (a new user's 10 Hz RTK walk, recorded headless from the simulator's survey and its
/// log): held, the map was 5 % filled (bounded: 100 %). Every sample is triangulated there, and
/// a 10 Hz track's wiggle makes most edges millimetres long, so the longest edge allowed (3× the
/// median) left out every triangle across two lines. The lines' spacing bounds the edge now,
/// as a planned survey's does: held and bounded both fill the walked area.
#[test]
fn a_10_hz_walk_fills_its_grid_held_and_bounded() {
    let root = tempfile::tempdir().unwrap();
    let spec = WalkSpec {
        spacing_m: 0.5,
        length_m: 12.0,
        ..WalkSpec::rtk(6, 10.0)
    };
    let dir = headless_walk(root.path(), &spec);
    for path in ["--in-memory", "--bounded"] {
        let w = map_walk(&dir, &[path]);
        assert_eq!(w.lines, spec.strips, "{path}: {}", w.said);
        let filled = w.report["grid"]["filled_pct"]
            .as_f64()
            .expect("the grid's fill");
        assert!(filled >= 80.0, "{path}: {filled:.0} % filled: {}", w.said);
    }
}
