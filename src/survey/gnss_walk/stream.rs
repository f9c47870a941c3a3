//! The walk a sample at a time: what [`super::walk_by_gnss`] does over the whole recording,
//! done as the samples go by, so the held map and the bounded one
//! (`cli::map_gnss_session::bounded`) place, line and count them with the same code.
//!
//! What it holds: the fixes (the caller's), their legs (one per interval between good fixes:
//! the fixes alone decide them, so the lines come from the track's turns before any sample is
//! seen), and one line's positions at a time (its [`StripPositioning`]: the median σ along it is
//! exact over the line held). Everything else is counted as it passes: the samples left out and
//! why, the dropouts, each line's kept and unpositioned samples, its first and last kept point.

use super::super::gnss_map::{StripPositioning, strip_positioning};
use super::super::gnss_track::{Fix, Placer, TrackPoint};
use super::{Dropout, LeftOut, Leg, WalkLine, WalkOptions, legs_of};

/// A sample kept for the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kept {
    /// The sensor's position (the fixes' local frame), m.
    pub x_m: f64,
    pub y_m: f64,
    /// The σ of the fix there, m.
    pub sigma_m: f64,
    /// Its line among the kept ones: 0, 1, 2, … in walking order (dense).
    pub line: u32,
}

/// The walk so far: the samples placed by the fixes and lined by the track's turns.
#[derive(Clone, Debug)]
pub struct WalkTally<'a> {
    placer: Placer<'a>,
    legs: Vec<Leg>,
    left_out: LeftOut,
    dropouts: Vec<Dropout>,
    /// Whether the last sample looked at was in a dropout (its samples run on).
    in_dropout: bool,
    /// The lines finished, in walking order.
    lines: Vec<WalkLine>,
    /// The line being walked: its splitter number and the track at each of its samples.
    current: Option<(u32, Vec<Option<TrackPoint>>)>,
    /// The time of each of the current line's samples, s (beside `current`'s track).
    current_t: Vec<f64>,
    kept: usize,
    /// The last kept sample's splitter line and its dense number.
    dense: Option<(u32, u32)>,
    /// Each dense line's first and last kept point (x0, y0, x1, y1), m.
    ends: Vec<[f64; 4]>,
    /// Most positions held at once (one line's).
    pub held_max: usize,
}

/// The walk once every sample went by.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkTotals {
    pub lines: Vec<WalkLine>,
    pub left_out: LeftOut,
    pub dropouts: Vec<Dropout>,
    /// Samples kept.
    pub kept: usize,
    pub held_max: usize,
}

impl<'a> WalkTally<'a> {
    /// The fixes' legs found (fixes alone), no sample seen yet.
    pub fn new(fixes: &'a [Fix], o: &WalkOptions) -> Self {
        let placer = Placer::new(fixes, &o.track);
        let legs = legs_of(placer.good(), placer.times(), o);
        WalkTally {
            placer,
            legs,
            left_out: LeftOut::default(),
            dropouts: Vec::new(),
            in_dropout: false,
            lines: Vec::new(),
            current: None,
            current_t: Vec::new(),
            kept: 0,
            dense: None,
            ends: Vec::new(),
            held_max: 0,
        }
    }

    /// Lines begun so far (the one being walked included).
    fn lines_begun(&self) -> usize {
        self.lines.len() + usize::from(self.current.is_some())
    }

    /// The next sample, in walking order: its time and value. `Some` when it is kept.
    pub fn push(&mut self, t: f64, value: f64) -> Option<Kept> {
        let ts = self.placer.times();
        let k = ts.partition_point(|&x| x <= t);
        // The interval the sample lies in, as the placer finds it (exactly on the last fix
        // still counts).
        let at = if k == 0 {
            None
        } else if k == ts.len() {
            self.legs
                .len()
                .checked_sub(1)
                .filter(|_| (t - ts[k - 1]).abs() < 1e-9)
        } else {
            Some(k - 1)
        };
        // A fix repeated at its time holds no time between the two: a sample at that time is
        // on the leg before them.
        let leg = at.and_then(|i| {
            self.legs[..=i.min(self.legs.len().saturating_sub(1))]
                .iter()
                .rev()
                .copied()
                .find(|l| *l != Leg::Repeat)
        });
        let line = match leg {
            Some(Leg::Line(l)) => l,
            Some(Leg::Standing) => {
                self.left_out.standing += 1;
                return None;
            }
            Some(Leg::Turn) => {
                self.left_out.off_line += 1;
                return None;
            }
            Some(Leg::Gap | Leg::Repeat) | None => {
                self.no_fix_at(t);
                return None;
            }
        };
        if self.in_dropout {
            self.in_dropout = false;
            let begun = self.lines_begun();
            let same = self.current.as_ref().is_some_and(|(l, _)| *l == line);
            if let Some(d) = self.dropouts.last_mut() {
                // The line after it: the one this sample is on (numbered as the lines will be).
                d.before_line = Some(if same { begun - 1 } else { begun });
            }
        }
        if self.current.as_ref().is_none_or(|(l, _)| *l != line) {
            self.finish_line();
            self.current = Some((line, Vec::new()));
        }
        let a = self.placer.at(t);
        if let Some((_, along)) = self.current.as_mut() {
            along.push(a);
            self.current_t.push(t);
        }
        match a {
            Some(p) if p.mappable && value.is_finite() => Some(self.keep(p, line)),
            Some(_) => {
                self.left_out.not_mappable += 1;
                None
            }
            None => {
                self.left_out.no_fix += 1;
                None
            }
        }
    }

    /// A sample without a fix about it: counted, and its dropout begun or run on.
    fn no_fix_at(&mut self, t: f64) {
        self.left_out.no_fix += 1;
        let after_line = self.lines_begun().checked_sub(1);
        match self.dropouts.last_mut() {
            Some(d) if self.in_dropout => {
                d.to_s = t;
                d.samples += 1;
            }
            _ => self.dropouts.push(Dropout {
                from_s: t,
                to_s: t,
                samples: 1,
                after_line,
                before_line: None,
            }),
        }
        self.in_dropout = true;
    }

    fn keep(&mut self, p: TrackPoint, line: u32) -> Kept {
        self.kept += 1;
        let dense = match self.dense {
            Some((l, d)) if l == line => d,
            Some((_, d)) => d + 1,
            None => 0,
        };
        if self.dense.is_none_or(|(l, _)| l != line) {
            self.ends.push([p.x_m, p.y_m, p.x_m, p.y_m]);
        }
        self.dense = Some((line, dense));
        if let Some(e) = self.ends.last_mut() {
            e[2] = p.x_m;
            e[3] = p.y_m;
        }
        Kept {
            x_m: p.x_m,
            y_m: p.y_m,
            sigma_m: p.sigma_m,
            line: dense,
        }
    }

    /// The line being walked, finished: how it was positioned, from its samples held.
    fn finish_line(&mut self) {
        let Some((_, along)) = self.current.take() else {
            return;
        };
        self.held_max = self.held_max.max(along.len());
        let ok = along
            .iter()
            .filter(|a| a.is_some_and(|p| p.mappable))
            .count();
        let positioning: StripPositioning = strip_positioning(self.lines.len(), &along);
        let times = std::mem::take(&mut self.current_t);
        self.lines.push(WalkLine {
            positioning,
            kept: ok,
            unpositioned: along.len() - ok,
            length_m: 0.0,
            gaps: super::gaps_along_line(&along, &times),
        });
    }

    /// Every sample seen: the lines, each with its length (its first kept point to its last).
    pub fn finish(mut self) -> WalkTotals {
        self.finish_line();
        let mut with_kept = self.lines.iter_mut().filter(|l| l.kept > 0);
        for e in &self.ends {
            if let Some(l) = with_kept.next() {
                l.length_m = (e[2] - e[0]).hypot(e[3] - e[1]);
            }
        }
        WalkTotals {
            lines: self.lines,
            left_out: self.left_out,
            dropouts: self.dropouts,
            kept: self.kept,
            held_max: self.held_max,
        }
    }
}
