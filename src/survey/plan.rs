//! The survey plan: how many strips, how far apart, how long, how fast, in which pattern.
//!
//! One plan for the walk's geometry, used by the survey pipeline, the simulator (which wraps it
//! with the operator's imperfections in `sim::motion::Walker`), the TUI's setup form and the CLI.
//! Strips are numbered from 0 in walk order. A plan is checked once, at the edge
//! ([`Plan::validate`]), with an error that names the field; the rest then trusts it.

use serde::{Deserialize, Serialize};

/// Most strips a plan may have (a walk of more is a typing error, not a survey).
pub const MAX_STRIPS: usize = 10_000;

/// Fastest pace taken for a walk, m/s.
pub const MAX_WALKING_SPEED_M_S: f64 = 20.0;

/// How consecutive strips are walked. On the command line: `zigzag` (or `zig-zag`), `parallel`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// Up the first strip, down the second, up the third… (the study's procedure).
    #[default]
    #[serde(alias = "zigzag")]
    #[value(name = "zigzag", alias = "zig-zag")]
    ZigZag,
    /// Every strip walked in the same direction (walk back between strips).
    Parallel,
}

/// Which corner of the area the first strip starts from. x grows across strips and y along
/// them; the grid always has its origin at the south-west (bottom-left) corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum StartCorner {
    /// First strip at x = 0, walked towards +y.
    #[default]
    BottomLeft,
    /// First strip at x = (strips − 1)·spacing, walked towards +y.
    BottomRight,
    /// First strip at x = 0, walked towards −y.
    TopLeft,
    /// First strip at x = (strips − 1)·spacing, walked towards −y.
    TopRight,
}

/// A walked survey as planned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Number of strips.
    pub strips: usize,
    /// Distance between neighbouring strips, m.
    pub spacing_m: f64,
    /// Length of every strip, m; `None` when it was not measured (positions then come from pace).
    pub length_m: Option<f64>,
    /// Walking pace, m/s.
    #[serde(alias = "speed_mps")]
    pub speed_m_s: f64,
    /// Sample rate of the recording, Hz (the simulator keeps its sensor's own and ignores this).
    pub rate_hz: f64,
    pub pattern: Pattern,
    pub start: StartCorner,
}

impl Default for Plan {
    fn default() -> Self {
        Plan {
            strips: 10,
            spacing_m: 0.5,
            length_m: None,
            speed_m_s: 1.0,
            rate_hz: 250.0,
            pattern: Pattern::ZigZag,
            start: StartCorner::BottomLeft,
        }
    }
}

/// A plan that cannot be walked; the message names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("plan field `{field}`: {reason}")]
    Invalid { field: &'static str, reason: String },
}

fn invalid(field: &'static str, reason: impl Into<String>) -> PlanError {
    PlanError::Invalid {
        field,
        reason: reason.into(),
    }
}

fn positive_finite(field: &'static str, v: f64) -> Result<(), PlanError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a positive number, got {}", crate::echo::Num(v)),
        ))
    }
}

impl Plan {
    /// The simulator's site and the setup form's starting point: ten 20 m strips 1 m apart,
    /// walked at 1 m/s.
    pub fn example_site() -> Plan {
        Plan {
            strips: 10,
            spacing_m: 1.0,
            length_m: Some(20.0),
            speed_m_s: 1.0,
            ..Plan::default()
        }
    }

    /// Checks every field; the error names the first one that is wrong.
    pub fn validate(&self) -> Result<(), PlanError> {
        if !(1..=MAX_STRIPS).contains(&self.strips) {
            return Err(invalid(
                "strips",
                format!("must be 1 to {MAX_STRIPS}, got {}", self.strips),
            ));
        }
        positive_finite("spacing_m", self.spacing_m)?;
        if let Some(l) = self.length_m {
            positive_finite("length_m", l)?;
        }
        positive_finite("speed_m_s", self.speed_m_s)?;
        if self.speed_m_s > MAX_WALKING_SPEED_M_S {
            return Err(invalid(
                "speed_m_s",
                format!("{} m/s is not a walking pace", self.speed_m_s),
            ));
        }
        positive_finite("rate_hz", self.rate_hz)?;
        Ok(())
    }

    /// Samples per metre along a strip.
    pub fn samples_per_m(&self) -> f64 {
        self.rate_hz / self.speed_m_s
    }

    /// Along-track distance between two samples, m.
    pub fn sample_interval_m(&self) -> f64 {
        self.speed_m_s / self.rate_hz
    }

    /// Width of the surveyed area across the strips, m.
    pub fn width_m(&self) -> f64 {
        self.spacing_m * (self.strips.saturating_sub(1)) as f64
    }

    /// Time spent walking strips, s (`None` without a length).
    pub fn walking_time_s(&self) -> Option<f64> {
        self.length_m
            .map(|l| l * self.strips as f64 / self.speed_m_s)
    }

    /// Expected duration including the turns and moves between strips, s (`None` without a
    /// length). A turn-and-step is taken as `turn_s` plus the walk across the spacing, and for a
    /// parallel pattern the walk back along the strip as well.
    pub fn expected_duration_s(&self, turn_s: f64) -> Option<f64> {
        let walk = self.walking_time_s()?;
        let gaps = self.strips.saturating_sub(1) as f64;
        let back = match self.pattern {
            Pattern::ZigZag => 0.0,
            Pattern::Parallel => self.length_m.unwrap_or(0.0) / self.speed_m_s,
        };
        Some(walk + gaps * (2.0 * turn_s + self.spacing_m / self.speed_m_s + back))
    }

    /// Expected number of samples over the whole walk (`None` without a length).
    pub fn expected_samples(&self, turn_s: f64) -> Option<f64> {
        self.expected_duration_s(turn_s).map(|d| d * self.rate_hz)
    }

    /// x of strip `index` (0-based), m, honouring the start corner.
    pub fn strip_x_m(&self, index: usize) -> f64 {
        let x = self.spacing_m * index as f64;
        match self.start {
            StartCorner::BottomLeft | StartCorner::TopLeft => x,
            StartCorner::BottomRight | StartCorner::TopRight => self.width_m() - x,
        }
    }

    /// True when strip `index` (0-based) is walked towards +y.
    pub fn strip_goes_up(&self, index: usize) -> bool {
        let first_up = matches!(
            self.start,
            StartCorner::BottomLeft | StartCorner::BottomRight
        );
        let same_as_first = match self.pattern {
            Pattern::Parallel => true,
            Pattern::ZigZag => index.is_multiple_of(2),
        };
        first_up == same_as_first
    }

    /// Default grid cell: a quarter of the spacing or 0.25 m, whichever is smaller.
    pub fn default_cell_m(&self) -> f64 {
        cell_for_spacing_m(self.spacing_m)
    }
}

/// The grid cell for strips `spacing_m` apart: a quarter of the spacing or 0.25 m, whichever
/// is smaller (a plan's default, and a GNSS walk's from its measured spacing).
pub fn cell_for_spacing_m(spacing_m: f64) -> f64 {
    (spacing_m / 4.0).min(0.25)
}

/// Why a line found is doubted when the count is off the plan's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineDoubt {
    /// Fewer lines than planned: this one is at least [`MERGED_SHARE`] of the typical length.
    Merged,
    /// More lines than planned: this one is under [`CUT_SHARE`] of the typical length.
    Cut,
}

impl LineDoubt {
    /// The reason said after the lines' numbers, for one line or for several.
    fn reason(self, one: bool) -> &'static str {
        match (self, one) {
            (LineDoubt::Merged, true) => "may be two strips merged (a turn not found)",
            (LineDoubt::Merged, false) => "may each be two strips merged (a turn not found)",
            (LineDoubt::Cut, true) => {
                "is under half the others' length (a strip cut in two, or a stretch walked again)"
            }
            (LineDoubt::Cut, false) => {
                "are under half the others' length (a strip cut in two, or a stretch walked again)"
            }
        }
    }
}

/// A count of lines (or strips) off the plan's, and the lines likely to blame.
#[derive(Clone, Debug, PartialEq)]
pub struct LineCountOff {
    pub found: usize,
    pub planned: usize,
    /// The 1-based numbers of the lines to doubt, in walking order (empty: none stands out).
    pub doubted: Vec<usize>,
    pub why: LineDoubt,
}

/// The lines to doubt when `lengths.len()` lines were found where the plan has `planned`: with
/// fewer, those at least [`MERGED_SHARE`] of the typical (median) length — two strips taken as
/// one, a turn missed; with more, those under [`CUT_SHARE`] of it — a strip cut in two.
/// `lengths` in walking order, in any unit (metres, samples). None when the counts agree or
/// nothing is planned.
pub fn line_count_off(lengths: &[f64], planned: usize) -> Option<LineCountOff> {
    let found = lengths.len();
    if planned == 0 || found == planned {
        return None;
    }
    let mut sorted: Vec<f64> = lengths.iter().copied().filter(|l| l.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let typical = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let why = if found < planned {
        LineDoubt::Merged
    } else {
        LineDoubt::Cut
    };
    let doubted = (0..found)
        .filter(|&k| {
            let r = lengths[k] / typical;
            typical > 0.0
                && match why {
                    LineDoubt::Merged => r >= MERGED_SHARE,
                    LineDoubt::Cut => r < CUT_SHARE,
                }
        })
        .map(|k| k + 1)
        .collect();
    Some(LineCountOff {
        found,
        planned,
        doubted,
        why,
    })
}

impl LineCountOff {
    /// The lines to doubt alone ("lines 7 and 8 may each be two strips merged (…)"), for a
    /// report that already says the counts; None when no line stands out.
    pub fn doubt(&self, noun: &str) -> Option<String> {
        let named = name_list(&self.doubted);
        match self.doubted.len() {
            0 => None,
            1 => {
                let single = noun.strip_suffix('s').unwrap_or(noun);
                Some(format!("{single} {named} {}", self.why.reason(true)))
            }
            _ => Some(format!("{noun} {named} {}", self.why.reason(false))),
        }
    }

    /// The whole warning: the counts, then the lines to doubt or, when none stands out, that
    /// the lines are not the plan's strips.
    pub fn warning(&self, noun: &str) -> String {
        let head = format!("{} {noun} found, the plan has {}", self.found, self.planned);
        match self.doubt(noun) {
            Some(tail) => format!("{head}: {tail}"),
            None => format!(
                "{head}: the map's {noun} are not the plan's strips (check the turns and the plan)"
            ),
        }
    }
}

/// What a map says when it found `lengths.len()` lines (or strips: `noun`) where the plan has
/// `planned` ([`line_count_off`]'s warning). None when the counts agree or nothing is planned.
pub fn line_count_warning(noun: &str, lengths: &[f64], planned: usize) -> Option<String> {
    line_count_off(lengths, planned).map(|off| off.warning(noun))
}

/// [`line_count_off`]'s lines to doubt alone, for a report that already says the counts; None
/// when the counts agree or no line stands out.
pub fn line_count_doubt(noun: &str, lengths: &[f64], planned: usize) -> Option<String> {
    line_count_off(lengths, planned)?.doubt(noun)
}

/// A line at least this share of the typical length is likely two strips in one.
pub const MERGED_SHARE: f64 = 1.6;
/// A line under this share of the typical length is likely part of a strip.
pub const CUT_SHARE: f64 = 0.5;

/// "3", "3 and 7", "3, 7 and 9"; past eight, the first eight and how many in all.
fn name_list(n: &[usize]) -> String {
    const LISTED: usize = 8;
    let words: Vec<String> = n.iter().take(LISTED).map(|k| k.to_string()).collect();
    if n.len() > LISTED {
        return format!("{} … ({} in all)", words.join(", "), n.len());
    }
    match words.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => words.join(""),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_count_off_the_plan_names_the_lines_to_doubt() {
        let mut l = vec![20.0; 19];
        l[6] = 41.0;
        l[7] = 40.0;
        assert_eq!(
            line_count_warning("lines", &l, 21).as_deref(),
            Some(
                "19 lines found, the plan has 21: lines 7 and 8 may each be two strips merged (a turn not found)"
            )
        );
        l[7] = 20.0;
        assert_eq!(
            line_count_warning("strips", &l, 20).as_deref(),
            Some(
                "19 strips found, the plan has 20: strip 7 may be two strips merged (a turn not found)"
            )
        );
        let mut more = vec![20.0; 22];
        more[3] = 4.0;
        assert!(
            line_count_warning("lines", &more, 21)
                .unwrap()
                .contains("line 4 is under half")
        );
        assert_eq!(line_count_warning("lines", &more, 22), None);
        assert_eq!(line_count_warning("lines", &more, 0), None);
        assert!(
            line_count_warning("lines", &[20.0; 19], 21)
                .unwrap()
                .contains("not the plan's strips")
        );
    }

    #[test]
    fn the_doubt_is_the_warnings_naming_of_the_lines() {
        let mut l = vec![20.0; 19];
        l[6] = 41.0;
        let off = line_count_off(&l, 21).unwrap();
        assert_eq!((off.found, off.planned), (19, 21));
        assert_eq!(
            (off.doubted.as_slice(), off.why),
            (&[7][..], LineDoubt::Merged)
        );
        assert_eq!(
            line_count_doubt("strips", &l, 21).as_deref(),
            Some("strip 7 may be two strips merged (a turn not found)")
        );
        assert_eq!(
            off.warning("strips"),
            format!(
                "19 strips found, the plan has 21: {}",
                off.doubt("strips").unwrap()
            )
        );
        let mut more = vec![20.0; 23];
        more[3] = 4.0;
        more[9] = 3.0;
        assert_eq!(
            line_count_doubt("lines", &more, 21).as_deref(),
            Some(
                "lines 4 and 10 are under half the others' length (a strip cut in two, or a stretch walked again)"
            )
        );
        // No line stands out, or the counts agree: nothing to doubt.
        assert_eq!(line_count_doubt("strips", &[20.0; 19], 21), None);
        assert_eq!(line_count_doubt("strips", &[20.0; 21], 21), None);
    }

    #[test]
    fn default_plan_is_valid() {
        Plan::default().validate().unwrap();
    }

    #[test]
    fn errors_name_the_field() {
        let p = Plan {
            spacing_m: -1.0,
            ..Plan::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("spacing_m"), "{e}");
        let p = Plan {
            length_m: Some(f64::NAN),
            ..Plan::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("length_m"));
        let p = Plan {
            strips: 0,
            ..Plan::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("strips"));
        let p = Plan {
            rate_hz: 0.0,
            ..Plan::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("rate_hz"));
    }

    #[test]
    fn the_strip_limit_is_the_one_constant() {
        let at = |strips| Plan {
            strips,
            ..Plan::default()
        };
        assert!(at(MAX_STRIPS).validate().is_ok());
        let e = at(MAX_STRIPS + 1).validate().unwrap_err().to_string();
        assert!(e.contains("strips") && e.contains("10000"), "{e}");
        let e = Plan {
            speed_m_s: 25.0,
            ..Plan::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("speed_m_s"), "{e}");
    }

    #[test]
    fn example_site_is_valid_and_ten_by_twenty() {
        let p = Plan::example_site();
        p.validate().unwrap();
        assert_eq!((p.strips, p.length_m, p.spacing_m), (10, Some(20.0), 1.0));
        assert_eq!(p.width_m(), 9.0);
    }

    #[test]
    fn pattern_spellings_on_the_command_line() {
        use clap::ValueEnum;
        for (s, p) in [
            ("zigzag", Pattern::ZigZag),
            ("zig-zag", Pattern::ZigZag),
            ("parallel", Pattern::Parallel),
        ] {
            assert_eq!(Pattern::from_str(s, false), Ok(p), "{s}");
        }
        let name = Pattern::ZigZag.to_possible_value().unwrap();
        assert_eq!(name.get_name(), "zigzag");
        assert_eq!(
            StartCorner::from_str("top-right", false),
            Ok(StartCorner::TopRight)
        );
    }

    #[test]
    fn an_old_plan_table_with_speed_mps_still_reads() {
        let text = "strips = 4\nspacing_m = 0.5\nspeed_mps = 0.8\nrate_hz = 100.0\n\
                    pattern = \"zig-zag\"\nstart = \"bottom-left\"\n";
        let p: Plan = toml::from_str(text).unwrap();
        assert_eq!((p.strips, p.speed_m_s, p.length_m), (4, 0.8, None));
        let back: Plan = toml::from_str(&toml::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn derived_figures() {
        let p = Plan {
            strips: 4,
            spacing_m: 0.5,
            length_m: Some(20.0),
            speed_m_s: 1.0,
            rate_hz: 100.0,
            ..Plan::default()
        };
        assert_eq!(p.samples_per_m(), 100.0);
        assert_eq!(p.walking_time_s(), Some(80.0));
        // 3 gaps × (2 × 1 s turn + 0.5 s step)
        assert_eq!(p.expected_duration_s(1.0), Some(87.5));
        assert_eq!(p.width_m(), 1.5);
        assert_eq!(p.default_cell_m(), 0.125);
    }

    #[test]
    fn zigzag_and_corners() {
        let p = Plan {
            strips: 3,
            spacing_m: 1.0,
            ..Plan::default()
        };
        assert!(p.strip_goes_up(0) && !p.strip_goes_up(1) && p.strip_goes_up(2));
        assert_eq!(p.strip_x_m(2), 2.0);
        let p = Plan {
            start: StartCorner::TopRight,
            pattern: Pattern::Parallel,
            ..p
        };
        assert!(!p.strip_goes_up(0) && !p.strip_goes_up(1));
        assert_eq!(p.strip_x_m(0), 2.0);
        assert_eq!(p.strip_x_m(2), 0.0);
    }
}
