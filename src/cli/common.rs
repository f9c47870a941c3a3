//! Options and helpers the file-reading subcommands share.

use crate::io::readers::{RateFrom, ReadOptions, Recording, read_recording};
use crate::profile::{SensorProfile, Units};
use anyhow::Context;
use std::path::{Path, PathBuf};

pub use crate::calib::field::{DEFAULT_DECLINATION_DEG, DEFAULT_INCLINATION_DEG};

/// How to read input files.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct InputArgs {
    /// Units of the field columns: nT, uT, mG, G, V or counts (default: the calibration's,
    /// else the sensor profile's). Counts are scaled to nT by a known field (--field, or the
    /// WMM's for --lat/--lon/--date); other units are checked against an Earth field.
    #[arg(long, value_name = "UNIT")]
    pub units: Option<Units>,
    /// Names of the x, y, z columns, e.g. `mx,my,mz`.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_columns)]
    pub columns: Option<ColumnNames>,
    /// Sample rate, Hz: a file without a time column is stamped at it (default: the profile's);
    /// `map` and `grid` also take it as the survey's rate where the times give another.
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ColumnNames(pub [String; 3]);

fn parse_columns(s: &str) -> Result<ColumnNames, String> {
    let parts: Vec<String> = s.split(',').map(|p| p.trim().to_string()).collect();
    match <[String; 3]>::try_from(parts) {
        Ok(c) if c.iter().all(|n| !n.is_empty()) => Ok(ColumnNames(c)),
        _ => Err(format!(
            "--columns needs three names separated by commas, got '{s}'"
        )),
    }
}

impl InputArgs {
    /// The read options where a calibration is applied: its units (those of the readings it
    /// was fitted on) are the default before the sensor profile's; counts read with a
    /// calibration not fitted on counts (or the other way about) are refused, since its matrix
    /// would scale them wrongly by the sensor's sensitivity. A calibration that cannot be read
    /// is left to the command's own reading of it, which names the fault.
    pub fn read_options_for(
        &self,
        profile: &SensorProfile,
        calibration: Option<&Path>,
    ) -> anyhow::Result<ReadOptions> {
        let fitted_on = calibration.and_then(calibration_units);
        let mut options = self.read_options(profile)?;
        if self.units.is_none()
            && let Some(u) = fitted_on
        {
            options.units = u;
        }
        if let (Some(u), Some(path)) = (fitted_on, calibration)
            && u.is_physical() != options.units.is_physical()
        {
            anyhow::bail!(
                "{} was fitted on readings in {u}; these are read as {}: a calibration scales counts to nT only when fitted on counts (give --units {u}, or calibrate on these readings)",
                path.display(),
                options.units
            );
        }
        Ok(options)
    }

    pub fn read_options(&self, profile: &SensorProfile) -> anyhow::Result<ReadOptions> {
        if let Some(r) = self.rate
            && !(r.is_finite() && r > 0.0)
        {
            anyhow::bail!(
                "--rate must be a positive number of Hz, got {}",
                crate::echo::Num(r)
            );
        }
        Ok(ReadOptions {
            units: self.units.unwrap_or(profile.units),
            scaling_mv_per_ut: profile.scaling_mv_per_ut,
            columns: self.columns.clone().map(|c| c.0),
            rate_hz: self.rate,
            default_rate_hz: profile.default_rate_hz,
        })
    }
}

/// Reads one file, printing every refused row (up to a limit) to stderr with its line number,
/// and notes on how it was read (a preamble skipped, a rate assumed).
pub fn read_reporting(path: &Path, options: &ReadOptions) -> anyhow::Result<Recording> {
    let rec = read_recording(path, options)?;
    report_reading(&rec, options);
    Ok(rec)
}

/// What [`read_reporting`] tells of a recording read: the notes, the refused rows, the time
/// faults.
pub fn report_reading(rec: &Recording, options: &ReadOptions) {
    report_reading_notes(rec, options);
    report_bad_rows(rec);
    report_time_faults(rec);
}

/// As [`read_reporting`], then the readings' units checked: their typical |B| must be an Earth
/// field (or near `expected_nt`, a field the run names), else the run is refused with the unit
/// they are likely in.
pub fn read_checked(
    path: &Path,
    options: &ReadOptions,
    expected_nt: Option<f64>,
) -> anyhow::Result<Recording> {
    let rec = read_reporting(path, options)?;
    check_units(&rec, options, expected_nt)?;
    Ok(rec)
}

/// What the user should know of how a file was read: the preamble lines skipped before its
/// header, and the rate its rows were stamped at when it has no time column (with the flag
/// that sets it, unless `--rate` already did).
pub(super) fn report_reading_notes(rec: &Recording, options: &ReadOptions) {
    if rec.preamble_lines > 0 {
        let plural = if rec.preamble_lines == 1 { "" } else { "s" };
        eprintln!(
            "note: {}: skipped {} preamble line{plural} before the header",
            rec.path.display(),
            rec.preamble_lines
        );
    }
    if options.units == Units::Counts {
        eprintln!(
            "note: {}: readings in counts: raw figures are in counts, corrected ones in nT (scaled by the known field)",
            rec.path.display()
        );
    }
    if !rec.has_time {
        let hint = match rec.assumed_rate_from {
            RateFrom::Flag => "as --rate says",
            RateFrom::File => "as the file's header says",
            RateFrom::Profile => "the sensor profile's rate (set --rate)",
            RateFrom::Guess => "(set --rate)",
        };
        eprintln!(
            "note: {} has no time column: rows were stamped at {} Hz {hint}; the turn rate and the averaged figures assume it",
            rec.path.display(),
            rec.assumed_rate_hz.unwrap_or(1.0)
        );
    }
}

/// Readings the typical |B| is the median of, at most (about).
pub const TYPICAL_POINTS: usize = 200_000;

/// Refuses a recording whose readings are not in the units assumed (see
/// [`crate::calib::units`]), naming the file and the likely unit; or whose one axis is in
/// another unit than the other two ([`crate::calib::axis_units`]). Judged on a thinned set
/// of a long recording (the checks' bounds are factors of units apart: a copy of every
/// reading would be 24 bytes a sample).
pub fn check_units(
    rec: &Recording,
    options: &ReadOptions,
    expected_nt: Option<f64>,
) -> anyhow::Result<()> {
    let picks: Vec<[f64; 3]> = crate::calib::thin::thinned(rec.samples.len(), TYPICAL_POINTS)
        .map(|i| rec.samples[i].raw)
        .collect();
    check_units_on(&picks, &rec.path, options, expected_nt)
}

/// [`check_units`] of the readings `picks` (`thin::thinned(n, TYPICAL_POINTS)` of a
/// recording's, or a streamed file's same picks): the typical |B| is their median (so a few
/// glitches, or a reading near f64's limit, do not decide it), then each axis against the
/// other two.
pub fn check_units_on(
    picks: &[[f64; 3]],
    path: &Path,
    options: &ReadOptions,
    expected_nt: Option<f64>,
) -> anyhow::Result<()> {
    let m: Vec<f64> = picks.iter().map(|&h| crate::sample::norm3(h)).collect();
    check_units_of(
        crate::numeric::robust::median(&m),
        path,
        options,
        expected_nt,
    )?;
    // Counts are scaled per axis by the fit itself; the units of a physical reading are the
    // same for all three axes, so one a power of ten off the others is a wrong column.
    if options.units.is_physical() {
        crate::calib::axis_units::check_axis_units(picks)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// [`check_units`] of a recording whose typical |B| (the median over
/// `thin::thinned(n, TYPICAL_POINTS)`) is `typical_nt` (a streamed file's).
pub fn check_units_of(
    typical_nt: f64,
    path: &Path,
    options: &ReadOptions,
    expected_nt: Option<f64>,
) -> anyhow::Result<()> {
    let factor = options.units.to_nt_factor(options.scaling_mv_per_ut)?;
    crate::calib::units::check_units(typical_nt, options.units, factor, expected_nt)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// The field a spin's units are judged against, nT (a field the run names: `--field` or the
/// WMM's), refusing counts without one: they are scaled to nT by it.
pub fn spin_units_field(
    options: &ReadOptions,
    normalize: &crate::calib::Normalize,
) -> anyhow::Result<Option<f64>> {
    let known = match normalize {
        crate::calib::Normalize::Field(f) => Some(*f),
        _ => None,
    };
    if !options.units.is_physical() && known.is_none() {
        anyhow::bail!("{}", crate::calib::units::UnitsRefused::CountsNeedField);
    }
    Ok(known)
}

/// Says, by line, where a recording's time jumps, runs backwards or is not a number: the turn
/// rate, the smear estimate and the averaged figures assume a steady clock (at most ten shown).
pub(super) fn report_time_faults(rec: &Recording) {
    let faults = crate::io::time_rows::time_faults(rec);
    report_time_faults_of(&rec.path, &faults, faults.len());
}

/// As [`report_time_faults`], of `shown`, the first of `total` faults (a streamed file keeps
/// only the first few).
pub(super) fn report_time_faults_of(path: &Path, shown: &[String], total: usize) {
    let lines = shown
        .iter()
        .map(|f| format!("{f} (the turn rate and averaged figures near it are not to be trusted)"));
    warn_first_then_count(path, lines, total, SHOWN_TIME_FAULTS, "time faults");
}

/// Prints the first `shown_at_most` of `lines` as warnings, then how many more of `total` there
/// were (`more_what`: "rows left out"), so a file with a million faults says ten and a count.
fn warn_first_then_count(
    path: &Path,
    lines: impl Iterator<Item = String>,
    total: usize,
    shown_at_most: usize,
    more_what: &str,
) {
    for line in lines.take(shown_at_most) {
        eprintln!("warning: {line}");
    }
    if total > shown_at_most {
        eprintln!(
            "warning: {}: {} more {more_what}",
            path.display(),
            total - shown_at_most
        );
    }
}

/// Time faults printed by line (the rest counted).
pub(super) const SHOWN_TIME_FAULTS: usize = 10;

/// Reads a survey recording: as [`read_checked`], with its times settled first (rows off the
/// time track left out and named by line, breaks closed or kept as `breaks` says: kept for a
/// survey placed by GNSS). Returns the notes on the breaks, for the command's report; the rows
/// left out are printed with the other refused rows.
pub fn read_survey(
    path: &Path,
    options: &ReadOptions,
    breaks: crate::io::time_rows::Breaks,
) -> anyhow::Result<(Recording, Vec<String>)> {
    let mut rec = read_recording(path, options)?;
    let settled = crate::io::time_rows::settle_times_with(&mut rec, breaks);
    report_reading_notes(&rec, options);
    report_bad_rows(&rec);
    if rec.samples.is_empty() {
        anyhow::bail!("{}: no rows left with a time on the track", path.display());
    }
    check_units(&rec, options, None)?;
    Ok((rec, settled.breaks))
}

pub fn report_bad_rows(rec: &Recording) {
    report_bad_rows_of(&rec.path, &rec.bad_rows, rec.bad_rows.len());
}

/// The rows left out, of `shown`, the first of `total` (a streamed file keeps only the first).
pub(super) fn report_bad_rows_of(path: &Path, shown: &[crate::io::readers::BadRow], total: usize) {
    let lines = shown
        .iter()
        .map(|b| format!("{}:{}: {} (row left out)", path.display(), b.line, b.reason));
    warn_first_then_count(path, lines, total, SHOWN_BAD_ROWS, "rows left out");
}

/// Refused rows printed by line (the rest counted).
pub(super) const SHOWN_BAD_ROWS: usize = 10;

/// The units a calibration profile says its fit was made on, quietly (`None` when it does not
/// say, or cannot be read: its reader reports that).
fn calibration_units(path: &Path) -> Option<Units> {
    let text = std::fs::read_to_string(path).ok()?;
    crate::calib::profile_check::check_profile(&text, "")
        .ok()?
        .calibration
        .units
}

/// Reads a calibration profile, checked (a profile that cannot be a correction is refused by
/// file and field); its warnings (unknown keys, a newer version) go to stderr.
pub fn read_calibration(path: &Path) -> anyhow::Result<crate::calib::Calibration> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read calibration {}", path.display()))?;
    let checked = crate::calib::profile_check::check_profile(&text, &path.display().to_string())?;
    for w in &checked.warnings {
        eprintln!("warning: {w}");
    }
    Ok(checked.calibration)
}

/// The moving-average window of the averaged quality figures (`calibrate`, `evaluate`).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct AverageArgs {
    /// Moving-average window for the averaged figures, s.
    #[arg(
        long,
        default_value_t = 0.1,
        value_name = "S",
        allow_negative_numbers = true
    )]
    pub window: f64,
}

impl AverageArgs {
    /// The window, s, once checked: zero (no average) or a positive number.
    pub fn window_s(&self) -> anyhow::Result<f64> {
        let w = self.window;
        if !(w.is_finite() && w >= 0.0) {
            anyhow::bail!(
                "--window must be zero or a positive number of seconds, got {}",
                crate::echo::Num(w)
            );
        }
        Ok(w)
    }
}

/// The sensor profile a command names: one of the user's own in the data directory when there
/// is one, else a shipped profile or a path.
pub fn sensor_profile(
    data: Option<&crate::io::store::DataDir>,
    name_or_path: &str,
) -> anyhow::Result<SensorProfile> {
    Ok(match data {
        Some(d) => crate::io::store::resolve_sensor_in(d, name_or_path)?,
        None => crate::io::profiles::resolve_sensor(name_or_path)?,
    })
}

/// The file a `--sensor` names, when it is one (a user's profile in the data dir, or a path; a
/// shipped profile is built in): an input like the recordings, never to be written over.
pub fn sensor_profile_file(data_dir: Option<&Path>, name_or_path: &str) -> Option<PathBuf> {
    let data = crate::io::store::DataDir::resolve(data_dir).ok();
    if let Some(p) = data.and_then(|d| crate::io::store::user_profile_path(&d, name_or_path)) {
        return Some(p);
    }
    if crate::io::profiles::shipped(name_or_path).is_some() {
        return None;
    }
    let p = Path::new(name_or_path);
    p.exists().then(|| p.to_path_buf())
}

/// `map` and `grid` read a survey more than once (its layout is looked at, then its rows are
/// read; a large one in two passes): from a pipe or a FIFO the first look would take the head
/// of the survey away from the reading. Refused, naming the input, before anything is opened.
pub(super) fn refuse_a_pipe_as_survey(path: &Path, command: &str) -> anyhow::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() && !m.is_dir() => anyhow::bail!(
            "{}: a pipe or FIFO (or a device): {command} reads a survey more than once; save it to a file and {command} that",
            path.display()
        ),
        _ => Ok(()),
    }
}

/// Checks a run's outputs before anything is read: none is one of its inputs (writing it would
/// destroy the recording, calibration or profile the run is made from) or a session's own
/// recording, no two are one file, and each can be made. When one is standard output, the
/// run's report goes to stderr so the data on stdout stays clean. Also starts removing
/// temporaries on SIGINT/SIGTERM.
pub fn check_outputs(outputs: &[Option<&Path>], inputs: &[&Path]) -> anyhow::Result<()> {
    use crate::io::output;
    let outputs: Vec<&Path> = outputs.iter().flatten().copied().collect();
    output::refuse_repeated_outputs(&outputs)?;
    for out in &outputs {
        output::refuse_input_as_output(out, inputs)?;
        output::refuse_session_recording(out)?;
        output::refuse_unmakeable(out)?;
    }
    if outputs.iter().any(|o| o.as_os_str() == "-") {
        super::report_to_stderr();
    }
    // Best effort: without the handler a signal leaves a temporary for the next write to sweep.
    let _ = output::remove_temporaries_on_signals();
    Ok(())
}

/// How far the corrected |B| may be from the calibration's field before the calibration is
/// refused for the recording (a factor): beyond it the readings are in other units or from
/// another sensor (a counts profile on nT readings gives 1.8 M nT), and every figure would be
/// meaningless. Within 10 % it is taken without a word; between, it is a warning.
const MISMATCH_REFUSED_FACTOR: f64 = 2.0;
const MISMATCH_WARNED_FRACTION: f64 = 0.1;

/// Whether a calibration fits a recording: refused when its corrected |B| (median of a thinned
/// set) is off the calibration's field by more than [`MISMATCH_REFUSED_FACTOR`]; the warnings
/// otherwise (a milder mismatch, a profile saved as a poor or forced fit).
pub fn calibration_fits(
    cal: &crate::calib::Calibration,
    rec: &Recording,
) -> anyhow::Result<Vec<String>> {
    let mut warnings = Vec::new();
    let c = cal.correction();
    let stride = (rec.samples.len() / 20_000).max(1);
    let mags: Vec<f64> = rec
        .samples
        .iter()
        .step_by(stride)
        .map(|s| c.magnitude_nt(s.raw))
        .filter(|m| m.is_finite())
        .collect();
    let m = crate::numeric::robust::median(&mags);
    let field_nt = cal.field_nt;
    if m.is_finite() && field_nt > 0.0 {
        let ratio = m / field_nt;
        let text = format!(
            "{}: corrected |B| is {m:.0} nT, the calibration's field {field_nt:.0} nT",
            rec.path.display()
        );
        if !(1.0 / MISMATCH_REFUSED_FACTOR..=MISMATCH_REFUSED_FACTOR).contains(&ratio) {
            anyhow::bail!(
                "the calibration does not fit this recording: {text} (readings in other units than the calibration's {}, or another sensor? pass --units, or the calibration of this sensor); nothing was written",
                cal.units.map_or("nT".to_string(), |u| u.to_string())
            );
        }
        if (ratio - 1.0).abs() > MISMATCH_WARNED_FRACTION {
            warnings.push(format!(
                "the calibration does not match this recording: {text} (wrong sensor, units or calibration file?)"
            ));
        }
    }
    if cal.fit_quality.starts_with("poor") || cal.fit_quality.contains("forced") {
        warnings.push(format!(
            "the calibration was saved as \"{}\": its figures may not hold",
            cal.fit_quality
        ));
    }
    Ok(warnings)
}
