//! The lines of a headless GNSS walk as the field sees them: a 10 Hz RTK receiver on a swaying
//! pole (fixes 0.1 m apart at 1 m/s, a few cm of noise) and an autonomous one (metres of
//! wander) must give one line per strip walked and the strips' spacing, not a line cut wherever
//! the noise made a step look like it went back.

use crate::support::gnss_walk::{WalkSpec, headless_walk, map_walk};

#[test]
fn probe() {
    let root = tempfile::tempdir().unwrap();
    for spec in [WalkSpec::rtk(3, 10.0), WalkSpec::rtk(3, 5.0)] {
        let dir = headless_walk(root.path(), &spec);
        let w = map_walk(&dir, &[]);
        eprintln!("{}: {} lines, spacing {:?} m; strips {}", spec.name(), w.lines, w.spacing_m, w.report["strips"]);
    }
}
