//! `positions.csv` in a session: one row per fix, `t,utc_s,lat_deg,lon_deg,e_m,n_m,zone,
//! quality,hdop,sigma_m,date` (t: arrival on the session clock; e/n: UTM in `zone`; date: the
//! UTC date of utc_s, `2026-12-25`, so a file of two days tells them apart; files written
//! before it, of ten columns, still read, each day then taken as the one nearest the row
//! before). Written with the
//! session's habits: append-only, whole rows, handed to the OS at every fix and fsynced at least
//! every second, so a crash loses at most the last second; a failed write is cut back to the
//! last whole row and reported.

use super::{DAY_S, FixClock};
use crate::survey::geo::{LocalFrame, UtmZone, to_utm_in};
use crate::survey::gnss_track::{Fix, FixQuality};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub const POSITIONS_FILE: &str = "positions.csv";
pub const HEADER: &str = "t,utc_s,lat_deg,lon_deg,e_m,n_m,zone,quality,hdop,sigma_m,date";
/// The columns of a file written before the date was: read as they were.
const UNDATED_COLUMNS: usize = 10;
const SYNC_EVERY: Duration = Duration::from_secs(1);
/// Why `positions.csv` must be a regular file, as its refusal says.
pub const POSITIONS_REGULAR: &str = "a session's positions must be a regular file";

#[derive(Debug, thiserror::Error)]
pub enum PositionsError {
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("{path}, line {line}: {reason}")]
    Row {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    /// No regular file (a pipe): said as every session's file is.
    #[error(transparent)]
    NotAFile(#[from] crate::io::session::SessionError),
}

/// Appends fixes to `positions.csv`.
pub struct PositionsWriter {
    file: File,
    path: PathBuf,
    good_len: u64,
    last_sync: Instant,
    /// Rows written since the last fsync.
    unsynced: bool,
    pub rows: u64,
    /// Rows the file held when it was opened (a resumed session's).
    pub rows_before: u64,
    /// The bytes of a last row a crash cut short, cut off when the file was continued.
    pub torn: Option<String>,
}

impl PositionsWriter {
    /// Opens (or continues) `dir/positions.csv`, writing the header into a new file.
    pub fn open(dir: &Path) -> Result<PositionsWriter, PositionsError> {
        let path = dir.join(POSITIONS_FILE);
        let io = |e: std::io::Error| PositionsError::Io {
            path: path.clone(),
            reason: e.to_string(),
        };
        // Looked at before it is opened: a pipe nobody reads is waited on in open() for ever,
        // and no signal ends that wait.
        crate::io::session::SessionError::unless_regular(&path, POSITIONS_REGULAR)?;
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(io)?;
        let mut good_len = file.metadata().map_err(io)?.len();
        let torn = cut_torn_row(&path, good_len).map_err(io)?;
        if let Some(t) = &torn {
            good_len -= t.len() as u64;
        }
        let rows_before = count_rows(&path).map_err(io)?;
        if good_len == 0 {
            file.write_all(format!("{HEADER}\n").as_bytes())
                .map_err(io)?;
            file.sync_all().map_err(io)?;
            good_len = HEADER.len() as u64 + 1;
        }
        Ok(PositionsWriter {
            file,
            path,
            good_len,
            last_sync: Instant::now(),
            unsynced: false,
            rows: 0,
            rows_before,
            torn,
        })
    }

    /// Makes the rows written durable when the last fsync is a second old (the session's
    /// policy: a crash, even of the machine, loses at most the last second).
    pub fn sync_if_due(&mut self) -> Result<(), PositionsError> {
        if self.unsynced && self.last_sync.elapsed() >= SYNC_EVERY {
            self.sync()?;
        }
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one fix's row (its UTM in `zone`, its UTC date `day`, days since 1970, when
    /// known).
    pub fn write(
        &mut self,
        f: &Fix,
        zone: UtmZone,
        day: Option<i64>,
    ) -> Result<(), PositionsError> {
        let row = format_row(f, zone, day);
        let res = self.file.write_all(row.as_bytes()).and_then(|_| {
            if self.last_sync.elapsed() >= SYNC_EVERY {
                self.last_sync = Instant::now();
                self.unsynced = false;
                self.file.sync_data()
            } else {
                self.unsynced = true;
                Ok(())
            }
        });
        match res {
            Ok(()) => {
                self.good_len += row.len() as u64;
                self.rows += 1;
                Ok(())
            }
            Err(e) => {
                // A half row would read as garbage: cut back to the last whole one.
                let _ = self.file.set_len(self.good_len);
                Err(PositionsError::Io {
                    path: self.path.clone(),
                    reason: e.to_string(),
                })
            }
        }
    }

    /// Makes everything written durable.
    pub fn sync(&mut self) -> Result<(), PositionsError> {
        self.last_sync = Instant::now();
        self.unsynced = false;
        self.file.sync_all().map_err(|e| PositionsError::Io {
            path: self.path.clone(),
            reason: e.to_string(),
        })
    }
}

/// Whole rows after the header, streamed (the file is never held whole).
fn count_rows(path: &Path) -> std::io::Result<u64> {
    use std::io::Read;
    let mut f = File::open(path)?;
    let mut buf = vec![0u8; 64 * 1024];
    let mut lines = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        lines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
    }
    Ok(lines.saturating_sub(1))
}

/// Cuts a last row without its newline (a crash mid-write) off `path` of `len` bytes, so rows
/// appended after it stay whole; returns what was cut.
fn cut_torn_row(path: &Path, len: u64) -> std::io::Result<Option<String>> {
    use std::io::{Read, Seek, SeekFrom};
    if len == 0 {
        return Ok(None);
    }
    let mut f = OpenOptions::new().read(true).write(true).open(path)?;
    let from = len.saturating_sub(4096);
    f.seek(SeekFrom::Start(from))?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail)?;
    if tail.last() == Some(&b'\n') {
        return Ok(None);
    }
    let keep = match tail.iter().rposition(|&b| b == b'\n') {
        Some(i) => from + i as u64 + 1,
        None if from == 0 => 0,
        // A "row" of 4 KiB without a newline is no row of this file: leave it for the reader.
        None => return Ok(None),
    };
    let cut = String::from_utf8_lossy(&tail[(keep - from) as usize..]).into_owned();
    f.set_len(keep)?;
    f.sync_all()?;
    Ok(Some(cut))
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// One row; f64's Display reads back to the same number.
pub fn format_row(f: &Fix, zone: UtmZone, day: Option<i64>) -> String {
    let (e, n) = to_utm_in(zone, f.lat_deg, f.lon_deg)
        .map(|u| (u.easting_m, u.northing_m))
        .unwrap_or((f64::NAN, f64::NAN));
    format!(
        "{},{},{},{},{:.4},{:.4},{},{},{},{},{}\n",
        f.t,
        opt(f.utc_s),
        f.lat_deg,
        f.lon_deg,
        e,
        n,
        zone.label(),
        f.quality.as_str(),
        opt(f.hdop),
        opt(f.sigma_m),
        day.map(super::iso_day).unwrap_or_default()
    )
}

fn quality_of(s: &str) -> Option<FixQuality> {
    (0..=8).map(FixQuality::from_gga).find(|q| q.as_str() == s)
}

/// The session clock's time of the last whole row of `dir/positions.csv` (None when there is
/// none, or no file): a resume's clock must go on after it as after the last sample, since
/// fixes are fsynced as they come and a kill can leave a fix later than the last sample kept.
/// A file that is there but cannot be read (no permission, a directory, a link to itself, an
/// I/O error) is an error naming it and why: taken as "no fix", a resume's clock went on after
/// the samples alone and stamped its fixes before the crash's last. Streamed: a day of fixes
/// is never held.
pub fn last_fix_t(dir: &Path) -> Result<Option<f64>, crate::io::session::SessionError> {
    use std::io::BufRead;
    let path = dir.join(POSITIONS_FILE);
    let err = |action: &'static str, e: std::io::Error| crate::io::session::SessionError::Io {
        path: path.clone(),
        action,
        kind: e.kind(),
        reason: e.to_string(),
    };
    let file = match File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(err("open", e)),
    };
    let mut rows = std::io::BufReader::new(file);
    let mut line = Vec::new();
    let mut last = None;
    loop {
        line.clear();
        if rows
            .read_until(b'\n', &mut line)
            .map_err(|e| err("read", e))?
            == 0
        {
            break;
        }
        // A last row a crash cut short (no newline) is not taken: it is cut when the file
        // goes on.
        if line.last() != Some(&b'\n') {
            break;
        }
        let first = line.split(|&b| b == b',').next().unwrap_or_default();
        if let Some(t) = std::str::from_utf8(first)
            .ok()
            .and_then(|s| s.trim().parse::<f64>().ok())
            .filter(|t| t.is_finite())
        {
            last = Some(t);
        }
    }
    Ok(last)
}

/// Reads `positions.csv` into fixes in the local frame `frame` (None: about the first fix),
/// on the clock asked for. A last row cut short by a crash is left out; any other bad row is an
/// error naming its line.
pub fn read_positions(
    path: &Path,
    clock: FixClock,
    frame: Option<LocalFrame>,
) -> Result<(Vec<Fix>, Option<LocalFrame>), PositionsError> {
    read_positions_lined(path, clock, frame).map(|r| (r.fixes, r.frame))
}

/// `positions.csv` read, each fix with its line (for a screening to name it by).
#[derive(Clone, Debug, Default)]
pub struct PositionsRead {
    pub fixes: Vec<Fix>,
    /// The 1-based line of each fix.
    pub lines: Vec<u64>,
    /// The UTC date of each fix (days since 1970), None where its row has none.
    pub days: Vec<Option<i64>>,
    pub frame: Option<LocalFrame>,
}

/// Where undated rows leave their day open: two rows next to each other, one or both without
/// a date, whose times of day either pause an hour or more (the rows after may be of the same
/// day or of any day after it) or go back, the rows after keeping the earlier time (a second
/// recording appended: no date says which day either is).
#[derive(Clone, Debug, PartialEq)]
pub struct UndatedStep {
    /// The two rows' lines and times (s, the clock run on).
    pub from: (u64, f64),
    pub to: (u64, f64),
}

/// Rows after a step back that must run on in order behind it for it to be a second
/// recording, not a stray row or two nor rows shuffled (which the screening judges).
const KEPT_BACK_ROWS: usize = 10;

impl PositionsRead {
    /// The first place undated rows leave their day open ([`UndatedStep`]); None when every
    /// such place has its dates, or there is none.
    pub fn first_undated_step(&self) -> Option<UndatedStep> {
        let f = &self.fixes;
        (1..f.len()).find_map(|i| {
            let undated = self.days[i - 1].is_none() || self.days[i].is_none();
            let step_s = f[i].t - f[i - 1].t;
            let paused = step_s >= super::MAX_PAUSE_ACROSS_DAYS_S;
            // Back by more than a second, and the rows after run on in order from there,
            // behind it: a second recording, not a stray row nor a shuffle (a second recording
            // of fewer rows, at the end, is left to the screening).
            let after = f.get(i..=i + KEPT_BACK_ROWS).unwrap_or_default();
            let back_kept = step_s < -1.0
                && !after.is_empty()
                && after.iter().all(|n| n.t < f[i - 1].t)
                && after.windows(2).all(|w| w[1].t >= w[0].t);
            (undated && (paused || back_kept)).then(|| UndatedStep {
                from: (self.lines[i - 1], f[i - 1].t),
                to: (self.lines[i], f[i].t),
            })
        })
    }
}

/// [`read_positions`], each fix with its line and date; on the receiver's UTC clock the time
/// runs on across midnight: by the rows' dates where they have them (two days at the same
/// times are two days, in order), else each UTC taken as the day's nearest the fix before it.
pub fn read_positions_lined(
    path: &Path,
    clock: FixClock,
    frame: Option<LocalFrame>,
) -> Result<PositionsRead, PositionsError> {
    let bytes = std::fs::read(path).map_err(|e| PositionsError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    // Bytes that are not text are named by their line, not as "stream did not contain valid UTF-8".
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        PositionsError::Row {
            path: path.to_path_buf(),
            line: e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1,
            reason: format!(
                "bytes that are not UTF-8 text (byte {} of the file)",
                at + 1
            ),
        }
    })?;
    let mut frame = frame;
    let mut out = Vec::new();
    let mut line_of = Vec::new();
    let mut days = Vec::new();
    // The day the UTC clock's 0 s is midnight of, once a row gave a date.
    let mut base_day: Option<i64> = None;
    let lines: Vec<&str> = text.lines().collect();
    let ends_whole = text.ends_with('\n');
    let mut last_t: Option<f64> = None;
    for (i, line) in lines.iter().enumerate() {
        // A BOM before the first line (a file saved by a Windows editor) is no part of it.
        let line: &str = if i == 0 {
            crate::io::session::header::without_bom(line)
        } else {
            line
        };
        if i == 0 && line.starts_with("t,") || line.trim().is_empty() {
            continue;
        }
        let last_cut = i + 1 == lines.len() && !ends_whole;
        match parse_row(line, clock, &mut frame) {
            Ok(Some((mut f, day))) => {
                if clock == FixClock::Utc {
                    f.t = match day {
                        Some(d) => {
                            let base = *base_day.get_or_insert_with(|| {
                                // Undated rows before it ran on to a day: it is that day.
                                let run_on =
                                    last_t.map_or(0.0, |l| day_nearest(f.t, Some(l)) - f.t);
                                d - (run_on / DAY_S).round() as i64
                            });
                            (d - base) as f64 * DAY_S + f.t
                        }
                        None => day_nearest(f.t, last_t),
                    };
                    last_t = Some(f.t).filter(|t| t.is_finite());
                }
                out.push(f);
                line_of.push(i as u64 + 1);
                days.push(day);
            }
            Ok(None) => {}
            Err(_) if last_cut => {}
            Err(reason) => {
                return Err(PositionsError::Row {
                    path: path.to_path_buf(),
                    line: i + 1,
                    reason,
                });
            }
        }
    }
    Ok(PositionsRead {
        fixes: out,
        lines: line_of,
        days,
        frame,
    })
}

/// A UTC of the day `utc_s` on the clock that runs on from `last_t` (None: the first): the
/// day whose `utc_s` is nearest it, so a walk past midnight runs on and a stray time is still
/// stray.
pub fn day_nearest(utc_s: f64, last_t: Option<f64>) -> f64 {
    match last_t {
        Some(l) if utc_s.is_finite() => utc_s + DAY_S * ((l - utc_s) / DAY_S).round(),
        _ => utc_s,
    }
}

/// How far a row's e_m/n_m may lie from its lat_deg/lon_deg projected, m: they are written
/// to 0.1 mm from the same numbers, so only an edit moves them a metre.
const UTM_COPY_TOLERANCE_M: f64 = 1.0;

/// The positions come from lat_deg/lon_deg; e_m/n_m are their copy in `zone`. A row whose
/// copy disagrees (an edit, a tool that rewrote one pair) is refused rather than mapped by the
/// pair the reader did not look at, without a word. Empty or unprojectable copies are passed
/// over (the writer leaves NaN when a fix falls outside its zone).
fn check_utm_copy(
    e_m: Option<f64>,
    n_m: Option<f64>,
    zone: &str,
    lat: f64,
    lon: f64,
) -> Result<(), String> {
    let (Some(e), Some(n), Some(z)) = (e_m, n_m, UtmZone::parse(zone)) else {
        return Ok(());
    };
    let Ok(u) = to_utm_in(z, lat, lon) else {
        return Ok(());
    };
    let off_m = (u.easting_m - e).hypot(u.northing_m - n);
    if off_m.is_finite() && off_m > UTM_COPY_TOLERANCE_M {
        return Err(format!(
            "e_m,n_m {e:.2},{n:.2} lie {off_m:.0} m from lat_deg,lon_deg {lat},{lon} in zone \
             {zone} ({:.2},{:.2}): the row was edited? the positions are taken from lat/lon",
            u.easting_m, u.northing_m
        ));
    }
    Ok(())
}

/// One row: its fix, and its UTC date (days since 1970) when it has one.
fn parse_row(
    line: &str,
    clock: FixClock,
    frame: &mut Option<LocalFrame>,
) -> Result<Option<(Fix, Option<i64>)>, String> {
    let c: Vec<&str> = line.split(',').collect();
    let columns = HEADER.split(',').count();
    if c.len() != columns && c.len() != UNDATED_COLUMNS {
        return Err(format!(
            "{} fields, {columns} expected ({HEADER}; or {UNDATED_COLUMNS}, without the date)",
            c.len()
        ));
    }
    let day = match c.get(UNDATED_COLUMNS).map(|d| d.trim()) {
        None | Some("") => None,
        Some(d) => Some(
            super::day_of_iso(d)
                .ok_or_else(|| format!("date '{d}' is no date (yyyy-mm-dd, UTC)"))?,
        ),
    };
    let num = |i: usize, name: &str| -> Result<Option<f64>, String> {
        if c[i].is_empty() {
            return Ok(None);
        }
        c[i].parse::<f64>()
            .map(Some)
            .map_err(|_| format!("{name} '{}' is not a number", c[i]))
    };
    let t = num(0, "t")?.ok_or("no t")?;
    let utc_s = num(1, "utc_s")?;
    let lat = num(2, "lat_deg")?.ok_or("no lat_deg")?;
    let lon = num(3, "lon_deg")?.ok_or("no lon_deg")?;
    let quality = quality_of(c[7]).ok_or_else(|| format!("quality '{}' unknown", c[7]))?;
    check_utm_copy(num(4, "e_m")?, num(5, "n_m")?, c[6], lat, lon)?;
    if frame.is_none() {
        *frame = LocalFrame::about(lat, lon).ok();
    }
    let Some(fr) = frame else {
        return Err(format!("{lat},{lon} is no place"));
    };
    let (x, y) = fr.to_local(lat, lon).map_err(|e| e.to_string())?;
    let t = match clock {
        FixClock::Arrival => t,
        FixClock::Utc => match utc_s {
            Some(u) => u,
            None => return Ok(None),
        },
    };
    Ok(Some((
        Fix {
            t,
            utc_s,
            lat_deg: lat,
            lon_deg: lon,
            x_m: x,
            y_m: y,
            quality,
            hdop: num(8, "hdop")?,
            sigma_m: num(9, "sigma_m")?,
        },
        day,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seen: a positions.csv that could not be read (a directory, a link to itself, no
    /// permission) was "no fix", so a resume's clock went on after the samples alone, the
    /// fixes ignored. It is an error naming the file and why; a missing file is no fix.
    #[test]
    fn an_unreadable_positions_file_is_an_error_naming_it_not_no_fix() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(POSITIONS_FILE);
        // A link to itself: its metadata cannot be had either, so nothing before it refused it.
        std::os::unix::fs::symlink(&path, &path).unwrap();
        let e = crate::io::session::last_recorded_t(dir.path(), Some(4.0))
            .expect_err("a positions.csv that cannot be read is no 'no fix'")
            .to_string();
        assert!(
            e.contains(&path.display().to_string()) && e.contains("symbolic links"),
            "{e}"
        );
        // A directory where the file should be: read, it says so (the session's readers
        // refuse it by its kind before they get here; this reader does not lean on that).
        std::fs::remove_file(&path).unwrap();
        std::fs::create_dir(&path).unwrap();
        let e = last_fix_t(dir.path()).expect_err("a directory").to_string();
        assert!(
            e.contains(&path.display().to_string()) && e.contains("directory"),
            "{e}"
        );
    }

    /// A row's UTC date is written and read back; rows of a file written before the date
    /// column (ten fields) read as before, undated; a date that is no date is refused by its
    /// line. On the UTC clock the dates run the time on (two days at the same times are a day
    /// apart), and undated rows around a pause of an hour or more are found by their lines.
    #[test]
    fn the_date_column_is_written_read_back_and_runs_the_clock_on() {
        use crate::survey::geo::LocalFrame;
        let dir = tempfile::tempdir().unwrap();
        let frame = LocalFrame::about(59.8586, 17.6389).unwrap();
        let fix = |utc: f64| Fix {
            t: utc - 36_000.0,
            utc_s: Some(utc),
            lat_deg: 59.8586,
            lon_deg: 17.6389,
            x_m: 0.0,
            y_m: 0.0,
            quality: FixQuality::RtkFixed,
            hdop: Some(0.7),
            sigma_m: Some(0.02),
        };
        let mut w = PositionsWriter::open(dir.path()).unwrap();
        let day = 20_812; // 2026-12-25
        w.write(&fix(36_000.0), frame.zone, Some(day)).unwrap();
        w.write(&fix(36_000.2), frame.zone, Some(day + 1)).unwrap();
        w.write(&fix(36_000.4), frame.zone, None).unwrap();
        w.sync().unwrap();
        let path = dir.path().join(POSITIONS_FILE);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(&format!("{HEADER}\n")), "{text}");
        assert!(
            text.lines().nth(1).unwrap().ends_with(",2026-12-25"),
            "{text}"
        );
        // An older row of ten fields among them.
        let old_row = "4.0,36004.0,59.8586,17.6389,,,33V,rtk-fixed,0.7,0.02\n";
        std::fs::write(&path, format!("{text}{old_row}")).unwrap();
        let r = read_positions_lined(&path, FixClock::Utc, Some(frame)).unwrap();
        assert_eq!(r.days, [Some(day), Some(day + 1), None, None]);
        let t: Vec<f64> = r.fixes.iter().map(|f| f.t).collect();
        assert_eq!(
            t,
            [
                36_000.0,
                86_400.0 + 36_000.2,
                86_400.0 + 36_000.4,
                86_400.0 + 36_004.0
            ]
        );
        assert_eq!(r.first_undated_step(), None);
        let r = read_positions_lined(&path, FixClock::Arrival, Some(frame)).unwrap();
        assert!(
            (r.fixes[1].t - 0.2).abs() < 1e-9,
            "the session's clock is the arrival's"
        );
        // A pause of two hours between undated rows.
        std::fs::write(
            &path,
            format!(
                "{HEADER}\n{}{}",
                format_row(&fix(36_000.0), frame.zone, None),
                format_row(&fix(43_200.0), frame.zone, None)
            ),
        )
        .unwrap();
        let r = read_positions_lined(&path, FixClock::Utc, Some(frame)).unwrap();
        let step = r.first_undated_step().expect("a pause of two hours");
        assert_eq!((step.from, step.to), ((2, 36_000.0), (3, 43_200.0)));
        std::fs::write(
            &path,
            format!(
                "{HEADER}\n{}",
                format_row(&fix(36_000.0), frame.zone, None).replace(",\n", ",2026-02-30\n")
            ),
        )
        .unwrap();
        let e = read_positions_lined(&path, FixClock::Utc, Some(frame))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: date '2026-02-30' is no date"), "{e}");
    }

    /// Seen under load: a receiver's session killed, then resumed, got fixes stamped before the
    /// crash's last fix (the clock went on after the last sample kept, and the fixes, fsynced
    /// as they come, ran later). The resume's clock takes the last whole fix's time too.
    #[test]
    fn the_last_whole_fix_time_is_read_and_a_torn_row_is_not() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(last_fix_t(dir.path()), Ok(None), "no positions.csv");
        let path = dir.path().join(POSITIONS_FILE);
        std::fs::write(&path, format!("{HEADER}\n")).unwrap();
        assert_eq!(last_fix_t(dir.path()), Ok(None), "header only");
        let row = |t: f64| format!("{t},1000.5,59.8,17.6,1.0,2.0,33V,rtk,0.8,0.02\n");
        std::fs::write(&path, format!("{HEADER}\n{}{}", row(12.2), row(12.4))).unwrap();
        assert_eq!(last_fix_t(dir.path()), Ok(Some(12.4)));
        std::fs::write(
            &path,
            format!("{HEADER}\n{}{}13.1,100", row(12.2), row(12.4)),
        )
        .unwrap();
        assert_eq!(
            last_fix_t(dir.path()),
            Ok(Some(12.4)),
            "a torn last row is not taken"
        );
    }
}
