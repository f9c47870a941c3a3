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
    /// Go on with an unfinished session: the one given, else the newest of the data dir. Its
    /// calibration, plan and strips come back and the walk goes on at the next strip.
    #[arg(long, num_args = 0..=1, value_name = "SESSION_DIR")]
    pub resume: Option<Option<PathBuf>>,
    /// Draw in plain ASCII only (sphere, sparklines, map and borders), as a locale without
    /// UTF-8 gets anyway.
    #[arg(long)]
    pub ascii: bool,
    /// Rate of a sensor's lines without a time column, Hz (default: measured from their
    /// arrival; a file's: the profile's rate).
    #[arg(long)]
    pub rate: Option<f64>,
    /// A GNSS receiver beside the sensor (off by default): serial:…, tcp:…, file:…[?realtime],
    /// -, or sim (the simulator's receiver on its walk, RTK-like; sim?grade=autonomous for a
    /// stand-alone one). Its fixes go to positions.csv in the session.
    #[command(flatten)]
    pub gnss: super::record_gnss::RecordGnssArgs,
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
            resume: None,
            ascii: false,
            rate: None,
            gnss: Default::default(),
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
    /// What a resumed session brings back (None for a new one).
    pub resumed: Option<Resumed>,
    pub recorder: Box<dyn Recorder>,
    pub feed: Feed,
    /// The sensor serial the session was opened with.
    pub serial: String,
    /// The GNSS receiver beside the sensor, if one was asked for (or the resumed session had).
    pub gnss: Option<crate::tui::plug_gnss::GnssLink>,
}

/// Opens the session, then starts the source with the session's `rejects.csv` as the sink of
/// every line it sends that is not a sample (the session must exist before the first line
/// arrives). A source spec that does not parse is refused before the session is made; a source
/// that cannot start takes its session with it (no empty session is left behind).
pub fn start(args: &Args, profile: &SensorProfile, data_dir: &Path) -> anyhow::Result<Started> {
    start_with(args, profile, data_dir, None)
}

/// As [`start`], or with `resume`, continues that session (`Session::resume`) and reads back
/// what it recorded (calibration, plan, walk) for the app to rebuild.
pub fn start_with(
    args: &Args,
    profile: &SensorProfile,
    data_dir: &Path,
    resume: Option<&Path>,
) -> anyhow::Result<Started> {
    let spec = if args.is_sim() {
        None
    } else {
        Some(SourceSpec::parse(&args.source)?)
    };
    let serial = args.sensor_serial(profile);
    let resumed = resume.map(read_resume).transpose()?;
    let opened = match resume {
        Some(dir) => plug::resume_session(dir)?,
        None => plug::open_session(
            data_dir,
            &args.sensor,
            profile,
            &serial,
            &args.source,
            args.calibration.as_deref(),
            args.rate,
        )?,
    };
    let mut opened = opened;
    let feed = match spec {
        None => Feed::Sim {
            sim: simulator(profile, args.seed, resumed.as_ref()),
            speed_up: args.speed_up,
        },
        Some(spec) => {
            let options = source_options(args, resume, resumed.as_ref());
            match plug::spawn_source(spec, profile, options, opened.rejects) {
                Ok((rx, handle)) => Feed::Source { rx, handle },
                Err(e) => {
                    let e = anyhow::Error::from(e);
                    return Err(match opened.recorder.discard() {
                        Ok(()) => e,
                        Err(d) => e.context(format!("and the session it began is left: {d}")),
                    });
                }
            }
        }
    };
    let gnss = match open_gnss(args, &mut opened.recorder, &feed, resume) {
        Ok(g) => g,
        Err(e) => {
            drop(feed);
            return Err(match opened.recorder.discard() {
                Ok(()) => e,
                Err(d) => e.context(format!("and the session it began is left: {d}")),
            });
        }
    };
    Ok(Started {
        resumed,
        recorder: Box::new(opened.recorder),
        feed,
        serial,
        gnss,
    })
}

/// The GNSS receiver `--gnss` (or the resumed session) names, on the sensor source's clock;
/// `sim` only beside the simulator.
fn open_gnss(
    args: &Args,
    recorder: &mut plug::SessionRecorder,
    feed: &Feed,
    resume: Option<&Path>,
) -> anyhow::Result<Option<crate::tui::plug_gnss::GnssLink>> {
    let before = resume
        .and_then(|dir| crate::io::session::SessionMeta::read(dir).ok())
        .and_then(|m| m.gnss);
    let Some(meta) = args.gnss.meta(before.as_ref())? else {
        return Ok(None);
    };
    let (clock, with_sim) = match feed {
        Feed::Sim { .. } => (None, true),
        Feed::Source { handle, .. } => {
            if meta.source.trim() == "-" && *handle.spec() == SourceSpec::Stdin {
                anyhow::bail!("--gnss -: stdin is the sensor's already (--source -)");
            }
            (Some(handle.clock()), false)
        }
    };
    Ok(Some(crate::tui::plug_gnss::open_gnss(
        meta, recorder, clock, with_sim,
    )?))
}

/// How the outside source runs: at the stated rate (`--rate`, else the one a resumed session
/// was stated to have), else measuring the sensor's; a resumed session's clock going on after
/// everything it holds, as `record --resume`'s does.
fn source_options(
    args: &Args,
    resume: Option<&Path>,
    resumed: Option<&Resumed>,
) -> crate::io::source::SourceOptions {
    let meta = resume.and_then(|dir| crate::io::session::SessionMeta::read(dir).ok());
    let rate_hz = args
        .rate
        .or(meta.as_ref().and_then(|m| m.stamping_rate_hz()));
    // The clock carries the outage: the wall time since the session last wrote a sample.
    let outage_s = resume
        .and_then(|dir| {
            crate::io::session::wall_since_written(&dir.join(crate::io::session::SAMPLES_FILE))
        })
        .unwrap_or(0.0);
    let time_offset_s = match resumed {
        Some(r) => {
            crate::io::session::resumed_clock_s(
                r.clock_from_t,
                rate_hz.or(meta.and_then(|m| m.rate_hz)),
            ) + outage_s
        }
        None => 0.0,
    };
    crate::io::source::SourceOptions {
        rate_hz,
        time_offset_s,
        clock_floor_s: resumed.and_then(|r| r.clock_from_t),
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

/// Time between the newest recorded time (last sample or last whole fix) and the first sample
/// of a resumed simulator, s.
pub const RESUME_GAP_S: f64 = 1.0;

/// The built-in simulator; for a resumed session its clock goes on after the last recorded
/// sample and the last whole fix, and its sensor is already warm.
fn simulator(
    profile: &SensorProfile,
    seed: u64,
    resumed: Option<&Resumed>,
) -> Box<dyn crate::tui::ports::Simulator> {
    let config = match resumed {
        None => crate::sim::live::LiveConfig {
            seed,
            ..Default::default()
        },
        Some(r) => crate::sim::live::LiveConfig {
            seed,
            time_offset_s: r.clock_from_t.unwrap_or(0.0) + RESUME_GAP_S,
            cold_start: false,
            ..Default::default()
        },
    };
    Box::new(plug::SimOperator::with_config(profile, config))
}

pub use super::session_input::{Resumed, read_resume};

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.speed_up.is_finite() && args.speed_up > 0.0) {
        anyhow::bail!(
            "--speed-up must be a positive number, got {}",
            crate::echo::Num(args.speed_up)
        );
    }
    if let Some(r) = args.rate
        && !(r.is_finite() && r > 0.0)
    {
        anyhow::bail!(
            "--rate must be a positive number of Hz, got {}",
            crate::echo::Num(r)
        );
    }
    if !args.is_sim() {
        SourceSpec::parse(&args.source)?;
    }
    super::record_gnss::refuse_speed_up_beside_a_real_source(
        args.speed_up,
        &args.source,
        args.gnss.gnss.as_deref(),
    )?;
    let profile = crate::io::profiles::resolve_sensor(&args.sensor)?;
    let data = crate::io::store::DataDir::resolve(args.data_dir.as_deref())?;
    let dir = data.root().to_path_buf();
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let _log = start_log(&dir)?;
    let mut theme = Theme::from_env();
    theme.ascii |= args.ascii;
    let mut args = args;
    let Some(resume) = choose_start(&mut args, &profile, &data, theme)? else {
        return Ok(());
    };
    // A resumed session's receiver, when --gnss names none: the one it goes on with.
    if args.gnss.gnss.is_none()
        && let Some(g) = resume
            .as_deref()
            .and_then(|d| crate::io::session::SessionMeta::read(d).ok())
            .and_then(|m| m.gnss)
    {
        super::record_gnss::refuse_speed_up_beside_a_real_source(
            args.speed_up,
            &args.source,
            Some(&g.source),
        )?;
    }
    let calibration = args
        .calibration
        .as_deref()
        .map(super::common::read_calibration)
        .transpose()?;
    // Checked before the session is made: a run without a terminal leaves nothing behind.
    crate::tui::run::require_a_terminal()?;
    let started = start_with(&args, &profile, &dir, resume.as_deref())?;
    let session = started.recorder.path().map(Path::to_path_buf);
    let start_unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    // Every module behind the app's ports is chosen here; the app knows only the ports.
    let mut cfg = Config::new(profile, dir, plug::adapters());
    cfg.source_name = args.source.clone();
    cfg.is_sim = args.is_sim();
    cfg.calibration = calibration;
    cfg.calibration_path = args.calibration.clone();
    cfg.sensor_serial = started.serial;
    cfg.theme = theme;
    cfg.start_unix_s = start_unix_s;
    if let Some(r) = started.resumed {
        if r.calibration.is_some() {
            cfg.calibration_path = r.calibration_path;
        }
        cfg.calibration = r.calibration.or(cfg.calibration);
        cfg.resume = Some(r.resume);
    }
    let result = crate::tui::run::run_with_gnss(cfg, started.recorder, started.feed, started.gnss);
    if let Some(s) = &session {
        print!("{}", exit_summary(s));
    }
    result
}

/// How this run starts: `Some(Some(dir))` resumes `dir`, `Some(None)` opens a new session,
/// `None` leaves. `--resume` decides; else the newest unfinished session is offered, and a
/// fresh start without `--calibration` is offered the newest calibration of this serial.
/// A session whose map was shown is done: resuming it would rewrite it as unfinished and
/// walk strips past its plan. Its map is made again with `fluxmap map DIR`.
fn refuse_finished(dir: &Path) -> anyhow::Result<()> {
    let meta = crate::io::session::SessionMeta::read(dir)?;
    if meta.stage.as_ref().is_some_and(|s| s.finished) {
        anyhow::bail!(
            "{}: this session is finished (its map was shown); nothing was changed. Map it again with `fluxmap map {}`, or start a new session",
            dir.display(),
            dir.display()
        );
    }
    Ok(())
}

fn choose_start(
    args: &mut Args,
    profile: &SensorProfile,
    data: &crate::io::store::DataDir,
    theme: Theme,
) -> anyhow::Result<Option<Option<PathBuf>>> {
    use crate::tui::offer::{Answer, Offer, ask};
    match &args.resume {
        Some(Some(dir)) => {
            refuse_finished(dir)?;
            return Ok(Some(Some(dir.clone())));
        }
        Some(None) => {
            let dir = crate::io::store::resumable_session(data).with_context(|| {
                format!(
                    "no unfinished session in {} to resume",
                    data.sessions_dir().display()
                )
            })?;
            return Ok(Some(Some(dir)));
        }
        None => {}
    }
    if let Some(offer) = super::session_input::session_offer(data) {
        match ask(&Offer::Resume(offer.clone()), theme)? {
            Answer::Yes => return Ok(Some(Some(offer.dir))),
            Answer::No => {}
            Answer::Leave => return Ok(None),
        }
    }
    if args.calibration.is_none() {
        let serial = args.sensor_serial(profile);
        if let Some(offer) = super::session_input::calibration_offer(data, &serial) {
            match ask(&Offer::Calibration(offer.clone()), theme)? {
                Answer::Yes => args.calibration = Some(offer.path),
                Answer::No => {}
                Answer::Leave => return Ok(None),
            }
        }
    }
    Ok(Some(None))
}

/// What is printed once the terminal is restored: where the session is, what was exported,
/// and how to go on with it when it is unfinished.
pub fn exit_summary(session: &Path) -> String {
    let mut out = format!("Session: {}\n", session.display());
    let exported: Vec<String> = crate::io::export::session_bundle_files(session)
        .iter()
        .filter(|(_, p)| p.is_file())
        .map(|(_, p)| p.display().to_string())
        .collect();
    if exported.is_empty() {
        out.push_str("Exported: nothing (Enter on the map writes the grid, targets and a PNG)\n");
    } else {
        out.push_str(&format!("Exported: {}\n", exported.join(", ")));
    }
    let meta = crate::io::session::SessionMeta::read(session).ok();
    if meta.is_some_and(|m| m.resumable()) {
        out.push_str(&format!(
            "Unfinished: start fluxmap again on this data directory, or fluxmap tui --resume {}\n",
            session.display()
        ));
    }
    out
}
