//! Sessions with a receiver, written with the library's session and positions writers as
//! `record --gnss` and the TUI write them: a headless one (samples, fixes, `[gnss]`, no plan)
//! or a planned one (a `[plan]`, a walk's start and its strips' events beside them), from a
//! simulated survey CSV (`simulate survey --markers --gnss-out`).
#![allow(dead_code)]

use fluxmap::event_kind::{EventKind, StripEndDetail};
use fluxmap::io::gnss::positions::PositionsWriter;
use fluxmap::io::session::{GnssMeta, Session, SessionMeta, SessionStage};
use fluxmap::sample::Sample;
use fluxmap::survey::gnss_track::Fix;
use fluxmap::survey::plan::Plan;
use std::path::Path;

/// A simulated survey CSV (`t,x,y,z[,marker]`) read back: its samples (raw nT) and, from its
/// `strip_start` / `strip_end` markers, each strip's first and last sample time, s.
pub struct SurveyRows {
    pub samples: Vec<Sample>,
    pub strips: Vec<(f64, f64)>,
}

pub fn survey_rows(csv: &Path) -> SurveyRows {
    let text = std::fs::read_to_string(csv).expect("the survey CSV");
    let mut samples = Vec::new();
    let mut strips = Vec::new();
    let mut open = None;
    for l in text.lines().skip(1) {
        let mut cols = l.split(',');
        let v: Vec<f64> = cols
            .by_ref()
            .take(4)
            .map(|x| x.parse().expect("a number"))
            .collect();
        let t = v[0];
        samples.push(Sample {
            t,
            raw: [v[1], v[2], v[3]],
        });
        let marker = cols.next().unwrap_or("");
        if marker.contains("strip_start") {
            open = Some(t);
        }
        if marker.contains("strip_end")
            && let Some(a) = open.take()
        {
            strips.push((a, t));
        }
    }
    SurveyRows { samples, strips }
}

/// The samples of a survey CSV, raw nT.
pub fn survey_samples(csv: &Path) -> Vec<Sample> {
    survey_rows(csv).samples
}

/// A walk the session recorded: its plan, and each kept strip's start and end as the TUI logs
/// them (the end naming its start as mapped, unless `ends_name_starts` is false: a session
/// written before the TUI recorded it, whose strips a re-map finds again by the heading).
pub struct PlannedWalk<'a> {
    pub plan: &'a Plan,
    pub strips: &'a [(f64, f64)],
    pub ends_name_starts: bool,
}

/// A session in `dir` at `rate_hz`: `samples`, and `fixes` (their `t` on the samples' clock)
/// in `positions.csv` unless None, the receiver's `[gnss]` (with its frame) from `receiver`;
/// with `walk`, its `[plan]`, a walk's start at the first sample and its strips' events.
pub fn write_gnss_session(
    dir: &Path,
    rate_hz: f64,
    samples: &[Sample],
    fixes: Option<&[Fix]>,
    receiver: GnssMeta,
    walk: Option<PlannedWalk<'_>>,
) {
    write_session(dir, rate_hz, samples, fixes, Some(receiver), walk);
}

/// A planned session without a receiver (no `[gnss]`, no `positions.csv`), as the TUI
/// writes a day walked by pace.
pub fn write_planned_session(dir: &Path, rate_hz: f64, samples: &[Sample], walk: PlannedWalk<'_>) {
    write_session(dir, rate_hz, samples, None, None, Some(walk));
}

/// A small planned session in `dir`: four 5 m strips of a still sensor at 100 Hz, no
/// `positions.csv`; with `receiver`, its `[gnss]` named (a receiver that wrote no fix).
pub fn write_small_still_session(dir: &Path, receiver: Option<GnssMeta>) {
    let plan = Plan {
        strips: 4,
        spacing_m: 1.0,
        length_m: Some(5.0),
        speed_m_s: 1.0,
        rate_hz: 100.0,
        ..Plan::default()
    };
    let samples: Vec<Sample> = (0..4000)
        .map(|k| Sample::new(k as f64 * 0.01, [20000.0, 1000.0, 43000.0]))
        .collect();
    let strips: Vec<(f64, f64)> = (0..4)
        .map(|s| (s as f64 * 10.0 + 1.0, s as f64 * 10.0 + 6.0))
        .collect();
    let walk = PlannedWalk {
        plan: &plan,
        strips: &strips,
        ends_name_starts: true,
    };
    write_session(dir, 100.0, &samples, None, receiver, Some(walk));
}

/// [`write_gnss_session`], the receiver's `[gnss]` left out when `receiver` is None.
pub fn write_session(
    dir: &Path,
    rate_hz: f64,
    samples: &[Sample],
    fixes: Option<&[Fix]>,
    receiver: Option<GnssMeta>,
    walk: Option<PlannedWalk<'_>>,
) {
    let meta = SessionMeta {
        created_utc: "2026-12-24T10:00:00Z".into(),
        sensor: "generic".into(),
        source: "sim".into(),
        rate_hz: Some(rate_hz),
        gnss: receiver.map(|r| GnssMeta {
            source: "sim".into(),
            ..r
        }),
        ..SessionMeta::default()
    };
    let mut s = Session::create(dir, meta).expect("a session");
    // Event times as the session writes its samples' (the simulator's: fixed places), so a
    // strip's recorded start reads back equal to its first sample's time.
    let places = fluxmap::io::session::time_decimals(Some(rate_hz)) as i32;
    let held = |t: f64| {
        let f = 10f64.powi(places);
        (t * f).round() / f
    };
    if let Some(w) = &walk {
        let t0 = samples.first().map_or(0.0, |x| x.t);
        s.event(held(t0), EventKind::SurveyStart, "plan").unwrap();
        for (k, &(a, b)) in w.strips.iter().enumerate() {
            s.event(held(a), EventKind::StripStart, &(k + 1).to_string())
                .unwrap();
            let end = StripEndDetail {
                strip: k + 1,
                start_t_s: w.ends_name_starts.then(|| held(a)),
            };
            s.event(held(b), EventKind::StripEnd, &end.to_detail())
                .unwrap();
        }
        let m = s.meta_mut();
        m.plan = Some(toml::Table::try_from(w.plan).expect("a plan as TOML"));
        m.stage = Some(SessionStage {
            screen: "map".into(),
            segmentation: None,
            finished: true,
        });
    }
    for chunk in samples.chunks(4096) {
        s.append(chunk).unwrap();
    }
    let frame = super::gnss::sim_frame();
    if let Some(fixes) = fixes {
        let mut w = PositionsWriter::open(dir).unwrap();
        for f in fixes {
            w.write(f, frame.zone, None).unwrap();
        }
        w.sync().unwrap();
        if let Some(g) = s.meta_mut().gnss.as_mut() {
            g.fixes = fixes.len() as u64;
            g.note_frame(
                fixes
                    .iter()
                    .any(|f| f.quality.has_position())
                    .then_some(frame),
            );
        }
    }
    s.close().unwrap();
}
