//! `fluxmap evaluate`: how well a calibration holds on recordings, or the study's comparison of
//! calibration strategies over several spins.

use super::common::{InputArgs, read_calibration, read_checked};
use crate::calib::CalibOptions;
use crate::calib::Quality;
use crate::calib::strategies::{compare_strategies, quality_with};
use anyhow::bail;
use std::path::PathBuf;

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// The calibration profile to evaluate (not with --strategies).
    #[arg(long, value_name = "CAL.toml", required_unless_present = "strategies")]
    pub calibration: Option<PathBuf>,
    /// Compare the study's strategies (each alone, best spin, united) over these spins.
    #[arg(long, conflicts_with = "calibration")]
    pub strategies: bool,
    /// Recordings (CSV or .lvm).
    #[arg(required = true, value_name = "FILES")]
    pub files: Vec<PathBuf>,
    /// Sensor profile for units, rate and dynamics.
    #[arg(long, default_value = "generic", value_name = "NAME|PATH")]
    pub sensor: String,
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub average: super::common::AverageArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn quality_json(q: &Quality) -> serde_json::Value {
    serde_json::json!({
        "ptp_nt": q.ptp_nt, "variance_nt2": q.variance_nt2, "std_nt": q.std_nt,
        "ptp_avg_nt": q.ptp_avg_nt, "variance_avg_nt2": q.variance_avg_nt2, "mean_nt": q.mean_nt,
    })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let window_s = args.average.window_s()?;
    let data = crate::io::store::DataDir::resolve(None).ok();
    let profile = super::common::sensor_profile(data.as_ref(), &args.sensor)?;
    let read = args
        .input
        .read_options_for(&profile, args.calibration.as_deref())?;
    let mut recs = Vec::new();
    for f in &args.files {
        recs.push(read_checked(f, &read, None)?);
    }
    if args.strategies {
        if recs.len() < 2 {
            bail!("--strategies compares several spins: give at least two files");
        }
        let spins: Vec<_> = recs.iter().map(|r| r.samples.clone()).collect();
        let mut options = CalibOptions::for_profile(&profile);
        options.window_s = window_s;
        let results =
            compare_strategies(&spins, &options).map_err(|(i, e)| match args.files.get(i) {
                Some(f) => anyhow::anyhow!("{}: calibration refused: {e}", f.display()),
                None => anyhow::anyhow!("united spins: calibration refused: {e}"),
            })?;
        if args.json {
            let rows: Vec<_> = results
                .iter()
                .map(|r| serde_json::json!({
                    "strategy": r.strategy.name(), "mean_ptp_nt": r.mean_ptp_nt,
                    "mean_variance_nt2": r.mean_variance_nt2, "mean_ptp_avg_nt": r.mean_ptp_avg_nt,
                    "mean_variance_avg_nt2": r.mean_variance_avg_nt2,
                    "per_spin": r.per_spin.iter().map(quality_json).collect::<Vec<_>>(),
                }))
                .collect();
            say!("{}", serde_json::Value::Array(rows));
        } else {
            say!(
                "{:<20} {:>12} {:>16} {:>14} {:>18}",
                "strategy",
                "p-p [nT]",
                "variance [nT²]",
                "p-p avg [nT]",
                "variance avg [nT²]"
            );
            for r in &results {
                say!(
                    "{:<20} {:>12.3} {:>16.4} {:>14.3} {:>18.4}",
                    r.strategy.name(),
                    r.mean_ptp_nt,
                    r.mean_variance_nt2,
                    r.mean_ptp_avg_nt,
                    r.mean_variance_avg_nt2
                );
            }
            say!(
                "(means over {} spins; averages over {:.2} s)",
                spins.len(),
                window_s
            );
        }
        return Ok(());
    }
    let Some(cal_path) = &args.calibration else {
        bail!("give --calibration CAL.toml, or --strategies");
    };
    let cal = read_calibration(cal_path)?;
    let correction = cal.correction();
    let identity = crate::calib::Correction::IDENTITY;
    let mut rows = Vec::new();
    for r in &recs {
        let raw = quality_with(&r.samples, &identity, window_s);
        let cor = quality_with(&r.samples, &correction, window_s);
        rows.push((r.path.display().to_string(), r.samples.len(), raw, cor));
    }
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|(f, n, raw, cor)| serde_json::json!({"file": f, "samples": n, "raw": quality_json(raw), "corrected": quality_json(cor)}))
            .collect();
        say!("{}", serde_json::Value::Array(v));
    } else {
        say!(
            "{:<32} {:>9} {:>12} {:>12} {:>14} {:>14} {:>12}",
            "file",
            "samples",
            "raw p-p",
            "p-p [nT]",
            "variance [nT²]",
            "std [nT]",
            "p-p avg"
        );
        for (f, n, raw, cor) in &rows {
            say!(
                "{:<32} {:>9} {:>12.2} {:>12.3} {:>14.4} {:>14.4} {:>12.3}",
                f,
                n,
                raw.ptp_nt,
                cor.ptp_nt,
                cor.variance_nt2,
                cor.std_nt,
                cor.ptp_avg_nt
            );
        }
    }
    Ok(())
}
