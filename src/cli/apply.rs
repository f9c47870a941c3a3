//! `fluxmap apply`: corrected `t,x,y,z,total` (nT) of a recording, with `total_avg` when asked.

use super::common::{InputArgs, read_calibration, read_checked};
use crate::calib::quality::{moving_average_centred, window_len};
use anyhow::bail;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// The calibration profile to apply.
    #[arg(long, value_name = "CAL.toml")]
    pub calibration: PathBuf,
    /// The recording (CSV or .lvm) to correct.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Where to write the corrected CSV.
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Also write `total_avg`, the centred moving average of |B| over this window, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub window: Option<f64>,
    /// Sensor profile for units and rate of the input (default: generic).
    #[arg(long, default_value = "generic", value_name = "NAME|PATH")]
    pub sensor: String,
    #[command(flatten)]
    pub input: InputArgs,
}

/// Refuses, before anything is written, a run whose corrected values are not all finite (a
/// reading near f64's limit overflows through the matrix): the row is named by its line.
fn refuse_non_finite(
    rec: &crate::io::readers::Recording,
    corrected: &[[f64; 3]],
    total: &[f64],
    avg: Option<&[f64]>,
) -> anyhow::Result<()> {
    let bad = (0..corrected.len()).find(|&i| {
        !(corrected[i].iter().all(|v| v.is_finite())
            && total[i].is_finite()
            && avg.is_none_or(|a| a[i].is_finite()))
    });
    let Some(i) = bad else {
        return Ok(());
    };
    let at = match rec.lines.line_of(i) {
        Some(line) => format!("{}:{line}", rec.path.display()),
        None => format!("{} (sample {})", rec.path.display(), i + 1),
    };
    bail!(
        "{at}: the corrected value is not a finite number (a reading of {:e}, {:e}, {:e} nT overflows); nothing written",
        rec.samples[i].raw[0],
        rec.samples[i].raw[1],
        rec.samples[i].raw[2]
    )
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let sensor_file = super::common::sensor_profile_file(None, &args.sensor);
    let mut inputs: Vec<&std::path::Path> = vec![&args.file, &args.calibration];
    inputs.extend(sensor_file.as_deref());
    super::common::check_outputs(&[Some(args.output.as_path())], &inputs)?;
    if let Some(w) = args.window
        && !(w.is_finite() && w > 0.0)
    {
        bail!("--window must be a positive number of seconds, got {w}");
    }
    let cal = read_calibration(&args.calibration)?;
    let data = crate::io::store::DataDir::resolve(None).ok();
    let profile = super::common::sensor_profile(data.as_ref(), &args.sensor)?;
    let read = args
        .input
        .read_options_for(&profile, Some(&args.calibration))?;
    let rec = read_checked(&args.file, &read, None)?;
    for w in super::common::calibration_fits(&cal, &rec)? {
        eprintln!("warning: {w}");
    }
    let corrected: Vec<[f64; 3]> = rec.samples.iter().map(|s| cal.apply(s.raw)).collect();
    let total: Vec<f64> = corrected.iter().map(|v| crate::sample::norm3(*v)).collect();
    let avg = args.window.map(|w| {
        let t: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
        moving_average_centred(&total, window_len(&t, w))
    });
    refuse_non_finite(&rec, &corrected, &total, avg.as_deref())?;
    let mut out = String::with_capacity(rec.samples.len() * 64);
    out.push_str(if avg.is_some() {
        "t,x,y,z,total,total_avg\n"
    } else {
        "t,x,y,z,total\n"
    });
    for (i, s) in rec.samples.iter().enumerate() {
        let c = corrected[i];
        let _ = write!(out, "{},{},{},{},{}", s.t, c[0], c[1], c[2], total[i]);
        if let Some(a) = &avg {
            let _ = write!(out, ",{}", a[i]);
        }
        out.push('\n');
    }
    crate::io::output::write_bytes(&args.output, out.as_bytes())?;
    eprintln!(
        "corrected {} samples of {} into {}",
        rec.samples.len(),
        args.file.display(),
        args.output.display()
    );
    Ok(())
}
