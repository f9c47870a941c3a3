//! Following a survey as it is walked, a batch at a time, for the walk screen.
//!
//! [`StripTracker`] keeps only the samples since the last finished strip (plus a small reservoir
//! of the strongest axis for its two levels) and runs the same rule as the offline segmentation
//! on them each batch: when a strip is followed by enough idle samples it is finished —
//! positioned, binned and levelled exactly as `map_survey` would — and its samples dropped. So an
//! hour of survey is never re-processed; the screen can redraw a partial map from
//! [`StripTracker::points`] or [`grid_strips`] at any time.

use super::grid::{Grid, GridError, GridOptions, grid_points};
use super::pipeline::{
    MapOptions, ProcessedStrip, StripSamples, SurveyPoint, level_and_despike, points_of,
    process_strip_still,
};
use super::position::StillSpan;
use super::segment::{
    HighRule, MarkerKind, ScanSign, StripSpan, high_runs_are_longer_in, marker_kind,
    strips_from_runs, trim_turns,
};
use crate::calib::Correction;
use crate::sample::{Marker, Sample, norm3};

mod heading;
use heading::median_vector;
pub use heading::{HeadingOffset, heading_offset};

/// Something the walk screen may want to announce.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StripEvent {
    /// The sensor turned to scan: strip `index` (0-based) is being walked since `t`.
    Started { index: usize, t: f64 },
    /// Strip `index` is finished and in [`StripTracker::strips`].
    Finished { index: usize, t_end: f64 },
}

/// Where the tracker takes strip boundaries from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LiveSource {
    Heading,
    Markers,
}

const RESERVOIR: usize = 20_000;

/// The strongest axis with its low and high levels.
type Levels = (usize, f64, f64);

/// The buffer's samples classified high/low so far, as runs (start, end, is_high): each batch
/// classifies only its own samples, so a batch costs its length and not the buffer's. Made
/// again from the buffer's start when the levels (the rule) change or the buffer is cut.
#[derive(Clone, Debug)]
struct HighRuns {
    rule: HighRule,
    /// Samples of the buffer classified.
    len: usize,
    state: bool,
    runs: Vec<(usize, usize, bool)>,
}

impl HighRuns {
    fn new(rule: HighRule) -> Self {
        HighRuns {
            rule,
            len: 0,
            state: false,
            runs: Vec::new(),
        }
    }

    /// Classifies `v[self.len..]` (the samples that came since), as `classify_high` would.
    fn extend(&mut self, v: &[[f64; 3]]) {
        for x in v.get(self.len..).unwrap_or(&[]) {
            let before = if self.len == 0 {
                self.rule.initial(x)
            } else {
                self.state
            };
            let s = self.rule.next(before, x);
            match self.runs.last_mut() {
                Some(last) if last.2 == s && last.1 == self.len => last.1 += 1,
                _ => self.runs.push((self.len, self.len + 1, s)),
            }
            self.state = s;
            self.len += 1;
        }
    }
}

/// The scan runs in the buffer and what trims their turns (see `candidate_strips`).
struct Candidates {
    /// (scan run, strip) pairs; the strip is the run until trimmed.
    runs: Vec<StripSpan>,
    /// The strongest axis and its idle level, for the turn timing.
    turn: (usize, f64),
}

/// Online segmentation and processing of a survey.
pub struct StripTracker {
    options: MapOptions,
    correction: Correction,
    source: LiveSource,
    /// Global index of `t[0]`.
    offset: usize,
    t: Vec<f64>,
    v: Vec<[f64; 3]>,
    total: Vec<f64>,
    /// Every k-th vector seen, for the levels of the strongest axis.
    reservoir: Vec<[f64; 3]>,
    reservoir_step: usize,
    /// Vectors the reservoir has taken so far; the levels found with it holding that many, at
    /// that percentile (see [`levels_now`](Self::levels_now)).
    reservoir_taken: usize,
    levels_at: Option<(usize, f64, Option<Levels>)>,
    /// The buffer classified so far (see [`HighRuns`]).
    high: Option<HighRuns>,
    seen: usize,
    /// Which state is scan, once a strip has been finished (or as set by the rule).
    scan_high: Option<bool>,
    last_scan_high: Option<bool>,
    strips: Vec<ProcessedStrip>,
    /// Indices into `strips` the operator undid: they are walked again and left off the map.
    undone: Vec<usize>,
    started: Option<usize>,
    marker_open: Option<usize>,
    /// Strips whose start has been announced.
    announced: usize,
    /// A corrected reading in the scan orientation, if the operator gave one (or, failing that,
    /// the median of the first strip walked).
    scan_reference: Option<[f64; 3]>,
    /// Global index of the last sample of the lead-in: a scan spell begun at or before it (the
    /// orientation the sensor lay in when the walk was started, or the one held for the scan
    /// reference) is no strip. A strip starts at a turn into scan.
    lead_end: usize,
    dt: f64,
    /// Spans the operator held still (the source lost), from the buffer's start on.
    still: Vec<StillSpan>,
    /// Seconds held still within finished strips: (tracker index, seconds), those with any.
    still_s: Vec<(usize, f64)>,
    /// A strip's scan is over and the heading rule has yet to confirm it (a second): it is the
    /// last strip walked, the one an undo now means.
    ending: bool,
    /// An undo came while a strip was [`ending`](Self::strip_ending): that strip leaves the map
    /// as it is confirmed (or, should its scan go on, is dropped as a strip under way).
    undo_ending: bool,
}

impl StripTracker {
    /// A tracker for `options.plan`, correcting raw samples with `correction`. With
    /// `SegmentMethod::Markers` boundaries come from [`push_marker`](Self::push_marker); otherwise
    /// from the heading rule.
    pub fn new(options: MapOptions, correction: Correction) -> Self {
        let source = match options.segment {
            super::segment::SegmentMethod::Markers => LiveSource::Markers,
            _ => LiveSource::Heading,
        };
        let scan_high = match options.heading.scan_sign {
            ScanSign::Auto => None,
            ScanSign::Positive => Some(true),
            ScanSign::Negative => Some(false),
        };
        StripTracker {
            dt: 1.0 / options.plan.rate_hz.max(1e-9),
            options,
            correction,
            source,
            offset: 0,
            t: Vec::new(),
            v: Vec::new(),
            total: Vec::new(),
            reservoir: Vec::new(),
            reservoir_step: 1,
            reservoir_taken: 0,
            levels_at: None,
            high: None,
            seen: 0,
            scan_high,
            last_scan_high: None,
            strips: Vec::new(),
            undone: Vec::new(),
            started: None,
            marker_open: None,
            announced: 0,
            scan_reference: None,
            lead_end: 0,
            still: Vec::new(),
            still_s: Vec::new(),
            ending: false,
            undo_ending: false,
        }
    }

    /// The operator held still from `from_t` to `to_t` (sensor time: the last sample before the
    /// source was lost, the first after it came back; the walk screen said "keep still"): that
    /// span does not advance the position along the strip it falls in. False when it is too
    /// short to be an outage (see `survey::position::MIN_STILL_S`).
    pub fn hold_still(&mut self, from_t: f64, to_t: f64) -> bool {
        match StillSpan::between(from_t, to_t) {
            Some(span) => {
                self.still.push(span);
                true
            }
            None => false,
        }
    }

    /// Seconds held still within finished strip `m` (tracker index): not counted as walked.
    pub fn still_s(&self, m: usize) -> f64 {
        self.still_s
            .iter()
            .find(|(k, _)| *k == m)
            .map_or(0.0, |(_, s)| *s)
    }

    /// Seconds held still since sensor time `t` (a strip under way's start): the pace along it
    /// leaves them out.
    pub fn still_since_s(&self, t: f64) -> f64 {
        self.still.iter().map(|s| s.within(t, f64::INFINITY)).sum()
    }

    /// A strip's scan is over and it is not yet confirmed (the heading rule waits a second past
    /// its end to time the turn): it is the last strip walked, the one an undo now takes.
    pub fn strip_ending(&self) -> bool {
        self.ending && !self.undo_ending
    }

    /// Tells the tracker which orientation is scan from one raw reading taken while the operator
    /// holds the sensor as for walking a strip (the setup screen asks for it). Needed for a
    /// parallel pattern, where the walk back in idle lasts as long as a strip and run lengths
    /// cannot tell the two apart; harmless otherwise.
    pub fn set_scan_reference(&mut self, raw_nt: [f64; 3]) {
        self.scan_reference = Some(self.correction.apply(raw_nt));
        self.lead_end = self.lead_end.max(self.seen);
    }

    /// Takes the scan reference from the last half second of samples, the operator holding the
    /// scan orientation now (the walk screen asks for it before strip 1); false when there are
    /// no samples yet. The spell held now is lead-in: strip 1 starts at the next turn to scan.
    pub fn take_scan_reference(&mut self) -> bool {
        let k = ((0.5 / self.dt).ceil() as usize).clamp(1, self.v.len().max(1));
        let Some(tail) = self.v.get(self.v.len().saturating_sub(k)..) else {
            return false;
        };
        if tail.is_empty() {
            return false;
        }
        self.scan_reference = Some(median_vector(tail));
        self.lead_end = self.lead_end.max(self.seen);
        true
    }

    /// Whether a scan reference is known (given, or from the first strip).
    pub fn has_scan_reference(&self) -> bool {
        self.scan_reference.is_some()
    }

    /// How far the sensor is turned from the scan reference now, degrees: about the sensor's z
    /// axis (held vertical: scan and idle are turned about it), positive when the operator must
    /// turn it left (counter-clockwise seen from above) to be back on heading; and the whole
    /// angle between the two field vectors. `None` without a reference or samples.
    pub fn heading_offset_deg(&self) -> Option<HeadingOffset> {
        let r = self.scan_reference?;
        let k = ((0.2 / self.dt).ceil() as usize).max(1);
        let tail = self.v.get(self.v.len().saturating_sub(k)..)?;
        if tail.is_empty() {
            return None;
        }
        Some(heading_offset(r, median_vector(tail)))
    }

    /// Finished strips, levelled, in walking order.
    pub fn strips(&self) -> &[ProcessedStrip] {
        &self.strips
    }

    /// Number of samples taken so far.
    pub fn samples_seen(&self) -> usize {
        self.seen
    }

    /// The strip being walked (0-based), if the sensor is in scan now.
    pub fn walking(&self) -> Option<usize> {
        self.started.map(|_| self.strips.len())
    }

    /// All finished points so far.
    pub fn points(&self) -> Vec<SurveyPoint> {
        points_of(&self.strips)
    }

    /// Drops the last strip still kept from the map (the operator walks it again); false when
    /// there is none. Its samples are gone already, so it is only marked: the next strip
    /// finished takes its place in the walk order. A strip under way (the sensor in scan
    /// since the last one) is dropped with it: it lies on the next strip's line, and taken
    /// for the strip walked again it was mapped on the undone one's line and its end logged
    /// under the undone strip's number. The operator walks the undone strip from its start.
    ///
    /// While a strip is [ending](Self::strip_ending) the strip just walked is the last: it is
    /// undone as it is confirmed, not the one before it (which the strip just walked would then
    /// have replaced on the map, the strip before walked again replacing it in turn).
    pub fn undo_last_strip(&mut self) -> bool {
        if self.strip_ending() {
            self.undo_ending = true;
            return true;
        }
        let last_kept = (0..self.strips.len())
            .rev()
            .find(|m| !self.undone.contains(m));
        let Some(m) = last_kept else {
            return false;
        };
        self.undone.push(m);
        self.drop_strip_under_way();
        true
    }

    /// The scan spell held now is no strip (as the lead-in is none): the next strip starts
    /// at the next turn to scan, or the next start marker.
    fn drop_strip_under_way(&mut self) {
        match self.source {
            LiveSource::Markers => self.marker_open = None,
            LiveSource::Heading if self.in_scan_spell() => {
                self.lead_end = self.lead_end.max(self.seen)
            }
            LiveSource::Heading => {}
        }
        self.started = None;
        self.announced = self.announced.min(self.strips.len());
    }

    /// Whether the newest samples are in the scan orientation (a strip under way, announced
    /// or not yet).
    fn in_scan_spell(&self) -> bool {
        let newest = self.high.as_ref().and_then(|h| h.runs.last());
        match (newest, self.scan_high.or(self.last_scan_high)) {
            (Some(&(_, _, high)), Some(scan_high)) => high == scan_high,
            _ => self.started.is_some(),
        }
    }

    /// Finished strips that were not undone.
    pub fn strips_kept(&self) -> usize {
        self.strips.len() - self.undone.len()
    }

    /// Strips finished and strips undone: the map of the kept strips changes with either.
    pub fn strip_counts(&self) -> (usize, usize) {
        (self.strips.len(), self.undone.len())
    }

    /// The walk-order index (0-based) of tracker strip `tracker_index` (as in [`StripEvent`])
    /// once the undone strips before it are taken out.
    pub fn walk_index(&self, tracker_index: usize) -> usize {
        tracker_index - self.undone.iter().filter(|&&u| u < tracker_index).count()
    }

    /// The kept strips' points, each strip placed where its walk-order index puts it. A strip
    /// walked again after an undo was positioned as the next strip in the tracker's count; it is
    /// moved to its plan position (and mirrored along y when that strip runs the other way).
    /// `strip` is the walk-order index.
    pub fn kept_points(&self) -> Vec<SurveyPoint> {
        let mut out = Vec::new();
        for m in 0..self.strips.len() {
            self.extend_kept_strip(m, &mut out);
        }
        out
    }

    /// The points of tracker strip `m` as [`kept_points`](Self::kept_points) places them (none
    /// when it was undone): what the live map adds when a strip is finished.
    pub fn kept_strip_points(&self, m: usize) -> Vec<SurveyPoint> {
        let mut out = Vec::new();
        self.extend_kept_strip(m, &mut out);
        out
    }

    fn extend_kept_strip(&self, m: usize, out: &mut Vec<SurveyPoint>) {
        let plan = &self.options.plan;
        let Some(strip) = self.strips.get(m) else {
            return;
        };
        if self.undone.contains(&m) {
            return;
        }
        {
            let p = self.walk_index(m);
            let g = strip.report.geometry;
            let x_m = if p == m { g.x_m } else { plan.strip_x_m(p) };
            let mirror = p != m && plan.strip_goes_up(p) != g.goes_up;
            out.extend(strip.bins.iter().map(|b| SurveyPoint {
                x_m,
                y_m: if mirror {
                    g.y_start_m + g.y_end_m - b.y_m
                } else {
                    b.y_m
                },
                value_nt: b.value_nt,
                strip: p,
                t: b.t,
            }));
        }
    }

    /// Feeds a batch of raw samples (non-finite ones are skipped).
    pub fn push(&mut self, samples: &[Sample]) -> Vec<StripEvent> {
        for s in samples.iter().filter(|s| s.is_finite()) {
            let c = self.correction.apply(s.raw);
            self.t.push(s.t);
            self.v.push(c);
            self.total.push(norm3(c));
            if self.seen.is_multiple_of(self.reservoir_step) {
                self.reservoir.push(c);
                self.reservoir_taken += 1;
                if self.reservoir.len() >= RESERVOIR {
                    // Halve the reservoir and double the step: it keeps spanning the whole walk.
                    let kept: Vec<[f64; 3]> = self.reservoir.iter().step_by(2).copied().collect();
                    self.reservoir = kept;
                    self.reservoir_step *= 2;
                }
            }
            self.seen += 1;
        }
        match self.source {
            LiveSource::Heading => self.scan_heading(),
            LiveSource::Markers => Vec::new(),
        }
    }

    /// Feeds an operator marker (`strip_start` / `strip_end`); `marker.index` is the global
    /// sample index. Returns the events it caused.
    pub fn push_marker(&mut self, marker: &Marker) -> Vec<StripEvent> {
        if self.source != LiveSource::Markers {
            return Vec::new();
        }
        match marker_kind(&marker.label) {
            Some(MarkerKind::Start) => {
                self.marker_open = Some(marker.index.max(self.offset));
                self.started = self.marker_open;
                self.announced = self.strips.len() + 1;
                vec![StripEvent::Started {
                    index: self.strips.len(),
                    t: marker.t,
                }]
            }
            Some(MarkerKind::End) => match self.marker_open.take() {
                Some(a) => {
                    let b = marker.index.min(self.offset + self.t.len());
                    self.started = None;
                    let local = StripSpan {
                        start: a.saturating_sub(self.offset),
                        end: b.saturating_sub(self.offset),
                    };
                    self.finish_strip(local)
                }
                None => Vec::new(),
            },
            None => Vec::new(),
        }
    }

    /// Ends the walk: a strip still being walked is finished as it is.
    pub fn finish(&mut self) -> Vec<StripEvent> {
        let mut ev = Vec::new();
        match self.source {
            LiveSource::Markers => {
                if let Some(a) = self.marker_open.take() {
                    let local = StripSpan {
                        start: a.saturating_sub(self.offset),
                        end: self.t.len(),
                    };
                    ev.extend(self.finish_strip(local));
                }
            }
            LiveSource::Heading => {
                if let Some(c) = self.candidate_strips() {
                    let strips: Vec<StripSpan> =
                        c.runs.iter().map(|r| self.trimmed(*r, c.turn)).collect();
                    for s in strips {
                        let finished = self.finish_strip(s);
                        ev.extend(self.undone_if_asked(finished));
                    }
                }
            }
        }
        self.started = None;
        ev
    }

    /// Levels of the strongest axis from the reservoir, once both orientations were seen.
    fn levels(&self, percentile: f64) -> Option<(usize, f64, f64)> {
        let (axis, lo, hi) = super::segment::strongest_axis(&self.reservoir, percentile)?;
        let mut mags: Vec<f64> = self.reservoir.iter().map(|v| norm3(*v)).collect();
        let field = super::process::median_in_place(&mut mags);
        // A 180° turn moves the axis by twice the horizontal field: demand a real turn.
        (hi - lo > 0.2 * field).then_some((axis, lo, hi))
    }

    /// The percentile the levels are read at. The levels are those of orientations *held*: at
    /// least a shortest strip's worth of samples beyond each level. Early in a walk the
    /// reservoir is short and the turn from however the sensor was carried to the walking
    /// orientation would otherwise set the levels (and the axis) alone.
    fn level_percentile(&self) -> f64 {
        let rule = &self.options.heading;
        let held = (rule.min_strip_s / self.dt) / self.seen.max(1) as f64;
        rule.level_percentile.max(100.0 * held).min(25.0)
    }

    /// [`levels`](Self::levels), found again only when the reservoir or the percentile changed:
    /// a look sorts the reservoir's 20,000 vectors, too much for every 50 ms batch once the
    /// reservoir takes one vector in thousands (the same levels as found every batch).
    fn levels_now(&mut self) -> Option<(usize, f64, f64)> {
        let percentile = self.level_percentile();
        match self.levels_at {
            Some((taken, p, levels)) if taken == self.reservoir_taken && p == percentile => levels,
            _ => {
                let levels = self.levels(percentile);
                self.levels_at = Some((self.reservoir_taken, percentile, levels));
                levels
            }
        }
    }

    /// Scan runs in the buffer by the heading rule (spans local to the buffer), with what trims
    /// them: the run decides whether a strip is over, [`trimmed`](Self::trimmed) gives the strip
    /// (only for those finished: the turn timing reads the whole strip).
    fn candidate_strips(&mut self) -> Option<Candidates> {
        let (axis, lo, hi) = self
            .levels_now()
            .or_else(|| self.scan_reference.and_then(levels_from_reference))?;
        let rule = self.options.heading.clone();
        let high_rule = HighRule::new(axis, lo, hi, &rule);
        let high = match self.high.take() {
            Some(h) if h.rule == high_rule => h,
            _ => HighRuns::new(high_rule),
        };
        let high = self.high.insert(high);
        high.extend(&self.v);
        let from_reference = self.scan_reference.map(|r| r[axis] > 0.5 * (lo + hi));
        let idle_level = |scan_high: bool| if scan_high { lo } else { hi };
        let scan_high = match self.scan_high.or(from_reference) {
            Some(s) => s,
            None => match decide_from_complete_runs(&high.runs) {
                Some(s) => s,
                // Not yet both orientations held for a whole spell: nothing is a strip yet.
                None => {
                    return Some(Candidates {
                        runs: Vec::new(),
                        turn: (axis, idle_level(true)),
                    });
                }
            },
        };
        self.last_scan_high = Some(scan_high);
        let scan_runs: Vec<(usize, usize, bool)> = high
            .runs
            .iter()
            .map(|&(a, b, h)| (a, b, h == scan_high))
            .collect();
        let min_idle = rule
            .min_idle_samples
            .max((rule.min_idle_s / self.dt).ceil() as usize)
            .max(1);
        let min_strip = ((rule.min_strip_s / self.dt).ceil() as usize).max(1);
        let mut spans = strips_from_runs(&scan_runs, min_idle, min_strip);
        // The lead-in is no strip: what was held when the walk began (or for the reference).
        let lead_end = self.lead_end;
        let offset = self.offset;
        spans.retain(|s| offset + s.start > lead_end);
        // Is a strip under way at the end of the buffer (a scan spell of at least an idle
        // spell's length, begun after the lead-in)?
        let n = self.v.len();
        let walking = n > min_idle
            && scan_runs
                .last()
                .is_some_and(|&(a, b, scan)| scan && b - a >= min_idle && offset + a > lead_end);
        self.started = if walking { Some(self.offset + n) } else { None };
        Some(Candidates {
            runs: spans,
            turn: (axis, idle_level(scan_high)),
        })
    }

    /// The strip of scan run `run`: its ends moved past the turns, when the rule says so.
    fn trimmed(&self, run: StripSpan, turn: (usize, f64)) -> StripSpan {
        let rule = &self.options.heading;
        if !rule.trim_turns {
            return run;
        }
        trim_turns(&self.v, &self.t, run, rule.min_turn_rate_deg_s, Some(turn))
    }

    fn scan_heading(&mut self) -> Vec<StripEvent> {
        let was_walking = self.started.is_some();
        let Some(candidates) = self.candidate_strips() else {
            return Vec::new();
        };
        let rule = &self.options.heading;
        let min_idle = rule
            .min_idle_samples
            .max((rule.min_idle_s / self.dt).ceil() as usize)
            .max(1);
        let n = self.t.len();
        let mut ev = Vec::new();
        let walking_now = self.started.is_some();
        // Finished: the scan run is followed by at least an idle spell within the buffer.
        // Wait a second past the end so the turn that ended it can be timed as offline.
        let settle = min_idle.max((1.0 / self.dt) as usize);
        let done: Vec<(StripSpan, StripSpan)> = candidates
            .runs
            .iter()
            .filter(|run| run.end + settle <= n)
            .map(|run| (*run, self.trimmed(*run, candidates.turn)))
            .collect();
        if !done.is_empty() && self.scan_high.is_none() {
            self.scan_high = self.last_scan_high;
        }
        let last_end = done.last().map(|(run, _)| run.end);
        for (_, s) in done {
            let finished = self.finish_strip(s);
            ev.extend(self.undone_if_asked(finished));
        }
        // A strip's scan over, not yet confirmed: the last strip walked (for an undo).
        self.ending = !walking_now && candidates.runs.iter().any(|run| run.end + settle > n);
        // The scan went on after all: the strip the undo named is under way, and dropped.
        let dropped = walking_now && self.undo_ending;
        if dropped {
            self.undo_ending = false;
            self.drop_strip_under_way();
        }
        if let Some(e) = last_end {
            self.drop_before(e);
        }
        if walking_now && !dropped && !was_walking && self.announced <= self.strips.len() {
            self.announced = self.strips.len() + 1;
            ev.push(StripEvent::Started {
                index: self.strips.len(),
                t: self.t.last().copied().unwrap_or(0.0),
            });
        }
        ev
    }

    /// A strip just confirmed (`finished`: its events) that an undo named while it was ending is
    /// undone now: it leaves the map, and its end is no strip's end.
    fn undone_if_asked(&mut self, finished: Vec<StripEvent>) -> Vec<StripEvent> {
        if !self.undo_ending {
            return finished;
        }
        let Some(&StripEvent::Finished { index, .. }) = finished.last() else {
            return finished;
        };
        self.undo_ending = false;
        self.ending = false;
        self.undone.push(index);
        finished
            .into_iter()
            .filter(|e| !matches!(e, StripEvent::Finished { .. }))
            .collect()
    }

    /// Processes buffer span `s` as the next strip and drops the buffer before its end.
    fn finish_strip(&mut self, s: StripSpan) -> Vec<StripEvent> {
        let (a, b) = (s.start.min(self.t.len()), s.end.min(self.t.len()));
        if b <= a + 1 {
            return Vec::new();
        }
        let index = self.strips.len();
        let prev = self.strips.last().map(|p| p.report.geometry.y_end_m);
        let global = StripSpan {
            start: a + self.offset,
            end: b + self.offset,
        };
        // The spans held still within it (the source lost mid-strip): not walked.
        let (t_a, t_b) = (self.t[a], self.t[b - 1]);
        let still: Vec<StillSpan> = self
            .still
            .iter()
            .copied()
            .filter(|s| s.within(t_a, t_b) > 0.0)
            .collect();
        let held_s: f64 = still.iter().map(|s| s.within(t_a, t_b)).sum();
        let samples = StripSamples {
            times: &self.t[a..b],
            totals_nt: &self.total[a..b],
        };
        let mut p = process_strip_still(
            &self.options.plan,
            index,
            global,
            samples,
            self.options.position,
            prev,
            self.options.smooth_s,
            self.options.bin(),
            &still,
        );
        if held_s > 0.0 {
            self.still_s.push((index, held_s));
        }
        level_and_despike(&mut p, None, self.options.despike, self.options.absolute);
        let t_end = p.report.t_end;
        let t_start = p.report.t_start;
        if self.scan_reference.is_none() && self.source == LiveSource::Heading {
            // The heading prompt's reference, when the operator gave none: strip 1 as walked.
            self.scan_reference = Some(median_vector(&self.v[a..b]));
        }
        self.strips.push(p);
        let mut ev = Vec::new();
        if self.announced <= index {
            // The scan orientation became known only after this strip began.
            ev.push(StripEvent::Started { index, t: t_start });
            self.announced = index + 1;
        }
        if self.source == LiveSource::Markers {
            self.drop_before(b);
        }
        ev.push(StripEvent::Finished { index, t_end });
        ev
    }

    fn drop_before(&mut self, local: usize) {
        let k = local.min(self.t.len());
        self.t.drain(..k);
        self.v.drain(..k);
        self.total.drain(..k);
        self.offset += k;
        // Classified again from the new start, as the whole buffer would be.
        self.high = None;
        if let Some(&t0) = self.t.first() {
            self.still.retain(|s| s.to_t >= t0);
        }
    }
}

/// Which state is scan, from the runs that are over (the last one may still be growing),
/// leaving out the first: whatever the sensor was held in (or lay still in, however long) when
/// the walk began is lead-in, not a strip, and must not vote (the field test: 28 s at rest read
/// as a strip). Needs at least two finished runs of each state after it; scan runs (strips) are
/// the longer ones.
///
/// One run of each is not enough: a walk starts with the sensor turned from however it was
/// carried to idle (a spell that may read as scan) and held idle for a lead-in of a few
/// seconds, longer than that spell. Told apart on those two alone, the lead-in is taken for a
/// strip and the scan sign is wrong for the whole walk. With two of each, the first strip
/// walked is among them.
fn decide_from_complete_runs(r: &[(usize, usize, bool)]) -> Option<bool> {
    let complete = r.get(1..r.len().saturating_sub(1)).unwrap_or(&[]);
    let has = |want: bool| complete.iter().filter(|(_, _, s)| *s == want).count() >= 2;
    if !(has(true) && has(false)) {
        return None;
    }
    Some(high_runs_are_longer_in(complete))
}

/// The levels a scan reference implies, when the reservoir cannot tell them yet: idle is scan
/// turned 180° about the sensor's z axis (held vertical), which flips the two horizontal
/// components; the axis is the horizontal one the reference reads most of.
fn levels_from_reference(r: [f64; 3]) -> Option<(usize, f64, f64)> {
    let axis = if r[0].abs() >= r[1].abs() { 0 } else { 1 };
    let a = r[axis].abs();
    (a > 0.1 * norm3(r)).then_some((axis, -a, a))
}

/// A quick grid of the strips so far (for the partial map on the walk screen).
pub fn grid_strips(strips: &[ProcessedStrip], options: &GridOptions) -> Result<Grid, GridError> {
    let pts = points_of(strips);
    let xs: Vec<f64> = pts.iter().map(|p| p.x_m).collect();
    let ys: Vec<f64> = pts.iter().map(|p| p.y_m).collect();
    let vs: Vec<f64> = pts.iter().map(|p| p.value_nt).collect();
    grid_points(&xs, &ys, &vs, options)
}

#[cfg(test)]
mod tests;
