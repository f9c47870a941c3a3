//! GNSS receivers: NMEA 0183 in (`nmea`), fixes assembled per epoch and projected to a local
//! metric frame (`survey::geo`), positions recorded as `positions.csv` (`positions`), and a
//! receiver read live from the same specs as the magnetometer's `--source` (`source`).

mod days;
pub mod nmea;
pub mod positions;
pub mod raw;
pub mod recorder;
pub mod source;

use crate::survey::geo::LocalFrame;
// A fix further from the last than anything moves is a glitch: one limit, live and offline.
use crate::survey::gnss_screen::{MAX_JUMP_SLACK_M, MAX_SPEED_M_S};
use crate::survey::gnss_track::{Fix, FixQuality};
pub use days::{
    LogDay, MAX_PAUSE_ACROSS_DAYS_S, day_of_iso, days_of, days_since_1970, iso_date, iso_day,
    lay_on_walk_days, separate_days_of,
};
use nmea::{NmeaError, Sentence};

/// Which clock a fix's `t` is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FixClock {
    /// When its first sentence arrived (a live receiver beside a live sensor).
    Arrival,
    /// The receiver's UTC, seconds of the day (a log replayed beside a recording on that clock).
    Utc,
}

/// What a stream of lines gave.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct NmeaCounts {
    /// Sentences whose checksum held.
    pub good: u64,
    /// Lines with a wrong checksum.
    pub bad_checksum: u64,
    /// Other lines that are no sentence (no checksum, unknown talker, bad field...).
    pub other_rejects: u64,
    pub fixes: u64,
}

/// A line that was no sentence, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct NmeaReject {
    pub line_no: u64,
    pub t: f64,
    pub text: String,
    pub error: NmeaError,
}

/// Live, the first fix waits for the one after it: a fix with its first sentence's line and
/// text and its arrival, its x/y not yet in a frame.
struct Candidate {
    fix: Fix,
    /// Its UTC date ([`FixAssembler::take_days`]).
    day: Option<i64>,
    line: (u64, String),
    arrival_t: f64,
}

#[derive(Default)]
struct Epoch {
    utc_s: Option<f64>,
    arrival_t: f64,
    /// The line number and text of its first position sentence, for its reject.
    first_line: Option<(u64, String)>,
    gga: Option<nmea::Gga>,
    rmc: Option<nmea::Rmc>,
    gst: Option<nmea::Gst>,
}

/// Gathers the sentences of one epoch (same UTC) into one fix: GGA's position, quality and
/// HDOP, else RMC's (valid: autonomous); GST's σ when the receiver sends it.
pub struct FixAssembler {
    clock: FixClock,
    frame: Option<LocalFrame>,
    epoch: Option<Epoch>,
    pub counts: NmeaCounts,
    line_no: u64,
    /// The last fix let out: its UTC (s of the day) and local position.
    last: Option<(f64, f64, f64)>,
    /// Fixes in a row refused as too far from `last` (enough of them move `last`).
    jumps_in_row: u32,
    rejects: Vec<NmeaReject>,
    /// Live: a fix too far from the last, or not after it, is refused as it comes. Offline (a
    /// whole log) they are let out, for [`crate::survey::gnss_screen`] to judge from both
    /// neighbours (a first fix that is the glitch then costs itself, not the ten after it).
    live_checks: bool,
    /// The last fix's time on the UTC clock run on past midnight (offline), s.
    last_t_s: Option<f64>,
    /// Offline: the day (days since 1970-01-01) the clock's 0 s is midnight of, once an RMC
    /// gave a date: a dated fix's time is its day's distance from it plus its UTC.
    base_day: Option<i64>,
    /// The RMC date of the last fix let out (day, month, two-digit year), if it had one.
    pub last_fix_date: Option<(u32, u32, u32)>,
    /// The line of the last fix let out's first sentence.
    pub last_fix_line: u64,
    /// Live, until a first fix is confirmed by the one after it: the fix waiting (neither the
    /// frame nor the jump check is laid on a fix alone: a first fix 10 km off framed the
    /// session about itself and refused the nine good fixes after it as jumps).
    candidate: Option<Candidate>,
    /// A first fix was confirmed (live): the fixes after it are judged against the last.
    confirmed: bool,
    /// The UTC date (days since 1970) and UTC (s of the day) of the last fix dated, for the
    /// date of an epoch without an RMC.
    last_day: Option<(i64, f64)>,
    /// The UTC date of each fix let out since [`FixAssembler::take_days`], in their order.
    out_days: Vec<Option<i64>>,
}

impl FixAssembler {
    /// `frame`: the local frame to project into; `None` takes the first fix's.
    pub fn new(clock: FixClock, frame: Option<LocalFrame>) -> FixAssembler {
        FixAssembler {
            clock,
            frame,
            epoch: None,
            counts: NmeaCounts::default(),
            line_no: 0,
            rejects: Vec::new(),
            last: None,
            jumps_in_row: 0,
            live_checks: true,
            last_t_s: None,
            base_day: None,
            last_fix_date: None,
            last_fix_line: 0,
            candidate: None,
            confirmed: false,
            last_day: None,
            out_days: Vec::new(),
        }
    }

    /// The UTC date (days since 1970) of each fix let out since the last call, in their
    /// order: its RMC's, else the day the fix before it had, run on across midnight (None
    /// before any RMC gave a date: a GGA carries none).
    pub fn take_days(&mut self) -> Vec<Option<i64>> {
        std::mem::take(&mut self.out_days)
    }

    /// The UTC date of epoch `e`'s fix ([`Self::take_days`]).
    fn day_of(&mut self, e: &Epoch) -> Option<i64> {
        let utc = e.utc_s?;
        let day = match e.rmc.as_ref().and_then(|r| r.date) {
            Some(d) => days_since_1970(d),
            None => {
                let (day, last_utc) = self.last_day?;
                // The day whose `utc` is nearest the last fix's time.
                day + ((last_utc - utc) / DAY_S).round() as i64
            }
        };
        self.last_day = Some((day, utc));
        Some(day)
    }

    /// For a whole log read at once: no jump or time-order check as the fixes come (the log
    /// is screened whole, [`crate::survey::gnss_screen::screen_fixes`]).
    pub fn offline(mut self) -> Self {
        self.live_checks = false;
        self
    }

    pub fn frame(&self) -> Option<LocalFrame> {
        self.frame
    }

    /// The line from which rejects wait: the first of the epoch under way, or of the first
    /// fix waiting to be confirmed (either may still be refused, its reject at that line).
    fn held_from(&self) -> Option<u64> {
        let epoch = self
            .epoch
            .as_ref()
            .and_then(|e| e.first_line.as_ref())
            .map(|l| l.0);
        let candidate = self.candidate.as_ref().map(|c| c.line.0);
        match (epoch, candidate) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The rejects of lines after the one they wait from ([`Self::held_from`]).
    fn held_rejects(&self) -> usize {
        self.held_from().map_or(0, |first| {
            self.rejects.len() - self.rejects.partition_point(|r| r.line_no < first)
        })
    }

    /// The rejects kept since the last call, in the order of their lines. The epoch under way
    /// (or a first fix waiting for the next) may still be refused, its reject at its first
    /// line: the rejects of the lines after that wait for it (until the epoch closes, at most
    /// an epoch's time; a first fix waits at most [`MAX_HELD_REJECTS`] rejects).
    pub fn take_rejects(&mut self) -> Vec<NmeaReject> {
        match self.held_from() {
            Some(first) => {
                let ready = self.rejects.partition_point(|r| r.line_no < first);
                self.rejects.drain(..ready).collect()
            }
            None => std::mem::take(&mut self.rejects),
        }
    }

    /// Keeps the reject of the line `line_no` (`text`, arrived at `t`), among the others in the
    /// order of their lines.
    fn reject_at(&mut self, line_no: u64, text: String, t: f64, why: String) {
        self.counts.other_rejects += 1;
        let at = self.rejects.partition_point(|r| r.line_no < line_no);
        self.rejects.insert(
            at,
            NmeaReject {
                line_no,
                t,
                text,
                error: NmeaError::Unusable(why),
            },
        );
    }

    /// Refuses the first fix waiting to be confirmed, saying why.
    fn refuse_candidate(&mut self, why: String) {
        if let Some(c) = self.candidate.take() {
            self.reject_at(c.line.0, c.line.1, c.arrival_t, why);
        }
    }

    /// The end of the stream: the last epoch's fix, and a first fix that nothing came after
    /// to confirm refused.
    pub fn finish(&mut self) -> Vec<Fix> {
        let out = self.flush();
        self.refuse_candidate(UNCONFIRMED_AT_END.into());
        out
    }

    /// One line that arrived at `arrival_t`; a fix when it closed an epoch (two when it
    /// confirmed the first, live).
    pub fn push_line(&mut self, line: &str, arrival_t: f64) -> Vec<Fix> {
        self.line_no += 1;
        if line.trim().is_empty() {
            return Vec::new();
        }
        let s = match nmea::parse_sentence(line) {
            Ok(s) => s,
            Err(error) => {
                match error {
                    NmeaError::Checksum { .. } => self.counts.bad_checksum += 1,
                    _ => self.counts.other_rejects += 1,
                }
                // A storm of bad lines inside one epoch: it is over by then, and is let out, so
                // the rejects held for it (see `take_rejects`) are never held without end.
                let mut out = Vec::new();
                if self.held_rejects() >= MAX_HELD_REJECTS {
                    out = self.flush();
                    if self.held_rejects() >= MAX_HELD_REJECTS {
                        // Nor is a first fix waited on for ever.
                        self.refuse_candidate(UNCONFIRMED_AT_END.into());
                    }
                }
                self.rejects.push(NmeaReject {
                    line_no: self.line_no,
                    t: arrival_t,
                    text: line.trim_end().chars().take(200).collect(),
                    error,
                });
                return out;
            }
        };
        self.counts.good += 1;
        let utc = match &s {
            Sentence::Gga(g) => g.utc_s,
            Sentence::Rmc(r) => r.utc_s,
            Sentence::Gst(g) => g.utc_s,
            _ => return Vec::new(),
        };
        let mut out = Vec::new();
        // A part the epoch already has, at its time, is the next epoch stamped alike (a
        // receiver's times in whole seconds at 5 Hz): its own fix, not laid over the last's
        // (the screening then says the times repeat).
        let same = self.epoch.as_ref().is_some_and(|e| {
            let has_part = match &s {
                Sentence::Gga(_) => e.gga.is_some(),
                Sentence::Rmc(_) => e.rmc.is_some(),
                Sentence::Gst(_) => e.gst.is_some(),
                _ => false,
            };
            utc.is_some() && e.utc_s == utc && !has_part
        });
        if !same {
            out = self.flush();
            self.epoch = Some(Epoch {
                utc_s: utc,
                arrival_t,
                ..Epoch::default()
            });
        }
        if let Some(e) = self.epoch.as_mut() {
            if e.first_line.is_none() && matches!(s, Sentence::Gga(_) | Sentence::Rmc(_)) {
                e.first_line = Some((self.line_no, line.trim_end().chars().take(200).collect()));
            }
            match s {
                Sentence::Gga(g) => e.gga = Some(g),
                Sentence::Rmc(r) => e.rmc = Some(r),
                Sentence::Gst(g) => e.gst = Some(g),
                _ => {}
            }
        }
        out
    }

    /// The last epoch's fix (at the end of the stream). An epoch that gives none is a kept
    /// reject with its reason: every sentence is a fix's part or said why not.
    pub fn flush(&mut self) -> Vec<Fix> {
        let Some(e) = self.epoch.take() else {
            return Vec::new();
        };
        match self.epoch_fix(&e) {
            Ok(dated) => {
                let (fixes, days): (Vec<Fix>, Vec<Option<i64>>) = dated.into_iter().unzip();
                self.out_days.extend(days);
                self.counts.fixes += fixes.len() as u64;
                if !fixes.is_empty() {
                    self.last_fix_line = e.first_line.as_ref().map_or(self.line_no, |l| l.0);
                    self.last_fix_date = e.rmc.as_ref().and_then(|r| r.date);
                }
                fixes
            }
            Err(why) => {
                let (line_no, text) = e
                    .first_line
                    .clone()
                    .unwrap_or((self.line_no, String::new()));
                if !text.is_empty() {
                    // Before the rejects of the lines that came after its first (held for it).
                    self.reject_at(line_no, text, e.arrival_t, why);
                }
                if self.held_rejects() >= MAX_HELD_REJECTS {
                    // Epochs without a fix for long after a first fix: it is not waited on
                    // for ever (nor are their rejects held behind it).
                    self.refuse_candidate(UNCONFIRMED_AT_END.into());
                }
                Vec::new()
            }
        }
    }

    /// Live, the first fix: it waits for the next, which confirms it (near enough for the time
    /// between them) or refuses it as a glitch and waits in its place. Confirmed, the frame
    /// (when none was given) is laid about it and both go out.
    fn confirm_first(
        &mut self,
        e: &Epoch,
        fix: Fix,
        day: Option<i64>,
    ) -> Result<Vec<(Fix, Option<i64>)>, String> {
        let waiting = |fix: Fix| Candidate {
            fix,
            day,
            line: e
                .first_line
                .clone()
                .unwrap_or((self.line_no, String::new())),
            arrival_t: e.arrival_t,
        };
        let Some(mut c) = self.candidate.take() else {
            self.candidate = Some(waiting(fix));
            return Ok(Vec::new());
        };
        let dt = match (c.fix.utc_s, fix.utc_s) {
            (Some(a), Some(b)) => utc_forward_s(a, b),
            _ => fix.t - c.fix.t,
        };
        if dt <= 0.0 {
            let why = format!(
                "time {:.2} s is not after the first fix's {:.2} s (a stale or repeated epoch)",
                fix.utc_s.unwrap_or(fix.t),
                c.fix.utc_s.unwrap_or(c.fix.t)
            );
            self.candidate = Some(c);
            return Err(why);
        }
        let frame = self
            .frame
            .or_else(|| LocalFrame::about(c.fix.lat_deg, c.fix.lon_deg).ok());
        let local = |f: &Fix| frame.and_then(|fr| fr.to_local(f.lat_deg, f.lon_deg).ok());
        let (Some(a), Some(b)) = (local(&c.fix), local(&fix)) else {
            self.refuse_candidate_then_wait(
                c,
                waiting(fix),
                "cannot be put in a frame with the fix after it".into(),
            );
            return Ok(Vec::new());
        };
        let apart_m = (b.0 - a.0).hypot(b.1 - a.1);
        if apart_m > MAX_SPEED_M_S * dt + MAX_JUMP_SLACK_M {
            let why = format!(
                "not confirmed by the fix after it: {apart_m:.0} m from it in {dt:.2} s (faster than {MAX_SPEED_M_S:.0} m/s: a glitch); the frame is laid on a first fix the next one confirms"
            );
            self.refuse_candidate_then_wait(c, waiting(fix), why);
            return Ok(Vec::new());
        }
        self.frame = frame;
        self.confirmed = true;
        let mut fix = fix;
        (c.fix.x_m, c.fix.y_m) = a;
        (fix.x_m, fix.y_m) = b;
        if let Some(utc) = fix.utc_s {
            self.last = Some((utc, b.0, b.1));
        }
        Ok(vec![(c.fix, c.day), (fix, day)])
    }

    /// `refused` (the first fix waiting) refused for `why`, and `next` waits in its place.
    fn refuse_candidate_then_wait(&mut self, refused: Candidate, next: Candidate, why: String) {
        self.candidate = Some(refused);
        self.refuse_candidate(why);
        self.candidate = Some(next);
    }

    /// The fix `e` gives (live, the first waits for the next: none, or two), or why it gives
    /// none.
    fn epoch_fix(&mut self, e: &Epoch) -> Result<Vec<(Fix, Option<i64>)>, String> {
        let (lat, lon, quality, hdop) = if let Some(g) = &e.gga {
            let q = FixQuality::from_gga(g.quality);
            if !q.has_position() {
                return Err(format!("no fix (GGA quality {})", g.quality));
            }
            let (Some(lat), Some(lon)) = (g.lat_deg, g.lon_deg) else {
                return Err("no position in the GGA".into());
            };
            (lat, lon, q, g.hdop)
        } else if let Some(r) = &e.rmc {
            if !r.valid {
                return Err("no fix (RMC status V)".into());
            }
            let (Some(lat), Some(lon)) = (r.lat_deg, r.lon_deg) else {
                return Err("no position in the RMC".into());
            };
            (lat, lon, FixQuality::Autonomous, None)
        } else {
            return Err("no position sentence in the epoch".into());
        };
        if lat.abs() > 84.0 {
            return Err(format!("latitude {lat}° is outside the UTM frame (±84°)"));
        }
        let sigma_m = e.gst.as_ref().and_then(nmea::Gst::horizontal_sigma_m);
        let day = self.day_of(e);
        if self.live_checks && !self.confirmed {
            let t = match self.clock {
                FixClock::Arrival => e.arrival_t,
                FixClock::Utc => e.utc_s.ok_or("no UTC in the epoch")?,
            };
            let fix = Fix {
                t,
                utc_s: e.utc_s,
                lat_deg: lat,
                lon_deg: lon,
                x_m: f64::NAN,
                y_m: f64::NAN,
                quality,
                hdop,
                sigma_m,
            };
            return self.confirm_first(e, fix, day);
        }
        if self.frame.is_none() {
            self.frame = LocalFrame::about(lat, lon).ok();
        }
        let frame = self.frame.ok_or("no local frame for this position")?;
        let (x, y) = frame
            .to_local(lat, lon)
            .map_err(|err| format!("position cannot be put in the local frame: {err}"))?;
        if let (Some(utc), Some((last_utc, lx, ly)), true) = (e.utc_s, self.last, self.live_checks)
        {
            let dt = utc_forward_s(last_utc, utc);
            if dt <= 0.0 {
                return Err(format!(
                    "UTC {utc:.2} s is not after the last fix's {last_utc:.2} s (a stale or repeated epoch)"
                ));
            }
            let jump_m = ((x - lx).powi(2) + (y - ly).powi(2)).sqrt();
            if jump_m > MAX_SPEED_M_S * dt + MAX_JUMP_SLACK_M {
                self.jumps_in_row += 1;
                // Many in a row agreeing is the receiver moved (or the first fix was the
                // glitch): the next one is taken as the new place.
                if self.jumps_in_row < JUMPS_TO_MOVE {
                    return Err(format!(
                        "{jump_m:.0} m from the last fix in {dt:.2} s (faster than {MAX_SPEED_M_S:.0} m/s: a glitch)"
                    ));
                }
            }
        }
        self.jumps_in_row = 0;
        if let Some(utc) = e.utc_s {
            self.last = Some((utc, x, y));
        }
        let t = match self.clock {
            FixClock::Arrival => e.arrival_t,
            FixClock::Utc => {
                let utc = e.utc_s.ok_or("no UTC in the epoch")?;
                // Offline, the clock runs on past midnight: by the RMC's date where the epoch
                // has one (two days at the same times are then two days, in order), else the
                // day nearest the last fix's; live, a replay beside a recording on the same
                // clock of the day keeps it.
                if self.live_checks {
                    utc
                } else {
                    let date = e.rmc.as_ref().and_then(|r| r.date);
                    let t = match date {
                        Some(d) => self.dated_t_s(d, utc),
                        None => positions::day_nearest(utc, self.last_t_s),
                    };
                    self.last_t_s = Some(t);
                    t
                }
            }
        };
        Ok(vec![(
            Fix {
                t,
                utc_s: e.utc_s,
                lat_deg: lat,
                lon_deg: lon,
                x_m: x,
                y_m: y,
                quality,
                hdop,
                sigma_m,
            },
            day,
        )])
    }
}

impl FixAssembler {
    /// The offline clock's time of UTC `utc_s` on `date`: the days from the clock's first day
    /// (the first dated fix's, or the day the undated fixes before it had run on to).
    fn dated_t_s(&mut self, date: (u32, u32, u32), utc_s: f64) -> f64 {
        let day = days_since_1970(date);
        let base = *self.base_day.get_or_insert_with(|| {
            let run_on = self
                .last_t_s
                .map_or(0.0, |l| positions::day_nearest(utc_s, Some(l)) - utc_s);
            day - (run_on / DAY_S).round() as i64
        });
        (day - base) as f64 * DAY_S + utc_s
    }
}

/// A day, s.
const DAY_S: f64 = 86_400.0;

/// Why a first fix is refused when nothing came after it to confirm it.
const UNCONFIRMED_AT_END: &str =
    "not confirmed: no fix came after it (the frame is laid on a first fix the next one confirms)";

/// Rejected lines inside one epoch past which it is taken to be over: a receiver's epoch is a
/// dozen sentences, so only a stream of junk reaches it.
const MAX_HELD_REJECTS: usize = 100;

/// Fixes in a row far from the last good one after which the receiver is taken to have moved.
const JUMPS_TO_MOVE: u32 = 10;

/// Seconds from UTC `from_s` to `to_s` (seconds of the day), across one midnight: a time more
/// than 12 h earlier is the next day's.
fn utc_forward_s(from_s: f64, to_s: f64) -> f64 {
    let dt = to_s - from_s;
    if dt < -43_200.0 { dt + 86_400.0 } else { dt }
}

/// The fixes of a whole NMEA log, on the receiver's UTC clock, with the counts and rejects.
pub fn read_nmea_log(
    text: &str,
    frame: Option<LocalFrame>,
) -> (Vec<Fix>, NmeaCounts, Vec<NmeaReject>, Option<LocalFrame>) {
    let mut a = FixAssembler::new(FixClock::Utc, frame);
    let mut fixes = Vec::new();
    for line in text.lines() {
        fixes.extend(a.push_line(line, 0.0));
    }
    fixes.extend(a.finish());
    let rejects = a.take_rejects();
    (fixes, a.counts.clone(), rejects, a.frame())
}

/// A whole NMEA log read for screening: every fix let out as it is (no check against the one
/// before, [`FixAssembler::offline`]), its UTC running on across midnight, each with the line
/// of its first sentence.
pub struct NmeaLog {
    pub fixes: Vec<Fix>,
    /// The 1-based line of each fix's first sentence.
    pub lines: Vec<u64>,
    /// The RMC date of each fix (None when its epoch had none).
    pub dates: Vec<Option<(u32, u32, u32)>>,
    pub counts: NmeaCounts,
    pub rejects: Vec<NmeaReject>,
    pub frame: Option<LocalFrame>,
}

/// [`NmeaLog`] of `text`.
pub fn read_nmea_log_offline(text: &str, frame: Option<LocalFrame>) -> NmeaLog {
    let mut a = FixAssembler::new(FixClock::Utc, frame).offline();
    let (mut fixes, mut lines, mut dates) = (Vec::new(), Vec::new(), Vec::new());
    // Offline, each epoch gives one fix at most (no first fix waits for the next).
    for line in text.lines() {
        for f in a.push_line(line, 0.0) {
            fixes.push(f);
            lines.push(a.last_fix_line);
            dates.push(a.last_fix_date);
        }
    }
    for f in a.finish() {
        fixes.push(f);
        lines.push(a.last_fix_line);
        dates.push(a.last_fix_date);
    }
    NmeaLog {
        fixes,
        lines,
        dates,
        rejects: a.take_rejects(),
        counts: a.counts.clone(),
        frame: a.frame(),
    }
}

/// The frame of a screened fix list: `given` when there is one (a session's frame, kept so its
/// positions stay in it), else laid about the first of `kept` with a position, and every fix
/// of `kept` projected into it. The frame a file was read in was laid about its first fix,
/// which the screening may have left out as a glitch: one 10 km off framed the map about it.
pub fn frame_screened(kept: &mut [Fix], given: Option<LocalFrame>) -> Option<LocalFrame> {
    if given.is_some() {
        return given;
    }
    let first = kept.iter().find(|f| f.quality.has_position())?;
    let frame = LocalFrame::about(first.lat_deg, first.lon_deg).ok()?;
    for f in kept.iter_mut() {
        if let Ok((x, y)) = frame.to_local(f.lat_deg, f.lon_deg) {
            (f.x_m, f.y_m) = (x, y);
        }
    }
    Some(frame)
}

/// Speeds over ground the log states (RMC, VTG) by UTC, m/s.
pub fn logged_speeds_m_s(text: &str) -> Vec<(Option<f64>, f64)> {
    const KNOT_M_S: f64 = 1852.0 / 3600.0;
    text.lines()
        .filter_map(|l| match nmea::parse_sentence(l).ok()? {
            Sentence::Rmc(r) => Some((r.utc_s, r.speed_knots? * KNOT_M_S)),
            Sentence::Vtg(v) => Some((None, v.speed_knots? * KNOT_M_S)),
            _ => None,
        })
        .collect()
}

/// GGA, RMC and (with a σ) GST for one fix, checksummed, talker `GN`; `date` is (d, m, yy).
pub fn fix_sentences(f: &Fix, date: (u32, u32, u32)) -> Vec<String> {
    let mut out = vec![
        nmea::format_gga(&nmea::Gga {
            talker: "GN".into(),
            utc_s: f.utc_s,
            lat_deg: Some(f.lat_deg),
            lon_deg: Some(f.lon_deg),
            quality: f.quality.gga_code(),
            satellites: Some(12),
            hdop: f.hdop,
            altitude_m: Some(100.0),
        }),
        nmea::format_rmc(&nmea::Rmc {
            talker: "GN".into(),
            utc_s: f.utc_s,
            valid: f.quality.has_position(),
            lat_deg: Some(f.lat_deg),
            lon_deg: Some(f.lon_deg),
            speed_knots: None,
            course_deg: None,
            date: Some(date),
        }),
    ];
    if let Some(s) = f.sigma_m {
        let axis = s / std::f64::consts::SQRT_2;
        out.push(nmea::format_gst(&nmea::Gst {
            talker: "GN".into(),
            utc_s: f.utc_s,
            rms_m: Some(s),
            sigma_lat_m: Some(axis),
            sigma_lon_m: Some(axis),
            sigma_alt_m: Some(2.0 * s),
        }));
    }
    out
}

#[cfg(test)]
mod tests;
