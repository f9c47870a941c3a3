//! Known-answer and property tests of the calibration engine on points generated from a known
//! sensor error: raw = A h + b with A = M⁻¹, h on a sphere.

use fluxmap::Sample;
use fluxmap::calib::moments::Moments;
use fluxmap::calib::{CalibError, CalibOptions, Correction, Normalize, calibrate};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// A sensor error: non-orthogonality (small lower-triangular mixing), scale errors, offset.
fn sensor_error(
    angles_deg: [f64; 3],
    scale: [f64; 3],
    offset_nt: [f64; 3],
) -> (Matrix3<f64>, Vector3<f64>) {
    let [a, b, c] = angles_deg.map(f64::to_radians);
    // Axis 1 along x; axis 2 tilted by a in the xy plane; axis 3 tilted by b, c out of z.
    let axes = Matrix3::new(
        1.0,
        0.0,
        0.0,
        a.sin(),
        a.cos(),
        0.0,
        b.sin(),
        c.sin(),
        (1.0 - b.sin().powi(2) - c.sin().powi(2)).sqrt(),
    );
    let s = Matrix3::from_diagonal(&Vector3::from(scale));
    (s * axes, Vector3::from(offset_nt))
}

fn random_unit(rng: &mut SmallRng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.sample::<f64, _>(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        );
        if v.norm() > 1e-6 {
            return v.normalize();
        }
    }
}

fn spin(
    a: &Matrix3<f64>,
    b: &Vector3<f64>,
    field_nt: f64,
    n: usize,
    noise_nt: f64,
    seed: u64,
) -> Vec<Sample> {
    let mut rng = SmallRng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let h = random_unit(&mut rng) * field_nt;
            let mut raw = a * h + b;
            for k in 0..3 {
                raw[k] += noise_nt * rng.sample::<f64, _>(StandardNormal);
            }
            Sample::new(i as f64 / 100.0, [raw[0], raw[1], raw[2]])
        })
        .collect()
}

fn options() -> CalibOptions {
    CalibOptions {
        dynamics: false,
        ..CalibOptions::default()
    }
}

/// The options of `options()`, the corrected field normalised to `field_nt`.
fn field_options(field_nt: f64) -> CalibOptions {
    CalibOptions {
        normalize: Normalize::Field(field_nt),
        ..options()
    }
}

/// The true correction's shape MᵀM and offset, which a fit must give back whatever its rotation.
fn assert_recovers(
    c: &Correction,
    a: &Matrix3<f64>,
    b: &Vector3<f64>,
    tol_rel: f64,
    tol_offset_nt: f64,
) {
    let m_true = a.try_inverse().unwrap();
    let m = fluxmap::calib::fit::from_rows(&c.matrix);
    let shape_true = m_true.transpose() * m_true;
    let shape = m.transpose() * m;
    let err = (shape - shape_true).norm() / shape_true.norm();
    assert!(err < tol_rel, "shape error {err:e}");
    for k in 0..3 {
        assert!(
            (c.offset_nt[k] - b[k]).abs() < tol_offset_nt,
            "offset {:?} vs {b:?}",
            c.offset_nt
        );
    }
}

#[test]
fn noiseless_spin_gives_back_m_and_b() {
    let (a, b) = sensor_error(
        [1.0, -0.7, 0.5],
        [1.005, 0.996, 1.002],
        [100.0, -80.0, 55.0],
    );
    let s = spin(&a, &b, 45_000.0, 5_000, 0.0, 1);
    let r = calibrate(&s, &field_options(45_000.0)).unwrap();
    assert_recovers(&r.correction, &a, &b, 1e-9, 1e-5);
    assert!(r.quality_after.ptp_nt < 1e-5, "{}", r.quality_after.ptp_nt);
}

#[test]
fn noisy_spin_gives_back_m_and_b_within_noise() {
    let (a, b) = sensor_error([0.9, 0.4, -1.0], [0.995, 1.004, 1.0], [-60.0, 100.0, 20.0]);
    let s = spin(&a, &b, 45_000.0, 50_000, 0.1, 2);
    let r = calibrate(&s, &field_options(45_000.0)).unwrap();
    assert_recovers(&r.correction, &a, &b, 2e-6, 0.05);
    // The residual is the noise.
    assert!(r.quality_after.std_nt < 0.12, "{}", r.quality_after.std_nt);
    assert!(r.quality_before.ptp_nt > 100.0);
}

#[test]
fn plain_algebraic_fit_also_recovers_a_noiseless_sensor() {
    let (a, b) = sensor_error([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [100.0, 100.0, 100.0]);
    let s = spin(&a, &b, 45_000.0, 2_000, 0.0, 3);
    let r = calibrate(&s, &options().plain_algebraic()).unwrap();
    assert!(r.quality_after.ptp_nt < 1e-4);
    assert_eq!(r.method, "ellipsoid-rms");
}

#[test]
fn normalisations_set_the_radius() {
    let (a, b) = sensor_error([1.0, -0.5, 0.3], [1.01, 0.99, 1.0], [10.0, 20.0, 30.0]);
    let s = spin(&a, &b, 45_000.0, 5_000, 0.0, 4);
    let field = calibrate(&s, &field_options(44_321.0)).unwrap();
    assert!((field.quality_after.mean_nt - 44_321.0).abs() < 1e-3);
    let rms = calibrate(&s, &options()).unwrap();
    let vol = calibrate(
        &s,
        &CalibOptions {
            normalize: Normalize::Volume,
            ..options()
        },
    )
    .unwrap();
    // The raw ellipsoid's axes are within 1 % of 45,000 nT, so both radii are too.
    assert!(
        (rms.field_nt / 45_000.0 - 1.0).abs() < 0.01,
        "{}",
        rms.field_nt
    );
    assert!(
        (vol.field_nt / 45_000.0 - 1.0).abs() < 0.01,
        "{}",
        vol.field_nt
    );
    assert!((vol.field_nt - rms.field_nt).abs() > 1e-6);
}

#[test]
fn static_planar_short_and_nan_data_are_refused() {
    let (a, b) = sensor_error([1.0, 0.0, 0.0], [1.0; 3], [0.0; 3]);
    let still: Vec<Sample> = (0..1000)
        .map(|i| Sample::new(i as f64, [45_000.0, 0.1 * (i % 7) as f64, 0.0]))
        .collect();
    assert!(matches!(
        calibrate(&still, &options()),
        Err(CalibError::Static { .. })
    ));
    let planar: Vec<Sample> = (0..1000)
        .map(|i| {
            let t = i as f64 * 0.05;
            let h = a * Vector3::new(t.cos(), t.sin(), 0.0) * 45_000.0 + b;
            Sample::new(t, [h[0], h[1], h[2]])
        })
        .collect();
    assert!(
        matches!(
            calibrate(&planar, &options()),
            Err(CalibError::Planar { .. })
        ),
        "{:?}",
        calibrate(&planar, &options()).err()
    );
    let short = spin(&a, &b, 45_000.0, 49, 0.0, 5);
    assert!(matches!(
        calibrate(&short, &options()),
        Err(CalibError::TooFewSamples { got: 49, .. })
    ));
    let nan: Vec<Sample> = (0..100)
        .map(|i| Sample::new(i as f64, [f64::NAN; 3]))
        .collect();
    assert_eq!(
        calibrate(&nan, &options()).unwrap_err(),
        CalibError::NoFiniteValues
    );
    assert_eq!(
        calibrate(&[], &options()).unwrap_err(),
        CalibError::NoFiniteValues
    );
}

#[test]
fn a_small_cap_of_orientations_is_refused_for_coverage() {
    let (a, b) = sensor_error([1.0, 0.5, 0.2], [1.0; 3], [50.0, 0.0, 0.0]);
    let mut rng = SmallRng::seed_from_u64(9);
    // Directions within ~50° of +z: about 18 % of the sphere.
    let s: Vec<Sample> = (0..5000)
        .filter_map(|i| {
            let v = random_unit(&mut rng);
            (v[2] > 0.64).then(|| {
                let h = a * v * 45_000.0 + b;
                Sample::new(i as f64, [h[0], h[1], h[2]])
            })
        })
        .collect();
    let err = calibrate(&s, &options()).unwrap_err();
    // Refused for what its directions determine, naming the turn that is missing.
    assert!(matches!(err, CalibError::Unobservable { .. }), "{err:?}");
    assert!(err.to_string().contains("upside down"), "{err}");
    assert!(
        err.to_string().contains("turn it about its x or y axis"),
        "{err}"
    );
}

#[test]
fn nan_rows_in_a_good_spin_are_left_out_and_counted() {
    let (a, b) = sensor_error([1.0, 0.5, 0.2], [1.0; 3], [50.0, 0.0, 0.0]);
    let mut s = spin(&a, &b, 45_000.0, 3000, 0.05, 6);
    s[100].raw[1] = f64::NAN;
    s[200].t = f64::INFINITY;
    let r = calibrate(&s, &options()).unwrap();
    assert_eq!(r.samples_used + r.samples_left_out(), 3000);
    assert_eq!(r.left_out[0].count, 2);
    assert_eq!(
        r.left_out[0].reason,
        fluxmap::calib::LeftOutReason::NonFinite
    );
}

proptest! {
    #![proptest_config(crate::support::props::cases(24))]

    #[test]
    fn chunked_accumulation_equals_one_shot(seed in 0u64..1000, chunk in 1usize..700) {
        let (a, b) = sensor_error([1.0, -0.3, 0.6], [1.003, 0.998, 1.0], [80.0, -40.0, 10.0]);
        let s = spin(&a, &b, 45_000.0, 2000, 0.1, seed);
        let raw: Vec<[f64; 3]> = s.iter().map(|x| x.raw).collect();
        let mut once = Moments::new();
        once.add_batch(&raw);
        let mut chunked = Moments::with_frame(once.frame().unwrap());
        for c in raw.chunks(chunk) {
            chunked.add_batch(c);
        }
        // Also: separate accumulators (each its own frame) merged.
        let mut merged = Moments::new();
        for c in raw.chunks(chunk.max(50)) {
            let mut part = Moments::new();
            part.add_batch(c);
            merged.merge(&part);
        }
        let e1 = fluxmap::calib::fit::fit_ellipsoid(&once).unwrap();
        let e2 = fluxmap::calib::fit::fit_ellipsoid(&chunked).unwrap();
        let e3 = fluxmap::calib::fit::fit_ellipsoid(&merged).unwrap();
        for k in 0..3 {
            prop_assert!((e1.centre_nt[k] - e2.centre_nt[k]).abs() < 1e-6);
            prop_assert!((e1.centre_nt[k] - e3.centre_nt[k]).abs() < 1e-5);
        }
        prop_assert!((e1.shape - e2.shape).norm() / e1.shape.norm() < 1e-9);
        prop_assert!((e1.shape - e3.shape).norm() / e1.shape.norm() < 1e-8);
    }

    #[test]
    fn calibration_of_its_own_training_sphere_gives_constant_magnitude(
        seed in 0u64..1000,
        ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0,
        ox in -500.0f64..500.0, oy in -500.0f64..500.0, oz in -500.0f64..500.0,
    ) {
        let (a, b) = sensor_error([ax, ay, az], [1.004, 0.997, 1.001], [ox, oy, oz]);
        let s = spin(&a, &b, 45_000.0, 1000, 0.0, seed);
        let r = calibrate(&s, &options()).unwrap();
        let mags: Vec<f64> = s.iter().map(|x| r.correction.magnitude_nt(x.raw)).collect();
        let (lo, hi) = mags.iter().fold((f64::MAX, f64::MIN), |(l, h), &m| (l.min(m), h.max(m)));
        prop_assert!(hi - lo < 1e-6, "p-p {}", hi - lo);
        // The constant is the sphere's radius.
        prop_assert!((r.field_nt - mags[0]).abs() < 1e-6);
    }
}

fn count_of(r: &fluxmap::calib::CalibReport, reason: fluxmap::calib::LeftOutReason) -> usize {
    r.left_out
        .iter()
        .find(|l| l.reason == reason)
        .map_or(0, |l| l.count)
}

#[test]
fn sentinels_zeros_and_saturated_readings_are_left_out_by_name() {
    let (a, b) = sensor_error([1.0, -0.6, 0.4], [1.004, 0.997, 1.0], [90.0, -30.0, 15.0]);
    let mut s = spin(&a, &b, 45_000.0, 5000, 0.05, 31);
    s[10].raw = [2_147_483_647.0, 0.0, 0.0];
    s[20].raw = [0.0; 3];
    s[30].raw[2] = 1e12;
    s[40].raw[0] = 100_000.0; // full scale of a ±100 uT sensor
    let o = CalibOptions {
        range_nt: Some(100_000.0),
        ..options()
    };
    let r = calibrate(&s, &o).unwrap();
    let count = |reason| count_of(&r, reason);
    // Beyond the range counts as saturated first; the zero is a glitch.
    assert_eq!(
        count(fluxmap::calib::LeftOutReason::Saturated),
        3,
        "{:?}",
        r.left_out
    );
    assert_eq!(
        count(fluxmap::calib::LeftOutReason::Glitch),
        1,
        "{:?}",
        r.left_out
    );
    assert_recovers(
        &r.correction.scaled(45_000.0 / r.field_nt),
        &a,
        &b,
        1e-4,
        0.5,
    );
    // A sensor of unknown range: the sentinels are glitches.
    s[40] = s[41];
    let r = calibrate(&s, &options()).unwrap();
    assert_eq!(
        count_of(&r, fluxmap::calib::LeftOutReason::Glitch),
        3,
        "{:?}",
        r.left_out
    );
    assert!(r.quality_after.ptp_nt < 1.0);
}

#[test]
fn the_live_fit_ignores_a_glitch_it_could_never_forget() {
    let (a, b) = sensor_error([1.0, -0.6, 0.4], [1.004, 0.997, 1.0], [90.0, -30.0, 15.0]);
    let s = spin(&a, &b, 45_000.0, 5000, 0.05, 32);
    let mut live = fluxmap::calib::LiveCalibrator::new(CalibOptions {
        range_nt: Some(100_000.0),
        ..options()
    });
    live.push(&s[..100]);
    live.push(&[
        Sample::new(1.0, [0.0; 3]),
        Sample::new(1.01, [1e6, 0.0, 0.0]),
    ]);
    live.push(&s[100..]);
    assert_eq!(live.glitches(), 2);
    let fit = live.fit().unwrap();
    assert!(fit.residual_rms_nt < 0.2, "{}", fit.residual_rms_nt);
}
