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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Mode {
    /// A calibration hand spin through random orientations.
    #[default]
    Spin,
    /// Random orientations, each held still (held-out evaluation, noise studies).
    Static,
    /// A walked survey: strips in the scan orientation, idle between them.
    Survey,
}

#[derive(Debug, Default, clap::Args)]
#[command(after_help = "Examples:\n  \
    fluxmap simulate spin --sensor mag649 -o spin.csv\n  \
    fluxmap simulate static --sensor mag649 --duration 600 --holds 1 -o still.csv\n  \
    fluxmap simulate survey --sensor mag649 --strips 10 --spacing 1 --length 20 --speed 1 \\\n      \
    --target 4,8,0.6,1.5 --target 7,15,0.8,3 --drift 20 -o survey.csv --truth truth.csv")]
pub struct Args {
    /// spin, static or survey.
    #[arg(value_enum)]
    pub mode: Mode,
    /// Sensor profile: mag649, mag648, generic, or a path to a profile (.toml).
    #[arg(long, value_name = "NAME")]
    pub sensor: String,
    /// Output CSV (t,x,y,z in nT).
    #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
    pub output: PathBuf,
    /// Also write the truth of every sample: t,x_m,y_m,state,strip,anomaly_nt,total_nt.
    #[arg(long, value_name = "TRUTH.csv")]
    pub truth: Option<PathBuf>,
    /// Add a `marker` column with strip_start / strip_end at the strips' first and last samples.
    #[arg(long)]
    pub markers: bool,
    /// Sampling rate fs, Hz (default: the profile's).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true, value_parser = positive_f64)]
    pub rate: Option<f64>,
    /// Duration of a spin or static run, s (default: a spin 120, long enough at the default rate
    /// for the ≥ 90 % coverage the TUI asks for; static 60; a survey's follows from its plan).
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = positive_f64)]
    pub duration: Option<f64>,
    /// Seed of the sensor's errors, the motion and the noise.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Mean angular rate of the spin, °/s (default 36, the study's slow spin).
    #[arg(long, value_name = "DEG_S", allow_hyphen_values = true, value_parser = positive_f64)]
    pub spin_rate: Option<f64>,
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
    /// Number of static holds (static mode), each held for duration / holds.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub holds: u32,
    /// Start with a cold sensor (its offset drifts over the warm-up time).
    #[arg(long)]
    pub cold: bool,
    /// Put the sensor's errors at the data sheet's limits (the study's model) instead of
    /// drawing them within the limits.
    #[arg(long)]
    pub at_spec: bool,
    /// A buried target: x, y, depth (m) and moment (A·m²), magnetised along the Earth field.
    #[arg(long = "target", value_name = "X,Y,DEPTH,MOMENT", allow_hyphen_values = true,
          value_parser = parse_target)]
    pub targets: Vec<Dipole>,
    /// Survey: number of strips (default 10).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=MAX_STRIPS as i64))]
    pub strips: Option<u32>,
    /// Survey: distance between strips, m (default 1).
    #[arg(long, value_name = "M", allow_hyphen_values = true, value_parser = positive_f64)]
    pub spacing: Option<f64>,
    /// Survey: length of each strip, m (default 20).
    #[arg(long, value_name = "M", allow_hyphen_values = true, value_parser = positive_f64)]
    pub length: Option<f64>,
    /// Survey: walking pace, m/s (default 1).
    #[arg(long, value_name = "MPS", allow_hyphen_values = true, value_parser = positive_f64)]
    pub speed: Option<f64>,
    /// Survey: zigzag (the study's) or parallel strips.
    #[arg(long, value_enum)]
    pub pattern: Option<Pattern>,
    /// Survey: pace variation, fraction (default 0.05 = ±5 %).
    #[arg(long, value_name = "F")]
    pub pace_jitter: Option<f64>,
    /// Survey: hand wobble, rms degrees (default 1.5).
    #[arg(long, value_name = "DEG")]
    pub wobble: Option<f64>,
    /// Survey: sensor height above the plane target depths are measured from, m (default 0).
    #[arg(long, value_name = "M")]
    pub sensor_height: Option<f64>,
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
    /// Survey: write a positioned survey (a gradiometer logger's fiducials with x, y, both
    /// sensors' total field and the line) in this layout instead of the raw `t,x,y,z`.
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
    if let Some(layout) = args.positioned {
        return run_positioned(&args, layout);
    }
    let sensor_file = super::common::sensor_profile_file(None, &args.sensor);
    let inputs: Vec<&Path> = sensor_file.as_deref().into_iter().collect();
    super::common::check_outputs(
        &[
            Some(args.output.as_path()),
            args.truth.as_deref(),
            args.gnss.gnss_out.as_deref(),
        ],
        &inputs,
    )?;
    let scenario = scenario_of(&args)?;
    check_size(&args, &scenario)?;
    let out = simulate(&scenario).map_err(with_flag)?;
    let markers = args.markers.then(|| strip_markers(&out.truth));
    write_samples(&args.output, &out, markers.as_deref())?;
    if let Some(path) = &args.truth {
        write_truth(path, &out.truth)?;
    }
    super::gnss_args::write_sim_gnss(&args.gnss, &out, args.seed)?;
    eprintln!(
        "fluxmap simulate: {} samples at {} Hz ({:.1} s) to {}{}",
        out.samples.len(),
        scenario.chain.rate_hz,
        out.samples.last().map_or(0.0, |s| s.t),
        args.output.display(),
        args.truth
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
fn check_size(args: &Args, scenario: &Scenario) -> anyhow::Result<()> {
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
    if !(samples <= MAX_SIM_SAMPLES) {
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
    args: &Args,
    layout: crate::io::positioned::write::PositionedLayout,
) -> anyhow::Result<()> {
    use crate::sim::positioned::{PositionedSpec, simulate_positioned};
    if args.mode != Mode::Survey {
        bail!("--positioned applies to a survey (use 'fluxmap simulate survey')");
    }
    if args.truth.is_some() || args.markers {
        bail!("--truth and --markers apply to the raw recording, not to --positioned");
    }
    super::common::check_outputs(&[Some(args.output.as_path())], &[])?;
    let d = PositionedSpec::default();
    let top = args.sensor_height.unwrap_or(d.top_height_m);
    if !(top.is_finite() && top >= GRADIOMETER_SEPARATION_M) {
        bail!(
            "--sensor-height: the top sensor must be at least {GRADIOMETER_SEPARATION_M} m up (the bottom one is {GRADIOMETER_SEPARATION_M} m below it), got {top}"
        );
    }
    let speed = args.speed.unwrap_or(d.speed_m_s);
    let stagger = args.stagger.unwrap_or(0.0);
    if !(stagger.is_finite() && stagger.abs() < 5.0) {
        bail!("--stagger must be a number of metres within ±5, got {stagger}");
    }
    let spec = PositionedSpec {
        lines: args.strips.map_or(d.lines, |n| n as usize),
        spacing_m: args.spacing.unwrap_or(d.spacing_m),
        length_m: args.length.unwrap_or(d.length_m),
        step_m: speed / args.rate.unwrap_or(10.0),
        speed_m_s: speed,
        top_height_m: top,
        bottom_height_m: top - GRADIOMETER_SEPARATION_M,
        stagger_m: stagger,
        drift_nt_per_h: args.drift,
        earth: earth_of(args)?,
        targets: args.targets.clone(),
        seed: args.seed,
        ..d
    };
    let rows = simulate_positioned(&spec).map_err(with_flag)?;
    let text =
        crate::io::positioned::write::positioned_text(&rows, layout, GRADIOMETER_SEPARATION_M);
    crate::io::export::write_file(&args.output, text.as_bytes())?;
    eprintln!(
        "fluxmap simulate: {} positioned fiducials on {} lines ({layout:?} layout) to {}",
        rows.len(),
        spec.lines,
        args.output.display()
    );
    Ok(())
}

/// Builds and checks the scenario the flags describe.
pub fn scenario_of(args: &Args) -> anyhow::Result<Scenario> {
    refuse_flags_of_other_modes(args)?;
    let mut profile = resolve_sensor(&args.sensor).context("--sensor")?;
    if let Some(bw) = args.bandwidth {
        profile.bandwidth_hz = Some(bw);
    }
    if let Some(order) = args.filter_order {
        profile.filter_order = order;
    }
    if let Some(k) = args.internal_avg {
        profile.internal_avg = k;
    }
    if let Some(r) = args.rate {
        profile.default_rate_hz = Some(r);
    }
    let sensor = if args.at_spec {
        SensorModel::with_errors(&profile, SensorErrors::at_spec(&profile, args.seed))
    } else {
        SensorModel::from_profile(&profile, args.seed)
    };
    let motion = motion_of(args)?;
    let mut scenario = Scenario::new(sensor, motion, args.seed);
    if let Some(a) = args.analog_rate {
        scenario.chain.analog_rate_hz = a;
    } else if args.mode == Mode::Survey {
        scenario.chain.analog_rate_hz =
            economical_analog_rate_hz(scenario.chain.rate_hz, scenario.chain.bandwidth_hz);
    }
    if args.cold {
        scenario.chain.powered_on_s = 0.0;
    }
    scenario.field = FieldModel::new(earth_of(args)?, args.drift, args.targets.clone());
    if !args.drift.is_finite() {
        bail!(
            "--drift: must be a finite number of nT per hour, got {}",
            args.drift
        );
    }
    scenario.record_truth = args.truth.is_some() || args.markers || args.gnss.gnss_out.is_some();
    scenario.validate().map_err(with_flag)?;
    Ok(scenario)
}

/// Survey flags on a spin (and the other way round) are a mistake worth saying.
fn refuse_flags_of_other_modes(args: &Args) -> anyhow::Result<()> {
    let survey_flags = [
        ("--strips", args.strips.is_some()),
        ("--spacing", args.spacing.is_some()),
        ("--length", args.length.is_some()),
        ("--speed", args.speed.is_some()),
        ("--pattern", args.pattern.is_some()),
        ("--pace-jitter", args.pace_jitter.is_some()),
        ("--wobble", args.wobble.is_some()),
        ("--sensor-height", args.sensor_height.is_some()),
    ];
    match args.mode {
        Mode::Survey => {
            if args.duration.is_some() {
                bail!(
                    "--duration does not apply to a survey: its length follows from --strips, --length and --speed"
                );
            }
            if args.spin_rate.is_some() {
                bail!("--spin-rate applies to a spin, not to a survey");
            }
        }
        Mode::Spin | Mode::Static => {
            if let Some((flag, _)) = survey_flags.iter().find(|(_, set)| *set) {
                bail!("{flag} applies to a survey only (use 'fluxmap simulate survey')");
            }
            if args.mode == Mode::Static && args.spin_rate.is_some() {
                bail!("--spin-rate applies to a spin, not to static holds");
            }
        }
    }
    if args.mode != Mode::Static && args.holds != 1 {
        bail!("--holds applies to static holds only (use 'fluxmap simulate static')");
    }
    Ok(())
}

/// A default spin's length, s: at the study's 36 °/s, 60 s cover about 70 % of orientations,
/// under the 90 % the TUI asks for; 120 s cover over 90 % (seeds 1 to 4: 93–98 %).
const DEFAULT_SPIN_S: f64 = 120.0;

fn motion_of(args: &Args) -> anyhow::Result<MotionPlan> {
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

fn earth_of(args: &Args) -> anyhow::Result<EarthField> {
    if let (Some(lat), Some(lon), Some(date)) = (args.lat, args.lon, &args.date) {
        return EarthField::from_wmm(lat, lon, date)
            .map_err(with_flag)
            .context("--lat/--lon/--date");
    }
    EarthField::try_from_elements(
        args.field.unwrap_or(crate::sim::field::DEFAULT_FIELD_NT),
        args.inclination.unwrap_or(DEFAULT_INCLINATION_DEG),
        args.declination.unwrap_or(DEFAULT_DECLINATION_DEG),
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
