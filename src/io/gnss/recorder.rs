//! A GNSS receiver recorded into a session, for `record --gnss` and the TUI alike: every fix
//! to `positions.csv` as it comes (handed to the OS at once, fsynced every second, as
//! `samples.csv`), every line that is no sentence to the session's `rejects.csv` with its
//! reason, everything it sent as it came to `gnss.nmea` (`raw`), and the receiver's spec,
//! counts and frame kept for `[gnss]` of `session.toml`.

use super::FixClock;
use super::positions::{PositionsError, PositionsWriter};
use super::raw::{RAW_NMEA_FILE, RawLog};
use super::source::{GnssItem, GnssSource, GnssSourceError, TruthFeed, sim_grade};
use crate::io::session::{GnssMeta, RejectLog};
use crate::io::source::{RejectSink, RejectedLine, SourceClock};
use crate::sim::gnss::GnssSimOptions;
use crate::survey::geo::{LocalFrame, UtmZone};
use std::path::Path;

/// Where the simulated receiver lays the simulator's plan on the globe (the plan's (0, 0)).
pub const SIM_ORIGIN_LAT_LON: (f64, f64) = (59.8586, 17.6389);

/// What `[gnss]` says its frame was laid on (`frame_laid_on`): a receiver's first fix once
/// the fix after it confirmed it (a first fix that jumps is refused, not framed on)...
pub const FRAME_CONFIRMED: &str =
    "the receiver's first fix confirmed by the fix after it (within 100 m/s)";
/// ... the simulator's plan origin ...
pub const FRAME_OF_SIM: &str = "the simulator's plan origin (59.8586, 17.6389)";
/// ... or, resumed, the session's frame (its positions stay in one frame).
pub const FRAME_KEPT: &str = "the session's frame, kept on resume";

#[derive(Debug, thiserror::Error)]
pub enum GnssRecordError {
    #[error(transparent)]
    Source(#[from] GnssSourceError),
    #[error(transparent)]
    Positions(#[from] PositionsError),
    #[error(
        "GNSS source '{0}': the simulated receiver walks with the simulated sensor (source sim)"
    )]
    NotSim(String),
}

/// The receiver being recorded.
pub struct GnssRecorder {
    source: GnssSource,
    /// The simulated receiver's truth (None for a real receiver).
    feed: Option<TruthFeed>,
    writer: PositionsWriter,
    rejects: RejectLog,
    meta: GnssMeta,
    /// The receiver is a log replayed from a file: its fixes were taken some other day, so a
    /// fix without a date of its own (a log of GGA alone) is written undated, never given
    /// this computer's date.
    replayed_log: bool,
}

impl GnssRecorder {
    /// Opens the receiver `meta.source` names for the session in `dir`: `sim` (or
    /// `sim?grade=…`) when the sensor is the simulator (`with_sim`), else the spec's receiver,
    /// stamped on the sensor source's `clock`. A session that had a frame keeps it.
    pub fn open(
        mut meta: GnssMeta,
        dir: &Path,
        rejects: RejectLog,
        clock: SourceClock,
        with_sim: bool,
    ) -> Result<GnssRecorder, GnssRecordError> {
        let frame = meta.frame();
        let raw_path = dir.join(RAW_NMEA_FILE);
        let raw_existed = raw_path.exists();
        let raw = RawLog::open(dir).map_err(|e| GnssSourceError::Start {
            spec: meta.source.clone(),
            reason: format!("{}: {e}", raw_path.display()),
        })?;
        let opened = open_source(&meta, frame, clock, with_sim, raw);
        if opened.is_err() && !raw_existed {
            // A start that fails leaves no gnss.nmea behind (it holds nothing yet).
            let _ = std::fs::remove_file(&raw_path);
        }
        let (source, feed) = opened?;
        // Opened after the receiver: a start that fails leaves no positions.csv behind.
        let writer = PositionsWriter::open(dir)?;
        // What the file holds is the count (a crash may have come before session.toml kept it).
        meta.fixes = writer.rows_before;
        let mut rejects = rejects;
        if let Some(torn) = &writer.torn {
            // The row a crash cut short is kept where the session keeps what it could not use.
            rejects.reject(&[RejectedLine {
                arrival_s: clock.now_s(),
                reason: "positions.csv: a row cut short by a crash".into(),
                line: torn.as_bytes().to_vec(),
            }]);
        }
        if frame.is_some() {
            if meta.frame_laid_on.is_none() {
                meta.frame_laid_on = Some(FRAME_KEPT.into());
            }
        } else if feed.is_some() {
            meta.frame_laid_on = Some(FRAME_OF_SIM.into());
        }
        meta.note_frame(source.frame());
        let replayed_log = is_replayed_log(&meta.source);
        Ok(GnssRecorder {
            source,
            feed,
            writer,
            rejects,
            meta,
            replayed_log,
        })
    }

    pub fn spec(&self) -> &str {
        &self.meta.source
    }

    /// `[gnss]` as it stands (counts and frame so far).
    pub fn meta(&self) -> &GnssMeta {
        &self.meta
    }

    /// Feeds the simulated receiver where the sensor truly is (`truth`: t, x, y of the plan),
    /// records what the receiver sent and returns it but its rejects (kept in `rejects.csv`).
    /// A failed write comes back after the fixes were still handed on.
    pub fn poll(
        &mut self,
        truth: Option<(f64, f64, f64)>,
    ) -> (Vec<GnssItem>, Option<PositionsError>) {
        if let (Some(feed), Some((t, x, y))) = (&self.feed, truth) {
            let _ = feed.push(t, x, y);
        }
        let items = self.source.try_items_dated();
        let (out, mut failure) = self.record(items);
        if let Err(e) = self.writer.sync_if_due() {
            failure = failure.or(Some(e));
        }
        (out, failure)
    }

    fn record(
        &mut self,
        items: Vec<(GnssItem, Option<i64>)>,
    ) -> (Vec<GnssItem>, Option<PositionsError>) {
        let mut out = Vec::with_capacity(items.len());
        let mut failure = None;
        for (item, day) in items {
            match item {
                GnssItem::Fix(f) => {
                    let zone = self
                        .source
                        .frame()
                        .map_or_else(|| UtmZone::of(f.lat_deg, f.lon_deg), |fr| fr.zone);
                    // The receiver's date (an RMC's), else this computer's for a live receiver
                    // (a fix arrives the moment it describes; a receiver of GGA alone sends
                    // none, and undated rows cannot tell two days apart). A log replayed was
                    // taken some other day: without its own date the row says none.
                    let day = day.or_else(|| {
                        (!self.replayed_log)
                            .then(|| f.utc_s.and_then(computer_day_of_utc))
                            .flatten()
                    });
                    match self.writer.write(&f, zone, day) {
                        Ok(()) => self.meta.fixes += 1,
                        Err(e) => failure = failure.or(Some(e)),
                    }
                    out.push(GnssItem::Fix(f));
                }
                GnssItem::Reject(r) => {
                    self.rejects.reject(&[RejectedLine {
                        arrival_s: r.t,
                        reason: format!("gnss line {}: {}", r.line_no, r.error),
                        line: r.text.into_bytes(),
                    }]);
                    self.meta.rejects += 1;
                }
                other => out.push(other),
            }
        }
        if self.meta.frame_laid_on.is_none() && self.source.frame().is_some() {
            self.meta.frame_laid_on = Some(FRAME_CONFIRMED.into());
        }
        self.meta.note_frame(self.source.frame());
        (out, failure)
    }

    /// Stops the receiver, records what it still had and makes the positions durable.
    pub fn close(&mut self) -> (Vec<GnssItem>, Result<GnssMeta, PositionsError>) {
        self.feed = None;
        let rest = self.source.close_dated();
        let (out, failure) = self.record(rest);
        if let Err(e) = self.source.sync_raw() {
            tracing::error!(%e, "gnss.nmea");
        }
        let synced = self.writer.sync();
        let meta = match (failure, synced) {
            (Some(e), _) | (None, Err(e)) => Err(e),
            (None, Ok(())) => Ok(self.meta.clone()),
        };
        (out, meta)
    }
}

/// True when `spec` replays a log from a regular file (`file:LOG.nmea[?realtime]`), not a
/// receiver's stream (a FIFO or a device named as a file).
fn is_replayed_log(spec: &str) -> bool {
    match crate::io::source::SourceSpec::parse(spec) {
        Ok(crate::io::source::SourceSpec::File { path, .. }) => {
            !crate::io::source::file::is_stream(&path)
        }
        _ => false,
    }
}

/// The UTC date (days since 1970) of a fix at `utc_s` (s of the day) that arrived now, by this
/// computer's clock: the day whose `utc_s` is nearest now (a fix at 23:59:59 written at
/// 00:00:01 is of the day before). None when the clock is before 1970.
fn computer_day_of_utc(utc_s: f64) -> Option<i64> {
    let now_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_secs_f64();
    day_of_utc_near(utc_s, now_s)
}

/// The UTC date (days since 1970) whose `utc_s` (s of the day) is nearest `unix_s`.
fn day_of_utc_near(utc_s: f64, unix_s: f64) -> Option<i64> {
    use super::DAY_S;
    let day = ((unix_s - utc_s) / DAY_S).round();
    (utc_s.is_finite() && day.is_finite()).then_some(day as i64)
}

/// The receiver `meta.source` names (the simulated one beside the simulator), its stream kept
/// in `raw`.
fn open_source(
    meta: &GnssMeta,
    frame: Option<LocalFrame>,
    clock: SourceClock,
    with_sim: bool,
    raw: RawLog,
) -> Result<(GnssSource, Option<TruthFeed>), GnssRecordError> {
    Ok(match sim_grade(&meta.source) {
        Some(grade) => {
            let grade = grade?;
            if !with_sim {
                return Err(GnssRecordError::NotSim(meta.source.clone()));
            }
            let (lat, lon) = SIM_ORIGIN_LAT_LON;
            let frame = match frame {
                Some(f) => f,
                None => LocalFrame::about(lat, lon).map_err(|e| GnssSourceError::Start {
                    spec: meta.source.clone(),
                    reason: e.to_string(),
                })?,
            };
            let o = GnssSimOptions {
                grade,
                ..GnssSimOptions::default()
            };
            let (s, feed) = GnssSource::simulated(o, frame, Some(raw))?;
            (s, Some(feed))
        }
        None => (
            GnssSource::open_on(&meta.source, FixClock::Arrival, frame, clock, Some(raw))?,
            None,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::day_of_utc_near;

    /// A fix stamped just before midnight and written just after is of the day before; one
    /// stamped just after midnight and written a moment before it (a fast receiver clock) of
    /// the day after.
    #[test]
    fn a_fix_s_date_by_the_computer_is_the_day_nearest_its_utc() {
        let day = 20_812.0 * 86_400.0; // 2026-12-25 00:00 UTC
        assert_eq!(day_of_utc_near(86_399.0, day + 1.0), Some(20_811));
        assert_eq!(day_of_utc_near(0.5, day - 0.2), Some(20_812));
        assert_eq!(day_of_utc_near(43_200.0, day + 43_100.0), Some(20_812));
        assert_eq!(day_of_utc_near(f64::NAN, day), None);
    }
}
