//! The vocabulary of segmentation: strips as sample spans, the methods and the heading rule's
//! parameters, and what a segmentation reports.

use serde::{Deserialize, Serialize};

/// A strip: samples `start..end` (end exclusive) of the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StripSpan {
    pub start: usize,
    pub end: usize,
}

impl StripSpan {
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub(super) fn overlap(&self, other: &StripSpan) -> usize {
        self.end
            .min(other.end)
            .saturating_sub(self.start.max(other.start))
    }
}

/// Which evidence decides where the strips are (`map --segment`, the setup screen's field).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentMethod {
    /// The strongest-axis (scan/idle heading) rule.
    #[default]
    Heading,
    /// Operator markers (`strip_start` / `strip_end` in a `marker` column, or the walk
    /// screen's marks).
    Markers,
    /// Both; heading boundaries where they agree, disagreements reported.
    Both,
}

/// Which sign of the strongest axis is the scan orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ScanSign {
    /// The state whose runs are longer (strips are longer than turns).
    #[default]
    Auto,
    Positive,
    Negative,
}

/// Parameters of the heading rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadingRule {
    /// `Some(f)`: the study's literal rule, scan when the axis reads ≥ f·|max| (no hysteresis,
    /// min/max levels, positive sign). `None`: the robust rule.
    pub study_threshold_frac: Option<f64>,
    /// Hysteresis half-width as a fraction of the half-range between the two levels.
    pub hysteresis_frac: f64,
    /// Percentile (0–50) used for the two levels instead of min and max.
    pub level_percentile: f64,
    /// A strip must be bounded by at least this many idle samples…
    pub min_idle_samples: usize,
    /// …and at least this long an idle spell, s (shorter idle glitches are bridged).
    pub min_idle_s: f64,
    /// Scan runs shorter than this are glitches, not strips, s.
    pub min_strip_s: f64,
    pub scan_sign: ScanSign,
    /// Trim each strip's ends to where the sensor's turn rate falls to the strip's own level.
    pub trim_turns: bool,
    /// Floor of the turn-rate threshold, °/s.
    pub min_turn_rate_deg_s: f64,
}

impl Default for HeadingRule {
    fn default() -> Self {
        HeadingRule {
            study_threshold_frac: None,
            hysteresis_frac: 0.2,
            level_percentile: 0.5,
            min_idle_samples: 10,
            min_idle_s: 0.15,
            min_strip_s: 1.0,
            scan_sign: ScanSign::Auto,
            trim_turns: true,
            min_turn_rate_deg_s: 10.0,
        }
    }
}

impl HeadingRule {
    /// The study's rule exactly as published (for comparison).
    pub fn study() -> Self {
        HeadingRule {
            study_threshold_frac: Some(0.6),
            hysteresis_frac: 0.0,
            level_percentile: 0.0,
            min_idle_samples: 10,
            min_idle_s: 0.0,
            min_strip_s: 0.0,
            scan_sign: ScanSign::Positive,
            trim_turns: false,
            min_turn_rate_deg_s: 0.0,
        }
    }
}

/// What the heading rule saw.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadingAxis {
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
    /// Level of the axis in the scan orientation, nT.
    pub scan_level_nt: f64,
    /// Level of the axis in the idle orientation, nT.
    pub idle_level_nt: f64,
}

/// One way the heading rule and the markers disagree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Disagreement {
    /// The markers mark a strip where the heading shows none.
    MarkerOnly { strip: StripSpan },
    /// The heading shows a strip that no markers bracket.
    HeadingOnly { strip: StripSpan },
    /// Both see the strip but its ends differ by more than the tolerance, s.
    Boundaries {
        heading: StripSpan,
        markers: StripSpan,
        start_diff_s: f64,
        end_diff_s: f64,
    },
}

impl std::fmt::Display for Disagreement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Disagreement::MarkerOnly { strip } => write!(
                f,
                "markers show a strip at samples {}..{} that the heading does not",
                strip.start, strip.end
            ),
            Disagreement::HeadingOnly { strip } => write!(
                f,
                "heading shows a strip at samples {}..{} without markers",
                strip.start, strip.end
            ),
            Disagreement::Boundaries {
                heading,
                start_diff_s,
                end_diff_s,
                ..
            } => write!(
                f,
                "strip at samples {}..{}: markers differ by {:+.2} s at the start, {:+.2} s at the end",
                heading.start, heading.end, start_diff_s, end_diff_s
            ),
        }
    }
}

/// The strips found, and how they compare with the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Segmentation {
    pub strips: Vec<StripSpan>,
    pub planned: usize,
    pub method: SegmentMethod,
    pub axis: Option<HeadingAxis>,
    pub disagreements: Vec<Disagreement>,
    /// Plain-language remarks (odd markers, missing strips…).
    pub notes: Vec<String>,
}

impl Segmentation {
    pub fn found(&self) -> usize {
        self.strips.len()
    }
    /// One line for a report: "12 strips found, 12 planned".
    pub fn summary(&self) -> String {
        format!("{} strips found, {} planned", self.found(), self.planned)
    }
    /// Per-sample scan flags over `n` samples.
    pub fn scan_mask(&self, n: usize) -> Vec<bool> {
        let mut m = vec![false; n];
        for s in &self.strips {
            for v in m.iter_mut().take(s.end.min(n)).skip(s.start) {
                *v = true;
            }
        }
        m
    }
}
