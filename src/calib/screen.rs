//! Screening the readings before and around the first fit: what is implausible (non-finite,
//! saturated, a glitch), whether a spin turned at all and out of one plane, and — with the
//! sensor's dynamics — which readings turned too fast or sit where the turn rate is unknown.

use super::dynamics::{
    averaging_variance_s2, derivative_half_window, smear_prior_s2, spin_dynamics,
};
use super::error::CalibError;
use super::filter_model::{FilterLead, FilterModel, chain_bias_nt, rate_for_chain_bias_rad_s};
use super::fit::Ellipsoid;
use super::moments::{Frame, Moments};
use super::parallel::{PASS_CHUNK, map_chunks};
use super::report::{CalibOptions, LeftOut, LeftOutReason, TurnRatesFrom, push_left_out};
use super::thin::thinned;
use crate::numeric::robust::median;
use crate::sample::{Sample, norm3};
use std::borrow::Cow;

/// Smear below which dynamics are not worth compensating: the bias of a one-turn-per-second
/// spin stays under this many nT.
const NEGLIGIBLE_SMEAR_BIAS_NT: f64 = 0.05;
/// Readings whose uncompensated smear would exceed this are left out as too fast.
const MAX_COMPENSATED_BIAS_NT: f64 = 50.0;
/// Readings where the exact inverse would leave more than this of |B| are left out as too
/// fast: a tenth of what the moment approximation may leave, as the exact model is meant to
/// reach well under a nT.
const MAX_RESIDUAL_BIAS_NT: f64 = 1.0;
/// No hand turns a sensor faster than this; faster readings are glitches.
const MAX_HAND_RATE_RAD_S: f64 = 4.0 * std::f64::consts::PI;

/// The finite, plausible readings (borrowed when all are) and their moments, with what was
/// left out counted into `left_out`; refuses empty, short, static and planar data. One pass
/// over the readings, on all cores, finds all of it.
pub(super) fn finite_samples<'a>(
    samples: &'a [Sample],
    options: &CalibOptions,
    left_out: &mut Vec<LeftOut>,
) -> Result<(Cow<'a, [Sample]>, Moments), CalibError> {
    let test = Plausibility::of(samples, options.range_nt);
    let shares = map_chunks(samples, PASS_CHUNK, |chunk| test.screen(chunk));
    let mut all = Screened::new(test.frame);
    for share in &shares {
        all.merge(share);
    }
    conclude_screening(&all, samples.len(), options, left_out)?;
    let finite = if all.kept == samples.len() {
        Cow::Borrowed(samples)
    } else {
        Cow::Owned(
            samples
                .iter()
                .copied()
                .filter(|s| test.verdict(s).is_none())
                .collect(),
        )
    };
    Ok((finite, all.moments))
}

/// What the screening pass over `total` readings found, counted into `left_out`; refuses
/// empty, short, static and planar data.
pub(super) fn conclude_screening(
    all: &Screened,
    total: usize,
    options: &CalibOptions,
    left_out: &mut Vec<LeftOut>,
) -> Result<(), CalibError> {
    push_left_out(left_out, LeftOutReason::NonFinite, all.non_finite);
    if all.non_finite == total {
        return Err(CalibError::NoFiniteValues);
    }
    push_left_out(left_out, LeftOutReason::Saturated, all.saturated);
    push_left_out(left_out, LeftOutReason::Glitch, all.glitches);
    if all.kept < options.min_samples {
        return Err(CalibError::TooFewSamples {
            got: all.kept,
            need: options.min_samples,
        });
    }
    all.geometry.check()
}

/// The screening pass of [`finite_samples`] fed in order (a streamed file): the readings
/// summed in the same shares ([`super::parallel::part_ranges`]) and batches as the pass over
/// all cores sums them, so the moments are the same digits. Holds one batch.
pub(super) struct ScreenFeed {
    test: Plausibility,
    part_ends: Vec<usize>,
    part: usize,
    seen: usize,
    share: Screened,
    batch: Vec<[f64; 3]>,
    total: Screened,
}

impl ScreenFeed {
    /// For `n` readings, with the plausibility test from the thinned ones.
    pub(super) fn new(test: Plausibility, n: usize) -> ScreenFeed {
        ScreenFeed {
            part_ends: super::parallel::part_ranges(n, PASS_CHUNK)
                .into_iter()
                .map(|r| r.end)
                .collect(),
            part: 0,
            seen: 0,
            share: Screened::new(test.frame),
            batch: Vec::with_capacity(SCREEN_BATCH),
            total: Screened::new(test.frame),
            test,
        }
    }

    pub(super) fn push(&mut self, s: &Sample) {
        self.share.count(&self.test, s, &mut self.batch);
        self.seen += 1;
        if self.part_ends.get(self.part) == Some(&self.seen) {
            self.share.moments.add_batch(&self.batch);
            self.batch.clear();
            self.share.kept = self.share.geometry.n;
            self.total.merge(&self.share);
            self.share = Screened::new(self.test.frame);
            self.part += 1;
        }
    }

    /// What the pass found, and the test (for the readings it keeps).
    pub(super) fn finish(self) -> (Screened, Plausibility) {
        (self.total, self.test)
    }
}

/// Plausible readings summed into the moments at once.
const SCREEN_BATCH: usize = 1024;

/// Readings a fit must never see: non-finite and saturated ones, and glitches — a reading
/// more than three times the median distance from the median reading and more than
/// [`GLITCH_FIELD_FACTOR`] fields from it (no turn of a sensor in a steady field does that,
/// nor its noise; a sentinel such as 2³¹ − 1 or a 1e12 does).
pub(super) struct Plausibility {
    range_nt: Option<f64>,
    centre_nt: [f64; 3],
    median_distance_nt: f64,
    /// The median |reading|: the field the sensor sits in, as it reads it.
    median_field_nt: f64,
    /// A frame for the moments of the plausible readings.
    frame: Option<Frame>,
}

/// How many fields (the median |reading|) from the median reading a reading must lie to be a
/// glitch: any turn of a sensor keeps its readings within twice the field of each other,
/// offsets and scale errors of a quarter included.
const GLITCH_FIELD_FACTOR: f64 = 2.5;

/// Readings the medians of the plausibility test are taken from (a thinned copy of a long
/// recording: the test's bounds are a factor of 3 wide).
pub(super) const PLAUSIBILITY_POINTS: usize = 50_000;

impl Plausibility {
    fn of(samples: &[Sample], range_nt: Option<f64>) -> Plausibility {
        let thinned: Vec<[f64; 3]> = thinned(samples.len(), PLAUSIBILITY_POINTS)
            .map(|i| &samples[i])
            .filter(|s| s.is_finite())
            .map(|s| s.raw)
            .collect();
        Plausibility::of_picks(thinned, range_nt)
    }

    /// The test from the finite readings of the thinned set
    /// (`thinned(n, PLAUSIBILITY_POINTS)`), in order.
    pub(super) fn of_picks(thinned: Vec<[f64; 3]>, range_nt: Option<f64>) -> Plausibility {
        let axis_median = |a: usize| {
            let v: Vec<f64> = thinned.iter().map(|h| h[a]).collect();
            median(&v)
        };
        let mut test = Plausibility {
            range_nt,
            centre_nt: [axis_median(0), axis_median(1), axis_median(2)],
            median_distance_nt: f64::NAN,
            median_field_nt: median(&thinned.iter().map(|&h| norm3(h)).collect::<Vec<f64>>()),
            frame: None,
        };
        let d: Vec<f64> = thinned.iter().map(|&h| test.distance_nt(h)).collect();
        test.median_distance_nt = median(&d);
        let plausible: Vec<[f64; 3]> = thinned
            .into_iter()
            .filter(|h| test.verdict_raw(*h).is_none())
            .collect();
        test.frame = Frame::for_batch(&plausible);
        test
    }

    fn distance_nt(&self, h: [f64; 3]) -> f64 {
        let c = self.centre_nt;
        norm3([h[0] - c[0], h[1] - c[1], h[2] - c[2]])
    }

    /// Why a reading is left out, or None when it is usable.
    pub(super) fn verdict(&self, s: &Sample) -> Option<LeftOutReason> {
        if !s.is_finite() {
            return Some(LeftOutReason::NonFinite);
        }
        self.verdict_raw(s.raw)
    }

    fn verdict_raw(&self, h: [f64; 3]) -> Option<LeftOutReason> {
        if self
            .range_nt
            .is_some_and(|r| h.iter().any(|v| v.abs() >= r))
        {
            return Some(LeftOutReason::Saturated);
        }
        // Only what lies far beyond every reading: the per-axis median sits off the shell when
        // part of the sphere is missing, so nearness to it says nothing. Readings too near the
        // centre (a zero) or between are judged about the fitted ellipsoid
        // (`off_the_fitted_shell`), after the first fit.
        let r = self.distance_nt(h);
        let d_med = self.median_distance_nt;
        // Three median distances alone is noise on a still sensor (d_med is then its noise: a
        // 3.9 σ reading was a "glitch"), and the idle readings of a walk (the sensor turned
        // over) are twice the field from the scanning majority. No turn moves a reading by
        // more than twice the field, so a glitch is also beyond [`GLITCH_FIELD_FACTOR`] fields.
        let bound = (3.0 * d_med).max(GLITCH_FIELD_FACTOR * self.median_field_nt);
        let glitch = d_med > 0.0 && (r.is_nan() || r > bound);
        glitch.then_some(LeftOutReason::Glitch)
    }

    /// Counts one share of the readings and sums the usable ones.
    fn screen(&self, chunk: &[Sample]) -> Screened {
        let mut out = Screened::new(self.frame);
        let mut batch = Vec::with_capacity(SCREEN_BATCH);
        for s in chunk {
            out.count(self, s, &mut batch);
        }
        out.moments.add_batch(&batch);
        out.kept = out.geometry.n;
        out
    }
}

/// What the screening pass found in a share of the readings.
pub(super) struct Screened {
    pub(super) kept: usize,
    non_finite: usize,
    saturated: usize,
    glitches: usize,
    geometry: Geometry,
    pub(super) moments: Moments,
}

impl Screened {
    /// Counts one reading; a usable one joins `batch`, which is summed when full.
    #[inline]
    fn count(&mut self, test: &Plausibility, s: &Sample, batch: &mut Vec<[f64; 3]>) {
        match test.verdict(s) {
            None => {
                self.geometry.add(s.raw);
                batch.push(s.raw);
                if batch.len() == SCREEN_BATCH {
                    self.moments.add_batch(batch);
                    batch.clear();
                }
            }
            Some(LeftOutReason::NonFinite) => self.non_finite += 1,
            Some(LeftOutReason::Saturated) => self.saturated += 1,
            Some(_) => self.glitches += 1,
        }
    }

    fn new(frame: Option<Frame>) -> Screened {
        Screened {
            kept: 0,
            non_finite: 0,
            saturated: 0,
            glitches: 0,
            geometry: Geometry::default(),
            moments: frame.map_or_else(Moments::new, Moments::with_frame),
        }
    }

    fn merge(&mut self, other: &Screened) {
        self.kept += other.kept;
        self.non_finite += other.non_finite;
        self.saturated += other.saturated;
        self.glitches += other.glitches;
        self.geometry.merge(&other.geometry);
        self.moments.merge(&other.moments);
    }
}

/// Readings far off the first fitted ellipsoid (below half or above one and a half times the
/// field): a zero, a sentinel, a transmission glitch. Judged about the fitted centre and shape,
/// so it holds at any coverage. One pass over the readings, on all cores.
pub(super) fn off_the_fitted_shell(
    samples: &[Sample],
    unit: &super::calibration::Correction,
) -> Vec<usize> {
    super::parallel::map_ranges(samples.len(), PASS_CHUNK, |r| {
        let first = r.start;
        samples[r]
            .iter()
            .enumerate()
            .filter(|(_, s)| off_shell(unit, s.raw))
            .map(|(j, _)| first + j)
            .collect::<Vec<_>>()
    })
    .concat()
}

/// Whether a reading lies off the first fitted ellipsoid (see [`off_the_fitted_shell`]).
#[inline]
pub(super) fn off_shell(unit: &super::calibration::Correction, raw: [f64; 3]) -> bool {
    let v = unit.apply(raw);
    let m2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    !(0.25..=2.25).contains(&m2)
}

/// What the dynamics screening found.
pub(super) struct Screening {
    pub(super) use_dynamics: bool,
    /// The smear the profile predicts, s².
    pub(super) smear0: f64,
    /// The sensor's filter, for the refinement to undo exactly (with dynamics and a bandwidth).
    pub(super) lead: Option<FilterLead>,
    /// ḧ per finite sample, zero where unknown (empty without dynamics).
    pub(super) second: Vec<[f64; 3]>,
    pub(super) keep: Vec<bool>,
    pub(super) median_rate_deg_s: f64,
    /// Things the surveyor should know about the time base.
    pub(super) notes: Vec<String>,
    /// Where the turn rates came from (for the front ends' judgement of time order).
    pub(super) turn_rates: TurnRatesFrom,
}

/// Decides whether the smear is worth compensating, measures turn rates, and leaves out what
/// turns too fast (or sits where the rate cannot be measured).
pub(super) fn screen_dynamics(
    finite: &[Sample],
    dt_s: f64,
    first: &Ellipsoid,
    rough_field_nt: f64,
    options: &CalibOptions,
    left_out: &mut Vec<LeftOut>,
) -> Result<Screening, CalibError> {
    let plan = DynamicsPlan::of(dt_s, rough_field_nt, options);
    let half = plan.half;
    let mut keep = vec![true; finite.len()];
    if !plan.use_dynamics {
        let rates = cheap_turn_rates_rad_s(finite, first.centre_nt, half);
        return Ok(Screening {
            use_dynamics: false,
            smear0: plan.smear0,
            lead: None,
            second: Vec::new(),
            keep,
            median_rate_deg_s: median(&rates).to_degrees(),
            notes: time_base_notes(dt_s, options),
            turn_rates: TurnRatesFrom::NotUsed,
        });
    }
    let centre = first.centre_nt;
    let mut d = spin_dynamics(finite, dt_s, half, true, centre);
    let mut notes = Vec::new();
    let mut turn_rates = TurnRatesFrom::Stamps;
    let gaps = d.known.iter().filter(|k| !**k).count();
    if gaps * 2 > finite.len() {
        turn_rates = TurnRatesFrom::RowOrder;
        // Most spacings are off the median: coarse (e.g. millisecond) or jittery stamps of a
        // converter that runs steadily. Take the samples as evenly spaced instead.
        d = spin_dynamics(finite, dt_s, half, false, centre);
        notes.push(irregular_stamps_note(gaps, finite.len(), dt_s));
    }
    let rates = &d.rate_rad_s;
    let (lead, limit) = plan.lead_and_limit(dt_s, rough_field_nt, options);
    let (mut too_fast, mut gap) = (0, 0);
    for (i, k) in keep.iter_mut().enumerate() {
        if !d.known[i] {
            *k = false;
            gap += 1;
        } else if too_fast_at(rates[i], limit) {
            *k = false;
            too_fast += 1;
        }
    }
    conclude_dynamics(gap, too_fast, finite.len(), left_out)?;
    Ok(Screening {
        use_dynamics: true,
        smear0: plan.smear0,
        lead,
        median_rate_deg_s: median(rates).to_degrees(),
        second: d.second,
        keep,
        notes,
        turn_rates,
    })
}

/// Whether a reading whose window was whole turned too fast to be compensated.
#[inline]
pub(super) fn too_fast_at(rate_rad_s: f64, limit_rad_s: f64) -> bool {
    rate_rad_s.is_nan() || rate_rad_s > limit_rad_s
}

/// The note on stamps too irregular for the gap check.
pub(super) fn irregular_stamps_note(gaps: usize, n: usize, dt_s: f64) -> String {
    format!(
        "the time stamps are irregular ({gaps} of {n} samples sit next to an uneven spacing): turn rates were taken from the sample order at {:.0} Hz",
        1.0 / dt_s
    )
}

/// Counts what the dynamics screening left out of `n`; refuses a spin mostly too fast.
pub(super) fn conclude_dynamics(
    gap: usize,
    too_fast: usize,
    n: usize,
    left_out: &mut Vec<LeftOut>,
) -> Result<(), CalibError> {
    push_left_out(left_out, LeftOutReason::TimeGap, gap);
    if too_fast * 2 > n {
        return Err(CalibError::TooFast {
            left_out: too_fast,
            total: n,
        });
    }
    push_left_out(left_out, LeftOutReason::TooFast, too_fast);
    Ok(())
}

/// What the dynamics screening decides before it looks at a reading: whether the smear is
/// worth compensating, the profile's smear, the derivative window.
pub(super) struct DynamicsPlan {
    pub(super) use_dynamics: bool,
    pub(super) smear0: f64,
    pub(super) half: usize,
    filter: Option<FilterModel>,
    avg_smear: f64,
}

impl DynamicsPlan {
    pub(super) fn of(dt_s: f64, rough_field_nt: f64, options: &CalibOptions) -> DynamicsPlan {
        let rate_hz = if dt_s.is_finite() && dt_s > 0.0 {
            1.0 / dt_s
        } else {
            f64::NAN
        };
        let smear0 = if options.dynamics {
            smear_prior_s2(
                options.bandwidth_hz,
                options.filter_order,
                options.internal_avg,
                rate_hz,
            )
        } else {
            0.0
        };
        // The chain's shrink by the filter's exact gain (so that a Butterworth of order ≥ 2,
        // whose smear is zero, is still judged by the fourth and higher powers of the rate) and
        // by the converter's averaging.
        let filter = FilterModel::butterworth(options.bandwidth_hz, options.filter_order)
            .filter(|_| options.dynamics);
        let avg_smear = if options.dynamics && rate_hz.is_finite() {
            0.5 * averaging_variance_s2(options.internal_avg, rate_hz)
        } else {
            0.0
        };
        let use_dynamics = options.dynamics
            && rate_hz.is_finite()
            && chain_bias_nt(
                filter.as_ref(),
                avg_smear,
                2.0 * std::f64::consts::PI,
                rough_field_nt,
            ) > NEGLIGIBLE_SMEAR_BIAS_NT;
        let half = derivative_half_window(if rate_hz.is_finite() { rate_hz } else { 1.0 });
        DynamicsPlan {
            use_dynamics,
            smear0,
            half,
            filter,
            avg_smear,
        }
    }

    /// The filter's exact inverse (where it pays) and the turn rate beyond which a reading is
    /// too fast, rad/s.
    pub(super) fn lead_and_limit(
        &self,
        dt_s: f64,
        rough_field_nt: f64,
        options: &CalibOptions,
    ) -> (Option<FilterLead>, f64) {
        let half = self.half;
        let lead = self
            .filter
            .filter(|m| m.exact_inverse_pays(rough_field_nt))
            .map(|model| FilterLead { model, dt_s, half });
        // Too fast is what the compensation cannot undo. With the exact inverse that is where
        // what it leaves (the derivative windows' error on the turn, the filter's terms past
        // s², the boxcar past its smear) passes MAX_RESIDUAL_BIAS_NT — the shrink itself it
        // undoes, at any rate a hand turns. Without it (a wide-band sensor, corrected by the
        // moment approximation alone), where the uncompensated shrink passes what that
        // approximation can be trusted with, by the filter's exact gain at any order.
        let limit = match &lead {
            Some(l) => rate_for_residual_bias_rad_s(l, options.internal_avg, rough_field_nt),
            None => rate_for_chain_bias_rad_s(
                self.filter.as_ref(),
                self.avg_smear,
                MAX_COMPENSATED_BIAS_NT,
                rough_field_nt,
                MAX_HAND_RATE_RAD_S,
            ),
        };
        (lead, limit)
    }
}

/// The turn rate from which the exact inverse's residual ([`FilterLead::residual_shrink`])
/// passes [`MAX_RESIDUAL_BIAS_NT`], rad/s, up to the hand's limit. The residual need not
/// rise steadily (the windows' responses ripple), so the first crossing is bracketed on a
/// grid and then bisected.
fn rate_for_residual_bias_rad_s(lead: &FilterLead, avg: u32, field_nt: f64) -> f64 {
    let over = |w: f64| {
        let b = lead.residual_shrink(w, avg).abs() * field_nt;
        b.is_nan() || b > MAX_RESIDUAL_BIAS_NT
    };
    const STEPS: usize = 256;
    let step = MAX_HAND_RATE_RAD_S / STEPS as f64;
    let Some(k) = (1..=STEPS).find(|k| over(*k as f64 * step)) else {
        return MAX_HAND_RATE_RAD_S;
    };
    let (mut lo, mut hi) = ((k - 1) as f64 * step, k as f64 * step);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if over(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Warnings about a time base the dynamics could not use.
pub(super) fn time_base_notes(dt_s: f64, options: &CalibOptions) -> Vec<String> {
    let mut notes = Vec::new();
    let wants_dynamics =
        options.dynamics && (options.bandwidth_hz.is_some() || options.internal_avg > 1);
    if !(dt_s.is_finite() && dt_s > 0.0) {
        if wants_dynamics {
            notes.push(
                "the time stamps do not increase, so the sensor's filter smear could not be compensated: check the t column, or drop it and give --rate".into(),
            );
        }
    } else {
        notes.extend(super::report::slow_samples_note(dt_s, "a hand spin"));
    }
    notes
}

/// First and second sums of the readings, for refusing static and planar spins before any fit
/// is tried. Sums are taken relative to an origin (the first reading a share sees) so the
/// digits survive at 45,000 nT.
#[derive(Clone, Copy, Debug, Default)]
struct Geometry {
    n: usize,
    origin: [f64; 3],
    s1: [f64; 3],
    /// xx, yy, zz, xy, xz, yz
    s2: [f64; 6],
}

impl Geometry {
    #[inline]
    fn add(&mut self, h: [f64; 3]) {
        if self.n == 0 {
            self.origin = h;
        }
        self.n += 1;
        let o = self.origin;
        let d = [h[0] - o[0], h[1] - o[1], h[2] - o[2]];
        self.s1[0] += d[0];
        self.s1[1] += d[1];
        self.s1[2] += d[2];
        self.s2[0] += d[0] * d[0];
        self.s2[1] += d[1] * d[1];
        self.s2[2] += d[2] * d[2];
        self.s2[3] += d[0] * d[1];
        self.s2[4] += d[0] * d[2];
        self.s2[5] += d[1] * d[2];
    }

    /// Adds another share's sums, moved to this share's origin.
    fn merge(&mut self, other: &Geometry) {
        if other.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *other;
            return;
        }
        // Σ(h − o) = Σ(h − o') + n (o' − o), and likewise for the products.
        let m = other.n as f64;
        let e: [f64; 3] = std::array::from_fn(|a| other.origin[a] - self.origin[a]);
        let t = other.s1;
        let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
        for (k, (a, b)) in pairs.into_iter().enumerate() {
            self.s2[k] += other.s2[k] + e[a] * t[b] + e[b] * t[a] + m * e[a] * e[b];
        }
        for a in 0..3 {
            self.s1[a] += t[a] + m * e[a];
        }
        self.n += other.n;
    }

    /// Refuses readings that hardly turned (static) or turned about one axis only (planar).
    fn check(&self) -> Result<(), CalibError> {
        let n = self.n.max(1) as f64;
        let (o, s1, s2) = (self.origin, self.s1, self.s2);
        let m = [s1[0] / n, s1[1] / n, s1[2] / n];
        let c = |k: usize, a: usize, b: usize| s2[k] / n - m[a] * m[b];
        let cov = nalgebra::Matrix3::new(
            c(0, 0, 0),
            c(3, 0, 1),
            c(4, 0, 2),
            c(3, 0, 1),
            c(1, 1, 1),
            c(5, 1, 2),
            c(4, 0, 2),
            c(5, 1, 2),
            c(2, 2, 2),
        );
        let mean = [o[0] + m[0], o[1] + m[1], o[2] + m[2]];
        let spread = cov.trace().max(0.0).sqrt();
        let spread_deg = spread.atan2(norm3(mean)).to_degrees();
        if spread_deg < 3.0 {
            return Err(CalibError::Static { spread_deg });
        }
        let eig = nalgebra::SymmetricEigen::new(cov);
        let lo = eig.eigenvalues.min().max(0.0);
        let hi = eig.eigenvalues.max();
        let thin_pct = 100.0 * (lo / hi).sqrt();
        if thin_pct < 5.0 {
            // The thinnest direction is the axis the sensor turned about; the turns missing
            // are about the other two.
            let k = eig.eigenvalues.imin();
            let v = eig.eigenvectors.column(k);
            let axis = (0..3)
                .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
                .unwrap_or(2);
            let names = ["x", "y", "z"];
            let turn = format!(
                "about its {} or {} axis too (upside down)",
                names[(axis + 1) % 3].min(names[(axis + 2) % 3]),
                names[(axis + 1) % 3].max(names[(axis + 2) % 3])
            );
            return Err(CalibError::Planar { thin_pct, turn });
        }
        Ok(())
    }
}

/// Turn rates the median of the report is taken from, at most this many.
pub(super) const RATE_POINTS: usize = 50_000;

/// Turn rates from the angle between readings `half` samples either side (no smoothing), for
/// every `half`-th sample (or sparser, at most `RATE_POINTS`): enough for the median the
/// report shows.
fn cheap_turn_rates_rad_s(samples: &[Sample], centre_nt: [f64; 3], half: usize) -> Vec<f64> {
    let n = samples.len();
    (0..n)
        .step_by(cheap_rate_step(n, half))
        .map(|i| {
            if i < half || i + half >= n {
                return f64::NAN;
            }
            cheap_turn_rate_rad_s(&samples[i - half], &samples[i + half], centre_nt)
        })
        .collect()
}

/// The step between the samples [`cheap_turn_rates_rad_s`] measures, of `n`.
pub(super) fn cheap_rate_step(n: usize, half: usize) -> usize {
    half.max(n.div_ceil(RATE_POINTS)).max(1)
}

/// The turn rate from the angle between readings `a` and `b` about `centre_nt`, rad/s.
pub(super) fn cheap_turn_rate_rad_s(a: &Sample, b: &Sample, centre_nt: [f64; 3]) -> f64 {
    let dir = |s: &Sample| {
        let v = [
            s.raw[0] - centre_nt[0],
            s.raw[1] - centre_nt[1],
            s.raw[2] - centre_nt[2],
        ];
        let r = norm3(v);
        [v[0] / r, v[1] / r, v[2] / r]
    };
    let dt = b.t - a.t;
    let (da, db) = (dir(a), dir(b));
    let cos = (da[0] * db[0] + da[1] * db[1] + da[2] * db[2]).clamp(-1.0, 1.0);
    if dt > 0.0 { cos.acos() / dt } else { f64::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cap_or_a_hemisphere_has_no_glitch_about_the_fitted_shell() {
        // Directions within 60° of +z (and, below, a hemisphere) of an offset sensor: the old
        // per-axis-median screen dropped the readings near the pole as "too near".
        for z_min in [0.5, 0.0] {
            let s: Vec<Sample> = (0..6000)
                .map(|i| {
                    let f = i as f64 / 6000.0;
                    let z = 1.0 - (1.0 - z_min) * f;
                    let r = (1.0 - z * z).sqrt();
                    let a = i as f64 * 0.05;
                    let jitter = 0.3 * ((i as f64 * 0.7548).fract() - 0.5);
                    let h = [r * a.cos(), r * a.sin(), z].map(|v| v * 48_000.0);
                    Sample::new(
                        i as f64 * 0.01,
                        [h[0] + 120.0 + jitter, h[1] - 80.0, h[2] + 45.0],
                    )
                })
                .collect();
            let mut left = Vec::new();
            let (finite, moments) =
                finite_samples(&s, &CalibOptions::default(), &mut left).unwrap();
            assert!(left.is_empty(), "{z_min}: {left:?}");
            let fit = super::super::fit::fit_ellipsoid(&moments).unwrap();
            assert!(off_the_fitted_shell(&finite, &fit.unit_correction()).is_empty());
            // A zero among them is caught about the fitted shell.
            let mut bad = finite.to_vec();
            bad[100].raw = [0.0; 3];
            assert_eq!(
                off_the_fitted_shell(&bad, &fit.unit_correction()),
                vec![100]
            );
        }
    }
    use crate::calib::moments::circle_readings_nt;

    #[test]
    fn geometry_of_shares_merges_into_the_geometry_of_the_whole() {
        let pts = circle_readings_nt(1000, [30.0, -7.0], |i, _| 100.0 * (i % 13) as f64);
        let mut whole = Geometry::default();
        pts.iter().for_each(|&h| whole.add(h));
        for cut in [0, 1, 400, 1000] {
            let (mut a, mut b) = (Geometry::default(), Geometry::default());
            pts[..cut].iter().for_each(|&h| a.add(h));
            pts[cut..].iter().for_each(|&h| b.add(h));
            // The later share first, so the merged sums are about another origin.
            b.merge(&a);
            assert_eq!(b.n, whole.n);
            let n = b.n as f64;
            let cov = |g: &Geometry| {
                let m: Vec<f64> = g.s1.iter().map(|v| v / n).collect();
                let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
                let c: Vec<f64> = pairs
                    .iter()
                    .enumerate()
                    .map(|(k, &(i, j))| g.s2[k] / n - m[i] * m[j])
                    .collect();
                let mean: Vec<f64> = (0..3).map(|k| g.origin[k] + m[k]).collect();
                (c, mean)
            };
            let ((c1, m1), (c2, m2)) = (cov(&b), cov(&whole));
            for k in 0..6 {
                assert!(
                    (c1[k] - c2[k]).abs() < 1e-6 * (1.0 + c2[k].abs()),
                    "{cut}: {c1:?} vs {c2:?}"
                );
            }
            for k in 0..3 {
                assert!((m1[k] - m2[k]).abs() < 1e-9 * (1.0 + m2[k].abs()), "{cut}");
            }
            assert_eq!(b.check().is_ok(), whole.check().is_ok());
        }
        let mut planar = Geometry::default();
        pts.iter()
            .map(|h| [h[0], h[1], 0.0])
            .for_each(|h| planar.add(h));
        assert!(matches!(planar.check(), Err(CalibError::Planar { .. })));
    }
}
