//! The live calibrator of the spin screen: fed a batch at a time, it re-fits from its moments
//! without re-reading old samples, and keeps the samples for the final offline fit.

use super::calibration::Correction;
use super::coverage::SphereCoverage;
use super::dynamics::{rate_for_bias_rad_s, smear_prior_s2};
use super::error::CalibError;
use super::fit::{Ellipsoid, fit_ellipsoid};
use super::moments::{Frame, Moments, index_of};
use super::observability::{DirectionMoments, Observability};
use super::pipeline::calibrate;
use super::report::{CalibOptions, CalibReport, Normalize};
use crate::numeric::robust::median;
use crate::sample::{Sample, norm3};

/// A live fit of the spin so far, from the accumulated moments.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveFit {
    pub correction: Correction,
    pub field_nt: f64,
    /// RMS of |B| − field over the samples so far, nT (from the moments, to first order).
    pub residual_rms_nt: f64,
    pub samples: usize,
    pub condition_number: f64,
    /// What the directions so far determine, and the turn that is missing (for the spin
    /// screen: "turn it about its y axis too").
    pub observability: Observability,
}

/// The rate above which the live screen asks the surveyor to slow down, °/s: where the filter's
/// smear would reach this many nT before compensation, and never above a steady hand's pace.
const SLOWER_BIAS_NT: f64 = 10.0;
const SLOWER_MAX_DEG_S: f64 = 180.0;
/// The live centre estimate is trusted for the coverage picture until it moves this far
/// (as a share of the field); then the picture is redrawn around the new centre.
const RECENTRE_SHARE: f64 = 0.02;

/// Feeds a spin a batch at a time; re-fits from moments without re-reading old samples.
///
/// It also keeps the samples (a 60 s spin at 3 kHz is 180,000 of them) so that the final,
/// refined fit of the review screen can run [`calibrate`] on them, and so that "add another
/// spin" simply keeps feeding the same calibrator (united data).
#[derive(Clone, Debug)]
pub struct LiveCalibrator {
    options: CalibOptions,
    samples: Vec<Sample>,
    moments: Moments,
    coverage: SphereCoverage,
    centre_nt: [f64; 3],
    rate_deg_s: f64,
    rate_hz: f64,
    non_finite: usize,
    /// Median |h| of the first readings, nT: later readings far from it are glitches, which
    /// moments could never forget.
    reference_radius_nt: Option<f64>,
    glitches: usize,
    /// The directions about the centre estimate, for what they determine.
    directions: DirectionMoments,
    /// Where each spin after the first starts in `samples` (the TUI's "another spin").
    spin_starts: Vec<usize>,
}

impl LiveCalibrator {
    pub fn new(options: CalibOptions) -> Self {
        LiveCalibrator {
            options,
            samples: Vec::new(),
            moments: Moments::new(),
            coverage: SphereCoverage::default(),
            centre_nt: [0.0; 3],
            rate_deg_s: 0.0,
            rate_hz: f64::NAN,
            non_finite: 0,
            reference_radius_nt: None,
            glitches: 0,
            spin_starts: Vec::new(),
            directions: DirectionMoments::default(),
        }
    }

    /// Marks the start of another spin: its data are united with the earlier ones, and
    /// [`Self::finish`] compares them spin by spin.
    pub fn start_another_spin(&mut self) {
        let at = self.samples.len();
        if at > 0 && self.spin_starts.last() != Some(&at) {
            self.spin_starts.push(at);
        }
    }

    pub fn options(&self) -> &CalibOptions {
        &self.options
    }

    /// Adds a batch of samples; non-finite ones are counted and skipped.
    pub fn push(&mut self, batch: &[Sample]) {
        let finite: Vec<Sample> = batch.iter().copied().filter(Sample::is_finite).collect();
        self.non_finite += batch.len() - finite.len();
        // Glitches are judged by the distance from the origin, a frame that never moves (the
        // live centre does, and an early fit of a short arc can put it anywhere).
        if self.reference_radius_nt.is_none() && finite.len() >= 5 {
            let r: Vec<f64> = finite.iter().map(|s| norm3(s.raw)).collect();
            self.reference_radius_nt = Some(median(&r)).filter(|r| *r > 0.0);
        }
        let range = self.options.range_nt;
        let reference = self.reference_radius_nt;
        let good: Vec<Sample> = finite
            .into_iter()
            .filter(|s| {
                let saturated = range.is_some_and(|r| s.raw.iter().any(|v| v.abs() >= r));
                let r = norm3(s.raw);
                let far = reference.is_some_and(|r0| !(r >= 0.2 * r0 && r <= 3.0 * r0));
                let bad = saturated || far;
                self.glitches += usize::from(bad);
                !bad
            })
            .collect();
        let (Some(first), Some(last)) = (good.first(), good.last()) else {
            return;
        };
        // Turn rate over the batch, smoothed: the gauge should not flicker.
        let prev = self.samples.last().copied().unwrap_or(*first);
        let dt = last.t - prev.t;
        if dt > 0.0 {
            let a = self.direction(prev.raw);
            let b = self.direction(last.raw);
            let cos = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
            let now = cos.acos().to_degrees() / dt;
            self.rate_deg_s = if self.samples.is_empty() {
                now
            } else {
                0.7 * self.rate_deg_s + 0.3 * now
            };
            let n = good.len() as f64 + if self.samples.is_empty() { -1.0 } else { 0.0 };
            if n > 0.0 {
                self.rate_hz = n / dt;
            }
        }
        for s in &good {
            let v = self.offset_from_centre(s.raw);
            self.coverage.add(v);
            self.directions.add(v);
        }
        let raw: Vec<[f64; 3]> = good.iter().map(|s| s.raw).collect();
        self.moments.add_batch(&raw);
        self.samples.extend_from_slice(&good);
    }

    fn offset_from_centre(&self, h: [f64; 3]) -> [f64; 3] {
        [
            h[0] - self.centre_nt[0],
            h[1] - self.centre_nt[1],
            h[2] - self.centre_nt[2],
        ]
    }

    fn direction(&self, h: [f64; 3]) -> [f64; 3] {
        let v = self.offset_from_centre(h);
        let r = norm3(v).max(f64::MIN_POSITIVE);
        [v[0] / r, v[1] / r, v[2] / r]
    }

    /// All samples fed so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Non-finite samples skipped so far.
    pub fn non_finite(&self) -> usize {
        self.non_finite
    }

    /// Saturated readings and glitches skipped so far.
    pub fn glitches(&self) -> usize {
        self.glitches
    }

    /// Coverage of the sphere so far (directions about the current centre estimate).
    pub fn coverage(&self) -> &SphereCoverage {
        &self.coverage
    }

    /// Smoothed angular rate over the last batches, °/s.
    pub fn angular_rate_deg_s(&self) -> f64 {
        self.rate_deg_s
    }

    /// The fastest turn the sensor's bandwidth and averaging take without noticeable smear, °/s.
    pub fn rate_limit_deg_s(&self) -> f64 {
        let rate_hz = if self.rate_hz.is_finite() {
            self.rate_hz
        } else {
            1.0e3
        };
        let smear = smear_prior_s2(
            self.options.bandwidth_hz,
            self.options.filter_order,
            self.options.internal_avg,
            rate_hz,
        );
        let field = if norm3(self.centre_nt) > 0.0 || !self.samples.is_empty() {
            self.samples
                .last()
                .map_or(45_000.0, |s| norm3(self.offset_from_centre(s.raw)))
        } else {
            45_000.0
        };
        rate_for_bias_rad_s(smear, SLOWER_BIAS_NT, field)
            .to_degrees()
            .min(SLOWER_MAX_DEG_S)
    }

    /// Algebraic fit of everything so far, from the moments (cheap: no sample is re-read unless
    /// the centre moved enough to redraw the coverage picture).
    pub fn fit(&mut self) -> Result<LiveFit, CalibError> {
        if self.samples.len() < self.options.min_samples {
            return Err(CalibError::TooFewSamples {
                got: self.samples.len(),
                need: self.options.min_samples,
            });
        }
        let e = fit_ellipsoid(&self.moments)?;
        let unit = e.unit_correction();
        let field_nt = match self.options.normalize {
            Normalize::Field(f) => f,
            Normalize::Volume => e.equal_volume_radius_nt(),
            Normalize::Rms => self.rms_radius_from_moments(e.centre_nt),
        };
        let residual_rms_nt = 0.5 * field_nt * self.unit_residual_rms(&e);
        let moved = norm3([
            e.centre_nt[0] - self.centre_nt[0],
            e.centre_nt[1] - self.centre_nt[1],
            e.centre_nt[2] - self.centre_nt[2],
        ]);
        if moved > RECENTRE_SHARE * field_nt {
            self.centre_nt = e.centre_nt;
            self.coverage.clear();
            self.directions = DirectionMoments::default();
            for i in 0..self.samples.len() {
                let v = self.offset_from_centre(self.samples[i].raw);
                self.coverage.add(v);
                self.directions.add(v);
            }
        }
        Ok(LiveFit {
            correction: unit.scaled(field_nt),
            field_nt,
            residual_rms_nt,
            samples: self.samples.len(),
            condition_number: e.condition_number,
            observability: self.directions.observability(),
        })
    }

    /// sqrt(mean |h − b|²) from the moments, nT.
    fn rms_radius_from_moments(&self, b: [f64; 3]) -> f64 {
        self.moments.rms_distance_nt(b).unwrap_or(f64::NAN)
    }

    /// RMS of q = |M (h − b)|² − 1 over the samples, exactly, from the degree-4 moments.
    fn unit_residual_rms(&self, e: &Ellipsoid) -> f64 {
        let Some(f) = self.moments.frame() else {
            return f64::NAN;
        };
        let frame = Frame {
            centre_nt: e.centre_nt,
            scale_nt: f.scale_nt,
        };
        let m = self.moments.reframed(frame);
        let q = e.shape * (f.scale_nt * f.scale_nt);
        // q(u) = uᵀ Q u − 1 in the frame centred on b: coefficients on monomials of degree ≤ 2.
        let terms: [([u8; 3], f64); 7] = [
            ([0, 0, 0], -1.0),
            ([2, 0, 0], q[(0, 0)]),
            ([0, 2, 0], q[(1, 1)]),
            ([0, 0, 2], q[(2, 2)]),
            ([1, 1, 0], 2.0 * q[(0, 1)]),
            ([1, 0, 1], 2.0 * q[(0, 2)]),
            ([0, 1, 1], 2.0 * q[(1, 2)]),
        ];
        let mut ss = 0.0;
        for (ea, ca) in &terms {
            for (eb, cb) in &terms {
                ss += ca * cb * m.sum(index_of(ea[0] + eb[0], ea[1] + eb[1], ea[2] + eb[2]));
            }
        }
        (ss / m.count()).max(0.0).sqrt()
    }

    /// The full offline fit (refinement and dynamics) of everything so far.
    ///
    /// With several spins, each is fitted alone too and compared (`calib::union`): spins that
    /// differ by more than the sensor's stability explains are refused, naming them; otherwise
    /// the report carries each spin's residual alone and united.
    pub fn finish(&self) -> Result<CalibReport, CalibError> {
        if self.spin_starts.is_empty() {
            return calibrate(&self.samples, &self.options);
        }
        let mut bounds = vec![0];
        bounds.extend(&self.spin_starts);
        bounds.push(self.samples.len());
        let spins: Vec<Vec<Sample>> = bounds
            .windows(2)
            .map(|w| self.samples[w[0]..w[1]].to_vec())
            .collect();
        let lenient = CalibOptions {
            accept_poor_fit: true,
            ..self.options.clone()
        };
        let mut report = calibrate(&self.samples, &lenient)?;
        let gaps = super::union::gaps_between_s(&spins);
        let cmp = super::union::compare_spins(&spins, &gaps, &report.correction, &self.options);
        let names: Vec<String> = (1..=spins.len()).map(|i| format!("spin {i}")).collect();
        if cmp.differs() {
            return Err(CalibError::SpinsDiffer {
                sentences: cmp.sentences(&names).join("; "),
            });
        }
        if report.fit_quality.poor && !self.options.accept_poor_fit {
            return Err(CalibError::PoorFit {
                sentence: report.fit_quality.complaint(),
            });
        }
        report.per_spin = names
            .into_iter()
            .enumerate()
            .map(|(i, name)| super::report::PerSpin {
                name,
                alone_std_nt: cmp.alone[i].as_ref().ok().map(|r| r.quality_after.std_nt),
                united_std_nt: cmp.united_std_nt[i],
            })
            .collect();
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_spin(n: usize) -> Vec<Sample> {
        // A spiral over the whole sphere of an offset, slightly squashed sensor.
        (0..n)
            .map(|i| {
                let t = i as f64 / 100.0;
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * 0.3;
                let h = [
                    45_000.0 * r * phi.cos(),
                    45_000.0 * r * phi.sin(),
                    45_000.0 * z,
                ];
                Sample::new(t, [1.004 * h[0] + 120.0, 0.997 * h[1] - 40.0, h[2] + 75.0])
            })
            .collect()
    }

    #[test]
    fn live_fit_in_batches_matches_the_offline_algebraic_fit() {
        let s = circle_spin(6000);
        let opts = CalibOptions {
            dynamics: false,
            refine: false,
            ..CalibOptions::default()
        };
        let mut live = LiveCalibrator::new(opts.clone());
        for chunk in s.chunks(137) {
            live.push(chunk);
        }
        let fit = live.fit().unwrap();
        let offline = calibrate(&s, &opts).unwrap();
        for k in 0..3 {
            assert!((fit.correction.offset_nt[k] - offline.correction.offset_nt[k]).abs() < 1e-6);
        }
        assert!(fit.residual_rms_nt < 1e-3, "{}", fit.residual_rms_nt);
        assert!(
            live.coverage().fraction() > 0.9,
            "{}",
            live.coverage().fraction()
        );
        assert!(live.angular_rate_deg_s() > 0.0);
        assert_eq!(live.samples().len(), 6000);
        assert!(live.finish().is_ok());
    }

    #[test]
    fn live_residual_reports_noise() {
        let mut s = circle_spin(6000);
        for (i, x) in s.iter_mut().enumerate() {
            x.raw[0] += if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        let mut live = LiveCalibrator::new(CalibOptions::default());
        live.push(&s);
        let fit = live.fit().unwrap();
        // ±1 nT on one axis: about 0.58 nT rms along the field direction.
        assert!(
            fit.residual_rms_nt > 0.3 && fit.residual_rms_nt < 0.9,
            "{}",
            fit.residual_rms_nt
        );
    }

    #[test]
    fn spins_added_are_compared_spin_by_spin() {
        let noisy = |shift: f64, t0: f64| -> Vec<Sample> {
            circle_spin(6000)
                .into_iter()
                .enumerate()
                .map(|(i, mut s)| {
                    s.t += t0;
                    s.raw[0] += shift + if i % 2 == 0 { 0.5 } else { -0.5 };
                    s
                })
                .collect()
        };
        for (shift, differs) in [(0.0, false), (2_000.0, true)] {
            let mut live = LiveCalibrator::new(CalibOptions::default());
            live.push(&noisy(0.0, 0.0));
            live.start_another_spin();
            live.push(&noisy(shift, 100.0));
            match live.finish() {
                Ok(r) if !differs => {
                    assert_eq!(r.per_spin.len(), 2);
                    assert!(r.per_spin.iter().all(|s| s.alone_std_nt.is_some()));
                }
                Err(CalibError::SpinsDiffer { sentences }) if differs => {
                    assert!(
                        sentences.contains("spin 2's offset differs from spin 1's"),
                        "{sentences}"
                    );
                }
                other => panic!("{shift}: {other:?}"),
            }
        }
    }

    #[test]
    fn too_early_to_fit_says_so() {
        let mut live = LiveCalibrator::new(CalibOptions::default());
        live.push(&circle_spin(6000)[..10]);
        assert!(matches!(
            live.fit(),
            Err(CalibError::TooFewSamples { got: 10, .. })
        ));
        live.push(&[Sample::new(1.0, [f64::NAN; 3])]);
        assert_eq!(live.non_finite(), 1);
    }

    #[test]
    fn narrow_band_sensor_has_a_rate_limit() {
        let opts = CalibOptions {
            bandwidth_hz: Some(5.0),
            ..CalibOptions::default()
        };
        let live = LiveCalibrator::new(opts);
        let lim = live.rate_limit_deg_s();
        assert!(lim > 10.0 && lim < 180.0, "{lim}");
        let wide = LiveCalibrator::new(CalibOptions {
            bandwidth_hz: Some(1000.0),
            ..CalibOptions::default()
        });
        assert_eq!(wide.rate_limit_deg_s(), 180.0);
    }
}
