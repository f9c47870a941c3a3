//! Segmentation: which samples were taken while walking a strip.
//!
//! (a) The study's strongest-axis rule: the sensor is held in a "scan" orientation along a strip
//! and turned to the opposite "idle" orientation between strips, so the axis with the largest
//! range tells the two apart (scan when it reads ≥ 0.6·|max|; a strip is a run of scan samples
//! bounded by ≥ 10 idle ones). Here it is made robust: percentile levels instead of min/max (one
//! glitch cannot move them), hysteresis around the midpoint (noise and wobble cannot chatter),
//! either sign of the scan orientation, short glitches bridged or dropped, and each strip's ends
//! trimmed to where the sensor stopped turning.
//! (b) Operator markers (`strip_start` / `strip_end`).
//! (c) Both, matched strip by strip, with every disagreement reported.
//!
//! The files, each on one seam: `types` (spans, methods, the rule's parameters, the report),
//! `heading` (the rule), `turns` (trimming a strip's ends to its turns) and `turn_fit`
//! (the shape of one turn), `markers` (the marker vocabulary and reconciling), `strided`
//! (levels of long recordings). This file chooses between them.

mod heading;
mod markers;
mod strided;
mod turn_fit;
mod turns;
mod types;

pub(crate) use heading::{HighRule, high_runs_are_longer_in, strips_from_runs};
#[cfg(test)]
pub(crate) use heading::{classify_high, runs};
pub use heading::{segment_by_heading, strips_from_flags, strongest_axis};
pub use markers::{MarkerKind, marker_kind, reconcile, segment_by_markers};
pub use turns::TURN_MIDDLE_SHARE;
pub(crate) use turns::trim_turns;
pub use types::{
    Disagreement, HeadingAxis, HeadingRule, ScanSign, SegmentMethod, Segmentation, StripSpan,
};

use crate::sample::Marker;

/// Segments a recording by the chosen method and compares the count with the plan.
pub fn segment(
    vectors: &[[f64; 3]],
    times: &[f64],
    markers: &[Marker],
    method: SegmentMethod,
    rule: &HeadingRule,
    planned: usize,
) -> Segmentation {
    let n = vectors.len().min(times.len());
    let mut seg = Segmentation {
        planned,
        method,
        ..Segmentation::default()
    };
    if method != SegmentMethod::Markers {
        (seg.strips, seg.axis) = segment_by_heading(vectors, times, rule, planned);
    }
    if method != SegmentMethod::Heading {
        let (marked, notes) = segment_by_markers(markers, n);
        seg.notes = notes;
        if method == SegmentMethod::Markers {
            seg.strips = marked;
            if markers.is_empty() {
                seg.notes
                    .push("no markers in the recording: no strips by markers".into());
            }
        } else if marked.is_empty() {
            seg.notes
                .push("no strip markers: strips from the heading alone".into());
        } else {
            (seg.strips, seg.disagreements) = reconcile(&seg.strips, &marked, &times[..n], 0.5);
        }
    }
    if seg.found() != planned {
        // Each strip's duration: one twice the others' is likely two strips and a missed turn.
        let t = |i: usize| {
            times
                .get(i.min(n.saturating_sub(1)))
                .copied()
                .unwrap_or(0.0)
        };
        let lengths: Vec<f64> = seg
            .strips
            .iter()
            .map(|s| t(s.end.saturating_sub(1)) - t(s.start))
            .collect();
        let doubt = super::plan::line_count_doubt("strips", &lengths, planned)
            .map_or(String::new(), |d| format!(": {d}"));
        seg.notes.push(format!(
            "{} strips found but {} planned{doubt}",
            seg.found(),
            planned
        ));
    }
    seg
}

#[cfg(test)]
mod tests {
    use super::heading::tests::square;
    use super::*;

    #[test]
    fn both_reports_disagreements() {
        let (v, t) = square(3, 500, 50);
        let mk = |i: usize, label: &str| Marker {
            t: t[i],
            index: i,
            label: label.into(),
        };
        // markers agree on strip 1, lag by 1 s on strip 2, miss strip 3
        let m = vec![
            mk(50, "strip_start"),
            mk(550, "strip_end"),
            mk(700, "strip_start"),
            mk(1100, "strip_end"),
        ];
        let seg = segment(&v, &t, &m, SegmentMethod::Both, &HeadingRule::default(), 3);
        assert_eq!(seg.found(), 3);
        assert_eq!(seg.disagreements.len(), 2, "{:?}", seg.disagreements);
        assert!(matches!(
            seg.disagreements[0],
            Disagreement::Boundaries { .. }
        ));
        assert!(matches!(
            seg.disagreements[1],
            Disagreement::HeadingOnly { .. }
        ));
    }
}
