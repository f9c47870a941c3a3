//! The real modules plugged into the TUI's ports: the calibration store and, as they land, the
//! simulator, the strip tracker and the session log.

use crate::calib::Calibration;
use std::path::{Path, PathBuf};

/// Saves an accepted calibration under `data_dir/calibrations/`, atomically, never over an
/// earlier one (every calibration is kept; the newest is the one in use).
pub fn save_calibration(data_dir: &Path, cal: &Calibration) -> Result<PathBuf, String> {
    let dir = data_dir.join("calibrations");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let who = if cal.sensor_serial.trim().is_empty() {
        file_safe(&cal.sensor_model)
    } else {
        file_safe(&cal.sensor_serial)
    };
    let stamp = file_safe(&cal.created_utc);
    let mut path = dir.join(format!("{who}-{stamp}.toml"));
    let mut k = 2;
    while path.exists() {
        path = dir.join(format!("{who}-{stamp}-{k}.toml"));
        k += 1;
    }
    let text = cal
        .to_toml_string()
        .map_err(|e| format!("calibration to TOML: {e}"))?;
    crate::io::atomic::write_atomic(&path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Letters, digits, '-' and '_' kept; anything else becomes '-'.
fn file_safe(s: &str) -> String {
    let t: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    if t.is_empty() { "sensor".into() } else { t }
}

/// The simulator with its operator, for `--source sim`.
pub fn make_simulator(
    profile: &crate::profile::SensorProfile,
    seed: u64,
) -> Result<Box<dyn super::ports::Simulator>, String> {
    let _ = (profile, seed);
    Err("the simulator (sim::live) is not in this build yet".into())
}

/// Opens a new session under `data_dir` for this sensor and source.
pub fn open_session(
    data_dir: &Path,
    profile: &crate::profile::SensorProfile,
    source: &str,
) -> Result<Box<dyn super::ports::Recorder>, String> {
    let _ = (data_dir, profile, source);
    Err("the session log (io::session) is not in this build yet".into())
}

/// Starts an outside source (serial, tcp, file, stdin); its events arrive on the channel.
pub fn spawn_source(
    spec: &str,
    profile: &crate::profile::SensorProfile,
) -> Result<tokio::sync::mpsc::Receiver<super::event::Event>, String> {
    let _ = profile;
    Err(format!(
        "source '{spec}': outside sources (io::source) are not in this build yet"
    ))
}

/// The live survey on the survey module.
pub fn make_survey(
    plan: &super::ports::PlanForm,
    cal: &Calibration,
    rate_hz: f64,
) -> Result<Box<dyn super::ports::SurveyLive>, String> {
    super::ports::survey_unavailable(plan, cal, rate_hz)
}
