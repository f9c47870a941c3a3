//! A session's walk read back from its files: the events of `events.csv`, and from them the
//! last walk's plan, its samples, the operator's acts and the strips it kept. A resume rebuilds
//! the live map from this; `fluxmap map SESSION_DIR` maps the kept strips.

use super::error::SessionError;
use super::meta::{EVENTS_FILE, EVENTS_HEADER, EventKind, SessionMeta};
use super::read::{RowAt, SampleRows};
use crate::sample::Sample;
use crate::survey::plan::Plan;
use crate::survey::segment::SegmentMethod;
use std::path::{Path, PathBuf};

/// One row of `events.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionEvent {
    pub t: f64,
    /// None for a kind this version does not know (kept, not refused: a newer fluxmap wrote it).
    pub kind: Option<EventKind>,
    pub detail: String,
}

/// Reads `events.csv` (a torn last line is left out; any other bad row names its line).
pub fn read_session_events(dir: &Path) -> Result<Vec<SessionEvent>, SessionError> {
    let path = dir.join(EVENTS_FILE);
    SessionError::unless_regular(&path, "a session's events must be a regular file")?;
    let text = std::fs::read_to_string(&path).map_err(|e| SessionError::io(&path, "read", &e))?;
    let whole = text.rfind('\n').map_or("", |i| &text[..=i]);
    let mut rows = split_rows(whole).into_iter();
    if !rows
        .next()
        .is_some_and(|(_, r)| super::header::is_header(r.as_bytes(), EVENTS_HEADER))
    {
        return Err(SessionError::Invalid {
            path,
            reason: format!("line 1: expected the header '{EVENTS_HEADER}'"),
        });
    }
    let mut out = Vec::new();
    for (line, row) in rows {
        let bad = |why: &str| SessionError::Invalid {
            path: path.clone(),
            reason: format!("line {line}: {why}: '{row}'"),
        };
        let mut it = row.splitn(3, ',');
        let t = it
            .next()
            .and_then(|t| t.parse::<f64>().ok())
            .ok_or_else(|| bad("no time"))?;
        let kind = it.next().ok_or_else(|| bad("no kind"))?;
        let detail = unquote(it.next().unwrap_or(""));
        out.push(SessionEvent {
            t,
            kind: EventKind::from_name(kind),
            detail,
        });
    }
    Ok(out)
}

/// Rows with their first line number (a CRLF line end taken as LF); a quoted field may hold a
/// line break.
fn split_rows(text: &str) -> Vec<(usize, String)> {
    let mut rows = Vec::new();
    let mut row = String::new();
    let (mut quoted, mut line, mut first) = (false, 1, 1);
    for c in text.chars() {
        match c {
            '"' => quoted = !quoted,
            '\n' if !quoted => {
                // A line saved on Windows ends in CRLF: the same row as its LF line.
                if row.ends_with('\r') {
                    row.pop();
                }
                rows.push((first, std::mem::take(&mut row)));
                line += 1;
                first = line;
                continue;
            }
            '\n' => line += 1,
            _ => {}
        }
        row.push(c);
    }
    rows
}

/// A CSV field as written by the session (quoted when it holds a comma or a quote).
fn unquote(field: &str) -> String {
    match field.strip_prefix('"').and_then(|f| f.strip_suffix('"')) {
        Some(inner) => inner.replace("\"\"", "\""),
        None => field.to_string(),
    }
}

/// The last walk of a session, as recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionWalk {
    /// The plan `session.toml` holds (its `rate_hz` the rate the walk was mapped with).
    pub plan: Plan,
    pub segmentation: SegmentMethod,
    /// The calibration the session used (path), if any.
    pub calibration: Option<String>,
    /// Samples from the walk's start on, where they are in `samples.csv` (read again as often
    /// as needed, never held: a day at 3 kHz is 86 M of them).
    pub samples: WalkRows,
    /// The samples over the middle half of the first kept strip (what the sensor read in the
    /// scan orientation), in order.
    pub first_strip: Vec<Sample>,
    /// Undone strips, markers and the source's losses and returns, at their times, in order.
    pub acts: Vec<(f64, EventKind)>,
    /// The kept strips (finished, not undone), in walk order: start and end, s.
    pub strips: Vec<(f64, f64)>,
    /// True when every kept strip's end named its start as mapped (the TUI's own spans, not
    /// the lagging start events): a re-map can take them as they are.
    pub strips_exact: bool,
    /// Where a strip that was begun and not finished began (walked again on resume).
    pub open_strip_t: Option<f64>,
    /// Times of every strip start and end of the walk, kept or not, in order.
    pub strip_times: Vec<f64>,
    /// Time of the newest sample, s.
    pub last_t: Option<f64>,
}

/// The walk's samples in `samples.csv`: the rows from its first sample to the end of the
/// file as it was read, those at or after the walk's start time.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkRows {
    dir: PathBuf,
    /// The first row at or after `from_t`.
    from: RowAt,
    /// Where the file ended when it was read (rows appended since are the resumed session's).
    end_offset: u64,
    /// The walk's start, s: rows before it (a clock set back) are left out.
    from_t: f64,
    /// Rows the walk holds, and the time of its first.
    pub count: u64,
    pub first_t: Option<f64>,
}

impl WalkRows {
    /// The walk's samples, read afresh from the file in order (a bad row is an error naming
    /// its line).
    pub fn read(
        &self,
    ) -> Result<impl Iterator<Item = Result<Sample, SessionError>> + Send + use<>, SessionError>
    {
        let from_t = self.from_t;
        Ok(SampleRows::at(&self.dir, self.from, self.end_offset)?
            .filter(move |r| r.as_ref().map_or(true, |s| s.t >= from_t)))
    }

    /// The walk's samples for which `keep` holds, collected.
    pub fn collect_where(
        &self,
        mut keep: impl FnMut(&Sample) -> bool,
    ) -> Result<Vec<Sample>, SessionError> {
        let mut out = Vec::new();
        for s in self.read()? {
            let s = s?;
            if keep(&s) {
                out.push(s);
            }
        }
        Ok(out)
    }
}

/// What `events.csv` and `session.toml` say of a session's last walk (no sample read).
#[derive(Clone, Debug, PartialEq)]
pub struct WalkEvents {
    pub plan: Plan,
    pub segmentation: SegmentMethod,
    pub calibration: Option<String>,
    /// Time of the walk's start event, s.
    pub start_t: f64,
    pub acts: Vec<(f64, EventKind)>,
    pub strips: Vec<(f64, f64)>,
    pub strips_exact: bool,
    pub open_strip_t: Option<f64>,
    pub strip_times: Vec<f64>,
}

/// The last walk of the session in `dir` as its events tell it: refused, naming the file, when
/// `session.toml` has no plan or `events.csv` no walk.
pub fn read_walk_events(dir: &Path) -> Result<WalkEvents, SessionError> {
    let meta = SessionMeta::read(dir)?;
    let meta_path = dir.join(super::meta::META_FILE);
    let plan: Plan = meta
        .plan
        .clone()
        .ok_or_else(|| SessionError::Invalid {
            path: meta_path.clone(),
            reason: "no [plan]: no walk was started in this session".into(),
        })?
        .try_into()
        .map_err(|e: toml::de::Error| SessionError::Invalid {
            path: meta_path.clone(),
            reason: format!("[plan]: {e}"),
        })?;
    let events = read_session_events(dir)?;
    let start = events
        .iter()
        .rposition(|e| e.kind == Some(EventKind::SurveyStart))
        .ok_or_else(|| SessionError::Invalid {
            path: dir.join(EVENTS_FILE),
            reason: "no survey-start event: no walk was started in this session".into(),
        })?;
    let walk_events = &events[start..];
    let (strips, open_strip_t, strips_exact) = kept_strips(walk_events);
    let acts = walk_events
        .iter()
        .filter_map(|e| match e.kind {
            // The source lost and back: the span between was held still (not walked).
            Some(
                k @ (EventKind::StripUndone
                | EventKind::Marker
                | EventKind::SourceLost
                | EventKind::SourceBack),
            ) => Some((e.t, k)),
            _ => None,
        })
        .collect();
    let mut strip_times: Vec<f64> = walk_events
        .iter()
        .filter(|e| matches!(e.kind, Some(EventKind::StripStart | EventKind::StripEnd)))
        .map(|e| e.t)
        .collect();
    strip_times.sort_by(f64::total_cmp);
    Ok(WalkEvents {
        plan,
        segmentation: meta.stage.and_then(|s| s.segmentation).unwrap_or_default(),
        calibration: meta.calibration,
        start_t: walk_events[0].t,
        acts,
        strips,
        strips_exact,
        open_strip_t,
        strip_times,
    })
}

/// The last walk of the session in `dir`: its events, and one pass over `samples.csv` (memory
/// independent of its length) that finds where the walk's samples are, the newest sample's
/// time and the first kept strip's samples.
pub fn read_session_walk(dir: &Path) -> Result<SessionWalk, SessionError> {
    let w = read_walk_events(dir)?;
    let t0 = w.start_t;
    let first_strip_span = w.strips.first().map(|&(a, b)| {
        let quarter = 0.25 * (b - a);
        (a + quarter, b - quarter)
    });
    let mut rows = SampleRows::open(dir)?;
    let (mut from, mut count, mut first_t, mut last_t) = (None, 0u64, None, None);
    let mut first_strip = Vec::new();
    loop {
        let at = rows.position();
        let Some(s) = rows.next() else { break };
        let s = s?;
        if s.t.is_finite() {
            last_t = Some(s.t);
        }
        if s.t >= t0 {
            from.get_or_insert(at);
            first_t.get_or_insert(s.t);
            count += 1;
            if first_strip_span.is_some_and(|(a, b)| s.t >= a && s.t <= b && s.is_finite()) {
                first_strip.push(s);
            }
        }
    }
    let end = rows.position();
    Ok(SessionWalk {
        plan: w.plan,
        segmentation: w.segmentation,
        calibration: w.calibration,
        samples: WalkRows {
            dir: dir.to_path_buf(),
            from: from.unwrap_or(end),
            end_offset: end.offset,
            from_t: t0,
            count,
            first_t,
        },
        first_strip,
        acts: w.acts,
        strips: w.strips,
        strips_exact: w.strips_exact,
        open_strip_t: w.open_strip_t,
        strip_times: w.strip_times,
        last_t,
    })
}

/// Time of the newest finite sample of the session in `dir` (one pass, nothing held).
pub fn session_last_t(dir: &Path) -> Result<Option<f64>, SessionError> {
    let mut last = None;
    for s in SampleRows::open(dir)? {
        let t = s?.t;
        if t.is_finite() {
            last = Some(t);
        }
    }
    Ok(last)
}

/// The newest time the session in `dir` holds: its last sample's (`last_sample_t`, as a read
/// or a resume found it) or its last whole fix's (`positions.csv`). A resumed clock goes on
/// after it (see [`resumed_clock_s`]): fixes are fsynced as they come, so a kill can leave
/// them later than the samples kept, and a clock that went on after the samples alone stamped
/// the resumed fixes before the crash's last one. A `positions.csv` that is there but no
/// regular file (a pipe, a device) is refused as every session reader refuses one, before it
/// is opened (it would be waited on); a missing one holds no fix.
pub fn last_recorded_t(
    dir: &Path,
    last_sample_t: Option<f64>,
) -> Result<Option<f64>, SessionError> {
    use crate::io::gnss::positions::{POSITIONS_FILE, POSITIONS_REGULAR, last_fix_t};
    SessionError::unless_regular(&dir.join(POSITIONS_FILE), POSITIONS_REGULAR)?;
    Ok([last_sample_t, last_fix_t(dir)?]
        .into_iter()
        .flatten()
        .reduce(f64::max))
}

/// Where a resumed source's clock starts: one sample's step (at `rate_hz`, else 1 ms) after
/// the newest time the session holds ([`last_recorded_t`]); 0 s for a session without one.
pub fn resumed_clock_s(last_recorded_t: Option<f64>, rate_hz: Option<f64>) -> f64 {
    let step_s = rate_hz
        .filter(|r| r.is_finite() && *r > 0.0)
        .map_or(0.001, |r| 1.0 / r);
    last_recorded_t.map_or(0.0, |t| t + step_s)
}

/// The strips a walk's events leave: a strip begun (its number says where in the walk), ended,
/// or undone (it and every later one leave); where an unfinished one began; and whether every
/// kept strip's end named its start as mapped (then that start replaces the start event's time,
/// which lags it).
pub fn kept_strips(events: &[SessionEvent]) -> (Vec<(f64, f64)>, Option<f64>, bool) {
    use crate::event_kind::StripEndDetail;
    // (start, end, start as mapped)
    let mut strips: Vec<(f64, Option<f64>, bool)> = Vec::new();
    for e in events {
        let n = e.detail.trim().parse::<usize>().ok().filter(|n| *n >= 1);
        match (e.kind, n) {
            (Some(EventKind::StripStart), Some(n)) => {
                strips.truncate(n - 1);
                strips.push((e.t, None, false));
            }
            (Some(EventKind::StripEnd), _) => {
                let Some(d) = StripEndDetail::parse(&e.detail) else {
                    continue;
                };
                if let Some(s) = strips.get_mut(d.strip - 1) {
                    s.1 = Some(e.t);
                    if let Some(t) = d.start_t_s.filter(|t| *t <= e.t) {
                        (s.0, s.2) = (t, true);
                    }
                }
            }
            (Some(EventKind::StripUndone), Some(n)) => strips.truncate(n - 1),
            _ => {}
        }
    }
    let open = strips.iter().find(|s| s.1.is_none()).map(|s| s.0);
    let kept: Vec<(f64, f64, bool)> = strips
        .iter()
        .map_while(|&(a, b, x)| b.map(|b| (a, b, x)))
        .collect();
    let exact = !kept.is_empty() && kept.iter().all(|s| s.2);
    (kept.iter().map(|&(a, b, _)| (a, b)).collect(), open, exact)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(t: f64, kind: EventKind, detail: &str) -> SessionEvent {
        SessionEvent {
            t,
            kind: Some(kind),
            detail: detail.into(),
        }
    }

    #[test]
    fn an_undone_strip_and_an_open_one_leave_the_map() {
        use EventKind::*;
        let events = [
            ev(0.0, StripStart, "1"),
            ev(10.0, StripEnd, "1"),
            ev(12.0, StripStart, "2"),
            ev(20.0, StripEnd, "2"),
            ev(21.0, StripUndone, "2"),
            ev(30.0, StripStart, "2"),
            ev(40.0, StripEnd, "2"),
            ev(42.0, StripStart, "3"),
        ];
        let (kept, open, exact) = kept_strips(&events);
        assert_eq!(kept, [(0.0, 10.0), (30.0, 40.0)]);
        assert_eq!(open, Some(42.0));
        assert!(!exact);
    }

    #[test]
    fn a_strip_end_naming_its_start_gives_the_strip_as_mapped() {
        use EventKind::*;
        // The start event lags the strip's first sample (announced once the tracker was sure).
        let events = [
            ev(4.0, StripStart, "1"),
            ev(10.0, StripEnd, "1 start_s=1.5"),
            ev(16.0, StripStart, "2"),
            ev(20.0, StripEnd, "2 start_s=12.25"),
        ];
        let (kept, open, exact) = kept_strips(&events);
        assert_eq!(kept, [(1.5, 10.0), (12.25, 20.0)]);
        assert_eq!(open, None);
        assert!(exact);
    }

    #[test]
    fn events_read_back_with_quoted_details() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join(EVENTS_FILE),
            "t,kind,detail\n0.5,marker,\"stake \"\"A\"\", north\"\n1,strip-start,1\n2,nap,x\n3,strip-e",
        )
        .unwrap();
        let e = read_session_events(dir.path()).unwrap();
        assert_eq!(e.len(), 3);
        // Saved on Windows: the same events.
        let text = std::fs::read_to_string(dir.path().join(EVENTS_FILE)).unwrap();
        std::fs::write(dir.path().join(EVENTS_FILE), text.replace('\n', "\r\n")).unwrap();
        assert_eq!(read_session_events(dir.path()).unwrap(), e);
        assert_eq!(e[0].detail, "stake \"A\", north");
        assert_eq!(e[1].kind, Some(EventKind::StripStart));
        assert_eq!(e[2].kind, None);
        std::fs::write(dir.path().join(EVENTS_FILE), "t,kind,detail\nx,marker,1\n").unwrap();
        let err = read_session_events(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("events.csv") && err.contains("line 2"),
            "{err}"
        );
    }

    #[test]
    fn the_last_recorded_time_takes_the_last_fix_and_refuses_a_positions_pipe() {
        use crate::io::gnss::positions::{HEADER, POSITIONS_FILE};
        let dir = tempfile::tempdir().unwrap();
        // No positions.csv: the samples' time alone.
        assert_eq!(last_recorded_t(dir.path(), Some(4.0)), Ok(Some(4.0)));
        let positions = dir.path().join(POSITIONS_FILE);
        std::fs::write(&positions, format!("{HEADER}\n5.5,0,0,0,0,0,32N,4,1,0.1\n")).unwrap();
        assert_eq!(last_recorded_t(dir.path(), Some(4.0)), Ok(Some(5.5)));
        std::fs::remove_file(&positions).unwrap();
        let made = std::process::Command::new("mkfifo")
            .arg(&positions)
            .status()
            .unwrap();
        assert!(made.success());
        let e = last_recorded_t(dir.path(), Some(4.0))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("positions.csv is a pipe") && e.contains("regular file"),
            "{e}"
        );
    }
}
