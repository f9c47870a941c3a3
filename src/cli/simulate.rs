//! `fluxmap simulate spin|static|survey`: the physical simulator, writing `t,x,y,z` in nT and,
//! on request, the ground truth of every sample.

use super::common::{DEFAULT_DECLINATION_DEG, DEFAULT_INCLINATION_DEG};
use crate::io::profiles::resolve_sensor;
use crate::sim::SimError;
use crate::sim::engine::TruthRow;
use crate::sim::field::{Dipole, EarthField, FieldModel};
use crate::sim::motion::Walker;
use crate::sim::run::{DEFAULT_SPIN_RATE_DEG_S, MotionPlan, Scenario, SimOutput, simulate};
use crate::sim::sensor::{SensorErrors, SensorModel, economical_analog_rate_hz};
use crate::survey::plan::{MAX_STRIPS, Pattern, Plan};
use anyhow::{Context, bail};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// A calibration hand spin through random orientations.
    #[default]
    Spin,
    /// Random orientations, each held still (held-out evaluation, noise studies).
    Static,
    /// A walked survey: strips in the scan orientation, idle between them.
    Survey,
}

/// `fluxmap simulate MODE`: each mode a subcommand with the flags it uses, so its `--help`
/// lists only those.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    fluxmap simulate spin --sensor mag649 -o spin.csv\n  \
    fluxmap simulate static --sensor mag649 --duration 600 --holds 1 -o still.csv\n  \
    fluxmap simulate survey --sensor mag649 --strips 10 --spacing 1 --length 20 --speed 1 \\\n      \
    --target 4,8,0.6,1.5 --target 7,15,0.8,3 --drift 20 -o survey.csv --truth truth.csv")]
pub struct Args {
    #[command(subcommand)]
    pub mode: ModeArgs,
}

#[derive(Debug, clap::Subcommand)]
pub enum ModeArgs {
    /// A calibration hand spin through random orientations.
    #[command(
        after_help = "Example:\n  fluxmap simulate spin --sensor mag649 --spin-rate 36 -o spin.csv"
    )]
    Spin(SpinArgs),
    /// Random orientations, each held still (held-out evaluation, noise studies).
    #[command(
        after_help = "Example:\n  fluxmap simulate static --sensor mag649 --duration 600 --holds 1 -o still.csv"
    )]
    Static(StaticArgs),
    /// A walked survey: strips in the scan orientation, idle between them.
    #[command(
        after_help = "Example:\n  fluxmap simulate survey --sensor mag649 --strips 10 --spacing 1 --length 20 --speed 1 \\\n      \
        --target 4,8,0.6,1.5 --target 7,15,0.8,3 --drift 20 -o survey.csv --truth truth.csv"
    )]
    Survey(SurveyArgs),
}

/// The spin's own flags.
#[derive(Debug, clap::Args)]
pub struct SpinArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Duration of the spin, s (default 120: long enough at the default spin rate for the
    /// ≥ 90 % coverage the TUI asks for).
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = positive_f64)]
    pub duration: Option<f64>,
    /// Mean angular rate of the spin, °/s (default 36, the study's slow spin).
    #[arg(long, value_name = "DEG_S", allow_hyphen_values = true, value_parser = positive_f64)]
    pub spin_rate: Option<f64>,
}

/// The static holds' own flags.
#[derive(Debug, clap::Args)]
pub struct StaticArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Duration of the run, s (default 60).
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = positive_f64)]
    pub duration: Option<f64>,
    /// Number of static holds, each held for duration / holds.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub holds: u32,
}

/// The survey's own flags (its duration follows from its plan).
#[derive(Debug, clap::Args)]
pub struct SurveyArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Add a `marker` column with strip_start / strip_end at the strips' first and last samples.
    #[arg(long)]
    pub markers: bool,
    /// Number of strips (default 10).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=MAX_STRIPS as i64))]
    pub strips: Option<u32>,
    /// Distance between strips, m (default 1).
    #[arg(long, value_name = "M", allow_hyphen_values = true, value_parser = positive_f64)]
    pub spacing: Option<f64>,
    /// Length of each strip, m (default 20).
    #[arg(long, value_name = "M", allow_hyphen_values = true, value_parser = positive_f64)]
    pub length: Option<f64>,
    /// Walking pace, m/s (default 1).
    #[arg(long, value_name = "MPS", allow_hyphen_values = true, value_parser = positive_f64)]
    pub speed: Option<f64>,
    /// zigzag (the study's) or parallel strips.
    #[arg(long, value_enum)]
    pub pattern: Option<Pattern>,
    /// Pace variation, fraction (default 0.05 = ±5 %).
    #[arg(long, value_name = "F")]
    pub pace_jitter: Option<f64>,
    /// Hand wobble, rms degrees (default 1.5).
    #[arg(long, value_name = "DEG")]
    pub wobble: Option<f64>,
    /// Sensor height above the plane target depths are measured from, m (default 0).
    #[arg(long, value_name = "M")]
    pub sensor_height: Option<f64>,
    /// Write a positioned survey (a gradiometer logger's fiducials with x, y, both sensors'
    /// total field and the line) in this layout instead of the raw `t,x,y,z`.
    #[arg(long, value_enum, value_name = "LAYOUT")]
    pub positioned: Option<crate::io::positioned::write::PositionedLayout>,
    /// With --positioned: the logged position runs this far ahead of the sensor along the
    /// walk, m (a stagger to measure and remove).
    #[arg(
        long,
        value_name = "M",
        allow_hyphen_values = true,
        requires = "positioned"
    )]
    pub stagger: Option<f64>,
    #[command(flatten)]
    pub gnss: super::gnss_args::SimGnssArgs,
}

/// The flags every mode uses: the sensor, its signal chain, the field and the outputs.
#[derive(Debug, Default, clap::Args)]
pub struct CommonArgs {
    /// Sensor profile: mag649, mag648, generic, or a path to a profile (.toml).
    #[arg(long, value_name = "NAME")]
    pub sensor: String,
    /// Output CSV (t,x,y,z in nT).
    #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
    pub output: PathBuf,
    /// Also write the truth of every sample: t,x_m,y_m,state,strip,anomaly_nt,total_nt.
    #[arg(long, value_name = "TRUTH.csv")]
    pub truth: Option<PathBuf>,
    /// Sampling rate fs, Hz (default: the profile's).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true, value_parser = positive_f64)]
    pub rate: Option<f64>,
    /// Seed of the sensor's errors, the motion and the noise.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Conversions averaged into each sample by the converter (1 = none; default: profile's).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub internal_avg: Option<u32>,
    /// The sensor's −3 dB bandwidth, Hz (default: the profile's).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true, value_parser = positive_f64)]
    pub bandwidth: Option<f64>,
    /// Order of the sensor's low-pass (default: the profile's).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub filter_order: Option<u32>,
    /// Rate of the simulated analog world, Hz (default 50,000; a survey runs at 4 × fs, at least 10 × the bandwidth).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true, value_parser = positive_f64)]
    pub analog_rate: Option<f64>,
    /// Start with a cold sensor (its offset drifts over the warm-up time).
    #[arg(long)]
    pub cold: bool,
    /// Put the sensor's errors at the data sheet's limits (the study's model) instead of
    /// drawing them within the limits.
    #[arg(long)]
    pub at_spec: bool,
    /// A buried target: x, y, depth (m) and moment (A·m²), magnetised along the Earth field
    /// (a spin or a hold stands at x = y = 0).
    #[arg(long = "target", value_name = "X,Y,DEPTH,MOMENT", allow_hyphen_values = true,
          value_parser = parse_target)]
    pub targets: Vec<Dipole>,
    /// Diurnal drift of the total field, nT per hour.
    #[arg(
        long,
        value_name = "NT_PER_H",
        allow_hyphen_values = true,
        default_value_t = 0.0
    )]
    pub drift: f64,
    /// Site latitude for the World Magnetic Model, degrees (with --lon and --date).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true, requires_all = ["lon", "date"],
          conflicts_with_all = ["field", "inclination", "declination"])]
    pub lat: Option<f64>,
    /// Site longitude, degrees east.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true, requires_all = ["lat", "date"])]
    pub lon: Option<f64>,
    /// Date for the World Magnetic Model, YYYY-MM-DD.
    #[arg(long, value_name = "YYYY-MM-DD", requires_all = ["lat", "lon"])]
    pub date: Option<String>,
    /// Earth field total intensity, nT (default 45,000).
    #[arg(long, value_name = "NT", allow_hyphen_values = true, value_parser = positive_f64)]
    pub field: Option<f64>,
    /// Inclination, degrees (positive down; default 60, as `map` takes it).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub inclination: Option<f64>,
    /// Declination, degrees east (default 0).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub declination: Option<f64>,
}

/// Everything a simulation takes, whatever its mode: the subcommand's flags, with the other
/// modes' left at their defaults (which the mode's own run never reads).
#[derive(Debug, Default)]
pub struct Params {
    pub mode: Mode,
    pub common: CommonArgs,
    pub markers: bool,
    pub duration: Option<f64>,
    pub spin_rate: Option<f64>,
    pub holds: u32,
    pub strips: Option<u32>,
    pub spacing: Option<f64>,
    pub length: Option<f64>,
    pub speed: Option<f64>,
    pub pattern: Option<Pattern>,
    pub pace_jitter: Option<f64>,
    pub wobble: Option<f64>,
    pub sensor_height: Option<f64>,
    pub positioned: Option<crate::io::positioned::write::PositionedLayout>,
    pub stagger: Option<f64>,
    pub gnss: super::gnss_args::SimGnssArgs,
}

impl From<ModeArgs> for Params {
    fn from(m: ModeArgs) -> Params {
        match m {
            ModeArgs::Spin(a) => Params {
                mode: Mode::Spin,
                common: a.common,
                duration: a.duration,
                spin_rate: a.spin_rate,
                holds: 1,
                ..Params::default()
            },
            ModeArgs::Static(a) => Params {
                mode: Mode::Static,
                common: a.common,
                duration: a.duration,
                holds: a.holds,
                ..Params::default()
            },
            ModeArgs::Survey(a) => Params {
                mode: Mode::Survey,
                common: a.common,
                markers: a.markers,
                holds: 1,
                strips: a.strips,
                spacing: a.spacing,
                length: a.length,
                speed: a.speed,
                pattern: a.pattern,
                pace_jitter: a.pace_jitter,
                wobble: a.wobble,
                sensor_height: a.sensor_height,
                positioned: a.positioned,
                stagger: a.stagger,
                gnss: a.gnss,
                ..Params::default()
            },
        }
    }
}

/// A finite number above zero.
fn positive_f64(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a positive number, got {s}"))
    }
}

/// `X,Y,DEPTH,MOMENT` → a dipole.
fn parse_target(s: &str) -> Result<Dipole, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(format!(
            "'{s}' needs four numbers X,Y,DEPTH,MOMENT (m, m, m, A·m²), e.g. 4,8,0.6,1.5"
        ));
    }
    let mut v = [0.0; 4];
    for (i, (p, name)) in parts.iter().zip(["X", "Y", "DEPTH", "MOMENT"]).enumerate() {
        v[i] = p
            .parse()
            .map_err(|_| format!("{name} '{p}' in '{s}' is not a number"))?;
    }
    Dipole::new(v[0], v[1], v[2], v[3]).map_err(|e| e.to_string())
}

/// The command-line flag a simulation parameter comes from, so errors name what to change.
fn flag_of(field: &str) -> &'static str {
    match field {
        "rate_hz" => "--rate",
        "analog_rate_hz" => "--analog-rate",
        "internal_avg" => "--internal-avg",
        "bandwidth_hz" => "--bandwidth",
        "filter_order" => "--filter-order",
        "duration_s" => "--duration",
        "spin_rate_deg_s" => "--spin-rate",
        "holds" => "--holds",
        "strips" => "--strips",
        "spacing_m" => "--spacing",
        "length_m" => "--length",
        "speed_m_s" => "--speed",
        "pace_jitter" => "--pace-jitter",
        "wobble_deg" => "--wobble",
        "sensor_height_m" => "--sensor-height",
        "field_nt" => "--field",
        "inclination_deg" => "--inclination",
        "declination_deg" => "--declination",
        "date" => "--date",
        _ => "",
    }
}

/// A library error re-worded to name the flag at fault.
fn with_flag(e: SimError) -> anyhow::Error {
    match &e {
        SimError::Invalid { field, reason } if !flag_of(field).is_empty() => {
            anyhow::anyhow!("{}: {reason}", flag_of(field))
        }
        _ => anyhow::Error::new(e),
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let args = Params::from(args.mode);
    if let Some(layout) = args.positioned {
        return run_positioned(&args, layout);
    }
    let sensor_file = super::common::sensor_profile_file(None, &args.common.sensor);
    let inputs: Vec<&Path> = sensor_file.as_deref().into_iter().collect();
    super::common::check_outputs(
        &[
            Some(args.common.output.as_path()),
            args.common.truth.as_deref(),
            args.gnss.gnss_out.as_deref(),
        ],
        &inputs,
    )?;
    let scenario = scenario_of(&args)?;
    check_size(&args, &scenario)?;
    let out = simulate(&scenario).map_err(with_flag)?;
    let markers = args.markers.then(|| strip_markers(&out.truth));
    write_samples(&args.common.output, &out, markers.as_deref())?;
    if let Some(path) = &args.common.truth {
        write_truth(path, &out.truth)?;
    }
    super::gnss_args::write_sim_gnss(&args.gnss, &out, args.common.seed)?;
    eprintln!(
        "fluxmap simulate: {} samples at {} Hz ({:.1} s) to {}{}",
        out.samples.len(),
        scenario.chain.rate_hz,
        out.samples.last().map_or(0.0, |s| s.t),
        args.common.output.display(),
        args.common
            .truth
            .as_ref()
            .map(|p| format!(", truth to {}", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}

/// The most samples one run holds (each sample and its truth row are held until written: about
/// 5 GB at this count), so a mistyped duration or pace is refused before memory runs out.
const MAX_SIM_SAMPLES: f64 = 5e7;

/// Refuses a run that would hold more than [`MAX_SIM_SAMPLES`], naming the flag that makes it
/// so long (`--duration`, or a survey's `--speed`, `--length` and `--strips`).
fn check_size(args: &Params, scenario: &Scenario) -> anyhow::Result<()> {
    let rate_hz = scenario.chain.rate_hz;
    let (duration_s, flag) = match &scenario.motion {
        MotionPlan::Spin { duration_s, .. }
        | MotionPlan::Static { duration_s, .. }
        | MotionPlan::RandomPoints { duration_s, .. } => (*duration_s, "--duration".to_string()),
        MotionPlan::Survey(w) => {
            let Some(d) = w.plan.expected_duration_s(w.turn_s) else {
                return Ok(());
            };
            let given: Vec<String> = [
                ("--speed", args.speed),
                ("--length", args.length),
                ("--strips", args.strips.map(f64::from)),
            ]
            .into_iter()
            .filter_map(|(f, v)| v.map(|v| format!("{f} {v}")))
            .collect();
            let flags = if given.is_empty() {
                "the plan".to_string()
            } else {
                given.join(", ")
            };
            (d, flags)
        }
    };
    let samples = duration_s * rate_hz;
    // Written so that a NaN is refused too.
    if samples.is_nan() || samples > MAX_SIM_SAMPLES {
        bail!(
            "{flag}: a run of {duration_s:.3e} s at {rate_hz} Hz would be {samples:.3e} samples, more than one run holds ({MAX_SIM_SAMPLES:.0e}: at most {:.0} s at this rate); simulate a shorter run",
            MAX_SIM_SAMPLES / rate_hz
        );
    }
    Ok(())
}

/// Separation of the simulated gradiometer's two sensors, m.
const GRADIOMETER_SEPARATION_M: f64 = 0.5;

/// `simulate survey --positioned LAYOUT`: a logger's positioned export of a walked survey.
fn run_positioned(
    args: &Params,
    layout: crate::io::positioned::write::PositionedLayout,
) -> anyhow::Result<()> {
    use crate::sim::positioned::{PositionedSpec, simulate_positioned};
    if args.common.truth.is_some() || args.markers {
        bail!("--truth and --markers apply to the raw recording, not to --positioned");
    }
    super::common::check_outputs(&[Some(args.common.output.as_path())], &[])?;
    let d = PositionedSpec::default();
    let top = args.sensor_height.unwrap_or(d.top_height_m);
    if !(top.is_finite() && top >= GRADIOMETER_SEPARATION_M) {
        bail!(
            "--sensor-height: the top sensor must be at least {GRADIOMETER_SEPARATION_M} m up (the bottom one is {GRADIOMETER_SEPARATION_M} m below it), got {}",
            crate::echo::Num(top)
        );
    }
    let speed = args.speed.unwrap_or(d.speed_m_s);
    let stagger = args.stagger.unwrap_or(0.0);
    if !(stagger.is_finite() && stagger.abs() < 5.0) {
        bail!(
            "--stagger must be a number of metres within ±5, got {}",
            crate::echo::Num(stagger)
        );
    }
    let spec = PositionedSpec {
        lines: args.strips.map_or(d.lines, |n| n as usize),
        spacing_m: args.spacing.unwrap_or(d.spacing_m),
        length_m: args.length.unwrap_or(d.length_m),
        step_m: speed / args.common.rate.unwrap_or(10.0),
        speed_m_s: speed,
        top_height_m: top,
        bottom_height_m: top - GRADIOMETER_SEPARATION_M,
        stagger_m: stagger,
        drift_nt_per_h: args.common.drift,
        earth: earth_of(args)?,
        targets: args.common.targets.clone(),
        seed: args.common.seed,
        ..d
    };
    let rows = simulate_positioned(&spec).map_err(with_flag)?;
    let text =
        crate::io::positioned::write::positioned_text(&rows, layout, GRADIOMETER_SEPARATION_M);
    crate::io::export::write_file(&args.common.output, text.as_bytes())?;
    eprintln!(
        "fluxmap simulate: {} positioned fiducials on {} lines ({layout:?} layout) to {}",
        rows.len(),
        spec.lines,
        args.common.output.display()
    );
    Ok(())
}

/// Builds and checks the scenario the flags describe.
pub fn scenario_of(args: &Params) -> anyhow::Result<Scenario> {
    let mut profile = resolve_sensor(&args.common.sensor).context("--sensor")?;
    if let Some(bw) = args.common.bandwidth {
        profile.bandwidth_hz = Some(bw);
    }
    if let Some(order) = args.common.filter_order {
        profile.filter_order = order;
    }
    if let Some(k) = args.common.internal_avg {
        profile.internal_avg = k;
    }
    if let Some(r) = args.common.rate {
        profile.default_rate_hz = Some(r);
    }
    let sensor = if args.common.at_spec {
        SensorModel::with_errors(&profile, SensorErrors::at_spec(&profile, args.common.seed))
    } else {
        SensorModel::from_profile(&profile, args.common.seed)
    };
    let motion = motion_of(args)?;
    let mut scenario = Scenario::new(sensor, motion, args.common.seed);
    if let Some(a) = args.common.analog_rate {
        scenario.chain.analog_rate_hz = a;
    } else if args.mode == Mode::Survey {
        scenario.chain.analog_rate_hz =
            economical_analog_rate_hz(scenario.chain.rate_hz, scenario.chain.bandwidth_hz);
    }
    if args.common.cold {
        scenario.chain.powered_on_s = 0.0;
    }
    scenario.field = FieldModel::new(
        earth_of(args)?,
        args.common.drift,
        args.common.targets.clone(),
    );
    if !args.common.drift.is_finite() {
        bail!(
            "--drift: must be a finite number of nT per hour, got {}",
            crate::echo::Num(args.common.drift)
        );
    }
    scenario.record_truth =
        args.common.truth.is_some() || args.markers || args.gnss.gnss_out.is_some();
    scenario.validate().map_err(with_flag)?;
    Ok(scenario)
}

/// A default spin's length, s: at the study's 36 °/s, 60 s cover about 70 % of orientations,
/// under the 90 % the TUI asks for; 120 s cover over 90 % (seeds 1 to 4: 93–98 %).
const DEFAULT_SPIN_S: f64 = 120.0;

fn motion_of(args: &Params) -> anyhow::Result<MotionPlan> {
    let duration_s = args.duration.unwrap_or(match args.mode {
        Mode::Spin => DEFAULT_SPIN_S,
        _ => 60.0,
    });
    Ok(match args.mode {
        Mode::Spin => MotionPlan::Spin {
            duration_s,
            spin_rate_deg_s: args.spin_rate.unwrap_or(DEFAULT_SPIN_RATE_DEG_S),
        },
        Mode::Static => MotionPlan::Static {
            duration_s,
            holds: args.holds,
        },
        Mode::Survey => {
            let d = Walker::default();
            let p = &d.plan;
            MotionPlan::Survey(Walker {
                plan: Plan {
                    strips: args.strips.map_or(p.strips, |n| n as usize),
                    spacing_m: args.spacing.unwrap_or(p.spacing_m),
                    length_m: args.length.or(p.length_m),
                    speed_m_s: args.speed.unwrap_or(p.speed_m_s),
                    pattern: args.pattern.unwrap_or(p.pattern),
                    ..p.clone()
                },
                pace_jitter: args.pace_jitter.unwrap_or(d.pace_jitter),
                wobble_deg: args.wobble.unwrap_or(d.wobble_deg),
                sensor_height_m: args.sensor_height.unwrap_or(d.sensor_height_m),
                ..d
            })
        }
    })
}

fn earth_of(args: &Params) -> anyhow::Result<EarthField> {
    if let (Some(lat), Some(lon), Some(date)) =
        (args.common.lat, args.common.lon, &args.common.date)
    {
        return EarthField::from_wmm(lat, lon, date)
            .map_err(with_flag)
            .context("--lat/--lon/--date");
    }
    EarthField::try_from_elements(
        args.common
            .field
            .unwrap_or(crate::sim::field::DEFAULT_FIELD_NT),
        args.common.inclination.unwrap_or(DEFAULT_INCLINATION_DEG),
        args.common.declination.unwrap_or(DEFAULT_DECLINATION_DEG),
    )
    .map_err(with_flag)
}

/// `strip_start` at each strip's first sample and `strip_end` at its last, by row index.
pub fn strip_markers(truth: &[TruthRow]) -> Vec<(usize, &'static str)> {
    let mut marks = Vec::new();
    for (i, row) in truth.iter().enumerate() {
        let prev = if i == 0 { 0 } else { truth[i - 1].strip };
        let next = truth.get(i + 1).map_or(0, |r| r.strip);
        if row.strip != 0 && row.strip != prev {
            marks.push((i, "strip_start"));
        }
        if row.strip != 0 && row.strip != next {
            marks.push((i, "strip_end"));
        }
    }
    marks
}

/// Writes by the output rules (`io::output`): a regular file is replaced atomically, so a failed
/// run leaves no half file under the name asked for and an earlier file survives; a device, FIFO
/// or symlink is written through, never replaced.
fn write_via_temp(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    crate::io::output::write_output(path, body)?;
    Ok(())
}

fn write_samples(
    path: &Path,
    out: &SimOutput,
    markers: Option<&[(usize, &'static str)]>,
) -> anyhow::Result<()> {
    write_via_temp(path, |w| {
        match markers {
            None => {
                writeln!(w, "t,x,y,z")?;
                for s in &out.samples {
                    writeln!(w, "{},{},{},{}", s.t, s.raw[0], s.raw[1], s.raw[2])?;
                }
            }
            Some(marks) => {
                writeln!(w, "t,x,y,z,marker")?;
                let mut next = marks.iter().peekable();
                for (i, s) in out.samples.iter().enumerate() {
                    let mut label = String::new();
                    while let Some((_, l)) = next.next_if(|(j, _)| *j == i) {
                        if !label.is_empty() {
                            label.push(';');
                        }
                        label.push_str(l);
                    }
                    writeln!(
                        w,
                        "{},{},{},{},{}",
                        s.t, s.raw[0], s.raw[1], s.raw[2], label
                    )?;
                }
            }
        }
        Ok(())
    })
}

fn write_truth(path: &Path, truth: &[TruthRow]) -> anyhow::Result<()> {
    write_via_temp(path, |w| {
        writeln!(w, "t,x_m,y_m,state,strip,anomaly_nt,total_nt")?;
        for r in truth {
            writeln!(
                w,
                "{},{},{},{},{},{},{}",
                r.t,
                r.x_m,
                r.y_m,
                r.state.as_str(),
                r.strip,
                r.anomaly_nt,
                r.total_nt
            )?;
        }
        Ok(())
    })
}
