//! `fluxmap tui` (and `fluxmap` with no subcommand): the guided field workflow.

use crate::io::source::SourceSpec;
use crate::profile::SensorProfile;
use crate::tui::app::Config;
use crate::tui::plug;
use crate::tui::ports::Recorder;
use crate::tui::run::Feed;
use crate::tui::theme::Theme;
use anyhow::Context;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Where samples come from: sim, serial:/dev/ttyUSB0?baud=115200, tcp:HOST:PORT,
    /// file:PATH[?realtime] or - (stdin).
    #[arg(long, default_value = "sim")]
    pub source: String,
    /// Sensor profile: mag649, mag648, generic or a path to a TOML file.
    #[arg(long, default_value = "mag649")]
    pub sensor: String,
    /// A calibration profile to use; the spin may then be skipped.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Where sessions, calibrations and the log go (default: the user's data dir; FLUXMAP_DATA
    /// overrides it).
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
    /// Run the simulator this many times faster than real time.
    #[arg(long, default_value_t = 1.0)]
    pub speed_up: f64,
    /// The sensor's serial number, written into the calibration profile.
    #[arg(long, default_value = "")]
    pub serial: String,
    /// Seed of the simulator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rate of a sensor's lines without a time column, Hz (default: measured from their
    /// arrival; a file's: the profile's rate).
    #[arg(long)]
    pub rate: Option<f64>,
}

impl Default for Args {
    fn default() -> Self {
        Args {
            source: "sim".into(),
            sensor: "mag649".into(),
            calibration: None,
            data_dir: None,
            speed_up: 1.0,
            serial: String::new(),
            seed: 1,
            rate: None,
        }
    }
}

impl Args {
    /// True for the built-in simulator (no outside source, so no lines to reject).
    fn is_sim(&self) -> bool {
        self.source == "sim"
    }

    /// The serial number the session and the calibration carry: the one given, else one named
    /// for the simulator's seed or the sensor profile.
    fn sensor_serial(&self, profile: &SensorProfile) -> String {
        if !self.serial.is_empty() {
            self.serial.clone()
        } else if self.is_sim() {
            format!("sim-{}", self.seed)
        } else {
            profile.name.clone()
        }
    }
}

/// What the loop runs on: the session it records into and the samples that feed it.
pub struct Started {
    pub recorder: Box<dyn Recorder>,
    pub feed: Feed,
    /// The sensor serial the session was opened with.
    pub serial: String,
}

/// Opens the session, then starts the source with the session's `rejects.csv` as the sink of
/// every line it sends that is not a sample (the session must exist before the first line
/// arrives). A source spec that does not parse is refused before the session is made; a source
/// that cannot start takes its session with it (no empty session is left behind).
pub fn start(args: &Args, profile: &SensorProfile, data_dir: &Path) -> anyhow::Result<Started> {
    let spec = if args.is_sim() {
        None
    } else {
        Some(SourceSpec::parse(&args.source)?)
    };
    let serial = args.sensor_serial(profile);
    let opened = plug::open_session(
        data_dir,
        &args.sensor,
        profile,
        &serial,
        &args.source,
        args.calibration.as_deref(),
        args.rate,
    )?;
    let feed = match spec {
        None => Feed::Sim {
            sim: plug::make_simulator(profile, args.seed),
            speed_up: args.speed_up,
        },
        Some(spec) => match plug::spawn_source(spec, profile, source_options(args), opened.rejects)
        {
            Ok((rx, handle)) => Feed::Source { rx, handle },
            Err(e) => {
                let e = anyhow::Error::from(e);
                return Err(match opened.recorder.discard() {
                    Ok(()) => e,
                    Err(d) => e.context(format!("and the session it began is left: {d}")),
                });
            }
        },
    };
    Ok(Started {
        recorder: Box::new(opened.recorder),
        feed,
        serial,
    })
}

/// How the outside source runs: at the stated rate, else measuring the sensor's.
fn source_options(args: &Args) -> crate::io::source::SourceOptions {
    crate::io::source::SourceOptions {
        rate_hz: args.rate,
        ..Default::default()
    }
}

/// Logs go to `DATA/logs/tui.log`, never to the terminal.
fn start_log(dir: &Path) -> anyhow::Result<tracing_appender::non_blocking::WorkerGuard> {
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("{}", logs.display()))?;
    let path = logs.join("tui.log");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("{}", path.display()))?;
    let (writer, guard) = tracing_appender::non_blocking(file);
    let _ = tracing_subscriber::fmt()
        .with_writer(writer)
        .with_ansi(false)
        .try_init();
    Ok(guard)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.speed_up.is_finite() && args.speed_up > 0.0) {
        anyhow::bail!(
            "--speed-up must be a positive number, got {}",
            args.speed_up
        );
    }
    if let Some(r) = args.rate
        && !(r.is_finite() && r > 0.0)
    {
        anyhow::bail!("--rate must be a positive number of Hz, got {r}");
    }
    let profile = crate::io::profiles::resolve_sensor(&args.sensor)?;
    let calibration = args
        .calibration
        .as_deref()
        .map(super::common::read_calibration)
        .transpose()?;
    let dir = crate::io::store::DataDir::resolve(args.data_dir.as_deref())?
        .root()
        .to_path_buf();
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let _log = start_log(&dir)?;
    let started = start(&args, &profile, &dir)?;
    let start_unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    // Every module behind the app's ports is chosen here; the app knows only the ports.
    let mut cfg = Config::new(profile, dir, plug::adapters());
    cfg.source_name = args.source.clone();
    cfg.is_sim = args.is_sim();
    cfg.calibration = calibration;
    cfg.sensor_serial = started.serial;
    cfg.theme = Theme::from_env();
    cfg.start_unix_s = start_unix_s;
    crate::tui::run::run(cfg, started.recorder, started.feed)
}
