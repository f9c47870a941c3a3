//! `fluxmap profiles list|show NAME`: sensor profiles (shipped and the user's) and calibration
//! profiles per sensor serial with their history.

use crate::io::store::{
    self, CalibrationHistory, DataDir, ProfileOrigin, calibrated_serials, calibration_history,
};
use anyhow::Context;
use std::path::PathBuf;

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub action: Option<Action>,
    /// The data directory (default: $FLUXMAP_DATA, else the platform's data dir).
    #[arg(long, global = true)]
    pub data_dir: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
pub enum Action {
    /// Sensor profiles, and calibrations per sensor serial (the default).
    List,
    /// One sensor profile (name or path) or a serial's calibrations (the newest in full).
    Show {
        /// A sensor profile name or path, or a sensor serial.
        name: String,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let data = DataDir::resolve(args.data_dir.as_deref())?;
    match args.action.unwrap_or(Action::List) {
        Action::List => list(&data),
        Action::Show { name } => show(&data, &name),
    }
}

fn list(data: &DataDir) -> anyhow::Result<()> {
    let (sensors, problems) = store::list_sensors(data);
    say!("Sensor profiles (--sensor NAME):");
    for e in &sensors {
        let origin = match &e.origin {
            ProfileOrigin::Shipped => "shipped".to_string(),
            ProfileOrigin::User(p) => p.display().to_string(),
        };
        say!("  {:<12} {:<28} {}", e.name, e.profile.model, origin);
    }
    for p in &problems {
        say!("  (unreadable) {}: {}", p.path.display(), p.reason);
    }
    let serials = calibrated_serials(data);
    say!("Calibrations ({}):", data.calibrations_dir().display());
    if serials.is_empty() {
        say!("  none yet");
    }
    for serial in serials {
        let h = calibration_history(data, &serial);
        match h.newest() {
            Some(newest) => say!(
                "  {:<12} {} calibration(s), newest {} ({}, {:.1} nT)",
                serial,
                h.entries.len(),
                newest.calibration.created_utc,
                newest.calibration.sensor_model,
                newest.calibration.field_nt
            ),
            None => say!("  {serial:<12} no readable calibration"),
        }
        print_problems(&h);
    }
    Ok(())
}

fn show(data: &DataDir, name: &str) -> anyhow::Result<()> {
    let history = calibration_history(data, name);
    if let Some(newest) = history.newest() {
        say!(
            "# calibration in use for serial {name}: {}",
            newest.path.display()
        );
        let text = newest
            .calibration
            .to_toml_string()
            .context("cannot show the calibration")?;
        say_part!("{text}");
        say!("# history, oldest first:");
        for e in &history.entries {
            say!(
                "#   {}  {}  p-p after {:.1} nT  {}",
                e.calibration.created_utc,
                e.calibration.method,
                e.calibration.quality_after.ptp_nt,
                e.path.display()
            );
        }
        print_problems(&history);
        return Ok(());
    }
    if let Some(shown) = show_calibration_file(name)? {
        return Ok(shown);
    }
    match store::sensor_profile_text(data, name) {
        Ok((text, origin)) => {
            match origin {
                ProfileOrigin::Shipped => say!("# shipped sensor profile {name}"),
                ProfileOrigin::User(p) => say!("# sensor profile {}", p.display()),
            }
            say_part!("{text}");
            Ok(())
        }
        Err(e) => {
            print_problems(&history);
            Err(e).with_context(|| {
                format!("'{name}' is neither a sensor profile nor a serial with calibrations")
            })
        }
    }
}

/// `profiles show cal.toml`: a path to a calibration profile (one `calibrate` wrote) is shown
/// as such, checked like `apply` checks it. `None` when `name` is not a file holding one.
fn show_calibration_file(name: &str) -> anyhow::Result<Option<()>> {
    let path = std::path::Path::new(name);
    if !path.is_file() {
        return Ok(None);
    }
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(None);
    };
    if crate::calib::Calibration::from_toml_str(&text, name).is_err() {
        return Ok(None);
    }
    let calibration = super::common::read_calibration(path)?;
    say!("# calibration {}", path.display());
    say!(
        "# {} on {}: p-p after {:.1} nT",
        calibration.method,
        calibration.created_utc,
        calibration.quality_after.ptp_nt
    );
    say_part!("{text}");
    Ok(Some(()))
}

fn print_problems(h: &CalibrationHistory) {
    for p in &h.problems {
        say!("  (unreadable) {}: {}", p.path.display(), p.reason);
    }
}
