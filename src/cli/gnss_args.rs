//! The GNSS flags of `map` and `simulate`, and what they run: the map's GNSS branch
//! (`survey::gnss_map`) fed from a session's `positions.csv`, a `positions.csv` or an NMEA log;
//! and the simulator's receiver written as NMEA.

use crate::io::gnss::positions::{POSITIONS_FILE, read_positions_lined};
use crate::io::gnss::{
    FixClock, LogDay, NmeaCounts, fix_sentences, frame_screened, iso_day, read_nmea_log_offline,
    separate_days_of,
};
use crate::io::session::{GnssMeta, SessionMeta};
use crate::sim::gnss::{GnssGrade, GnssSimOptions, simulate_fixes};
use crate::sim::{SimOutput, TruthRow};
use crate::survey::geo::LocalFrame;
use crate::survey::gnss_map::reposition_by_gnss_thinned;
use crate::survey::gnss_screen::{
    MAX_REPEATED_TIME_SHARE, MAX_SPEED_M_S, repeated_times, screen_fixes,
};
use crate::survey::gnss_track::{Fix, TrackOptions};
use crate::survey::pipeline::{MapOptions, SurveyError, SurveyMap};
use anyhow::{Context, bail};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

mod sim;
pub use sim::{GradeArg, SimGnssArgs, write_sim_gnss};

/// `A,B` → two finite numbers.
pub(super) fn pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' needs two numbers A,B"))?;
    let p = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("'{x}' in '{s}' is not a number"))
    };
    Ok((p(a)?, p(b)?))
}

/// `A,B` → two numbers, not yet checked (the command says which flag is wrong, on one line).
pub(super) fn any_pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' needs two numbers A,B"))?;
    let p = |x: &str| {
        x.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{x}' in '{s}' is not a number"))
    };
    Ok((p(a)?, p(b)?))
}

/// Most a receiver's latency is, s: a fix is late by tens to hundreds of milliseconds; seconds
/// mean a wrong clock, not a latency.
pub const MAX_LATENCY_S: f64 = 10.0;
/// Farthest the sensor is from the antenna along or across the walk, m: a pole, a backpack or
/// a cart puts them within a metre or two; 10 m is a towed sensor's worst, more is a typo.
pub const MAX_ANTENNA_OFFSET_M: f64 = 10.0;

/// A latency a receiver can have: 0 to [`MAX_LATENCY_S`] (a fix never comes before the
/// position it gives).
pub(super) fn checked_latency(flag: &str, s: f64) -> anyhow::Result<f64> {
    if !(s.is_finite() && (0.0..=MAX_LATENCY_S).contains(&s)) {
        bail!(
            "{flag}: a receiver's latency is 0 to {MAX_LATENCY_S} s, got {}",
            crate::echo::Num(s)
        );
    }
    Ok(s)
}

/// An antenna offset a carried sensor can have: each part within ±[`MAX_ANTENNA_OFFSET_M`].
pub(super) fn checked_offset(
    flag: &str,
    (along, across): (f64, f64),
) -> anyhow::Result<(f64, f64)> {
    let fits = |v: f64| v.is_finite() && v.abs() <= MAX_ANTENNA_OFFSET_M;
    if !(fits(along) && fits(across)) {
        bail!(
            "{flag}: the sensor is within {MAX_ANTENNA_OFFSET_M} m of the antenna along and \
             across the walk, got {},{}",
            crate::echo::Num(along),
            crate::echo::Num(across)
        );
    }
    Ok((along, across))
}

/// A fix maps the survey when it is RTK or its σ is at most this by default, m.
pub const DEFAULT_GNSS_MAX_SIGMA_M: f64 = 0.1;

#[derive(Debug, Clone, clap::Args)]
pub struct MapGnssArgs {
    /// Position the survey by GNSS: a `positions.csv` (from `record --gnss`) or an NMEA log
    /// (its UTC, seconds of the day, is taken as the recording's clock). A session directory's
    /// own positions.csv is used without this flag.
    #[arg(long, value_name = "POSITIONS.csv|LOG.nmea")]
    pub gnss: Option<PathBuf>,
    /// Sensor ahead of and right of the antenna, m (along the walk, across it).
    #[arg(long, value_name = "ALONG,ACROSS", allow_hyphen_values = true, value_parser = any_pair)]
    pub antenna_offset: Option<(f64, f64)>,
    /// The receiver's latency: a fix tells where the antenna was this long before it came, s
    /// (default 0, or what the session recorded).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub gnss_latency: Option<f64>,
    /// A fix maps the survey when it is RTK, or its σ is at most this, m.
    #[arg(long, value_name = "M", default_value_t = DEFAULT_GNSS_MAX_SIGMA_M)]
    pub gnss_max_sigma: f64,
}

/// As the command line's defaults (`grid SESSION_DIR` builds `map`'s arguments from them).
impl Default for MapGnssArgs {
    fn default() -> Self {
        MapGnssArgs {
            gnss: None,
            antenna_offset: None,
            gnss_latency: None,
            gnss_max_sigma: DEFAULT_GNSS_MAX_SIGMA_M,
        }
    }
}

impl MapGnssArgs {
    /// How fixes are carried to the sensor: the flags, else what the session recorded with its
    /// receiver (`[gnss]` of session.toml), else none.
    pub(super) fn track_options(&self, session: Option<&GnssMeta>) -> anyhow::Result<TrackOptions> {
        let latency = checked_latency(
            "--gnss-latency",
            self.gnss_latency
                .or(session.map(|g| g.latency_s))
                .unwrap_or(0.0),
        )?;
        if !(self.gnss_max_sigma.is_finite() && self.gnss_max_sigma > 0.0) {
            bail!("--gnss-max-sigma: must be a positive number of metres");
        }
        let (along, across) = checked_offset(
            "--antenna-offset",
            self.antenna_offset
                .unwrap_or(session.map_or((0.0, 0.0), |g| {
                    (g.antenna_offset_along_m, g.antenna_offset_across_m)
                })),
        )?;
        Ok(TrackOptions {
            offset_along_m: along,
            offset_across_m: across,
            latency_s: latency,
            max_sigma_m: self.gnss_max_sigma,
            ..TrackOptions::default()
        })
    }

    /// The positions file to use: the flag's, else a session directory's positions.csv.
    pub(super) fn source(&self, input: &Path) -> Option<(PathBuf, bool)> {
        if let Some(p) = &self.gnss {
            let is_nmea = !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
            return Some((p.clone(), is_nmea));
        }
        let p = input.join(POSITIONS_FILE);
        // There in any form (a pipe, a link that loops): taken, for its reading to refuse it by
        // name; only one not there at all is no positions (the map then by pace, and said).
        (input.is_dir() && std::fs::symlink_metadata(&p).is_ok()).then_some((p, false))
    }
}

/// What the positions file gave: its fixes in their local frame (those screened left out),
/// and for an NMEA log what its lines were.
pub(super) struct ReadFixes {
    pub(super) fixes: Vec<Fix>,
    pub(super) frame: Option<LocalFrame>,
    nmea: Option<NmeaCounts>,
    /// The first line rejected, and why (line number, reason).
    first_reject: Option<(u64, String)>,
    /// The fixes screened out (jumps, time going back).
    pub(super) screened: ScreenedFixes,
}

/// The fixes screened out of the positioning ([`crate::survey::gnss_screen`]), for the report
/// (`gnss.screened` / `screened_fixes` in `--json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ScreenedFixes {
    /// Fixes with a position looked at.
    pub looked_at: usize,
    /// Screened as jumps: faster than [`MAX_SPEED_M_S`] from their neighbours.
    pub jumps: usize,
    /// Screened as their time goes back (or is not a number).
    pub out_of_order: usize,
    /// The first jump screened: its line and why.
    pub first_jump: Option<String>,
    /// The first fix out of order: its line and why.
    pub first_out_of_order: Option<String>,
    /// Kept, but at the time of the fix before them in another place (epochs stamped alike).
    pub repeated_times: usize,
    /// The first of them: its line, time and distance from the fix before.
    pub first_repeated_time: Option<String>,
    /// Where a positions file without dates pauses an hour or more, so the rows after it may
    /// be of another day (its lines and times), when it does.
    pub undated_pause: Option<String>,
}

impl ScreenedFixes {
    /// What the report warns of, one line each.
    pub(super) fn warnings(&self, path: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let fixes = |n: usize| if n == 1 { "fix" } else { "fixes" };
        if let (n @ 1.., Some(first)) = (self.jumps, &self.first_jump) {
            let what = if n == 1 {
                "a jump (> {v} m/s from its neighbours)"
            } else {
                "jumps (> {v} m/s from their neighbours)"
            }
            .replace("{v}", &format!("{MAX_SPEED_M_S:.0}"));
            out.push(format!(
                "{}: {n} {} screened as {what} and left out of the positioning, first at {first}",
                path.display(),
                fixes(n)
            ));
        }
        if let (n @ 1.., Some(first)) = (self.repeated_times, &self.first_repeated_time) {
            out.push(format!(
                "{}: {n} {} share the time of the fix before them at another place, first at {first}: the walk between them is placed as a jump (the receiver's times too coarse?)",
                path.display(),
                fixes(n)
            ));
        }
        if let Some(pause) = &self.undated_pause {
            out.push(format!(
                "{}: {pause}; its rows have no date (written before positions.csv had one), so the fixes after it are taken as of the same day: were they of another, a survey at their times of day is placed by the wrong day's fixes",
                path.display()
            ));
        }
        if let (n @ 1.., Some(first)) = (self.out_of_order, &self.first_out_of_order) {
            out.push(format!(
                "{}: {n} {} out of time order screened and left out of the positioning, first at {first}",
                path.display(),
                fixes(n)
            ));
        }
        out
    }
}

/// Screens `fixes` (their lines `lines`) read from `path`: the ones screened left out, the
/// frame `given_frame` (a session's) or else laid on the fixes kept ([`frame_screened`]);
/// refused when the file is mostly out of time order or jumps where no short glitch explains
/// it.
fn screen_read(
    path: &Path,
    fixes: Vec<Fix>,
    lines: &[u64],
    given_frame: Option<LocalFrame>,
) -> anyhow::Result<(Vec<Fix>, Option<LocalFrame>, ScreenedFixes)> {
    let s = screen_fixes(&fixes);
    let line = |i: usize| format!("line {}", lines.get(i).copied().unwrap_or(0));
    let first = |it: &mut dyn Iterator<Item = &crate::survey::gnss_screen::Screened>| {
        it.next()
            .map(|x| format!("{}: {}", line(x.index), x.reason.describe(&line)))
    };
    let repeated = repeated_times(&fixes);
    let first_repeated_time = repeated.first().map(|&(i, k)| {
        let (f, p) = (&fixes[i], &fixes[k]);
        let apart = (f.x_m - p.x_m).hypot(f.y_m - p.y_m);
        format!(
            "{}: t {:.2} s, {apart:.2} m from the fix before",
            line(i),
            f.t
        )
    });
    let report = ScreenedFixes {
        looked_at: s.looked_at,
        jumps: s.by_jump().count(),
        out_of_order: s.by_time().count(),
        first_jump: first(&mut s.by_jump()),
        first_out_of_order: first(&mut s.by_time()),
        repeated_times: repeated.len(),
        first_repeated_time,
        undated_pause: None,
    };
    if repeated.len() as f64 > MAX_REPEATED_TIME_SHARE * s.looked_at as f64 {
        bail!(
            "{}: {} of {} fixes share the time of the fix before them at another place (first at {}): the receiver's times are too coarse to place the walk by (whole seconds?); log its fixes with their fractions of a second",
            path.display(),
            report.repeated_times,
            s.looked_at,
            report.first_repeated_time.as_deref().unwrap_or_default()
        );
    }
    if report.out_of_order > 0 && 4 * report.out_of_order > s.looked_at {
        bail!(
            "{}: not in time order: {} of {} fixes are out of the order of their times (first at {}); a receiver's fixes come in time order: were its rows sorted or shuffled?",
            path.display(),
            report.out_of_order,
            s.looked_at,
            report.first_out_of_order.as_deref().unwrap_or_default()
        );
    }
    if let Some(j) = s.kept_jumps.first() {
        bail!(
            "{}: the fixes jump {:.0} m in {:.2} s from {} to {} (faster than {MAX_SPEED_M_S:.0} m/s), and neither side is a short glitch ({} fixes before it, {} after): not one receiver's track; map each part by itself",
            path.display(),
            j.distance_m,
            j.dt_s.unwrap_or(f64::NAN),
            line(j.from),
            line(j.to),
            j.before,
            j.after
        );
    }
    let mut kept = s.kept(&fixes);
    let frame = frame_screened(&mut kept, given_frame);
    Ok((kept, frame, report))
}

/// A FIFO is read as it is written (a log piped from `gpspipe -r` or `zcat`): opening it waits
/// for its writer, and a surveyor is told so rather than left at a silent prompt.
fn say_if_fifo(path: &Path) {
    #[cfg(unix)]
    let fifo = {
        use std::os::unix::fs::FileTypeExt;
        std::fs::metadata(path).is_ok_and(|m| m.file_type().is_fifo())
    };
    #[cfg(not(unix))]
    let fifo = false;
    if fifo {
        eprintln!(
            "--gnss {}: waiting for a writer on {} (a FIFO: it is read once something writes \
             to it; Ctrl-C to stop)",
            path.display(),
            path.display()
        );
    }
}

/// Reads the fixes of the positions file at `path` (an NMEA log, or a `positions.csv`) and
/// screens them ([`screen_read`]).
pub(super) fn read_fixes(
    path: &Path,
    is_nmea: bool,
    in_session: bool,
    frame: Option<LocalFrame>,
) -> anyhow::Result<ReadFixes> {
    if in_session {
        // Looked at before it is opened: a pipe nobody writes to would be waited on.
        crate::io::session::SessionError::unless_regular(
            path,
            crate::io::gnss::positions::POSITIONS_REGULAR,
        )?;
    }
    say_if_fifo(path);
    if is_nmea {
        let bytes = std::fs::read(path)
            .with_context(|| format!("--gnss {}: cannot read", path.display()))?;
        // A receiver's junk bytes are rejects, not a refusal of the whole log.
        let text = String::from_utf8_lossy(&bytes);
        let log = read_nmea_log_offline(&text, None);
        if let Some(days) = log.separate_days() {
            return Err(two_days_refusal(path, &days, "log"));
        }
        let (fixes, frame, screened) = screen_read(path, log.fixes, &log.lines, None)?;
        return Ok(ReadFixes {
            fixes,
            frame,
            nmea: Some(log.counts),
            first_reject: log
                .rejects
                .first()
                .map(|r| (r.line_no, r.error.to_string())),
            screened,
        });
    }
    // A session's positions share its clock (arrival); a loose file is on the receiver's UTC.
    let clock = if in_session {
        FixClock::Arrival
    } else {
        FixClock::Utc
    };
    let read = read_positions_lined(path, clock, frame)?;
    let mut undated_pause = None;
    if clock == FixClock::Utc {
        // Its times of day are the survey's clock: each must name one moment.
        if let Some(days) = separate_days_of(&read.fixes, &read.lines, &read.days) {
            return Err(two_days_refusal(path, &days, "file"));
        }
        if let Some(step) = read.first_undated_step() {
            let hms = |t: f64| clock_hms(t.rem_euclid(86_400.0));
            let said = format!(
                "line {} ({}) to line {} ({})",
                step.from.0,
                hms(step.from.1),
                step.to.0,
                hms(step.to.1)
            );
            if step.to.1 < step.from.1 {
                bail!(
                    "{}: the time of day goes back {:.0} s from {said}, and the rows after keep it: the file holds two recordings, and its rows have no date to tell their days apart (written before positions.csv had one); map each recording by its own part of the file (cut it at line {})",
                    path.display(),
                    step.from.1 - step.to.1,
                    step.to.0
                );
            } else {
                undated_pause = Some(format!(
                    "no fix for {:.1} h from {said}",
                    (step.to.1 - step.from.1) / 3_600.0
                ));
            }
        }
    }
    let (fixes, frame, mut screened) = screen_read(path, read.fixes, &read.lines, frame)?;
    screened.undated_pause = undated_pause;
    Ok(ReadFixes {
        fixes,
        frame,
        nmea: None,
        first_reject: None,
        screened,
    })
}

/// The refusal of an NMEA log that holds more than one day's recording. Mapped in order, the
/// later day's fixes would run on past 86,400 s where no survey's clock (its time of day)
/// reaches, and a survey of the later day would be placed by the first day's fixes at the
/// same times, without a word: so it is refused, with the dates and where to cut the log.
fn two_days_refusal(path: &Path, days: &[LogDay], what: &str) -> anyhow::Error {
    let mut parts: Vec<String> = Vec::new();
    for (k, day) in days.iter().enumerate() {
        let last_line = days
            .get(k + 1)
            .map_or(String::from("the end"), |n| (n.first_line - 1).to_string());
        parts.push(format!(
            "{} ({} fixes, lines {}–{last_line})",
            iso_day(day.day),
            day.fixes,
            day.first_line
        ));
    }
    anyhow::anyhow!(
        "{}: the {what} holds {} days, {}: a survey's clock is its time of day, which names a moment on each day, so the fixes of one survey cannot be told from another's; map each day's survey by that day's part of the {what} (cut it at line {})",
        path.display(),
        days.len(),
        parts.join(", "),
        days.get(1).map_or(0, |d| d.first_line)
    )
}

/// A time of day as `hh:mm:ss` (s of the day).
fn clock_hms(s: f64) -> String {
    let s = s.floor() as u64;
    format!("{:02}:{:02}:{:02}", s / 3_600, (s / 60) % 60, s % 60)
}

/// The refusal of a positions file without two fixes, saying what its lines were.
pub(super) fn no_fix_refusal(path: &Path, r: &ReadFixes) -> anyhow::Error {
    let what = match &r.nmea {
        Some(c) => {
            let mut s = format!(
                "{} good sentences, {} with a bad checksum, {} other lines rejected",
                c.good, c.bad_checksum, c.other_rejects
            );
            if let Some((line, why)) = &r.first_reject {
                s.push_str(&format!(" (first at line {line}: {why})"));
            }
            s
        }
        None => format!("{} rows with a position", r.fixes.len()),
    };
    anyhow::anyhow!(
        "{}: no GNSS fix to position the survey by ({} fix(es) with a position; {what}): a log of a receiver with a fix (GGA quality 1-5, or RMC status A) is needed",
        path.display(),
        r.fixes.len()
    )
}

/// The NMEA lines rejected, for the report (None when every line was a sentence).
fn rejects_note(path: &Path, c: &NmeaCounts, first: Option<&(u64, String)>) -> Option<String> {
    let rejected = c.bad_checksum + c.other_rejects;
    (rejected > 0).then(|| {
        let mut s = format!(
            "{}: {rejected} NMEA line(s) rejected and left out ({} bad checksum, {} other) of {} read",
            path.display(),
            c.bad_checksum,
            c.other_rejects,
            c.good + rejected
        );
        if let Some((line, why)) = first {
            s.push_str(&format!("; first at line {line}: {why}"));
        }
        s
    })
}

/// The frame the GNSS-positioned map is in.
#[derive(Clone, Debug, Serialize)]
pub struct FrameReport {
    /// UTM zone (`33N`) and its EPSG code.
    pub zone: String,
    pub epsg: u32,
    /// x = easting − origin_e_m, y = northing − origin_n_m.
    pub origin_e_m: f64,
    pub origin_n_m: f64,
}

/// A target of the GNSS-positioned map, placed on the globe with its position σ.
#[derive(Clone, Debug, Serialize)]
pub struct GnssTarget {
    pub x_m: f64,
    pub y_m: f64,
    pub easting_m: f64,
    pub northing_m: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Horizontal σ from the positions (the fixes nearest it), m.
    pub position_sigma_m: f64,
    /// σ of x and y: the dipole fit's with the positions' added, m.
    pub sigma_x_m: Option<f64>,
    pub sigma_y_m: Option<f64>,
}

/// How one strip was positioned, and why (`gnss.per_strip[]` in `--json`).
#[derive(Clone, Debug, Serialize)]
pub struct StripRow {
    /// 1-based, in walking order.
    pub strip: usize,
    /// `gnss` or `pace` (laid onto the track).
    pub by: &'static str,
    /// Share of its samples with a mappable fix.
    pub cover: f64,
    /// How well it is placed, m: the median σ of the fixes along it when by GNSS, the RMS
    /// misfit of the pace laid onto the track when by pace (never the σ of fixes it was not
    /// placed by).
    pub sigma_m: Option<f64>,
    /// Walked shorter than the plan.
    pub cut_short: bool,
    /// Why, in words.
    pub why: String,
}

/// What the map's GNSS branch did, for the report (`gnss` in `--json`).
#[derive(Clone, Debug, Serialize)]
pub struct GnssReport {
    pub file: String,
    pub frame: FrameReport,
    /// The NMEA log's lines (None for a positions.csv).
    pub nmea: Option<NmeaCounts>,
    pub fixes: usize,
    /// The fixes screened out of the positioning (jumps, time going back).
    pub screened: ScreenedFixes,
    /// Per strip in walking order: G by GNSS, P by pace.
    pub strips: String,
    /// Each strip in walking order: how it was positioned and why.
    pub per_strip: Vec<StripRow>,
    pub strips_by_gnss: usize,
    /// Median σ of the fixes the strips by GNSS were placed by, m (null when none was).
    pub sigma_m: Option<f64>,
    /// The positions, not the field, limit the map.
    pub positions_limit: bool,
    pub pace_fit_rms_m: Option<f64>,
    pub targets: Vec<GnssTarget>,
    /// The text report's lines of what the positioning did (the fields above, in words).
    #[serde(skip)]
    pub notes: Vec<String>,
}

/// How well the map is placed, in words: by the fixes' σ for the strips by GNSS, by the pace
/// fit's misfit for those by pace (`by_pace`); never a σ of fixes no strip was placed by.
fn placement_quality(gnss_sigma_m: f64, pace_fit_rms_m: Option<f64>, by_pace: bool) -> String {
    let pace = match pace_fit_rms_m {
        Some(r) => format!("pace laid onto the track within {r:.3} m RMS"),
        None => "pace not laid onto the track".into(),
    };
    match (gnss_sigma_m.is_finite(), by_pace) {
        (true, false) => format!("GNSS σ {gnss_sigma_m:.3} m"),
        (true, true) => {
            format!("GNSS σ {gnss_sigma_m:.3} m (strips by GNSS), {pace} (strips by pace)")
        }
        (false, _) => format!("no strip by GNSS: placed by pace, {pace}"),
    }
}

/// The map's GNSS branch, when there are positions: re-positions `map` and returns what it did.
pub fn apply_gnss(
    args: &MapGnssArgs,
    input: &Path,
    map: &mut SurveyMap,
    o: &MapOptions,
) -> anyhow::Result<Option<GnssReport>> {
    apply_gnss_thinned(args, input, map, o, None)
}

/// [`apply_gnss`], the re-positioned points folded into sub-cells of `sub_cell_m` before they
/// are gridded when it is given (the bounded map's: [`reposition_by_gnss_thinned`]).
pub fn apply_gnss_thinned(
    args: &MapGnssArgs,
    input: &Path,
    map: &mut SurveyMap,
    o: &MapOptions,
    sub_cell_m: Option<f64>,
) -> anyhow::Result<Option<GnssReport>> {
    let Some((path, is_nmea)) = args.source(input) else {
        // A session that had a receiver but lost its positions is mapped by pace, and said so.
        if args.gnss.is_none()
            && input.is_dir()
            && SessionMeta::read(input).is_ok_and(|m| m.gnss.is_some())
        {
            map.warnings.push(format!(
                "{}: session.toml names a receiver ([gnss]) but there is no {POSITIONS_FILE}: every strip mapped by pace",
                input.display()
            ));
        }
        return Ok(None);
    };
    // A session's own positions come with its receiver's offset, latency and frame.
    let in_session = args.gnss.is_none();
    let session = if in_session {
        SessionMeta::read(input)
            .with_context(|| format!("the session of {}", path.display()))?
            .gnss
    } else {
        None
    };
    let track = args.track_options(session.as_ref())?;
    let frame = session.as_ref().and_then(GnssMeta::frame);
    let mut read = read_fixes(&path, is_nmea, in_session, frame)?;
    let span = |t: &mut dyn Iterator<Item = f64>| {
        t.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
    };
    let (walk_t0, walk_t1) = span(&mut map.points.iter().map(|p| p.t));
    // A loose file's clock is the receiver's UTC run on from its first day; the survey's is its
    // time of day: laid on the survey's day (a log begun before midnight, a survey after it).
    let days_moved = if in_session {
        0
    } else {
        crate::io::gnss::lay_on_walk_days(&mut read.fixes, (walk_t0, walk_t1))
    };
    let frame = match read.frame {
        Some(f) if read.fixes.len() >= 2 => f,
        _ => return Err(no_fix_refusal(&path, &read)),
    };
    if let Some(c) = &read.nmea
        && let Some(note) = rejects_note(&path, c, read.first_reject.as_ref())
    {
        map.warnings.push(note);
    }
    map.warnings.extend(read.screened.warnings(&path));
    let (fix_t0, fix_t1) = span(&mut read.fixes.iter().map(|f| f.t));
    let g = reposition_by_gnss_thinned(map, &read.fixes, &track, o, sub_cell_m).map_err(|e| match e {
        // No strip by GNSS, and pace is laid onto the track only through GNSS strips.
        SurveyError::NoSamples => anyhow::anyhow!(
            "GNSS positioning by {}: no strip has a fix along it (the fixes cover t {fix_t0:.1}–{fix_t1:.1} s, the strips {walk_t0:.1}–{walk_t1:.1} s), so none can be placed by GNSS nor by pace laid onto the track",
            path.display()
        ),
        e => anyhow::anyhow!("GNSS positioning by {}: {e}", path.display()),
    })?;
    let choice: String = g
        .strips
        .iter()
        .map(|s| if s.by_gnss { 'G' } else { 'P' })
        .collect();
    // What the positioning did, for the text report (the JSON has these as fields): notes, not
    // warnings.
    let mut notes = vec![g.notes.first().cloned().unwrap_or_default()];
    notes.push(format!(
        "positioning per strip (G: GNSS, P: pace): {choice}; {}",
        placement_quality(g.sigma_m, g.pace_fit_rms_m, choice.contains('P'))
    ));
    let cut_short = |k: usize| {
        map.strips
            .iter()
            .any(|r| r.geometry.index == k && r.geometry.cut_short)
    };
    let per_strip: Vec<StripRow> = g
        .strips
        .iter()
        .map(|s| StripRow {
            strip: s.strip + 1,
            by: if s.by_gnss { "gnss" } else { "pace" },
            cover: s.cover,
            sigma_m: if s.by_gnss {
                s.sigma_m.is_finite().then_some(s.sigma_m)
            } else {
                g.pace_fit_rms_m
            },
            cut_short: cut_short(s.strip),
            why: s.why(),
        })
        .collect();
    // Why each strip is as it is: those by GNSS together (a strip cut short among them is said
    // in the warnings), each by pace on its own.
    let by_gnss = per_strip.iter().filter(|r| r.by == "gnss").count();
    if by_gnss > 0 {
        notes.push(format!(
            "  {by_gnss} strip(s) by GNSS: at least {:.0} % of each one's samples with a mappable fix (RTK, or σ ≤ {:.2} m)",
            100.0 * crate::survey::gnss_map::MIN_COVER,
            track.max_sigma_m
        ));
    }
    for (s, r) in g.strips.iter().zip(&per_strip).filter(|(s, _)| !s.by_gnss) {
        notes.push(format!("  strip {} {}", r.strip, s.how()));
    }
    if days_moved != 0 {
        notes.push(format!(
            "{}: the fixes' clock runs on from the log's first day; the survey's times are \
             its time of day, on the day {} the log's first: the fixes were laid on it",
            path.display(),
            match days_moved {
                1 => "after".to_string(),
                -1 => "before".to_string(),
                k if k > 0 => format!("{k} days after"),
                k => format!("{} days before", -k),
            }
        ));
    }
    notes.push(format!(
        "GNSS frame: UTM {} (EPSG:{}), x = E − {:.0} m, y = N − {:.0} m",
        frame.zone.label(),
        frame.zone.epsg(),
        frame.origin_e_m,
        frame.origin_n_m
    ));
    let mut targets = Vec::with_capacity(g.target_sigma_m.len());
    for (k, (t, s)) in map
        .targets
        .targets
        .iter()
        .zip(&g.target_sigma_m)
        .enumerate()
    {
        let (lat, lon) = frame.to_latlon(t.x_m, t.y_m);
        notes.push(format!(
            "target {}: at ({:.2}, {:.2}) m ± {s:.2} m from the positions ({lat:.7}, {lon:.7})",
            k + 1,
            t.x_m,
            t.y_m
        ));
        targets.push(GnssTarget {
            x_m: t.x_m,
            y_m: t.y_m,
            easting_m: frame.origin_e_m + t.x_m,
            northing_m: frame.origin_n_m + t.y_m,
            lat_deg: lat,
            lon_deg: lon,
            position_sigma_m: *s,
            sigma_x_m: t.sigma_x_m.is_finite().then_some(t.sigma_x_m),
            sigma_y_m: t.sigma_y_m.is_finite().then_some(t.sigma_y_m),
        });
    }
    Ok(Some(GnssReport {
        file: path.display().to_string(),
        frame: FrameReport {
            zone: frame.zone.label(),
            epsg: frame.zone.epsg(),
            origin_e_m: frame.origin_e_m,
            origin_n_m: frame.origin_n_m,
        },
        nmea: read.nmea,
        fixes: read.fixes.len(),
        screened: read.screened,
        strips_by_gnss: g.strips.iter().filter(|s| s.by_gnss).count(),
        strips: choice,
        per_strip,
        sigma_m: g.sigma_m.is_finite().then_some(g.sigma_m),
        positions_limit: g.positions_limit,
        pace_fit_rms_m: g.pace_fit_rms_m,
        targets,
        notes,
    }))
}
