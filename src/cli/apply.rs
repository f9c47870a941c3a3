//! `fluxmap apply`: corrected `t,x,y,z,total` (nT) of a recording, with `total_avg` when asked.

use super::common::{InputArgs, read_calibration, read_reporting};
use crate::calib::quality::window_len;
use crate::io::{atomic::write_atomic, profiles::resolve_sensor};
use anyhow::{Context, bail};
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
    #[arg(long, value_name = "S")]
    pub window: Option<f64>,
    /// Sensor profile for units and rate of the input (default: generic).
    #[arg(long, default_value = "generic", value_name = "NAME|PATH")]
    pub sensor: String,
    #[command(flatten)]
    pub input: InputArgs,
}

/// Centred moving average of the same length (the window shrinks at the ends).
pub fn centred_average(values: &[f64], len: usize) -> Vec<f64> {
    let n = values.len();
    if len <= 1 || n == 0 {
        return values.to_vec();
    }
    let half = len / 2;
    let base = values[0];
    let mut prefix = vec![0.0; n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + (values[i] - base);
    }
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(n);
            base + (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(w) = args.window
        && !(w.is_finite() && w > 0.0)
    {
        bail!("--window must be a positive number of seconds, got {w}");
    }
    let cal = read_calibration(&args.calibration)?;
    let profile = resolve_sensor(&args.sensor)?;
    let rec = read_reporting(&args.file, &args.input.read_options(&profile)?)?;
    let corrected: Vec<[f64; 3]> = rec.samples.iter().map(|s| cal.apply(s.raw)).collect();
    let total: Vec<f64> = corrected.iter().map(|v| crate::sample::norm3(*v)).collect();
    let avg = args.window.map(|w| {
        let t: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
        centred_average(&total, window_len(&t, w))
    });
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
    write_atomic(&args.output, out.as_bytes())
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    eprintln!(
        "corrected {} samples of {} into {}",
        rec.samples.len(),
        args.file.display(),
        args.output.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centred_average_keeps_length_and_a_constant() {
        let v = vec![5.0; 10];
        assert_eq!(centred_average(&v, 3), v);
        let r: Vec<f64> = (0..5).map(|i| i as f64).collect();
        assert_eq!(centred_average(&r, 3), vec![0.5, 1.0, 2.0, 3.0, 3.5]);
    }
}
