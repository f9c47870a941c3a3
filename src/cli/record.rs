//! `fluxmap record`: headless acquisition from a source into a session directory.
//!
//! Prints once a second the rate, the parse errors by kind and the drops; ends cleanly (all
//! flushed and fsynced, `session.toml` rewritten) on `--duration`, the end of a file or stdin,
//! Ctrl-C, SIGTERM or SIGHUP. `--resume DIR` continues a session after a crash.

use crate::io::session::{EventKind, RateFrom, Session, SessionCounts, SessionMeta};
use crate::io::source::{
    SourceEvent, SourceOptions, SourceSpec, SourceStats, StampClock, spawn_source_keeping_rejects,
};
use crate::io::store::{self, DataDir};
use crate::profile::{SensorProfile, rate_warning};
use anyhow::{Context, bail};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// Where samples come from: sim, serial:/dev/ttyUSB0?baud=115200, tcp:HOST:PORT,
    /// file:PATH[?realtime], or - for stdin. With --resume, defaults to the session's source.
    #[arg(long)]
    pub source: Option<String>,
    /// Sensor profile: mag649, mag648, generic, one of yours in DATA/profiles, or a path.
    #[arg(long)]
    pub sensor: Option<String>,
    /// Serial number of the sensor (picks its newest calibration, noted in the session).
    #[arg(long)]
    pub serial: Option<String>,
    /// Rate of lines without a time column, Hz (default: a live sensor's is measured from the
    /// arrivals of its lines; a file's is the profile's rate, else the arrival time).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Stop after this many seconds of wall-clock time (with --speed-up N the simulator records
    /// N times as much).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Session directory (default: DATA/sessions/<time>).
    #[arg(long, conflicts_with = "resume")]
    pub session_dir: Option<PathBuf>,
    /// The data directory (default: $FLUXMAP_DATA, else the platform's data dir).
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
    /// Continue the session in this directory (after a crash or a stop).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Notes kept in session.toml.
    #[arg(long)]
    pub notes: Option<String>,
    /// The simulator runs this many times faster than the clock.
    #[arg(long)]
    pub speed_up: Option<f64>,
    /// No status lines, only the summary.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub gnss: super::record_gnss::RecordGnssArgs,
}

/// The rates a stated `--rate` may have: the readers' `Delta_X` range (0.001 Hz to 10 MHz);
/// outside it the time stamps would be meaningless (1e-300 Hz is one sample per 1e300 s).
const RATE_RANGE_HZ: (f64, f64) = (0.001, 1.0e7);

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            crate::echo::Num(d)
        );
    }
    if let Some(r) = args.rate
        && !(r.is_finite() && (RATE_RANGE_HZ.0..=RATE_RANGE_HZ.1).contains(&r))
    {
        bail!(
            "--rate must be between {} and {} Hz, got {}",
            RATE_RANGE_HZ.0,
            RATE_RANGE_HZ.1,
            crate::echo::Num(r)
        );
    }
    if let Some(s) = args.speed_up
        && !(s.is_finite() && s > 0.0)
    {
        bail!(
            "--speed-up must be a positive number, got {}",
            crate::echo::Num(s)
        );
    }
    let data = DataDir::resolve(args.data_dir.as_deref())?;
    let prepared = match &args.resume {
        Some(dir) => prepare_resume(&args, &data, dir)?,
        None => prepare_new(&args, &data)?,
    };
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(acquire(args, prepared))
}

/// Everything a run needs before the first sample.
struct Prepared {
    session: Session,
    spec: SourceSpec,
    profile: crate::SensorProfile,
    options: SourceOptions,
    /// Counts of earlier runs of a resumed session.
    base_counts: SessionCounts,
}

fn prepare_new(args: &Args, data: &DataDir) -> anyhow::Result<Prepared> {
    let source = args
        .source
        .as_deref()
        .context("--source is required (or --resume DIR)")?;
    let spec = SourceSpec::parse(source)?;
    super::record_gnss::refuse_speed_up_beside_a_real_source(
        args.speed_up.unwrap_or(1.0),
        source,
        args.gnss.gnss.as_deref(),
    )?;
    let sensor = args
        .sensor
        .as_deref()
        .context("--sensor is required: mag649, mag648, generic or a profile path")?;
    let profile = store::resolve_sensor_in(data, sensor)?;
    let created_utc = crate::io::clock::utc_now_rfc3339();
    let dir = match &args.session_dir {
        Some(d) => d.clone(),
        None => data.new_session_dir(&created_utc),
    };
    refuse_replaying_into_itself(&spec, &dir)?;
    let serial = args.serial.clone().unwrap_or_default();
    let calibration = (!serial.is_empty())
        .then(|| store::latest_calibration(data, &serial))
        .flatten()
        .map(|e| e.path.display().to_string());
    // A stated rate stamps the lines; without one a live sensor's rate is measured (and
    // written here once known) and a file's is the profile's.
    let rate_hz = args.rate;
    let meta = SessionMeta {
        created_utc,
        sensor: sensor.to_string(),
        sensor_model: profile.model.clone(),
        sensor_serial: serial,
        calibration,
        source: spec.to_string(),
        rate_hz: rate_hz.or(profile.default_rate_hz),
        rate_from: Some(if rate_hz.is_some() {
            RateFrom::Stated
        } else {
            RateFrom::Profile
        }),
        notes: args.notes.clone().unwrap_or_default(),
        ..SessionMeta::default()
    };
    let mut session = Session::create(&dir, meta)?;
    if let Some(w) = profile.warmup_s
        && let Err(e) = session.event(
            0.0,
            EventKind::WarmUp,
            &format!("sensor warm-up {w} s: offsets settle after it"),
        )
    {
        // A start that fails leaves the directory as it was.
        let _ = session.discard();
        return Err(e.into());
    }
    let options = SourceOptions {
        rate_hz,
        speed_up: args.speed_up.unwrap_or(1.0),
        ..SourceOptions::default()
    };
    Ok(Prepared {
        session,
        spec,
        profile,
        options,
        base_counts: SessionCounts::default(),
    })
}

/// A recording replayed into the session directory that holds it (`--resume S --source
/// file:S/samples.csv`) would read back its own rows as they are appended, for ever: refused
/// before the session is touched.
fn refuse_replaying_into_itself(spec: &SourceSpec, dir: &std::path::Path) -> anyhow::Result<()> {
    if let SourceSpec::File { path, .. } = spec {
        crate::io::output::refuse_input_inside_output_dir(path, dir)?;
    }
    Ok(())
}

fn prepare_resume(args: &Args, data: &DataDir, dir: &std::path::Path) -> anyhow::Result<Prepared> {
    // Everything that can refuse the run is checked before the session is touched.
    let meta = SessionMeta::read(dir)?;
    if let Some(s) = &args.sensor
        && s != &meta.sensor
    {
        bail!(
            "--sensor {s} differs from the session's sensor {} ({})",
            meta.sensor,
            dir.display()
        );
    }
    let profile = store::resolve_sensor_in(data, &meta.sensor)
        .with_context(|| format!("the sensor of session {}", dir.display()))?;
    let source = args.source.clone().unwrap_or(meta.source.clone());
    let spec = SourceSpec::parse(&source)?;
    let gnss = args
        .gnss
        .gnss
        .clone()
        .or_else(|| meta.gnss.as_ref().map(|g| g.source.clone()));
    super::record_gnss::refuse_speed_up_beside_a_real_source(
        args.speed_up.unwrap_or(1.0),
        &source,
        gnss.as_deref(),
    )?;
    refuse_replaying_into_itself(&spec, dir)?;
    let mut session = Session::resume(dir)?;
    let meta = session.meta().clone();
    let rate_hz = args.rate.or(meta.stamping_rate_hz());
    if let Some(r) = args.rate {
        let m = session.meta_mut();
        m.rate_hz = Some(r);
        m.rate_from = Some(RateFrom::Stated);
    }
    // The clock goes on after the last sample and the last fix (a kill can leave fixes, fsynced
    // as they come, later than the samples kept), so `t` stays increasing in both files.
    let last_t = crate::io::session::last_recorded_t(dir, session.last_t())?;
    // ... and after the outage: the wall time since the session last wrote a sample.
    let time_offset_s = crate::io::session::resumed_clock_s(last_t, rate_hz.or(meta.rate_hz))
        + session.outage_s().unwrap_or(0.0);
    let options = SourceOptions {
        rate_hz,
        time_offset_s,
        clock_floor_s: last_t,
        speed_up: args.speed_up.unwrap_or(1.0),
        ..SourceOptions::default()
    };
    Ok(Prepared {
        base_counts: meta.counts.clone(),
        session,
        spec,
        profile,
        options,
    })
}

/// The first time in `batch` below the one before it (`last_t`, the session's last sample,
/// then each of the batch's): (from, to), s.
fn first_step_back(last_t: Option<f64>, batch: &[crate::sample::Sample]) -> Option<(f64, f64)> {
    let mut before = last_t;
    for s in batch {
        if let Some(b) = before
            && s.t < b
        {
            return Some((b, s.t));
        }
        before = Some(s.t);
    }
    None
}

/// A file replayed as fast as it is read, whose lines have no time column and no rate to count
/// them by: their times are those of the reads, which say nothing of the sensor's.
fn read_time_warning(spec: &SourceSpec, s: &SourceStats) -> Option<String> {
    let SourceSpec::File {
        path,
        realtime: false,
        ..
    } = spec
    else {
        return None;
    };
    match s.clock {
        Some(StampClock::Arrival | StampClock::Measuring | StampClock::Measured(_)) => {
            Some(format!(
                "{}: its lines have no time column and no rate was given: they are timed by when they were read, not measured; pass --rate HZ (or use a profile with a rate)",
                path.display()
            ))
        }
        _ => None,
    }
}

/// Why the acquisition ended.
#[derive(Debug)]
enum Stop {
    Duration,
    SourceEnded,
    Signal(&'static str),
}

/// The signals that end a recording cleanly.
struct Signals {
    hangup: tokio::signal::unix::Signal,
    terminate: tokio::signal::unix::Signal,
    interrupt: tokio::signal::unix::Signal,
}

fn watch_signals() -> anyhow::Result<Signals> {
    use tokio::signal::unix::{SignalKind, signal};
    Ok(Signals {
        hangup: signal(SignalKind::hangup()).context("cannot watch SIGHUP")?,
        terminate: signal(SignalKind::terminate()).context("cannot watch SIGTERM")?,
        interrupt: signal(SignalKind::interrupt()).context("cannot watch SIGINT")?,
    })
}

async fn acquire(args: Args, prepared: Prepared) -> anyhow::Result<()> {
    let Prepared {
        mut session,
        spec,
        profile,
        options,
        base_counts,
    } = prepared;
    let options_speed_up = options.speed_up;
    let rejects = Box::new(session.reject_log());
    let started = watch_signals().and_then(|signals| {
        let source = spawn_source_keeping_rejects(spec.clone(), &profile, options, Some(rejects))?;
        Ok((signals, source))
    });
    let started = started.and_then(|(signals, (rx, handle))| {
        match super::record_gnss::RecordGnss::start(&args.gnss, &mut session, &handle) {
            Ok(gnss) => Ok((signals, (rx, handle), gnss)),
            Err(e) => {
                handle.stop();
                Err(e)
            }
        }
    });
    let (mut signals, (mut rx, handle), mut gnss) = match started {
        Ok(s) => s,
        Err(e) => {
            // A start that fails leaves no session behind (a resumed one is closed as it was).
            return match session.discard() {
                Ok(()) => Err(e),
                Err(d) => Err(e.context(format!("and the session it began is left: {d}"))),
            };
        }
    };
    let Signals {
        hangup,
        terminate,
        interrupt,
    } = &mut signals;
    let dir = session.dir().to_path_buf();
    if !args.quiet {
        say!("recording {spec} into {}", dir.display());
        if let Some(g) = &gnss {
            say!(
                "recording GNSS {} into {}",
                g.spec(),
                dir.join("positions.csv").display()
            );
        }
    }
    let mut gnss_tick = tokio::time::interval(Duration::from_millis(100));
    let started = Instant::now();
    let deadline = args.duration.map(Duration::from_secs_f64);
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.tick().await;
    let mut lost = false;
    // Why the source was last lost (what a run that recorded nothing says).
    let mut last_lost: Option<String> = None;
    // Back after a loss, and no sample since.
    let mut back_pending = false;
    let mut rate_warned = false;
    let mut time_back_said = false;
    let mut ticks = 0u64;
    let mut failure: Option<anyhow::Error> = None;
    let stop = loop {
        let until_deadline = deadline.map(|d| d.saturating_sub(started.elapsed()));
        tokio::select! {
            event = rx.recv() => match event {
                Some(SourceEvent::Samples(batch)) => {
                    // The return is written with the first sample that came back (the newest
                    // sample's time is the loss's).
                    if back_pending
                        && let Some(t) = batch.iter().map(|s| s.t).find(|t| t.is_finite())
                    {
                        back_pending = false;
                        if let Err(e) = session.event(t, EventKind::SourceBack, &spec.to_string()) {
                            failure = Some(e.into());
                            break Stop::Signal("write failure");
                        }
                    }
                    // A source that sends its own times keeps them (they are the sensor's), so
                    // a step back (a resumed replay, a logger's clock restarted) is said once
                    // and noted, never passed over.
                    if !time_back_said
                        && let Some((from_s, to_s)) = first_step_back(session.last_t(), &batch)
                    {
                        time_back_said = true;
                        let detail = format!(
                            "the source's time goes back from {from_s} s to {to_s} s (its own clock restarted, or a replay?); its rows are kept as sent"
                        );
                        say!("warning: {detail}");
                        if let Err(e) = session.event(from_s, EventKind::Note, &detail) {
                            failure = Some(e.into());
                            break Stop::Signal("write failure");
                        }
                    }
                    if let Err(e) = session.append(&batch) {
                        failure = Some(e.into());
                        break Stop::Signal("write failure");
                    }
                }
                // The tick reads the handle's counters.
                Some(SourceEvent::Status(_)) => {}
                Some(SourceEvent::Lost(reason)) => {
                    lost = true;
                    say!("source lost: {reason} (retrying)");
                    last_lost = Some(reason.clone());
                    let t = session.last_t().unwrap_or(0.0);
                    if std::mem::take(&mut back_pending)
                        && let Err(e) = session.event(t, EventKind::SourceBack, &spec.to_string())
                    {
                        failure = Some(e.into());
                        break Stop::Signal("write failure");
                    }
                    if let Err(e) = session.event(t, EventKind::SourceLost, &reason) {
                        failure = Some(e.into());
                        break Stop::Signal("write failure");
                    }
                }
                Some(SourceEvent::Back) => {
                    lost = false;
                    say!("source back");
                    back_pending = true;
                }
                Some(SourceEvent::ClockRestarted(c)) => {
                    say!("warning: {}", c.said());
                    if let Err(e) = session.event(c.session_t_s, EventKind::ClockRestarted, &c.detail()) {
                        failure = Some(e.into());
                        break Stop::Signal("write failure");
                    }
                }
                Some(SourceEvent::Ended) | None => break Stop::SourceEnded,
            },
            _ = gnss_tick.tick(), if gnss.is_some() => {
                if let Some(g) = gnss.as_mut()
                    && let Err(e) = g.poll(&mut session, &handle)
                {
                    failure = Some(e);
                    break Stop::Signal("write failure");
                }
            }
            _ = tick.tick() => {
                ticks += 1;

                let stats = handle.stats();
                if !args.quiet {
                    print_status(started.elapsed(), &stats, session.meta().counts.samples, lost);
                }
                note_rate(&mut session, &stats);
                if !rate_warned
                    && let Some(warning) = rate_differs(&stats, &profile)
                {
                    rate_warned = true;
                    say!("warning: {warning}");
                    let t = session.last_t().unwrap_or(0.0);
                    if let Err(e) = session.event(t, EventKind::Note, &format!("warning: {warning}")) {
                        failure = Some(e.into());
                        break Stop::Signal("write failure");
                    }
                }
                if ticks.is_multiple_of(5) {
                    set_counts(&mut session, &base_counts, &stats);
                    if let Err(e) = session.save_meta() {
                        failure = Some(e.into());
                        break Stop::Signal("write failure");
                    }
                }
            }
            _ = sleep_or_forever(until_deadline) => break Stop::Duration,
            _ = hangup.recv() => break Stop::Signal("SIGHUP"),
            _ = terminate.recv() => break Stop::Signal("SIGTERM"),
            _ = interrupt.recv() => break Stop::Signal("Ctrl-C"),
        }
    };
    handle.stop();
    // What the source had already read is kept: drain the channel until the reader has gone
    // (a reader blocked on stdin never goes: the drain gives up after a moment).
    let drain_until = tokio::time::Instant::now() + Duration::from_secs(2);
    while let Ok(Some(event)) = tokio::time::timeout_at(drain_until, rx.recv()).await {
        if failure.is_none()
            && let SourceEvent::ClockRestarted(c) = &event
            && let Err(e) = session.event(c.session_t_s, EventKind::ClockRestarted, &c.detail())
        {
            failure = Some(e.into());
        }
        if failure.is_none()
            && let SourceEvent::Samples(batch) = event
        {
            if back_pending && let Some(t) = batch.iter().map(|s| s.t).find(|t| t.is_finite()) {
                back_pending = false;
                if let Err(e) = session.event(t, EventKind::SourceBack, &spec.to_string()) {
                    failure = Some(e.into());
                }
            }
            if let Err(e) = session.append(&batch) {
                failure = Some(e.into());
            }
        }
    }
    // Back, and nothing came after: the return is still said, at the last sample's time.
    if back_pending && failure.is_none() {
        let t = session.last_t().unwrap_or(0.0);
        if let Err(e) = session.event(t, EventKind::SourceBack, &spec.to_string()) {
            failure = Some(e.into());
        }
    }
    let gnss_counts = match gnss.take().map(|g| g.finish(&mut session)) {
        Some(Ok(c)) => Some(c),
        Some(Err(e)) => {
            failure = failure.or(Some(e));
            None
        }
        None => None,
    };
    let final_stats = handle.join();
    set_counts(&mut session, &base_counts, &final_stats);
    note_rate(&mut session, &final_stats);
    if failure.is_none()
        && let Some(warning) = read_time_warning(&spec, &final_stats)
    {
        say!("warning: {warning}");
        let t = session.last_t().unwrap_or(0.0);
        if let Err(e) = session.event(t, EventKind::Note, &format!("warning: {warning}")) {
            failure = Some(e.into());
        }
    }
    if failure.is_none()
        && let Some(warning) = sim_behind(&spec, &final_stats, options_speed_up)
    {
        say!("warning: {warning}");
        let t = session.last_t().unwrap_or(0.0);
        if let Err(e) = session.event(t, EventKind::Note, &format!("warning: {warning}")) {
            failure = Some(e.into());
        }
    }
    let closed = session.close();
    // The last writes happen in close: a full disk may show up only there.
    let failure = failure.or_else(|| closed.as_ref().err().cloned().map(anyhow::Error::from));
    if let Some(e) = failure {
        return Err(e.context(format!(
            "recording stopped; the samples written before are intact in {}",
            dir.display()
        )));
    }
    let meta = closed.with_context(|| format!("closing session {}", dir.display()))?;
    if let Some((fixes, rejected)) = gnss_counts {
        say!("gnss: {fixes} fixes in positions.csv, {rejected} NMEA lines kept in rejects.csv");
    }
    let c = &meta.counts;
    say!(
        "done ({}): {} samples in {} — malformed {}, partial {}, non-finite {}, saturated {}, dropped {}; {}{} lines kept in rejects.csv{}",
        match stop {
            Stop::Duration => "duration reached",
            Stop::SourceEnded => "source ended",
            Stop::Signal(s) => s,
        },
        c.samples,
        dir.display(),
        c.malformed,
        c.partial,
        c.non_finite,
        c.saturated,
        c.dropped,
        headers_read(final_stats.headers),
        c.rejects,
        if c.rejects_cut > 0 {
            format!(
                " ({} more not kept: the file reached its cap)",
                c.rejects_cut
            )
        } else {
            String::new()
        }
    );
    no_sample_at_all(c, &dir)?;
    nothing_recorded(&spec, &final_stats, last_lost.as_deref())
}

/// A run that recorded no sample is no recording (exit 1), whatever ended it: the reason names
/// the source (refused, not a serial port, every sample dropped, nothing sent).
fn nothing_recorded(spec: &SourceSpec, s: &SourceStats, lost: Option<&str>) -> anyhow::Result<()> {
    if s.samples > 0 {
        return Ok(());
    }
    let why = match lost {
        Some(reason) => format!("it could not be read: {reason}"),
        _ if s.dropped > 0 => format!(
            "all {} samples it made were dropped: the recording could not keep up with it",
            s.dropped
        ),
        _ if s.lines > 0 => "none of its lines was a sample (see rejects.csv)".to_string(),
        _ => "it sent nothing".to_string(),
    };
    anyhow::bail!("source {spec}: no sample was recorded: {why}")
}

/// The simulator fell behind its `--speed-up` (a machine too slow for it): how much it
/// simulated of what was asked, said rather than hidden.
fn sim_behind(spec: &SourceSpec, s: &SourceStats, speed_up: f64) -> Option<String> {
    let (simulated_s, asked_s) = s.simulated?;
    if *spec != SourceSpec::Sim || asked_s <= 0.0 || simulated_s >= 0.95 * asked_s {
        return None;
    }
    Some(format!(
        "the simulator could not keep up with --speed-up {speed_up}: it simulated {simulated_s:.1} s of the {asked_s:.1} s asked ({:.0} %, {:.0}x); give a lower --speed-up for the rate asked",
        100.0 * simulated_s / asked_s,
        speed_up * simulated_s / asked_s
    ))
}

/// A recording in which the source's lines came but none was a sample is no recording: it
/// fails (the lines stay in rejects.csv), so neither a script nor a glance at the summary
/// takes it for one.
fn no_sample_at_all(
    c: &crate::io::session::SessionCounts,
    dir: &std::path::Path,
) -> anyhow::Result<()> {
    if c.samples > 0 || c.rejects == 0 {
        return Ok(());
    }
    anyhow::bail!(
        "{}: no line was a sample: all {} lines the source sent are in rejects.csv with their reasons (malformed {}, partial {}, non-finite {}, saturated {}); a live source's lines are t,x,y,z or x,y,z in the sensor profile's units (a logger's file of other columns is read by calibrate, evaluate, apply and map with --columns and --units)",
        dir.display(),
        c.rejects + c.rejects_cut,
        c.malformed,
        c.partial,
        c.non_finite,
        c.saturated
    )
}

async fn sleep_or_forever(d: Option<Duration>) {
    match d {
        Some(d) => tokio::time::sleep(d).await,
        None => std::future::pending().await,
    }
}

/// The rate measured from a live sensor's arrivals, else the rate of lines with their own
/// time, into `session.toml` (a stated rate stays as stated).
fn note_rate(session: &mut Session, s: &SourceStats) {
    let m = session.meta_mut();
    if m.rate_from == Some(RateFrom::Stated) {
        return;
    }
    match (s.clock, s.sample_rate_hz) {
        (Some(StampClock::Measured(r)), _) => {
            m.rate_hz = Some(r);
            m.rate_from = Some(RateFrom::Measured);
        }
        (None, Some(r)) => {
            m.rate_hz = Some(r);
            m.rate_from = Some(RateFrom::Sensor);
        }
        _ => {}
    }
}

/// The warning when the sensor's rate, measured or by its own times, is not its profile's.
fn rate_differs(s: &SourceStats, profile: &SensorProfile) -> Option<String> {
    let measured = match s.clock {
        Some(StampClock::Measured(r)) => r,
        None => s.sample_rate_hz?,
        _ => return None,
    };
    profile
        .rate_differs(measured)
        .map(|p| rate_warning(measured, p))
}

/// What the summary says of the header lines this run's source began with (its layout: in
/// `session.toml`'s counts, not in `rejects.csv`).
fn headers_read(n: u64) -> String {
    match n {
        0 => String::new(),
        1 => "its header line read as the layout; ".into(),
        n => format!("{n} header lines read as the layout; "),
    }
}

fn set_counts(session: &mut Session, base: &SessionCounts, s: &SourceStats) {
    let run = crate::io::session::SourceLines::from(s);
    session.meta_mut().counts.set_source_lines(base, &run);
}

fn print_status(elapsed: Duration, s: &SourceStats, samples: u64, lost: bool) {
    let clock = match s.clock {
        Some(StampClock::Measured(r)) => format!("  sensor {r:.1} Hz (measured)"),
        Some(StampClock::Measuring) => "  sensor rate: measuring".to_string(),
        Some(StampClock::Counted(r)) => format!("  sensor {r:.1} Hz (given)"),
        Some(StampClock::Arrival) => String::new(),
        None => s
            .sample_rate_hz
            .map_or(String::new(), |r| format!("  sensor {r:.1} Hz (its times)")),
    };
    say!(
        "[{:>5.0} s] rate {:>8.1} Hz{clock}  samples {samples}  malformed {} partial {} non-finite {} saturated {}  dropped {}{}",
        elapsed.as_secs_f64(),
        s.rate_hz,
        s.malformed,
        s.partial,
        s.non_finite,
        s.saturated,
        s.dropped,
        if lost { "  (source lost)" } else { "" }
    );
}
