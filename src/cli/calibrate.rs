//! `fluxmap calibrate`: fit a calibration from hand spins, print a before/after report and save
//! the calibration profile atomically. A refused fit writes nothing.

use super::common::{InputArgs, read_checked};
use crate::calib::field::{parse_date, wmm_field};
use crate::calib::strategies::unite;
use crate::calib::union::{SpinComparison, compare_spins, gaps_between_s};
use crate::calib::{CalibOptions, CalibReport, Normalize};
use crate::io::clock::utc_now_rfc3339;
use anyhow::{Context, bail};
use std::path::PathBuf;

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NormalizeArg {
    /// The RMS radius of the corrected readings.
    #[default]
    Rms,
    /// The sphere of equal volume to the fitted ellipsoid.
    Volume,
    /// A known field: --field, or --lat --lon --date.
    Field,
}

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// Spin recordings (CSV or LabVIEW .lvm); several are united into one fit.
    #[arg(required = true, value_name = "FILES")]
    pub files: Vec<PathBuf>,
    /// Sensor profile: mag649, mag648, generic, or a path to a .toml profile.
    #[arg(long, value_name = "NAME|PATH")]
    pub sensor: String,
    /// Where to write the calibration profile.
    #[arg(short, long, value_name = "CAL.toml")]
    pub output: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
    /// Expected field strength, nT (implies --normalize field).
    #[arg(long, value_name = "NT", conflicts_with_all = ["lat", "lon", "date"], allow_negative_numbers = true)]
    pub field: Option<f64>,
    /// Latitude for the World Magnetic Model, degrees north.
    #[arg(long, requires_all = ["lon", "date"], allow_negative_numbers = true)]
    pub lat: Option<f64>,
    /// Longitude for the World Magnetic Model, degrees east.
    #[arg(long, requires_all = ["lat", "date"], allow_negative_numbers = true)]
    pub lon: Option<f64>,
    /// Date for the World Magnetic Model, YYYY-MM-DD.
    #[arg(long, requires_all = ["lat", "lon"])]
    pub date: Option<String>,
    /// How to choose the corrected sphere's radius.
    #[arg(long, value_enum)]
    pub normalize: Option<NormalizeArg>,
    #[command(flatten)]
    pub average: super::common::AverageArgs,
    /// The sensor's serial number, kept in the profile.
    #[arg(long, default_value = "")]
    pub serial: String,
    /// The study's plain algebraic fit only (no refinement, no dynamics).
    #[arg(long)]
    pub plain: bool,
    /// Save a fit whose residual the sensor's noise and smear do not explain (the profile is
    /// marked `fit_quality = "poor (accepted by --accept-poor-fit)"`).
    #[arg(long)]
    pub accept_poor_fit: bool,
    /// Unite several files even when their offsets or shapes differ by more than the sensor's
    /// stability explains (the profile is marked).
    #[arg(long)]
    pub force_union: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also keep the calibration in the data dir's history for this sensor's serial.
    #[arg(long)]
    pub store: bool,
    /// Read each file with the blocked whole-file reader (its blocks and the joined samples
    /// are held at once, ≈ 1.5 × the samples at its peak). By default one file of 128 MiB or
    /// more is read once into a spool of its samples in the temporary directory (32 bytes a
    /// sample) and fitted over passes of it, in memory that does not grow with its length;
    /// a smaller one (or several files) of 4 MB or more is read in steps joined as they come.
    #[arg(long)]
    pub in_memory: bool,
    /// The size from which a single file is spooled and fitted over passes (for the tests
    /// and benchmarks that hold the two paths to each other).
    #[arg(long, hide = true, value_name = "BYTES", default_value_t = SPOOL_MIN_BYTES)]
    pub spool_min_bytes: u64,
    /// Data directory for --store and for user sensor profiles (default: FLUXMAP_DATA or the
    /// platform's data dir).
    #[arg(long, value_name = "DIR")]
    pub data_dir: Option<PathBuf>,
}

/// The radius normalisation the flags ask for.
fn normalisation(args: &Args) -> anyhow::Result<Normalize> {
    let known = match (args.field, args.lat, args.lon, args.date.as_deref()) {
        (Some(f), ..) => {
            if !(f.is_finite() && f > 0.0) {
                bail!(
                    "--field must be a positive number of nT, got {}",
                    crate::echo::Num(f)
                );
            }
            Some(f)
        }
        (None, Some(lat), Some(lon), Some(date)) => {
            let d = parse_date(date).map_err(anyhow::Error::msg)?;
            Some(
                wmm_field(lat, lon, d)
                    .map_err(anyhow::Error::msg)?
                    .total_nt(),
            )
        }
        _ => None,
    };
    if known.is_some()
        && matches!(
            args.normalize,
            Some(NormalizeArg::Rms | NormalizeArg::Volume)
        )
    {
        bail!(
            "--field (or --lat/--lon/--date) sets the radius: it cannot go with --normalize rms or volume"
        );
    }
    Ok(match (args.normalize, known) {
        (Some(NormalizeArg::Field), None) => {
            bail!("--normalize field needs --field NT or --lat, --lon and --date")
        }
        (Some(NormalizeArg::Rms), _) => Normalize::Rms,
        (Some(NormalizeArg::Volume), _) => Normalize::Volume,
        (_, Some(f)) => Normalize::Field(f),
        (None, None) => Normalize::Rms,
    })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::repeated_inputs::refuse_repeated_inputs(&args.files)?;
    let sensor_file = super::common::sensor_profile_file(args.data_dir.as_deref(), &args.sensor);
    let mut inputs: Vec<&std::path::Path> = args.files.iter().map(|f| f.as_path()).collect();
    inputs.extend(sensor_file.as_deref());
    super::common::check_outputs(&[Some(args.output.as_path())], &inputs)?;
    let window_s = args.average.window_s()?;
    let data = crate::io::store::DataDir::resolve(args.data_dir.as_deref());
    let profile = super::common::sensor_profile(data.as_ref().ok(), &args.sensor)?;
    let read = args.input.read_options(&profile)?;
    let normalize = normalisation(&args)?;
    let expected_nt = super::common::spin_units_field(&read, &normalize)?;
    let (spins, orders) = read_spins(&args, &read, expected_nt)?;
    let mut options = CalibOptions::for_profile(&profile);
    options.normalize = normalize;
    options.window_s = window_s;
    if args.plain {
        options = options.plain_algebraic();
    }
    let nothing_written = || format!("nothing was written to {}", args.output.display());
    let (mut report, union) = fit_checked(&args, spins, &options).with_context(nothing_written)?;
    // The files' time order judged by where the fit took its turn rates from: refused before
    // anything is written, or said in the report (see `cli::time_order`).
    let named: Vec<(&std::path::Path, &crate::io::readers::TimeOrder)> = args
        .files
        .iter()
        .map(|f| f.as_path())
        .zip(orders.iter())
        .collect();
    let order_notes =
        super::time_order::judge_calibration(&named, &report).with_context(nothing_written)?;
    report.warnings.extend(order_notes);
    let mut cal = report.to_calibration(&profile, &args.serial, &utc_now_rfc3339());
    cal.units = Some(read.units);
    if union.as_ref().is_some_and(|u| u.differs()) {
        cal.fit_quality
            .push_str("; union of spins that differ (forced by --force-union)");
    }
    let text = cal
        .to_toml_string()
        .context("cannot serialise the calibration")?;
    // A profile no loader would take is refused before anything is kept.
    crate::calib::profile_check::check_profile(&text, &args.output.display().to_string())
        .context("the fit is not a plausible correction; nothing was written")?;
    // Everything that can fail comes before `-o` is written: the history (its directory, its
    // name) first, then the profile; a profile that cannot be written takes its history entry
    // back, so a failed run leaves neither.
    let kept = if args.store {
        let data = data.context("--store needs a data directory")?;
        Some(crate::io::store::save_calibration(&data, &cal)?)
    } else {
        None
    };
    if let Err(e) = crate::io::output::write_bytes(&args.output, text.as_bytes()) {
        if let Some(k) = &kept {
            let _ = std::fs::remove_file(k);
        }
        return Err(e.into());
    }
    if let Some(k) = &kept {
        eprintln!("kept in the history: {}", k.display());
    }
    if args.json {
        say!("{}", report_json(&report, &args.output, &named));
    } else {
        say_part!("{}", report_text(&report, &profile.model, args.files.len()));
        if let Some(u) = &union {
            say_part!("{}", union_text(u, &file_names(&args)));
        }
        say!("saved {}", args.output.display());
    }
    Ok(())
}

/// The spins to fit: one file of `--spool-min-bytes` or more spooled for passes (bounded
/// memory), else each held.
enum Spins {
    Held(Vec<Vec<crate::sample::Sample>>),
    Spooled(super::calibrate_stream::Spool),
}

/// The spins, and each file's time order (counted as it was read: the same whole, joined or
/// spooled).
fn read_spins(
    args: &Args,
    read: &crate::io::readers::ReadOptions,
    expected_nt: Option<f64>,
) -> anyhow::Result<(Spins, Vec<crate::io::readers::TimeOrder>)> {
    if let ([one], false) = (args.files.as_slice(), args.in_memory)
        && let Some((spool, order)) =
            super::calibrate_stream::spool_spin(one, read, expected_nt, args.spool_min_bytes)?
    {
        return Ok((Spins::Spooled(spool), vec![order]));
    }
    let mut spins = Vec::new();
    let mut orders = Vec::new();
    for f in &args.files {
        let rec = read_spin(f, read, expected_nt, args.in_memory)?;
        orders.push(crate::io::readers::TimeOrder::of(&rec));
        spins.push(rec.samples);
    }
    Ok((Spins::Held(spins), orders))
}

/// The most samples a spin is read to, as the blocked reader's limit
/// (`io::readers::block::MAX_SAMPLES`): past it reading stops with a message.
const MAX_SAMPLES: usize = 64 << 20;

/// Files at least this large are read in steps, each joined onto the samples as it comes.
const JOINED_MIN_BYTES: u64 = 4 << 20;

/// A single file at least this large is spooled and fitted over passes of the spool. Below it
/// the samples are held (at most ≈ 3 M of them, ≈ 100–300 MB with the fit's masks and
/// derivatives): the held fit runs its passes on all cores, about twice as fast.
const SPOOL_MIN_BYTES: u64 = 128 << 20;

/// A spin read and checked as [`read_checked`] reads it (the same recording: samples, lines,
/// refused rows and markers, every refused row told with its line): a large file in steps
/// (`io::readers::open_stream`) joined onto one recording, so that only the samples are held,
/// not the blocked reader's blocks beside them. The held fit holds every sample (32 bytes
/// each): this is the path of several files united and of one below `--spool-min-bytes`
/// (one above it is spooled: `calibrate_stream`).
fn read_spin(
    path: &std::path::Path,
    read: &crate::io::readers::ReadOptions,
    expected_nt: Option<f64>,
    whole: bool,
) -> anyhow::Result<crate::io::readers::Recording> {
    use crate::io::readers::{Recording, open_stream};
    let stream = if whole {
        None
    } else {
        open_stream(path, read, JOINED_MIN_BYTES)?
    };
    let Some(stream) = stream else {
        return read_checked(path, read, expected_nt);
    };
    super::common::report_reading_notes(&super::streamed::info_only(stream.info()), read);
    // The times are judged on the recording joined, as a whole read judges them (by the
    // whole file's typical step), not spooled again beside it.
    let mut checks = super::streamed::StreamChecks::times_judged_apart(stream.info());
    let mut rec = Recording::default();
    let file_bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let too_many = || {
        anyhow::anyhow!(
            "{}: more than {} M samples ({} GiB of memory): split the recording",
            path.display(),
            MAX_SAMPLES >> 20,
            (MAX_SAMPLES * std::mem::size_of::<crate::sample::Sample>()) >> 30
        )
    };
    // The next step is read and parsed on the cores while this one is checked and joined.
    let info = super::streamed::read_ahead(stream, |part| {
        if rec.samples.is_empty() {
            // Room for the whole file at the first step's bytes a row, and a little more
            // (the rows' widths vary): the samples are not moved as they grow.
            let step = (crate::io::readers::STREAM_STEP_BYTES as u64).min(file_bytes.max(1));
            let rows = file_bytes.saturating_mul(part.samples.len() as u64) / step;
            let room = (rows + rows / 20).min(MAX_SAMPLES as u64) as usize;
            rec.samples.reserve_exact(room);
        }
        if rec.samples.len() + part.samples.len() > MAX_SAMPLES {
            return Err(too_many());
        }
        checks.add(part);
        rec.samples.extend_from_slice(&part.samples);
        rec.lines.append(&part.lines, 0);
        rec.bad_rows.append(&mut part.bad_rows);
        rec.markers.append(&mut part.markers);
        Ok(())
    })?;
    rec.path = path.to_path_buf();
    rec.has_time = info.has_time;
    rec.assumed_rate_hz = info.assumed_rate_hz;
    rec.assumed_rate_from = info.assumed_rate_from;
    rec.preamble_lines = info.preamble_lines;
    // The rows left out told as the steps went by, as a whole read tells them; then the
    // time faults of the recording joined.
    checks.report(&info)?;
    super::common::report_time_faults(&rec);
    super::common::check_units(&rec, read, expected_nt)?;
    Ok(rec)
}

/// The file names the refusals and the per-file table name spins by.
fn file_names(args: &Args) -> Vec<String> {
    args.files
        .iter()
        .map(|f| {
            f.file_name().map_or_else(
                || f.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        })
        .collect()
}

/// The fit with its gates: the fit-quality gate (unless --accept-poor-fit) and, with several
/// files, each fitted alone and compared (unless --force-union). A refusal says why, naming
/// the file.
fn fit_checked(
    args: &Args,
    spins: Spins,
    options: &CalibOptions,
) -> anyhow::Result<(CalibReport, Option<SpinComparison>)> {
    let spins = match spins {
        Spins::Held(spins) => spins,
        Spins::Spooled(mut spool) => {
            let options = CalibOptions {
                accept_poor_fit: args.accept_poor_fit,
                ..options.clone()
            };
            let report = crate::calib::calibrate_in_passes(&mut spool, &options);
            // A spool that could not be read back is told, not what the fit made of it.
            if let Some(e) = spool.take_error() {
                bail!("cannot read back the spooled samples: {e}");
            }
            return Ok((report.map_err(refusal)?, None));
        }
    };
    if let [one] = spins.as_slice() {
        let options = CalibOptions {
            accept_poor_fit: args.accept_poor_fit,
            ..options.clone()
        };
        let report = crate::calib::calibrate(one, &options).map_err(refusal)?;
        return Ok((report, None));
    }
    // The union is fitted whatever its quality, so that the comparison can say which file
    // spoils it; the gate is applied after.
    let samples = unite(&spins);
    let lenient = CalibOptions {
        accept_poor_fit: true,
        ..options.clone()
    };
    let report = crate::calib::calibrate(&samples, &lenient).map_err(refusal)?;
    let union = compare_spins(&spins, &gaps_between_s(&spins), &report.correction, options);
    let names = file_names(args);
    if union.differs() && !args.force_union {
        let mut why = union.sentences(&names).join("; ");
        if report.fit_quality.poor {
            why.push_str(&format!(" (united, {})", report.fit_quality.complaint()));
        }
        bail!("calibration refused: {why} (or pass --force-union to unite them anyway)");
    }
    if report.fit_quality.poor && !args.accept_poor_fit {
        bail!(
            "calibration refused: {} (pass --accept-poor-fit to save it anyway)",
            report.fit_quality.complaint()
        );
    }
    Ok((report, Some(union)))
}

/// A refusal of the core, with the flag that overrides a poor fit.
fn refusal(e: crate::calib::CalibError) -> anyhow::Error {
    match e {
        crate::calib::CalibError::PoorFit { .. } => {
            anyhow::anyhow!("calibration refused: {e} (pass --accept-poor-fit to save it anyway)")
        }
        e => anyhow::anyhow!("calibration refused: {e}"),
    }
}

/// Each file alone and under the united fit.
pub fn union_text(u: &SpinComparison, names: &[String]) -> String {
    let mut s = String::from(
        "\n  per file              alone std [nT]  united std [nT]  offset alone [nT]\n",
    );
    for (i, name) in names.iter().enumerate() {
        let (alone, offset) = match u.alone.get(i) {
            Some(Ok(r)) => (
                format!("{:.3}", r.quality_after.std_nt),
                format!(
                    "{:.1}, {:.1}, {:.1}",
                    r.correction.offset_nt[0], r.correction.offset_nt[1], r.correction.offset_nt[2]
                ),
            ),
            Some(Err(e)) => ("refused".into(), format!("alone: {e}")),
            None => (String::new(), String::new()),
        };
        s.push_str(&format!(
            "  {:<20} {:>15} {:>16.3}  {}\n",
            name,
            alone,
            u.united_std_nt.get(i).copied().unwrap_or(f64::NAN),
            offset
        ));
    }
    for f in u.sentences(names) {
        s.push_str(&format!("  warning: {f}\n"));
    }
    s
}

/// The before/after table (the study's Table 5, with standard deviations added).
pub fn report_text(r: &CalibReport, model: &str, files: usize) -> String {
    let (b, a) = (&r.quality_before, &r.quality_after);
    let mut s = String::new();
    let plural = if files == 1 { "" } else { "s" };
    s.push_str(&format!(
        "calibration of {model}: {files} file{plural}, {} samples, {} used\n",
        r.samples_total, r.samples_used
    ));
    for l in &r.left_out {
        s.push_str(&format!(
            "  left out {:>8}  {}\n",
            l.count,
            l.reason.describe()
        ));
    }
    let w = if a.window_s > 0.0 {
        format!("+ {:.2} s average", a.window_s)
    } else {
        "(no average)".into()
    };
    let comp = r.quality_compensated.as_ref();
    s.push_str(&format!(
        "\n  {:<16} {:>12} {:>12} {:>20}{}\n",
        "|B|",
        "raw",
        "corrected",
        format!("corrected {w}"),
        if comp.is_some() {
            format!(" {:>22}", "dynamics undone")
        } else {
            String::new()
        }
    ));
    type Row = (
        &'static str,
        fn(&crate::calib::Quality) -> f64,
        fn(&crate::calib::Quality) -> f64,
        usize,
    );
    let rows: [Row; 3] = [
        ("p-p [nT]", |q| q.ptp_nt, |q| q.ptp_avg_nt, 3),
        (
            "variance [nT²]",
            |q| q.variance_nt2,
            |q| q.variance_avg_nt2,
            4,
        ),
        ("std [nT]", |q| q.std_nt, |q| q.std_avg_nt, 4),
    ];
    for (name, plain, averaged, digits) in rows {
        s.push_str(&format!(
            "  {:<16} {:>12.2} {:>12.digits$} {:>20.digits$}",
            name,
            plain(b),
            plain(a),
            averaged(a)
        ));
        if let Some(c) = comp {
            s.push_str(&format!(" {:>22.digits$}", plain(c)));
        }
        s.push('\n');
    }
    if let Some(l) = &r.compensated_left_out {
        s.push_str(&format!(
            "  (dynamics undone at every sample; {} samples ({:.1} %) left out of that column:
   their derivative window misfits, a corner of the turn, or runs off an end)
",
            l.excluded,
            l.pct()
        ));
    }
    let (up, down) = r.coverage.hemisphere_fractions();
    s.push_str(&format!(
        "\n  field {:.1} nT ({}), method {}\n  coverage {:.0} % of {} cells (upper {:.0} %, lower {:.0} %), condition number {:.1}\n  {}, {}\n",
        r.field_nt,
        r.normalize.name(),
        r.method,
        100.0 * r.coverage.fraction(),
        r.coverage.cell_count(),
        100.0 * up,
        100.0 * down,
        r.condition_number,
        r.turn_rate_text(),
        if r.smear_s2 > 0.0 {
            format!("filter smear {:.3e} s² compensated", r.smear_s2)
        } else {
            "no filter smear to compensate".to_string()
        }
    ));
    s.push_str(&histogram_text(r));
    for w in &r.warnings {
        s.push_str(&format!("  warning: {w}\n"));
    }
    s
}

fn histogram_text(r: &CalibReport) -> String {
    let h = &r.residual_histogram;
    let max = h.counts.iter().copied().max().unwrap_or(0).max(1);
    let mut s = String::from("  residual |B| − field:\n");
    for (i, c) in h.counts.iter().enumerate() {
        let lo = h.start_nt + i as f64 * h.bin_nt;
        let bar = "█".repeat((40 * c).div_ceil(max));
        s.push_str(&format!("  {:>9.3} nT {:>8} {bar}\n", lo, c));
    }
    s
}

fn report_json(
    r: &CalibReport,
    output: &std::path::Path,
    orders: &[(&std::path::Path, &crate::io::readers::TimeOrder)],
) -> String {
    let q = |q: &crate::calib::Quality| {
        serde_json::json!({
            "mean_nt": q.mean_nt, "ptp_nt": q.ptp_nt, "variance_nt2": q.variance_nt2,
            "std_nt": q.std_nt, "window_s": q.window_s, "ptp_avg_nt": q.ptp_avg_nt,
            "variance_avg_nt2": q.variance_avg_nt2, "std_avg_nt": q.std_avg_nt,
        })
    };
    serde_json::json!({
        "output": output.display().to_string(),
        "method": r.method,
        "normalize": r.normalize.name(),
        "field_nt": r.field_nt,
        "matrix": r.correction.matrix,
        "offset_nt": r.correction.offset_nt,
        "smear_s2": r.smear_s2,
        "samples_total": r.samples_total,
        "samples_used": r.samples_used,
        "left_out": r.left_out.iter().map(|l| serde_json::json!({"reason": l.reason.describe(), "count": l.count})).collect::<Vec<_>>(),
        "coverage_pct": 100.0 * r.coverage.fraction(),
        "condition_number": r.condition_number,
        "median_rate_deg_s": r.turn_rate_judged().then_some(r.median_rate_deg_s),
        "median_spacing_s": r.median_spacing_s,
        "quality_before": q(&r.quality_before),
        "quality_after": q(&r.quality_after),
        "quality_compensated": r.quality_compensated.as_ref().map(q),
        "compensated_left_out": r.compensated_left_out.map(|l| serde_json::json!({"samples": l.excluded, "pct": l.pct(), "misfit_limit_nt": l.misfit_limit_nt, "why": "derivative window misfits (a corner of the turn) or runs off an end"})),
        "fit_quality": r.fit_quality.label(), "fit_residual_nt": r.fit_quality.residual_nt,
        "fit_explained_nt": r.fit_quality.explained_nt, "fit_ratio": r.fit_quality.ratio,
        "observability_pct": 100.0 * r.observability.ratio,
        "residual_histogram": {"start_nt": r.residual_histogram.start_nt, "bin_nt": r.residual_histogram.bin_nt, "counts": r.residual_histogram.counts},
        "warnings": r.warnings,
        // Each file's time order (steps back, repeated stamps, rows written twice).
        "time_order": orders.iter().map(|(f, o)| {
            let mut v = o.to_json();
            v["file"] = serde_json::json!(f.display().to_string());
            v
        }).collect::<Vec<_>>(),
    })
    .to_string()
}
