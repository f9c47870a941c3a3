//! `fluxmap map`: a walked survey to an anomaly grid, an image and a target list.

use super::common::{
    DEFAULT_DECLINATION_DEG, DEFAULT_INCLINATION_DEG, InputArgs, read_calibration, read_survey,
};
use crate::calib::Correction;
use crate::echo::Num;
use crate::io::export::{BundlePart, GridFormat, MapBundle, write_map_bundle};
use crate::io::profiles::resolve_sensor;
use crate::survey::dipole::{FieldDirection, MomentModel};
use crate::survey::grid::Grid;
use crate::survey::pipeline::{Levelling, MapOptions, SurveyError, SurveyMap, map_survey};
use crate::survey::plan::{Pattern, Plan, StartCorner};
use crate::survey::process::Despike;
use crate::survey::segment::SegmentMethod;
use crate::survey::targets::{Target, TargetOptions, TargetReport};
use crate::tui::widgets::map::{MapWidget, render_to_string};
use anyhow::bail;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Outputs shared by `map` and `grid`.
#[derive(Debug, Default, Clone, clap::Args)]
pub struct OutputArgs {
    /// Grid cell, m (default: min(0.25 m, spacing/4) for `map`, 0.25 m for `grid`).
    #[arg(long, value_name = "M")]
    pub cell: Option<f64>,
    /// Gap mask: triangles with a longer edge stay blank, m.
    #[arg(long, value_name = "M")]
    pub max_edge: Option<f64>,
    /// Where to write the grid.
    #[arg(long, value_name = "FILE")]
    pub grid_out: Option<PathBuf>,
    /// Grid format.
    #[arg(long, value_enum, default_value_t = GridFormat::Esri)]
    pub format: GridFormat,
    /// Also write a PNG image of the map.
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// Where to write the targets (x,y,amplitude_nt,depth_m,moment_am2,quality).
    #[arg(long, value_name = "FILE.csv")]
    pub targets_out: Option<PathBuf>,
    /// Draw the map in the terminal (characters; the TUI's widget).
    #[arg(long)]
    pub ascii: bool,
    /// Width of the --ascii map, characters.
    #[arg(long, default_value_t = 80, value_name = "COLS")]
    pub ascii_width: u16,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Target threshold in robust noise σ.
    #[arg(long, default_value_t = 8.0, value_name = "K")]
    pub k_sigma: f64,
    /// Earth-field inclination for the dipole fit, degrees (positive down).
    #[arg(
        long,
        default_value_t = DEFAULT_INCLINATION_DEG,
        value_name = "DEG",
        allow_hyphen_values = true
    )]
    pub inclination: f64,
    /// Earth-field declination from the strip direction (+y) towards +x, degrees.
    #[arg(
        long,
        default_value_t = DEFAULT_DECLINATION_DEG,
        value_name = "DEG",
        allow_hyphen_values = true
    )]
    pub declination: f64,
    /// Fit the dipole moment in any direction (remanence) instead of along the field.
    #[arg(long)]
    pub free_moment: bool,
    /// Sensor height above ground, m (depths are reported below ground).
    #[arg(long, default_value_t = 0.0, value_name = "M")]
    pub sensor_height: f64,
    #[command(flatten)]
    pub georef: super::georef::GeorefArgs,
}

impl OutputArgs {
    pub fn target_options(&self) -> anyhow::Result<TargetOptions> {
        for (name, v) in [
            ("--k-sigma", self.k_sigma),
            ("--inclination", self.inclination),
            ("--declination", self.declination),
            ("--sensor-height", self.sensor_height),
        ] {
            if !v.is_finite() {
                bail!("{name} must be a number, got {}", Num(v));
            }
        }
        if self.k_sigma <= 0.0 {
            bail!("--k-sigma must be positive, got {}", Num(self.k_sigma));
        }
        if self.sensor_height < 0.0 {
            bail!(
                "--sensor-height must be ≥ 0, got {}",
                Num(self.sensor_height)
            );
        }
        if !(-90.0..=90.0).contains(&self.inclination) {
            bail!(
                "--inclination must be within ±90°, got {}",
                Num(self.inclination)
            );
        }
        Ok(TargetOptions {
            k_sigma: self.k_sigma,
            field: FieldDirection {
                inclination_deg: self.inclination,
                declination_deg: self.declination,
            },
            moment: if self.free_moment {
                MomentModel::Free
            } else {
                MomentModel::Induced
            },
            sensor_height_m: self.sensor_height,
            ..TargetOptions::default()
        })
    }

    pub fn check_cell(&self) -> anyhow::Result<()> {
        for (name, v) in [("--cell", self.cell), ("--max-edge", self.max_edge)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                bail!("{name} must be a positive number of metres, got {}", Num(v));
            }
        }
        Ok(())
    }
}

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// The survey recording (CSV `t,x,y,z[,marker]` raw, or .lvm), or a session directory:
    /// its plan, its calibration and the strips its walk kept are then used.
    #[arg(value_name = "SURVEY.csv|SESSION_DIR")]
    pub file: PathBuf,
    /// The calibration profile of the sensor (from `fluxmap calibrate`).
    #[arg(long, value_name = "CAL.toml")]
    pub calibration: Option<PathBuf>,
    /// Map the raw |B| without a calibration (heading errors stay in the map).
    #[arg(long, conflicts_with = "calibration")]
    pub uncalibrated: bool,
    /// Number of strips planned (needed, but for a session directory).
    #[arg(long, value_name = "N")]
    pub strips: Option<usize>,
    /// Distance between strips, m (needed, but for a session directory).
    #[arg(long, value_name = "M")]
    pub spacing: Option<f64>,
    /// Walking pace, m/s (needed, but for a session directory).
    #[arg(long, value_name = "MPS")]
    pub speed: Option<f64>,
    /// Strip length, m (strips are then stretched between their ends).
    #[arg(long, value_name = "M")]
    pub length: Option<f64>,
    /// zigzag (the study's) or parallel strips.
    #[arg(long, value_enum, default_value_t = Pattern::ZigZag)]
    pub pattern: Pattern,
    /// The corner the first strip starts from.
    #[arg(long, value_enum, default_value_t = StartCorner::BottomLeft)]
    pub start: StartCorner,
    /// How strips are found.
    #[arg(long, value_enum, default_value_t = SegmentMethod::Heading)]
    pub segment: SegmentMethod,
    /// Where to write the positioned, levelled points (x,y,value_nt,strip,t).
    #[arg(long, value_name = "FILE.csv")]
    pub points_out: Option<PathBuf>,
    /// Read the whole recording into memory (the exact path: memory grows with the recording,
    /// ≈ 80 bytes a sample). By default a file of 64 MB or more is mapped in bounded memory.
    #[arg(long, conflicts_with = "bounded")]
    pub in_memory: bool,
    /// Map in bounded memory whatever the file's size (two passes over the file).
    #[arg(long)]
    pub bounded: bool,
    /// Map a recording that looks like a calibration spin (the field's direction in the
    /// sensor frame spread over the sphere, as a hand spin spreads it), which is refused.
    #[arg(long)]
    pub allow_spin: bool,
    /// The study's |deviation| instead of the signed anomaly.
    #[arg(long)]
    pub absolute: bool,
    /// Remove the mean of the whole survey instead of each strip's median (the study's).
    #[arg(long)]
    pub no_level: bool,
    /// Keep spikes.
    #[arg(long)]
    pub no_despike: bool,
    /// Remove the along-track offset between up and down strips.
    #[arg(long)]
    pub destagger: bool,
    /// Centred moving average of |B| before binning, s.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub smooth: f64,
    /// Base-station file for diurnal correction (CSV with `t` and `total` columns, nT).
    #[arg(long, value_name = "BASE.csv")]
    pub base: Option<PathBuf>,
    /// Sensor profile for the input's units and rate.
    #[arg(long, default_value = "generic", value_name = "NAME|PATH")]
    pub sensor: String,
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub positioned: super::positioned::PositionedArgs,
    #[command(flatten)]
    pub out: OutputArgs,
    #[command(flatten)]
    pub gnss: super::gnss_args::MapGnssArgs,
}

/// The report printed (or emitted as JSON).
#[derive(Debug, Serialize)]
pub struct Report {
    pub file: String,
    pub samples: usize,
    pub rows_left_out: usize,
    pub strips_found: usize,
    pub strips_planned: usize,
    pub warnings: Vec<String>,
    pub grid: GridSummary,
    pub noise_sigma_nt: f64,
    pub threshold_nt: f64,
    pub targets: Vec<TargetRow>,
    pub stagger_m: Option<f64>,
    pub written: Vec<String>,
    /// How GNSS positioned the survey (absent without positions).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gnss: Option<super::gnss_args::GnssReport>,
}

#[derive(Debug, Serialize)]
pub struct GridSummary {
    pub nx: usize,
    pub ny: usize,
    pub cell_m: f64,
    pub x0_m: f64,
    pub y0_m: f64,
    pub filled_pct: f64,
    pub min_nt: Option<f64>,
    pub max_nt: Option<f64>,
}

impl GridSummary {
    /// The report's grid line; `unit` follows the range (" nT", or "" for a value of the
    /// file's own units).
    pub fn line(&self, unit: &str) -> String {
        let value = |v: Option<f64>| v.map_or("-".into(), |v| format!("{:.1}", Shown(v)));
        format!(
            "grid {} × {} cells of {} m from ({:.2}, {:.2}) m, {:.0} % filled, {} … {}{unit}",
            self.nx,
            self.ny,
            Num(self.cell_m),
            Shown(self.x0_m),
            Shown(self.y0_m),
            self.filled_pct,
            value(self.min_nt),
            value(self.max_nt),
        )
    }
}

/// A number of a text report, written as `f64` writes it with the same width, precision and
/// sign flags, except that a value which rounds to zero is written as zero: `0.00`, never
/// `-0.00` (an origin a millimetre below zero is no negative place).
#[derive(Clone, Copy, Debug)]
pub struct Shown(pub f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let negative_zero = v.is_finite() && v.is_sign_negative() && {
            let digits = match f.precision() {
                Some(p) => format!("{:.p$}", v),
                None => v.to_string(),
            };
            !digits.bytes().any(|b| (b'1'..=b'9').contains(&b))
        };
        std::fmt::Display::fmt(&Num(if negative_zero { 0.0 } else { v }), f)
    }
}

#[derive(Debug, Serialize)]
pub struct TargetRow {
    pub x: f64,
    pub y: f64,
    pub amplitude_nt: f64,
    pub depth_m: Option<f64>,
    pub moment_am2: Option<f64>,
    pub quality: f64,
}

pub fn grid_summary(g: &Grid) -> GridSummary {
    let range = g.range();
    GridSummary {
        nx: g.nx,
        ny: g.ny,
        cell_m: g.cell_m,
        x0_m: g.x0_m,
        y0_m: g.y0_m,
        filled_pct: 100.0 * g.filled() as f64 / (g.nx * g.ny).max(1) as f64,
        min_nt: range.map(|r| r.0),
        max_nt: range.map(|r| r.1),
    }
}

pub fn target_rows(t: &[Target]) -> Vec<TargetRow> {
    let fin = |v: f64| v.is_finite().then_some(v);
    t.iter()
        .map(|t| TargetRow {
            x: t.x_m,
            y: t.y_m,
            amplitude_nt: t.amplitude_nt,
            depth_m: fin(t.depth_m),
            moment_am2: fin(t.moment_am2),
            quality: t.quality,
        })
        .collect()
}

/// The bundle files `--grid-out`, `--png` and `--targets-out` ask for, in that order.
pub fn bundle_files(out: &OutputArgs) -> Vec<(BundlePart, PathBuf)> {
    [
        (BundlePart::Grid(out.format), &out.grid_out),
        (BundlePart::Png, &out.png),
        (BundlePart::Targets, &out.targets_out),
    ]
    .into_iter()
    .filter_map(|(part, path)| path.clone().map(|p| (part, p)))
    .collect()
}

/// Writes the bundle files asked for; returns what was written, as the report names them.
fn write_bundle(
    bundle: &MapBundle<'_>,
    files: &[(BundlePart, PathBuf)],
) -> anyhow::Result<Vec<String>> {
    let written = write_map_bundle(bundle, files)?;
    Ok(written.iter().map(|p| p.display().to_string()).collect())
}

/// Writes the grid, PNG and targets asked for; returns what was written.
pub fn write_outputs(
    out: &OutputArgs,
    grid: &Grid,
    targets: &TargetReport,
) -> anyhow::Result<Vec<String>> {
    let bundle = MapBundle {
        grid,
        targets: &targets.targets,
        points: &[],
    };
    write_bundle(&bundle, &bundle_files(out))
}

/// The terminal map with a legend line.
pub fn ascii_map(grid: &Grid, targets: &[Target], width: u16) -> String {
    let w = width.clamp(10, 400);
    let base = MapWidget::new(grid).colour(false);
    let s = base.metres_per_column(w, u16::MAX / 4);
    let rows = ((grid.ny as f64 * grid.cell_m) / (2.0 * s))
        .ceil()
        .clamp(1.0, 200.0) as u16;
    let s = base.metres_per_column(w, rows);
    let clip = base.scale_nt();
    let widget = base.targets(targets.iter().map(|t| (t.x_m, t.y_m)));
    let mut text = render_to_string(widget, w, rows);
    text.push_str(&format!(
        "north up; one character = {:.2} m × {:.2} m; full scale ±{:.1} nT; positive \" .:-=+*#%@\", negative \" .,;~ouvwW\"; X = target\n",
        s,
        2.0 * s,
        clip
    ));
    text
}

pub fn print_report(r: &Report, json: bool) -> anyhow::Result<()> {
    if json {
        say!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    if r.strips_planned == 0 {
        say!("{}: {} points", r.file, r.samples);
    } else {
        say!(
            "{}: {} samples, {} strips found, {} planned",
            r.file,
            r.samples,
            r.strips_found,
            r.strips_planned
        );
    }
    for n in r.gnss.iter().flat_map(|g| &g.notes) {
        say!("{n}");
    }
    for w in &r.warnings {
        say!("warning: {w}");
    }
    say!("{}", r.grid.line(" nT"));
    if let Some(s) = r.stagger_m {
        say!("stagger removed: {:+.3} m", Shown(s));
    }
    say!(
        "noise σ {:.2} nT, threshold {:.1} nT, {} targets",
        Num(r.noise_sigma_nt),
        Num(r.threshold_nt),
        r.targets.len()
    );
    if !r.targets.is_empty() {
        say!("       x m     y m   amp nT  depth m  moment A·m²  quality");
        for t in &r.targets {
            let o = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
            say!(
                "  {:8.2} {:7.2} {:8.1} {:>8} {:>12} {:8.3}",
                Shown(t.x),
                Shown(t.y),
                t.amplitude_nt,
                o(t.depth_m, 2),
                o(t.moment_am2, 3),
                t.quality
            );
        }
    }
    for w in &r.written {
        say!("wrote {w}");
    }
    Ok(())
}

pub(super) fn plan_from(args: &Args, rate_hz: f64) -> anyhow::Result<Plan> {
    let (Some(strips), Some(spacing_m), Some(speed_m_s)) = (args.strips, args.spacing, args.speed)
    else {
        bail!(
            "map needs --strips, --spacing and --speed (or a session directory, whose plan it takes)"
        );
    };
    Ok(Plan {
        strips,
        spacing_m,
        length_m: args.length,
        speed_m_s,
        rate_hz,
        pattern: args.pattern,
        start: args.start,
    })
}

/// A session directory given as the file: its walk, with the plan and calibration it recorded
/// filling what the command line left out.
fn session_input(args: &mut Args) -> anyhow::Result<Option<super::session_input::SessionSurvey>> {
    use super::session_input::{fill_map_args, is_session_dir, session_survey};
    if !is_session_dir(&args.file) {
        return Ok(None);
    }
    let s = session_survey(&args.file)?;
    fill_map_args(args, &s);
    Ok(Some(s))
}

/// A survey that could not be mapped, named by file, and by the lines of the rows that made its
/// grid too large when that was the reason.
fn survey_error(e: SurveyError, rec: &crate::io::readers::Recording) -> anyhow::Error {
    let file = rec.path.display();
    match &e {
        SurveyError::Extent(x) => {
            let first = rec.lines.line_of(x.span.start);
            let last = rec.lines.line_of(x.span.end.saturating_sub(1));
            match (first, last) {
                (Some(a), Some(b)) => anyhow::anyhow!("{file}:{a}–{b}: {x}"),
                _ => anyhow::anyhow!("{file}: {x}"),
            }
        }
        _ => anyhow::Error::new(e).context(file.to_string()),
    }
}

pub fn run(mut args: Args) -> anyhow::Result<()> {
    super::common::refuse_a_pipe_as_survey(&args.file, "map")?;
    // A survey that carries its own positions (x/y or lat/lon and a value) takes its own path.
    if !super::session_input::is_session_dir(&args.file)
        && (args.positioned.asked() || crate::io::positioned::is_positioned_file(&args.file))
    {
        return super::positioned::run_map(args);
    }
    // A session recorded headless with a receiver: no plan, mapped by its positions.
    if super::map_gnss_session::is_gnss_walk(&args) {
        return super::map_gnss_session::run(args);
    }
    if args.out.georef.asked() {
        bail!(
            "--origin, --azimuth, --epsg, --utm-zone and --targets-geojson place a positioned survey; for a time-positioned one, write its points with --points-out and place them with `fluxmap grid POINTS.csv --origin E,N --azimuth DEG --epsg CODE`"
        );
    }
    // A `record` session (no walk started): mapped by the command line's plan, or refused saying so.
    super::map_unplanned::plan_from_the_command_line(&mut args)?;
    let gnss_input = args.file.clone();
    // A large session (or --bounded) is streamed: super::map_bounded::session.
    let bounded_session = super::map_bounded::session::prepare(&mut args)?;
    let session = match bounded_session {
        Some(_) => None,
        None => session_input(&mut args)?,
    };
    let sensor_file = super::common::sensor_profile_file(None, &args.sensor);
    // The session directory as given (its every file an input: a session's samples are read
    // through `args.file`, rewritten to them) and the GNSS log the survey is placed by.
    let mut inputs: Vec<&Path> = vec![&args.file, &gnss_input];
    inputs.extend(args.calibration.as_deref());
    inputs.extend(args.base.as_deref());
    inputs.extend(sensor_file.as_deref());
    inputs.extend(args.gnss.gnss.as_deref());
    super::common::check_outputs(
        &[
            args.out.grid_out.as_deref(),
            args.out.png.as_deref(),
            args.out.targets_out.as_deref(),
            args.points_out.as_deref(),
        ],
        &inputs,
    )?;
    args.out.check_cell()?;
    let targets = args.out.target_options()?;
    if !(args.smooth.is_finite() && args.smooth >= 0.0) {
        bail!(
            "--smooth must be a non-negative number of seconds, got {}",
            Num(args.smooth)
        );
    }
    let (correction, calibration) = match (&args.calibration, args.uncalibrated) {
        (Some(p), _) => {
            let c = read_calibration(p)?;
            (c.correction(), Some(c))
        }
        (None, true) => (Correction::IDENTITY, None),
        (None, false) => bail!(
            "map needs --calibration CAL.toml (made by `fluxmap calibrate`), or --uncalibrated to map the raw |B|"
        ),
    };
    let profile = resolve_sensor(&args.sensor)?;
    let base = args
        .base
        .as_deref()
        .map(super::map_base::read_base_station)
        .transpose()?;
    // With --gnss too: the bounded map places its points by the fixes as the held one does.
    let bounded_file = session.is_none() && super::map_bounded::wants_bounded(&args);
    if bounded_file || bounded_session.is_some() {
        let read = args
            .input
            .read_options_for(&profile, args.calibration.as_deref())?;
        let inputs = super::map_bounded::Inputs {
            read: &read,
            correction: &correction,
            calibration: calibration.as_ref(),
            base: base.as_ref(),
            default_rate_hz: profile.default_rate_hz,
            targets,
        };
        if let Some(s) = &bounded_session {
            return super::map_bounded::session::run(&args, &inputs, s);
        }
        if super::map_bounded::run(&args, &inputs)? {
            return Ok(());
        }
    }
    let (mut rec, mut time_breaks) = match session {
        Some(s) => (
            super::session_input::session_recording(s, &args.file),
            Vec::new(),
        ),
        None => {
            let read = args
                .input
                .read_options_for(&profile, args.calibration.as_deref())?;
            // Placed by GNSS, a sample's time is its link to the fixes: a gap stays a gap.
            let breaks = if args.gnss.source(&args.file).is_some() {
                crate::io::time_rows::Breaks::Keep
            } else {
                crate::io::time_rows::Breaks::Close
            };
            read_survey(&args.file, &read, breaks)?
        }
    };
    // Whole-second stamps at 50 Hz would place fifty samples on one spot: re-stamped or refused.
    time_breaks.extend(super::map_stamps::settle_coarse_stamps(&mut rec)?);
    let times: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
    let dt_s = crate::calib::quality::median_spacing_s(&times);
    let rate_hz = match args.input.rate {
        Some(r) => r,
        None => {
            if dt_s.is_finite() && dt_s > 0.0 {
                1.0 / dt_s
            } else {
                profile.default_rate_hz.unwrap_or(1.0)
            }
        }
    };
    let plan = plan_from(&args, rate_hz)?;
    plan.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    let options = map_options(&args, plan, targets);
    let mut pre_warnings = time_breaks;
    if args.input.rate.is_none() {
        pre_warnings.extend(super::map_checks::slow_samples(
            &args.file, dt_s, args.speed,
        ));
    }
    if let Some(b) = &base {
        pre_warnings.extend(b.notes.iter().cloned());
        pre_warnings.extend(b.coverage(times.iter().copied())?);
    }
    if let Some(c) = &calibration {
        pre_warnings.extend(super::common::calibration_fits(c, &rec)?);
    }
    if args.uncalibrated {
        pre_warnings.push(UNCALIBRATED_WARNING.into());
    }
    super::map_spin::refuse_a_spin(&args.file, &rec.samples, &correction, args.allow_spin)?;
    let mut map: SurveyMap = map_survey(
        &rec.samples,
        &rec.markers,
        &correction,
        base.as_ref().map(|b| &b.station),
        &options,
    )
    .map_err(|e| survey_error(e, &rec))?;
    let gnss = super::gnss_args::apply_gnss(&args.gnss, &gnss_input, &mut map, &options)?;
    emit(
        &args,
        &map,
        rec.samples.len(),
        rec.bad_rows.len(),
        pre_warnings,
        gnss,
    )
}

/// The warning of a map of the raw |B|.
pub(super) const UNCALIBRATED_WARNING: &str =
    "no calibration: heading errors of the raw sensor stay in the map";

/// The processing options the command line asks for, on `plan`.
pub(super) fn map_options(args: &Args, plan: Plan, targets: TargetOptions) -> MapOptions {
    MapOptions {
        plan,
        segment: args.segment,
        smooth_s: args.smooth,
        levelling: if args.no_level {
            Levelling::GlobalMean
        } else {
            Levelling::StripMedian
        },
        absolute: args.absolute,
        despike: (!args.no_despike).then(Despike::default),
        destagger: args.destagger,
        cell_m: args.out.cell,
        max_edge_m: args.out.max_edge,
        targets,
        ..MapOptions::default()
    }
}

/// Refuses a map of `file` whose points `(xs, ys)` — those the grid is made from — cover less
/// ground than cells of `cell_m` can show; the warning for a small one, counting the grid's
/// cells ([`crate::survey::grid::coverage`]). Before anything is written: no file is left
/// behind of a map that was refused. `map`, `grid` and a headless session's map all judge by
/// it.
pub(super) fn walk_coverage(
    file: &Path,
    xs: &[f64],
    ys: &[f64],
    cell_m: f64,
) -> anyhow::Result<Option<String>> {
    use crate::survey::grid::{Coverage, coverage};
    match coverage(xs, ys, cell_m) {
        Coverage::Mappable => Ok(None),
        Coverage::Small(w) => Ok(Some(w)),
        Coverage::TooSmall(why) => bail!("{}: {why}", file.display()),
    }
}

/// Writes the files asked for and prints the report of `map` (made from `samples` samples,
/// `rows_left_out` rows refused), `pre_warnings` before the map's own.
pub(super) fn emit(
    args: &Args,
    map: &SurveyMap,
    samples: usize,
    rows_left_out: usize,
    pre_warnings: Vec<String>,
    gnss: Option<super::gnss_args::GnssReport>,
) -> anyhow::Result<()> {
    let mut warnings = pre_warnings;
    warnings.extend(super::map_checks::smoothing(
        args.smooth,
        map,
        args.spacing,
    )?);
    let xs: Vec<f64> = map.points.iter().map(|p| p.x_m).collect();
    let ys: Vec<f64> = map.points.iter().map(|p| p.y_m).collect();
    warnings.extend(walk_coverage(&args.file, &xs, &ys, map.grid.cell_m)?);
    let mut files = bundle_files(&args.out);
    if let Some(p) = &args.points_out {
        files.push((BundlePart::Points, p.clone()));
    }
    let bundle = MapBundle {
        grid: &map.grid,
        targets: &map.targets.targets,
        points: &map.points,
    };
    let written = write_bundle(&bundle, &files)?;
    warnings.extend(map.warnings.iter().cloned());
    let report = Report {
        file: args.file.display().to_string(),
        samples,
        rows_left_out,
        strips_found: map.segmentation.found(),
        strips_planned: map.segmentation.planned,
        warnings,
        grid: grid_summary(&map.grid),
        noise_sigma_nt: map.targets.noise_sigma_nt,
        threshold_nt: map.targets.threshold_nt,
        targets: target_rows(&map.targets.targets),
        stagger_m: map.stagger_m,
        written,
        gnss,
    };
    if args.out.ascii && !args.out.json {
        say_part!(
            "{}",
            ascii_map(&map.grid, &map.targets.targets, args.out.ascii_width)
        );
    }
    print_report(&report, args.out.json)
}

#[cfg(test)]
mod tests {
    use super::Shown;

    #[test]
    fn a_value_that_rounds_to_zero_is_written_without_a_minus() {
        assert_eq!(format!("{:.2}", Shown(-0.001)), "0.00");
        assert_eq!(format!("{:.2}", Shown(-0.0)), "0.00");
        assert_eq!(format!("{}", Shown(-0.0)), "0");
        assert_eq!(format!("{:8.2}", Shown(-0.004)), "    0.00");
        assert_eq!(format!("{:+.3}", Shown(-0.0004)), "+0.000");
        assert_eq!(format!("{:.1}", Shown(-0.04)), "0.0");
        // Anything else as f64 writes it.
        assert_eq!(format!("{:.2}", Shown(-0.006)), "-0.01");
        assert_eq!(format!("{:+.3}", Shown(-0.002)), "-0.002");
        assert_eq!(format!("{:7.2}", Shown(12.345)), "  12.35");
        assert_eq!(format!("{:.2}", Shown(f64::NEG_INFINITY)), "-inf");
        assert_eq!(format!("{:.2}", Shown(f64::NAN)), "NaN");
    }
}
