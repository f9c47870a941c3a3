//! `fluxmap evaluate`: how well a calibration holds on recordings, or the study's comparison of
//! calibration strategies over several spins.

use super::common::{InputArgs, read_calibration, read_checked};
use super::evaluate_stream::{Evaluated, STREAM_MIN_BYTES, evaluate_streamed};
use super::judged::{ensure_enough, judged_samples};
use crate::calib::CalibOptions;
use crate::calib::Quality;
use crate::calib::strategies::{Strategy, StrategyComparison, compare_strategies, quality_with};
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
    /// Read each file whole into memory (the path pipes and small files take: memory grows
    /// with the recording). By default a file of 4 MB or more is streamed, three passes in
    /// bounded memory, to the same figures.
    #[arg(long)]
    pub in_memory: bool,
}

fn quality_json(q: &Quality) -> serde_json::Value {
    serde_json::json!({
        "ptp_nt": q.ptp_nt, "variance_nt2": q.variance_nt2, "std_nt": q.std_nt,
        "ptp_avg_nt": q.ptp_avg_nt, "variance_avg_nt2": q.variance_avg_nt2, "mean_nt": q.mean_nt,
    })
}

/// The strategies' table (or JSON): a row per strategy evaluated, then each spin refused alone
/// and a strategy that could not be evaluated, with why.
fn strategies_report(
    cmp: &StrategyComparison,
    files: &[PathBuf],
    window_s: f64,
    json: bool,
) -> String {
    let name = |i: usize| {
        files
            .get(i)
            .map_or(format!("spin {}", i + 1), |f| f.display().to_string())
    };
    let refusals: Vec<(String, String)> = cmp
        .alone_refused
        .iter()
        .enumerate()
        .filter_map(|(i, e)| e.as_ref().map(|e| (name(i), e.to_string())))
        .collect();
    let missing: Vec<(&str, String)> = [
        (
            Strategy::BestSpin,
            cmp.best_refused
                .then(|| "every spin was refused alone".to_string()),
        ),
        (
            Strategy::United,
            cmp.united_refused.as_ref().map(|e| e.to_string()),
        ),
    ]
    .into_iter()
    .filter_map(|(s, why)| why.map(|w| (s.name(), w)))
    .collect();
    if json {
        let rows: Vec<_> = cmp
            .results
            .iter()
            .map(|r| serde_json::json!({
                "strategy": r.strategy.name(), "mean_ptp_nt": r.mean_ptp_nt,
                "mean_variance_nt2": r.mean_variance_nt2, "mean_ptp_avg_nt": r.mean_ptp_avg_nt,
                "mean_variance_avg_nt2": r.mean_variance_avg_nt2,
                "per_spin": r.per_spin.iter().enumerate().map(|(i, q)| match q {
                    Some(q) => quality_json(q),
                    None => serde_json::json!({"refused": cmp.alone_refused.get(i).cloned().flatten().map(|e| e.to_string())}),
                }).collect::<Vec<_>>(),
            }))
            .chain(missing.iter().map(|(s, why)| serde_json::json!({"strategy": s, "refused": why})))
            .collect();
        return format!("{}\n", serde_json::Value::Array(rows));
    }
    let mut out = format!(
        "{:<20} {:>12} {:>16} {:>14} {:>18}\n",
        "strategy", "p-p [nT]", "variance [nT²]", "p-p avg [nT]", "variance avg [nT²]"
    );
    for r in &cmp.results {
        let fitted = r.per_spin.iter().flatten().count();
        let of = if fitted < r.per_spin.len() {
            format!("  (over the {fitted} spins that calibrated alone)")
        } else {
            String::new()
        };
        out.push_str(&format!(
            "{:<20} {:>12.3} {:>16.4} {:>14.3} {:>18.4}{of}\n",
            r.strategy.name(),
            r.mean_ptp_nt,
            r.mean_variance_nt2,
            r.mean_ptp_avg_nt,
            r.mean_variance_avg_nt2
        ));
    }
    for (s, why) in &missing {
        out.push_str(&format!("{s:<20} refused: {why}\n"));
    }
    for (f, why) in &refusals {
        out.push_str(&format!("{f}: refused alone: {why}\n"));
    }
    out.push_str(&format!(
        "(means over {} spins; averages over {window_s:.2} s)\n",
        cmp.alone_refused.len()
    ));
    out
}

/// The figures of a file read whole: its samples' |B|, raw and corrected, over the readings
/// the calibration's screening keeps (`cli::judged`).
fn evaluate_whole(
    path: &std::path::Path,
    read: &crate::io::readers::ReadOptions,
    cal: &crate::calib::Calibration,
    window_s: f64,
    screen: &CalibOptions,
) -> anyhow::Result<Evaluated> {
    let rec = read_checked(path, read, None)?;
    for w in super::common::calibration_fits(cal, &rec)? {
        eprintln!("warning: {w}");
    }
    let (kept, left) = judged_samples(&rec, screen.range_nt);
    left.warn();
    ensure_enough(path, kept.len(), screen.min_samples)?;
    let identity = crate::calib::Correction::IDENTITY;
    Ok(Evaluated {
        samples: kept.len(),
        raw: quality_with(&kept, &identity, window_s),
        corrected: quality_with(&kept, &cal.correction(), window_s),
        order: crate::io::readers::TimeOrder::of(&rec),
        left_out: left.notes(),
    })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::repeated_inputs::refuse_repeated_inputs(&args.files)?;
    let window_s = args.average.window_s()?;
    let data = crate::io::store::DataDir::resolve(None).ok();
    let profile = super::common::sensor_profile(data.as_ref(), &args.sensor)?;
    let read = args
        .input
        .read_options_for(&profile, args.calibration.as_deref())?;
    if args.strategies {
        if args.files.len() < 2 {
            bail!("--strategies compares several spins: give at least two files");
        }
        // Each spin is calibrated alone and united: the spins are held (see `calibrate`).
        // Each spin is rated over the readings its own calibration keeps (a sentinel left in
        // would rate every strategy in the billions); a spin too short to judge is refused,
        // not averaged in at a p-p of 0.
        let mut options = CalibOptions::for_profile(&profile);
        options.window_s = window_s;
        let mut spins = Vec::new();
        for f in &args.files {
            let (kept, left) = judged_samples(&read_checked(f, &read, None)?, options.range_nt);
            left.warn();
            ensure_enough(f, kept.len(), options.min_samples)?;
            spins.push(kept);
        }
        let cmp = compare_strategies(&spins, &options);
        say_part!(
            "{}",
            strategies_report(&cmp, &args.files, window_s, args.json)
        );
        return Ok(());
    }
    let Some(cal_path) = &args.calibration else {
        bail!("give --calibration CAL.toml, or --strategies");
    };
    let cal = read_calibration(cal_path)?;
    let screen = CalibOptions::for_profile(&profile);
    let min_bytes = if args.in_memory {
        u64::MAX
    } else {
        STREAM_MIN_BYTES
    };
    let mut rows = Vec::new();
    for f in &args.files {
        let e = match evaluate_streamed(f, &read, &cal, window_s, min_bytes, &screen)? {
            Some(e) => e,
            None => evaluate_whole(f, &read, &cal, window_s, &screen)?,
        };
        // The figures hold for the rows as they come; what their time order means is said
        // (`cli::time_order`), on stderr and in the JSON row.
        let note = super::time_order::note_for_evaluate(&e.order, f, window_s);
        if let Some(n) = &note {
            eprintln!("warning: {n}");
        }
        let mut warnings = e.left_out.clone();
        warnings.extend(note);
        rows.push((f.display().to_string(), e, warnings));
    }
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|(f, e, warnings)| serde_json::json!({"file": f, "samples": e.samples, "raw": quality_json(&e.raw), "corrected": quality_json(&e.corrected), "warnings": warnings, "time_order": e.order.to_json()}))
            .collect();
        say!("{}", serde_json::Value::Array(v));
    } else {
        let header = format!(
            "{:>9} {:>12} {:>12} {:>14} {:>14} {:>12}",
            "samples", "raw p-p", "p-p [nT]", "variance [nT²]", "std [nT]", "p-p avg"
        );
        say!("{}", table_row("file", &header));
        for (f, e, _) in &rows {
            let (raw, cor) = (&e.raw, &e.corrected);
            let figures = format!(
                "{:>9} {:>12.2} {:>12.3} {:>14.4} {:>14.4} {:>12.3}",
                e.samples, raw.ptp_nt, cor.ptp_nt, cor.variance_nt2, cor.std_nt, cor.ptp_avg_nt
            );
            say!("{}", table_row(f, &figures));
        }
    }
    Ok(())
}

/// Characters of the table's file column.
const FILE_COLUMN: usize = 32;

/// A row of the evaluation table: the file, then its figures. A file whose name does not fit
/// the column stands on a line of its own, its figures on the next under the columns, so the
/// table aligns (and stays as wide as its header) whatever the path's length.
fn table_row(file: &str, figures: &str) -> String {
    if file.chars().count() <= FILE_COLUMN {
        format!("{file:<FILE_COLUMN$} {figures}")
    } else {
        format!("{file}\n{:<FILE_COLUMN$} {figures}", "")
    }
}
