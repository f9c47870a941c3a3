//! The user's data directory: sensor profiles of their own, calibration profiles per sensor
//! serial with their whole history, and sessions.
//!
//! ```text
//! DATA/profiles/<name>.toml                     sensor profiles (found before the shipped ones)
//! DATA/calibrations/<serial>/<created>.toml     every calibration ever accepted; the newest is used
//! DATA/sessions/<created>/                      sessions (see io::session)
//! ```
//! DATA is `--data-dir`, else `$FLUXMAP_DATA`, else the platform's data directory for fluxmap.
//! Every file here is written atomically: a crash or a full disk leaves the old file whole.

use crate::calib::Calibration;
use crate::io::profiles::{SHIPPED, resolve_sensor};
use crate::profile::{ProfileError, SensorProfile};
use std::path::{Path, PathBuf};

/// The environment variable that overrides the data directory.
pub const DATA_ENV: &str = "FLUXMAP_DATA";

/// A store that cannot be read or written; names the file and the reason.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: cannot {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
    #[error(
        "no data directory: the platform has none for this user; give --data-dir or set {DATA_ENV}"
    )]
    NoDataDir,
    #[error(transparent)]
    Profile(#[from] ProfileError),
}

impl StoreError {
    fn io(path: &Path, action: &'static str, source: std::io::Error) -> StoreError {
        StoreError::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }
}

/// The root of the user's data.
#[derive(Clone, Debug, PartialEq)]
pub struct DataDir {
    root: PathBuf,
}

impl DataDir {
    /// `override_dir` (from `--data-dir`), else `$FLUXMAP_DATA`, else the platform data dir.
    pub fn resolve(override_dir: Option<&Path>) -> Result<DataDir, StoreError> {
        if let Some(d) = override_dir {
            return Ok(DataDir::at(d));
        }
        if let Some(d) = std::env::var_os(DATA_ENV).filter(|d| !d.is_empty()) {
            return Ok(DataDir::at(Path::new(&d)));
        }
        directories::ProjectDirs::from("", "", "fluxmap")
            .map(|p| DataDir::at(p.data_dir()))
            .ok_or(StoreError::NoDataDir)
    }

    pub fn at(root: &Path) -> DataDir {
        DataDir {
            root: root.to_path_buf(),
        }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn profiles_dir(&self) -> PathBuf {
        self.root.join("profiles")
    }

    pub fn calibrations_dir(&self) -> PathBuf {
        self.root.join("calibrations")
    }

    pub fn sessions_dir(&self) -> PathBuf {
        self.root.join("sessions")
    }

    /// The directory for a new session created at `created_utc`.
    pub fn new_session_dir(&self, created_utc: &str) -> PathBuf {
        let base = self.sessions_dir().join(path_stamp(created_utc));
        first_free(&base, "")
    }

    /// The directory of one sensor's calibrations (one per serial: see `serial_names`).
    pub fn calibration_dir(&self, serial: &str) -> PathBuf {
        self.calibrations_dir()
            .join(super::serial_names::serial_dir_name(serial))
    }

    /// Where fluxmap before one-to-one names kept `serial`'s calibrations (shared by serials
    /// that differ only in characters it replaced by `_`), when that is another directory.
    fn legacy_calibration_dir(&self, serial: &str) -> Option<PathBuf> {
        let old = self.calibrations_dir().join(safe_component(serial));
        (old != self.calibration_dir(serial)).then_some(old)
    }
}

/// Where a sensor profile came from.
#[derive(Clone, Debug, PartialEq)]
pub enum ProfileOrigin {
    Shipped,
    User(PathBuf),
}

/// A sensor profile found in the store.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorEntry {
    /// The short name to give `--sensor`.
    pub name: String,
    pub profile: SensorProfile,
    pub origin: ProfileOrigin,
}

/// A sensor profile by short name: the user's `DATA/profiles/<name>.toml` first, then the
/// shipped profiles, then `name_or_path` as a path.
pub fn resolve_sensor_in(
    data: &DataDir,
    name_or_path: &str,
) -> Result<SensorProfile, ProfileError> {
    if let Some(path) = user_profile_path(data, name_or_path) {
        let text = std::fs::read_to_string(&path).map_err(|e| ProfileError::Parse {
            source_name: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let name = path.display().to_string();
        return SensorProfile::from_toml_str(&text, &name).map_err(|e| match e {
            ProfileError::Field { .. } => ProfileError::Parse {
                source_name: name.clone(),
                reason: e.to_string(),
            },
            other => other,
        });
    }
    resolve_sensor(name_or_path)
}

/// The TOML text of a sensor profile and where it is, for `profiles show`.
pub fn sensor_profile_text(
    data: &DataDir,
    name_or_path: &str,
) -> Result<(String, ProfileOrigin), StoreError> {
    if let Some(path) = user_profile_path(data, name_or_path) {
        let text = std::fs::read_to_string(&path).map_err(|e| StoreError::io(&path, "read", e))?;
        return Ok((text, ProfileOrigin::User(path)));
    }
    if let Some((_, text)) = SHIPPED.iter().find(|(n, _)| *n == name_or_path) {
        return Ok((text.to_string(), ProfileOrigin::Shipped));
    }
    let path = Path::new(name_or_path);
    // Validates it too, so `show` refuses what `--sensor` would refuse.
    resolve_sensor(name_or_path)?;
    let text = std::fs::read_to_string(path).map_err(|e| StoreError::io(path, "read", e))?;
    Ok((text, ProfileOrigin::User(path.to_path_buf())))
}

pub fn user_profile_path(data: &DataDir, name: &str) -> Option<PathBuf> {
    let plain = !name.is_empty() && name == safe_component(name) && !name.ends_with(".toml");
    let path = data.profiles_dir().join(format!("{name}.toml"));
    (plain && path.is_file()).then_some(path)
}

/// A file of the store that could not be used (listed, not fatal).
#[derive(Clone, Debug, PartialEq)]
pub struct StoreProblem {
    pub path: PathBuf,
    pub reason: String,
}

/// The user's sensor profiles (shadowing shipped ones of the same name) and the shipped ones.
pub fn list_sensors(data: &DataDir) -> (Vec<SensorEntry>, Vec<StoreProblem>) {
    let mut entries = Vec::new();
    let mut problems = Vec::new();
    for path in toml_files(&data.profiles_dir(), &mut problems) {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        match std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|t| {
                SensorProfile::from_toml_str(&t, &path.display().to_string())
                    .map_err(|e| e.to_string())
            }) {
            Ok(profile) => entries.push(SensorEntry {
                name,
                profile,
                origin: ProfileOrigin::User(path),
            }),
            Err(reason) => problems.push(StoreProblem { path, reason }),
        }
    }
    for (name, text) in SHIPPED {
        if entries.iter().any(|e| e.name == name) {
            continue;
        }
        if let Ok(profile) = SensorProfile::from_toml_str(text, name) {
            entries.push(SensorEntry {
                name: name.to_string(),
                profile,
                origin: ProfileOrigin::Shipped,
            });
        }
    }
    (entries, problems)
}

/// Saves a calibration into its sensor's history; earlier ones are never overwritten.
/// Returns the new file.
pub fn save_calibration(data: &DataDir, calibration: &Calibration) -> Result<PathBuf, StoreError> {
    let dir = data.calibration_dir(&calibration.sensor_serial);
    std::fs::create_dir_all(&dir).map_err(|e| StoreError::io(&dir, "create the directory", e))?;
    let stamp = if calibration.created_utc.trim().is_empty() {
        path_stamp(&crate::io::clock::utc_now_rfc3339())
    } else {
        path_stamp(&calibration.created_utc)
    };
    let base = dir.join(stamp);
    let text = calibration
        .to_toml_string()
        .map_err(|e| StoreError::Invalid {
            path: base.clone(),
            reason: format!("cannot serialise the calibration: {e}"),
        })?;
    keep_as_new_file(&base, ".toml", text.as_bytes())
}

/// Names a history entry may take before the history is called full.
const MAX_SAME_STAMP: u32 = 10_000;

/// Writes `bytes` as a new file `BASE.ext` (or `BASE-2.ext`, `BASE-3.ext`, … when taken),
/// whole or not at all: written to a temporary, then linked in under a name nobody holds
/// (`persist_noclobber`), so two runs in the same second each keep their own entry and a link
/// planted at the next name is never written through.
fn keep_as_new_file(base: &Path, ext: &str, bytes: &[u8]) -> Result<PathBuf, StoreError> {
    use std::io::Write;
    let dir = base.parent().unwrap_or(Path::new("."));
    let mut tmp =
        tempfile::NamedTempFile::new_in(dir).map_err(|e| StoreError::io(dir, "write", e))?;
    tmp.write_all(bytes)
        .and_then(|_| tmp.as_file().sync_all())
        .map_err(|e| StoreError::io(dir, "write", e))?;
    for i in 1..=MAX_SAME_STAMP {
        let mut name = base.as_os_str().to_os_string();
        if i > 1 {
            name.push(format!("-{i}"));
        }
        name.push(ext);
        let path = PathBuf::from(name);
        match tmp.persist_noclobber(&path) {
            Ok(_) => {
                if let Ok(d) = std::fs::File::open(dir) {
                    let _ = d.sync_all();
                }
                return Ok(path);
            }
            Err(e) if e.error.kind() == std::io::ErrorKind::AlreadyExists => tmp = e.file,
            Err(e) => return Err(StoreError::io(&path, "write", e.error)),
        }
    }
    Err(StoreError::Invalid {
        path: base.to_path_buf(),
        reason: format!("{MAX_SAME_STAMP} calibrations share this time stamp"),
    })
}

/// One calibration of a sensor's history.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationEntry {
    pub path: PathBuf,
    pub calibration: Calibration,
}

/// A sensor's calibrations, oldest first (by `created_utc`); unreadable files are listed apart.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CalibrationHistory {
    pub serial: String,
    pub entries: Vec<CalibrationEntry>,
    pub problems: Vec<StoreProblem>,
}

impl CalibrationHistory {
    /// The calibration in use: the newest.
    pub fn newest(&self) -> Option<&CalibrationEntry> {
        self.entries.last()
    }
}

/// Every calibration kept for `serial`.
pub fn calibration_history(data: &DataDir, serial: &str) -> CalibrationHistory {
    let dir = data.calibration_dir(serial);
    let mut history = CalibrationHistory {
        serial: serial.to_string(),
        ..CalibrationHistory::default()
    };
    read_history_dir(&dir, None, &mut history);
    // A history saved under the old, shared name: only the calibrations made for this serial.
    if let Some(old) = data.legacy_calibration_dir(serial) {
        read_history_dir(&old, Some(serial), &mut history);
    }
    // Same second: `X.toml` was saved before `X-2.toml`, which was before `X-10.toml`.
    let key = |e: &CalibrationEntry| {
        let stem = e.path.file_stem().map(|s| s.len()).unwrap_or(0);
        (e.calibration.created_utc.clone(), stem, e.path.clone())
    };
    history.entries.sort_by_key(key);
    history
}

/// Adds the calibrations in `dir` to `history`; with `only_serial`, those of that serial only
/// (the others of a shared old directory are not this sensor's, nor problems of it).
fn read_history_dir(dir: &Path, only_serial: Option<&str>, history: &mut CalibrationHistory) {
    let mut problems = Vec::new();
    for path in toml_files(dir, &mut problems) {
        let read = std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|t| Calibration::from_toml_str(&t, &path.display().to_string()));
        match read {
            Ok(c) if only_serial.is_some_and(|s| c.sensor_serial != s) => {}
            Ok(calibration) => history.entries.push(CalibrationEntry { path, calibration }),
            Err(_) if only_serial.is_some() => {}
            Err(reason) => history.problems.push(StoreProblem { path, reason }),
        }
    }
    if only_serial.is_none() {
        history.problems.extend(problems);
    }
}

/// The calibration to use for `serial`, if it has any.
pub fn latest_calibration(data: &DataDir, serial: &str) -> Option<CalibrationEntry> {
    calibration_history(data, serial).entries.pop()
}

/// The serials that have calibrations (a directory's name decoded; a hashed one by the serial
/// its calibrations name, else as it is).
pub fn calibrated_serials(data: &DataDir) -> Vec<String> {
    let mut serials: Vec<String> = std::fs::read_dir(data.calibrations_dir())
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            super::serial_names::serial_of_dir_name(&name)
                .or_else(|| serial_inside(&e.path()))
                .unwrap_or(name)
        })
        .collect();
    serials.sort();
    serials.dedup();
    serials
}

/// The serial the first readable calibration in `dir` was made for.
fn serial_inside(dir: &Path) -> Option<String> {
    toml_files(dir, &mut Vec::new()).iter().find_map(|p| {
        let text = std::fs::read_to_string(p).ok()?;
        Calibration::from_toml_str(&text, "")
            .ok()
            .map(|c| c.sensor_serial)
    })
}

fn toml_files(dir: &Path, problems: &mut Vec<StoreProblem>) -> Vec<PathBuf> {
    let read = match std::fs::read_dir(dir) {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Vec::new(),
        Err(e) => {
            problems.push(StoreProblem {
                path: dir.to_path_buf(),
                reason: e.to_string(),
            });
            return Vec::new();
        }
    };
    let mut files: Vec<PathBuf> = read
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "toml")
                // Leftovers of an interrupted atomic write are hidden files.
                && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    files.sort();
    files
}

/// `base` + `ext` if free, else `base-2` + `ext`, `base-3` + `ext`, ...
fn first_free(base: &Path, ext: &str) -> PathBuf {
    let candidate = |suffix: String| {
        let mut s = base.as_os_str().to_os_string();
        s.push(suffix);
        s.push(ext);
        PathBuf::from(s)
    };
    let first = candidate(String::new());
    if !first.exists() {
        return first;
    }
    (2u32..)
        .map(|i| candidate(format!("-{i}")))
        .find(|p| !p.exists())
        .unwrap_or(first)
}

/// A string made safe as one path component (a serial number, a time stamp).
pub fn safe_component(s: &str) -> String {
    let cleaned: String = s
        .trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let cleaned = cleaned.trim_start_matches('.').to_string();
    if cleaned.is_empty() {
        "no-serial".to_string()
    } else {
        cleaned
    }
}

/// An RFC 3339 time as a file name (`:` is not allowed everywhere).
pub fn path_stamp(rfc3339: &str) -> String {
    safe_component(&rfc3339.replace(':', "-"))
}

/// The session directories under `sessions/`, newest first (their names are their creation
/// stamps, so the name orders them; one without a `session.toml` is left out).
pub fn sessions_newest_first(data: &DataDir) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(data.sessions_dir())
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join(crate::io::session::META_FILE).is_file())
        .collect();
    dirs.sort();
    dirs.reverse();
    dirs
}

/// The newest session, when it is unfinished (it reached a calibration and its map was not
/// shown): the one a start offers to resume.
pub fn resumable_session(data: &DataDir) -> Option<PathBuf> {
    let newest = sessions_newest_first(data).into_iter().next()?;
    let meta = crate::io::session::SessionMeta::read(&newest).ok()?;
    meta.resumable().then_some(newest)
}

/// Seconds from an RFC 3339 UTC stamp (`2026-12-13T06:50:32Z`, fractions of a second allowed)
/// to `now_unix_s`; None for a stamp that is not one.
pub fn age_s(stamp_utc: &str, now_unix_s: f64) -> Option<f64> {
    let s = stamp_utc.trim().strip_suffix('Z')?;
    let (date, time) = s.split_once('T')?;
    let mut d = date.splitn(3, '-').map(|p| p.parse::<i64>().ok());
    let (y, m, day) = (d.next()??, d.next()??, d.next()??);
    let mut t = time.splitn(3, ':');
    let h = t.next()?.parse::<i64>().ok()?;
    let min = t.next()?.parse::<i64>().ok()?;
    let sec = t.next()?.parse::<f64>().ok()?;
    if !(1..=12).contains(&m)
        || !(1..=31).contains(&day)
        || h > 23
        || min > 59
        || !(0.0..61.0).contains(&sec)
    {
        return None;
    }
    let unix = days_from_civil(y, m, day) * 86_400 + h * 3600 + min * 60;
    Some(now_unix_s - unix as f64 - sec)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y.rem_euclid(400);
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// An age as a person says it: "40 s", "12 min", "3 h", "2 days".
pub fn age_words(age_s: f64) -> String {
    let a = age_s.max(0.0);
    match a {
        a if a < 90.0 => format!("{a:.0} s"),
        a if a < 5400.0 => format!("{:.0} min", a / 60.0),
        a if a < 172_800.0 => format!("{:.0} h", a / 3600.0),
        a => format!("{:.0} days", a / 86_400.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn calibration(serial: &str, created: &str, offset: f64) -> Calibration {
        Calibration {
            sensor_model: "Bartington Mag-649".into(),
            sensor_serial: serial.into(),
            created_utc: created.into(),
            method: "ellipsoid-rms".into(),
            normalize: "rms".into(),
            units: None,
            matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            offset_nt: [offset, -2.5, 3.25],
            field_nt: 48_000.0,
            smear_s2: 0.0,
            samples_used: 1000,
            samples_left_out: 0,
            left_out: Vec::new(),
            coverage_pct: 80.0,
            condition_number: 2.0,
            quality_before: Default::default(),
            quality_after: Default::default(),
            fit_quality: String::new(),
            observability_pct: 0.0,
            fluxmap_version: crate::VERSION.into(),
        }
    }

    #[test]
    fn calibrations_saved_at_once_in_one_second_are_all_kept() {
        let dir = tempfile::tempdir().unwrap();
        let data = DataDir::at(dir.path());
        let saved: Vec<PathBuf> = std::thread::scope(|s| {
            let runs: Vec<_> = (0..6)
                .map(|i| {
                    let data = &data;
                    s.spawn(move || {
                        let cal = calibration("RACE", "2026-12-13T08:00:00Z", i as f64);
                        save_calibration(data, &cal).unwrap()
                    })
                })
                .collect();
            runs.into_iter().map(|r| r.join().unwrap()).collect()
        });
        let distinct: std::collections::BTreeSet<_> = saved.iter().collect();
        assert_eq!(distinct.len(), 6, "{saved:?}");
        assert_eq!(calibration_history(&data, "RACE").entries.len(), 6);
    }

    #[test]
    fn a_link_planted_at_the_next_history_name_is_not_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let data = DataDir::at(dir.path());
        let hist = data.calibration_dir("SNX");
        std::fs::create_dir_all(&hist).unwrap();
        let outside = dir.path().join("planted.toml");
        std::os::unix::fs::symlink(&outside, hist.join("2026-12-13T08-00-00Z.toml")).unwrap();
        let kept =
            save_calibration(&data, &calibration("SNX", "2026-12-13T08:00:00Z", 1.0)).unwrap();
        assert!(!outside.exists(), "written through the planted link");
        assert!(
            kept.to_string_lossy()
                .ends_with("2026-12-13T08-00-00Z-2.toml"),
            "{kept:?}"
        );
    }

    #[test]
    fn every_calibration_is_kept_and_the_newest_used() {
        let dir = tempfile::tempdir().unwrap();
        let data = DataDir::at(dir.path());
        assert!(latest_calibration(&data, "SN42").is_none());
        let b = save_calibration(&data, &calibration("SN42", "2026-12-13T08:00:00Z", 2.0)).unwrap();
        let a = save_calibration(&data, &calibration("SN42", "2026-12-12T08:00:00Z", 1.0)).unwrap();
        // Same second: kept beside, not over.
        let c = save_calibration(&data, &calibration("SN42", "2026-12-13T08:00:00Z", 3.0)).unwrap();
        assert_ne!(b, c);
        assert!(
            c.to_string_lossy().ends_with("2026-12-13T08-00-00Z-2.toml"),
            "{c:?}"
        );
        std::fs::write(data.calibration_dir("SN42").join("junk.toml"), "matrix = 1").unwrap();
        let h = calibration_history(&data, "SN42");
        let offsets: Vec<f64> = h
            .entries
            .iter()
            .map(|e| e.calibration.offset_nt[0])
            .collect();
        assert_eq!(offsets, [1.0, 2.0, 3.0]);
        assert_eq!(h.entries[0].path, a);
        assert_eq!(h.problems.len(), 1);
        assert!(h.problems[0].reason.contains("junk.toml"));
        assert_eq!(
            latest_calibration(&data, "SN42")
                .unwrap()
                .calibration
                .offset_nt[0],
            3.0
        );
        assert_eq!(calibrated_serials(&data), ["SN42"]);
    }

    #[test]
    fn data_dir_override_comes_first() {
        let d = DataDir::resolve(Some(Path::new("/tmp/x"))).unwrap();
        assert_eq!(d.root(), Path::new("/tmp/x"));
        assert_eq!(
            d.calibration_dir("a/b"),
            Path::new("/tmp/x/calibrations/a%2Fb")
        );
    }

    #[test]
    fn an_old_shared_history_is_found_by_each_serial_in_it() {
        let dir = tempfile::tempdir().unwrap();
        let data = DataDir::at(dir.path());
        // Before one-to-one names, "SN/1" and "SN 1" both went to "SN_1".
        let old = data.calibrations_dir().join("SN_1");
        std::fs::create_dir_all(&old).unwrap();
        for (serial, stamp, offset) in [("SN/1", "a", 1.0), ("SN 1", "b", 2.0)] {
            let c = calibration(serial, "2026-12-12T08:00:00Z", offset);
            std::fs::write(
                old.join(format!("{stamp}.toml")),
                c.to_toml_string().unwrap(),
            )
            .unwrap();
        }
        save_calibration(&data, &calibration("SN/1", "2026-12-13T08:00:00Z", 3.0)).unwrap();
        let offsets = |serial: &str| -> Vec<f64> {
            let h = calibration_history(&data, serial);
            h.entries
                .iter()
                .map(|e| e.calibration.offset_nt[0])
                .collect()
        };
        assert_eq!(offsets("SN/1"), [1.0, 3.0]);
        assert_eq!(offsets("SN 1"), [2.0]);
        assert!(data.calibration_dir("SN/1").ends_with("SN%2F1"));
    }

    #[test]
    fn components_are_safe() {
        assert_eq!(safe_component("SN 0042/a"), "SN_0042_a");
        assert_eq!(safe_component("../../etc"), "_.._etc");
        assert_eq!(safe_component(""), "no-serial");
        assert_eq!(path_stamp("2026-12-13T07:05:09Z"), "2026-12-13T07-05-09Z");
    }

    #[test]
    fn user_profile_shadows_shipped_and_paths_still_work() {
        let dir = tempfile::tempdir().unwrap();
        let data = DataDir::at(dir.path());
        assert_eq!(
            resolve_sensor_in(&data, "mag648").unwrap().bandwidth_hz,
            Some(30.0)
        );
        std::fs::create_dir_all(data.profiles_dir()).unwrap();
        let mine = "name = \"mag648\"\nmodel = \"my 648\"\nbandwidth_hz = 25.0\n";
        std::fs::write(data.profiles_dir().join("mag648.toml"), mine).unwrap();
        std::fs::write(
            data.profiles_dir().join("broken.toml"),
            "name = \"b\"\nmodel = \"b\"\nbandwidth_hz = -1\n",
        )
        .unwrap();
        assert_eq!(
            resolve_sensor_in(&data, "mag648").unwrap().bandwidth_hz,
            Some(25.0)
        );
        let e = resolve_sensor_in(&data, "broken").unwrap_err().to_string();
        assert!(
            e.contains("broken.toml") && e.contains("bandwidth_hz"),
            "{e}"
        );
        let (list, problems) = list_sensors(&data);
        let names: Vec<_> = list.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["mag648", "mag649", "generic"]);
        assert_eq!(problems.len(), 1);
        let path = data.profiles_dir().join("mag648.toml");
        let by_path = resolve_sensor_in(&data, &path.display().to_string()).unwrap();
        assert_eq!(by_path.model, "my 648");
        let (text, origin) = sensor_profile_text(&data, "mag649").unwrap();
        assert!(text.contains("Mag-649") && origin == ProfileOrigin::Shipped);
    }

    #[test]
    fn ages_of_stamps() {
        let now = 1_797_144_032.0; // 2026-12-13T06:40:32Z
        assert_eq!(
            crate::io::clock::format_rfc3339(now as i64),
            "2026-12-13T06:40:32Z"
        );
        assert_eq!(age_s("2026-12-13T06:40:32Z", now), Some(0.0));
        assert_eq!(age_s("2026-12-13T04:40:32Z", now), Some(7200.0));
        assert_eq!(
            age_s("2024-02-29T06:40:32.5Z", now).map(|a| a.round()),
            Some((1018.0 * 86_400.0 - 0.5f64).round())
        );
        for bad in [
            "",
            "2026-13-01T00:00:00Z",
            "yesterday",
            "2026-12-13 06:40:32",
        ] {
            assert_eq!(age_s(bad, now), None, "{bad}");
        }
        assert_eq!(age_words(7200.0), "2 h");
        assert_eq!(age_words(30.0), "30 s");
    }

    #[test]
    fn the_newest_unfinished_session_is_offered() {
        use crate::io::session::{SessionMeta, SessionStage};
        let dir = tempfile::tempdir().unwrap();
        let data = DataDir::at(dir.path());
        let write = |name: &str, screen: &str, finished: bool| {
            let d = data.sessions_dir().join(name);
            std::fs::create_dir_all(&d).unwrap();
            let meta = SessionMeta {
                stage: Some(SessionStage {
                    screen: screen.into(),
                    segmentation: None,
                    finished,
                }),
                ..SessionMeta::default()
            };
            std::fs::write(d.join("session.toml"), toml::to_string(&meta).unwrap()).unwrap();
            d
        };
        assert_eq!(resumable_session(&data), None);
        write("2026-12-13T07-00-00Z", "walk", false);
        let newest = write("2026-12-13T08-00-00Z", "walk", false);
        assert_eq!(resumable_session(&data), Some(newest));
        write("2026-12-13T09-00-00Z", "map", true);
        assert_eq!(resumable_session(&data), None);
        write("2026-12-13T10-00-00Z", "warm-up", false);
        assert_eq!(
            resumable_session(&data),
            None,
            "nothing calibrated: nothing to resume"
        );
    }
}
