//! Acceptance of the survey chain on generated walks: segmentation against the truth, every
//! target found and placed, depth within 30 %, at most one false target.

use crate::support::survey::{Walk, nearest_target, placement_errors};
use fluxmap::survey::pipeline::{MapOptions, map_survey};
use fluxmap::survey::process::corrected_vectors;
use fluxmap::survey::segment::{HeadingRule, SegmentMethod, segment};

fn options(w: &Walk) -> MapOptions {
    w.map_options()
}

fn segmentation_agreement(w: &Walk) -> (f64, usize, usize) {
    let out = w.run();
    let v = corrected_vectors(&out.samples, &out.correction);
    let t: Vec<f64> = out.samples.iter().map(|s| s.t).collect();
    let seg = segment(
        &v,
        &t,
        &[],
        SegmentMethod::Heading,
        &HeadingRule::default(),
        w.strips,
    );
    let mask = seg.scan_mask(out.samples.len());
    let agree = mask.iter().zip(&out.scan).filter(|(a, b)| a == b).count();
    (
        agree as f64 / mask.len() as f64,
        seg.found(),
        out.strips_walked,
    )
}

#[test]
fn segmentation_matches_truth_on_995_permille() {
    for seed in [1, 2, 3] {
        let w = Walk::seeded(seed);
        let (share, found, walked) = segmentation_agreement(&w);
        eprintln!(
            "seed {seed}: segmentation agrees on {:.3} % of samples, {found}/{walked} strips",
            100.0 * share
        );
        assert!(share >= 0.995, "seed {seed}: {share}");
        assert_eq!(found, walked);
    }
}

#[test]
fn three_dipoles_found_placed_and_sized() {
    for seed in [11, 12, 13] {
        let w = Walk::seeded(seed);
        let out = w.run();
        let map = map_survey(
            &out.samples,
            &out.markers,
            &out.correction,
            None,
            &options(&w),
        )
        .unwrap();
        assert_eq!(map.segmentation.found(), w.strips, "{:?}", map.warnings);
        let mut matched = vec![false; map.targets.targets.len()];
        for d in &w.dipoles {
            let (k, t) = nearest_target(&map.targets.targets, d.x_m, d.y_m).expect("some target");
            matched[k] = true;
            let (err, peak_err, depth_err) = placement_errors(t, d.x_m, d.y_m, d.depth_m);
            eprintln!(
                "seed {seed}: dipole {:.1} A·m² at {:.1} m: fit error {err:.3} m, peak error {peak_err:.3} m, depth {:.2} m ({:.0} %), moment {:.2}, R² {:.3}",
                d.moment_magnitude_am2(),
                d.depth_m,
                t.depth_m,
                100.0 * depth_err,
                t.moment_am2,
                t.quality
            );
            assert!(err <= 0.25, "seed {seed}: {t:?}");
            assert!(peak_err <= 0.75, "seed {seed}: {t:?}");
            assert!(depth_err <= 0.30, "seed {seed}: {t:?}");
        }
        let false_targets = matched.iter().filter(|m| !**m).count();
        eprintln!(
            "seed {seed}: {} targets, {false_targets} false",
            matched.len()
        );
        assert!(
            false_targets <= 1,
            "seed {seed}: {:#?}",
            map.targets.targets
        );
    }
}
