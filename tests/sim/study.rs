//! The hardware study shows the study's trends with the plain algebraic fit (its method):
//! calibrated p-p falls as the bandwidth rises, converter averaging is worse at every
//! bandwidth, and fast spins are worse than slow ones.

use fluxmap::io::profiles::shipped;
use fluxmap::sim::study::{StudyRow, run_study, study_cases};

fn row<'a>(rows: &'a [StudyRow], group: &str, bw: f64, avg: u32, spin: f64) -> &'a StudyRow {
    rows.iter()
        .find(|r| {
            r.group == group
                && r.bandwidth_hz == Some(bw)
                && r.internal_avg == avg
                && r.spin_rate_deg_s == spin
        })
        .unwrap_or_else(|| panic!("no row {group} {bw} Hz avg {avg} {spin} °/s"))
}

#[test]
fn study_shows_the_trends_of_the_studys_table_13() {
    for seed in [1, 2, 3] {
        let rows = run_study(&study_cases(true), shipped, seed, true).unwrap();
        for r in &rows {
            assert!(r.error.is_none(), "seed {seed}: {r:?}");
            assert!(r.raw_ptp_nt > 10.0 * r.calibrated_ptp_nt || r.bandwidth_hz == Some(5.0));
        }
        let cal = |bw, avg| row(&rows, "bandwidth", bw, avg, 36.0).calibrated_ptp_nt;
        eprintln!(
            "seed {seed}: calibrated p-p (avg 5 / none): 5 Hz {:.2}/{:.2}, 30 Hz {:.2}/{:.2}, 250 Hz {:.2}/{:.2}",
            cal(5.0, 5),
            cal(5.0, 1),
            cal(30.0, 5),
            cal(30.0, 1),
            cal(250.0, 5),
            cal(250.0, 1)
        );
        for avg in [1, 5] {
            assert!(cal(5.0, avg) > cal(30.0, avg), "seed {seed} avg {avg}");
            assert!(cal(30.0, avg) > cal(250.0, avg), "seed {seed} avg {avg}");
        }
        for bw in [5.0, 30.0, 250.0] {
            assert!(cal(bw, 5) > cal(bw, 1), "seed {seed}: averaging at {bw} Hz");
        }
        let slow = row(&rows, "spin rate", 30.0, 1, 36.0).calibrated_ptp_nt;
        let fast = row(&rows, "spin rate", 30.0, 1, 180.0).calibrated_ptp_nt;
        assert!(fast > 2.0 * slow, "seed {seed}: fast {fast} vs slow {slow}");
    }
}
