//! The map of a recording too long to hold: the same chain as [`super::pipeline::map_survey`],
//! fed in blocks over two passes, so memory follows the map's area and the length of one strip,
//! not the length of the recording.
//!
//! - Pass 1 ([`SegmentSketch`]): segmentation needs the whole walk (the strongest axis' levels,
//!   the scan/idle runs, the turns around each strip). It runs on a **bounded-rate sketch**: the
//!   corrected vectors averaged over `k` samples to at most [`SKETCH_RATE_HZ`] (32 B per
//!   10 ms, ≈ 11.5 MB an hour whatever the sensor's rate). Strip ends come back at the sketch's
//!   resolution (`k` samples: 10 ms, 1 cm at a walking pace), which the binning absorbs. The
//!   in-memory map segments the same sketch ([`super::pipeline::map_survey`]), so the two
//!   maps of one recording have the same strips at any rate.
//! - Pass 2 ([`StripPass`]): a **second pass over the samples** (the caller's choice: the
//!   file read again, or the compact `(t, |B|)` pairs pass 1 kept of it: [`strip_value`]). Each strip's samples (|B|,
//!   base-corrected, exactly as the in-memory path computes it) are held only while that strip
//!   is walked, then positioned, smoothed and binned by the same [`process_strip`]. Levelling by
//!   each strip's median is exact: the median is over the strip's bins, which are kept.
//! - The bins are gridded as the in-memory map grids them (not folded into sub-cells: that
//!   moved a strip's short last bin, and with it the grid's edge row; the bins are kept for
//!   the medians anyway, one per bin's length walked).
//!
//! Pure: the caller reads the file (twice) and hands the blocks in, in order.

use super::pipeline::{
    Levelling, MapOptions, ProcessedStrip, SurveyError, SurveyMap, finish_map, level_and_despike,
    process_strip,
};
use super::process::{BaseStation, median};
use super::segment::{SegmentMethod, Segmentation, StripSpan, segment};
use crate::calib::Correction;
use crate::sample::{Marker, Sample, norm3};

/// The highest rate segmentation sees, Hz: turns last a second or more, so 100 Hz resolves
/// them; a 3 kHz day is averaged 30 to 1.
pub const SKETCH_RATE_HZ: f64 = 100.0;

/// Samples averaged into one sketch sample at `rate_hz`.
///
/// A rate read from the times carries their rounding: the held map read a 1 kHz file's rate
/// as 999.99999999878 Hz from every spacing (a sketch of 9 samples), the bounded one as
/// 1000.0000 Hz from its first block (10), and their strips ended 5 ms apart. Within a
/// millionth of a whole factor the rate is taken as that factor.
pub fn sketch_factor(rate_hz: f64) -> usize {
    if rate_hz.is_finite() && rate_hz > SKETCH_RATE_HZ {
        ((rate_hz / SKETCH_RATE_HZ) * (1.0 + 1e-6)).floor() as usize
    } else {
        1
    }
}

/// Pass 1: the block-averaged vectors and the markers, for segmentation.
#[derive(Clone, Debug)]
pub struct SegmentSketch {
    correction: Correction,
    k: usize,
    acc_v: [f64; 3],
    acc_t: f64,
    acc_n: usize,
    vectors: Vec<[f64; 3]>,
    times: Vec<f64>,
    /// Markers with full-rate indices.
    markers: Vec<Marker>,
    /// Samples seen (every one, finite or not: the indices of both passes must agree).
    seen: usize,
    /// The finite ones among them.
    finite: usize,
}

impl SegmentSketch {
    /// A sketch of a recording at `rate_hz`, corrected by `correction`.
    pub fn new(correction: Correction, rate_hz: f64) -> Self {
        SegmentSketch {
            correction,
            k: sketch_factor(rate_hz),
            acc_v: [0.0; 3],
            acc_t: 0.0,
            acc_n: 0,
            vectors: Vec::new(),
            times: Vec::new(),
            markers: Vec::new(),
            seen: 0,
            finite: 0,
        }
    }

    /// The samples averaged into one sketch sample.
    pub fn factor(&self) -> usize {
        self.k
    }

    /// Samples fed so far.
    pub fn samples(&self) -> usize {
        self.seen
    }

    /// Sketch samples held (what pass 1 costs).
    pub fn held(&self) -> usize {
        self.vectors.len()
    }

    /// Feeds the next block of samples and the markers that fall in it (full-rate indices).
    pub fn push(&mut self, block: &[Sample], markers: &[Marker]) {
        self.markers.extend_from_slice(markers);
        for s in block {
            if s.is_finite() {
                let c = self.correction.apply(s.raw);
                for (a, c) in self.acc_v.iter_mut().zip(c) {
                    *a += c;
                }
                self.acc_t += s.t;
                self.acc_n += 1;
                self.finite += 1;
            }
            self.seen += 1;
            if self.seen.is_multiple_of(self.k) {
                self.flush();
            }
        }
    }

    fn flush(&mut self) {
        if self.acc_n > 0 {
            let n = self.acc_n as f64;
            self.vectors.push(self.acc_v.map(|a| a / n));
            self.times.push(self.acc_t / n);
        } else {
            // A sketch sample of only non-finite ones keeps its slot (indices stay k-aligned).
            self.vectors.push([f64::NAN; 3]);
            self.times.push(f64::NAN);
        }
        self.acc_v = [0.0; 3];
        self.acc_t = 0.0;
        self.acc_n = 0;
    }

    /// Segments the sketch; strips come back in full-rate sample indices.
    pub fn segment(mut self, o: &MapOptions) -> Segmentation {
        if !self.seen.is_multiple_of(self.k) {
            self.flush();
        }
        let k = self.k;
        let n = self.seen;
        // Sketch samples that are all non-finite are dropped for segmenting (as `finite_only`
        // drops samples): `keep[j]` is the sketch index of the j-th kept one.
        let keep: Vec<usize> = (0..self.vectors.len())
            .filter(|&j| self.times[j].is_finite())
            .collect();
        let (vectors, times): (Vec<[f64; 3]>, Vec<f64>) = if keep.len() == self.vectors.len() {
            (
                std::mem::take(&mut self.vectors),
                std::mem::take(&mut self.times),
            )
        } else {
            keep.iter()
                .map(|&j| (self.vectors[j], self.times[j]))
                .unzip()
        };
        let sketch_markers: Vec<Marker> = self
            .markers
            .iter()
            .map(|m| Marker {
                index: keep.partition_point(|&j| j * k < m.index),
                ..m.clone()
            })
            .collect();
        let mut seg = segment(
            &vectors,
            &times,
            &sketch_markers,
            o.segment,
            &o.heading,
            o.plan.strips,
        );
        let full = |j: usize| keep.get(j).map_or(n, |&s| (s * k).min(n));
        for s in &mut seg.strips {
            *s = StripSpan {
                start: full(s.start),
                end: full(s.end),
            };
        }
        if o.segment == SegmentMethod::Markers && self.finite == n {
            // By markers alone the strips are the markers' own spans, at their full-rate
            // indices: exactly the in-memory map's (a session's kept strips), not rounded to
            // the sketch's `k` samples. (With a sample not finite the in-memory map counts its
            // indices among the finite samples only: the sketch's spans then stand.)
            seg.strips = super::segment::segment_by_markers(&self.markers, n).0;
        }
        seg
    }
}

/// What pass 2 takes of a sample: its time and its corrected |B| (before any base station),
/// or `(NaN, NaN)` for a sample that is not finite (skipped, as the in-memory path skips it).
pub fn strip_value(correction: &Correction, s: &Sample) -> (f64, f64) {
    if s.is_finite() {
        (s.t, norm3(correction.apply(s.raw)))
    } else {
        (f64::NAN, f64::NAN)
    }
}

/// Pass 2: each strip's samples while it is walked, then its bins.
#[derive(Clone, Debug)]
pub struct StripPass<'a> {
    o: &'a MapOptions,
    correction: Correction,
    base: Option<(&'a BaseStation, f64)>,
    spans: Vec<StripSpan>,
    next: usize,
    at: usize,
    times: Vec<f64>,
    totals: Vec<f64>,
    strips: Vec<ProcessedStrip>,
    /// Sum and count of |B| over the strips, for [`Levelling::GlobalMean`].
    sum_nt: f64,
    count: usize,
    /// Most samples held at once (one strip's).
    pub held_max: usize,
}

impl<'a> StripPass<'a> {
    pub fn new(
        o: &'a MapOptions,
        correction: Correction,
        base: Option<&'a BaseStation>,
        seg: &Segmentation,
    ) -> Self {
        StripPass {
            o,
            correction,
            base: base
                .filter(|b| !b.is_empty())
                .map(|b| (b, median(&b.total_nt))),
            spans: seg.strips.clone(),
            next: 0,
            at: 0,
            times: Vec::new(),
            totals: Vec::new(),
            strips: Vec::with_capacity(seg.strips.len()),
            sum_nt: 0.0,
            count: 0,
            held_max: 0,
        }
    }

    /// Feeds the next block of samples (the same samples, in the same order, as pass 1's).
    pub fn push(&mut self, block: &[Sample]) {
        for s in block {
            let (t, total) = strip_value(&self.correction, s);
            self.push_value(t, total);
        }
    }

    /// Feeds the next samples as [`strip_value`] made them (pass 1 may keep them so that pass
    /// 2 need not read the recording again).
    pub fn push_values(&mut self, values: &[(f64, f64)]) {
        for &(t, total) in values {
            self.push_value(t, total);
        }
    }

    fn push_value(&mut self, t: f64, total: f64) {
        let i = self.at;
        self.at += 1;
        let Some(span) = self.spans.get(self.next).copied() else {
            return;
        };
        if i < span.start || t.is_nan() {
            return;
        }
        let mut total = total;
        if let Some((b, med)) = self.base {
            total -= b.variation_at(t, med);
        }
        self.times.push(t);
        self.totals.push(total);
        if i + 1 >= span.end {
            self.finish_strip(span);
        }
    }

    fn finish_strip(&mut self, span: StripSpan) {
        self.held_max = self.held_max.max(self.times.len());
        self.sum_nt += self.totals.iter().sum::<f64>();
        self.count += self.totals.len();
        let prev = self.strips.last().map(|p| p.report.geometry.y_end_m);
        let s = process_strip(
            &self.o.plan,
            self.next,
            span,
            &self.times,
            &self.totals,
            self.o.position,
            prev,
            self.o.smooth_s,
            self.o.bin(),
        );
        self.strips.push(s);
        self.times.clear();
        self.totals.clear();
        self.next += 1;
    }

    /// Levels, despikes, grids and picks targets, as the in-memory path does: every strip's
    /// bins kept as the map's points, so a map re-positioned by GNSS places each point by its
    /// time before folding them (`gnss_map::reposition_by_gnss_thinned`).
    pub fn finish(
        mut self,
        seg: Segmentation,
        mut warnings: Vec<String>,
    ) -> Result<SurveyMap, SurveyError> {
        if let Some(span) = self.spans.get(self.next).copied()
            && !self.times.is_empty()
        {
            // The file ended inside the last strip's span.
            self.finish_strip(span);
        }
        let o = self.o;
        let global = match o.levelling {
            Levelling::GlobalMean => Some(self.sum_nt / self.count.max(1) as f64),
            Levelling::StripMedian => None,
        };
        for s in &mut self.strips {
            level_and_despike(s, global, o.despike, o.absolute);
        }
        super::pipeline::segmentation_warnings(&seg, o.plan.strips, &mut warnings)?;
        finish_map(seg, self.strips, warnings, o)
    }
}

/// Both passes over blocks held in memory (for tests and callers that have the samples): the
/// blocks are `block` samples long. `markers` carry full-rate indices.
pub fn map_survey_bounded(
    samples: &[Sample],
    markers: &[Marker],
    correction: &Correction,
    base: Option<&BaseStation>,
    o: &MapOptions,
    block: usize,
) -> Result<SurveyMap, SurveyError> {
    o.plan.validate()?;
    if !samples.iter().any(Sample::is_finite) {
        return Err(SurveyError::NoSamples);
    }
    let block = block.max(1);
    let mut sketch = SegmentSketch::new(*correction, o.plan.rate_hz);
    let mut from = 0;
    for b in samples.chunks(block) {
        let to = from + b.len();
        let ms: Vec<Marker> = markers
            .iter()
            .filter(|m| (from..to).contains(&m.index) || (to == samples.len() && m.index >= to))
            .cloned()
            .collect();
        sketch.push(b, &ms);
        from = to;
    }
    let seg = sketch.segment(o);
    let mut pass = StripPass::new(o, *correction, base, &seg);
    for b in samples.chunks(block) {
        pass.push(b);
    }
    pass.finish(seg, Vec::new())
}
