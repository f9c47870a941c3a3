//! Operator markers: strips from the `strip_start` / `strip_end` keypresses, and the heading's
//! strips reconciled with them.

use super::types::{Disagreement, StripSpan};
use crate::sample::Marker;

/// Whether a marker label opens or closes a strip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerKind {
    Start,
    End,
}

impl MarkerKind {
    pub const ALL: [MarkerKind; 2] = [MarkerKind::Start, MarkerKind::End];

    /// The words that name this kind in a label, lower case.
    pub fn words(self) -> &'static [&'static str] {
        match self {
            MarkerKind::Start => &["start", "begin", "s"],
            MarkerKind::End => &["end", "stop", "e"],
        }
    }

    /// The kind one word names (any case).
    fn of_word(word: &str) -> Option<MarkerKind> {
        MarkerKind::ALL
            .into_iter()
            .find(|k| k.words().iter().any(|w| w.eq_ignore_ascii_case(word)))
    }
}

/// Words a strip marker may carry besides its kind: `strip` and a strip number.
fn is_neutral_word(word: &str) -> bool {
    word.eq_ignore_ascii_case("strip") || word.bytes().all(|b| b.is_ascii_digit())
}

/// Reads a marker label as words (split at anything but letters and digits, any case): one
/// word naming a kind ([`MarkerKind::words`]: `start`, `begin`, `s` open; `end`, `stop`, `e`
/// close), with at most `strip` and a number beside it: `strip_start`, `Strip End 3`, `stop`.
/// Anything else is not a strip marker: a word that only contains a kind's word (`legend`,
/// `restart`), a word outside the vocabulary (`end of fence`) or both kinds at once.
pub fn marker_kind(label: &str) -> Option<MarkerKind> {
    let mut kind = None;
    let words = label
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty() && !is_neutral_word(w));
    for word in words {
        let named = MarkerKind::of_word(word)?;
        if kind.replace(named).is_some() {
            return None;
        }
    }
    kind
}

/// Strips from operator markers over `n` samples, with notes on anything odd.
pub fn segment_by_markers(markers: &[Marker], n: usize) -> (Vec<StripSpan>, Vec<String>) {
    let mut strips = Vec::new();
    let mut notes = Vec::new();
    let mut open: Option<&Marker> = None;
    let mut sorted: Vec<&Marker> = markers.iter().collect();
    sorted.sort_by_key(|m| m.index);
    for m in sorted {
        match marker_kind(&m.label) {
            Some(MarkerKind::Start) => {
                if let Some(o) = open {
                    notes.push(format!(
                        "marker '{}' at t = {:.2} s opens a strip while the one from t = {:.2} s is open; closed it there",
                        m.label, m.t, o.t
                    ));
                    push_span(&mut strips, o.index, m.index, n);
                }
                open = Some(m);
            }
            Some(MarkerKind::End) => match open.take() {
                Some(o) => push_span(&mut strips, o.index, m.index, n),
                None => notes.push(format!(
                    "marker '{}' at t = {:.2} s closes a strip that was never opened; ignored",
                    m.label, m.t
                )),
            },
            None => notes.push(format!(
                "marker '{}' at t = {:.2} s is not a strip marker; ignored",
                m.label, m.t
            )),
        }
    }
    if let Some(o) = open {
        notes.push(format!(
            "strip opened at t = {:.2} s was never closed; it runs to the end of the recording",
            o.t
        ));
        push_span(&mut strips, o.index, n, n);
    }
    (strips, notes)
}

fn push_span(strips: &mut Vec<StripSpan>, a: usize, b: usize, n: usize) {
    let s = StripSpan {
        start: a.min(n),
        end: b.min(n),
    };
    if !s.is_empty() {
        strips.push(s);
    }
}

/// Matches heading strips with marker strips by overlap. Matched strips take the heading's
/// boundaries (the keypress lags the turn); unmatched ones are kept and reported.
pub fn reconcile(
    heading: &[StripSpan],
    markers: &[StripSpan],
    times: &[f64],
    tolerance_s: f64,
) -> (Vec<StripSpan>, Vec<Disagreement>) {
    let t = |i: usize| {
        times
            .get(i.min(times.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
    };
    let mut used = vec![false; markers.len()];
    let mut out = Vec::new();
    let mut dis = Vec::new();
    for h in heading {
        let best = markers
            .iter()
            .enumerate()
            .filter(|(k, m)| !used[*k] && m.overlap(h) > 0)
            .max_by_key(|(_, m)| m.overlap(h));
        match best {
            Some((k, m)) => {
                used[k] = true;
                let ds = t(m.start) - t(h.start);
                let de = t(m.end.saturating_sub(1)) - t(h.end.saturating_sub(1));
                if ds.abs() > tolerance_s || de.abs() > tolerance_s {
                    dis.push(Disagreement::Boundaries {
                        heading: *h,
                        markers: *m,
                        start_diff_s: ds,
                        end_diff_s: de,
                    });
                }
                out.push(*h);
            }
            None => {
                dis.push(Disagreement::HeadingOnly { strip: *h });
                out.push(*h);
            }
        }
    }
    for (k, m) in markers.iter().enumerate() {
        if !used[k] {
            dis.push(Disagreement::MarkerOnly { strip: *m });
            out.push(*m);
        }
    }
    out.sort_by_key(|s| s.start);
    (out, dis)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A marker at `t` s, at 100 samples per second.
    fn mark(t: f64, label: &str) -> Marker {
        Marker {
            t,
            index: (t * 100.0) as usize,
            label: label.into(),
        }
    }

    #[test]
    fn markers_make_strips_and_notes() {
        let m = vec![
            mark(1.0, "strip_start"),
            mark(5.0, "strip_end"),
            mark(6.0, "end"),
            mark(7.0, "START"),
        ];
        let (s, notes) = segment_by_markers(&m, 1000);
        assert_eq!(
            s,
            vec![
                StripSpan {
                    start: 100,
                    end: 500
                },
                StripSpan {
                    start: 700,
                    end: 1000
                }
            ]
        );
        assert_eq!(notes.len(), 2, "{notes:?}");
    }

    #[test]
    fn a_word_that_contains_end_does_not_close_a_strip() {
        let m = vec![
            mark(1.0, "strip_start"),
            mark(3.0, "legend"),
            mark(5.0, "strip_end"),
        ];
        let (s, notes) = segment_by_markers(&m, 1000);
        assert_eq!(
            s,
            vec![StripSpan {
                start: 100,
                end: 500
            }]
        );
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(notes[0].contains("'legend'") && notes[0].contains("not a strip marker"));
    }

    #[test]
    fn labels_are_whole_words_from_the_vocabulary() {
        for label in [
            "strip_start",
            "START",
            "Strip Start 3",
            "begin",
            "s",
            " strip-start ",
        ] {
            assert_eq!(marker_kind(label), Some(MarkerKind::Start), "{label}");
        }
        for label in ["strip_end", "end", "STOP", "e", "strip 12 end", "strip.end"] {
            assert_eq!(marker_kind(label), Some(MarkerKind::End), "{label}");
        }
        for label in [
            "legend",
            "bend",
            "friend",
            "restart",
            "ends",
            "end of fence",
            "strip",
            "3",
            "",
            "start_end",
            "note",
        ] {
            assert_eq!(marker_kind(label), None, "{label}");
        }
    }
}
