//! Sources of samples behind one interface: an async stream of [`SourceEvent`]s (batches of
//! [`Sample`]s plus status) fed by a reader on its own thread.
//!
//! Sources: `sim`, `serial:/dev/ttyUSB0?baud=115200`, `tcp:HOST:PORT`, `file:PATH[?realtime]`
//! and `-` (stdin). A live reader never waits for its consumer: batches go into a bounded channel
//! with `try_send`, and what does not fit is counted as dropped. A file replayed as fast as
//! possible is not live, so it waits for the consumer instead and drops nothing. Serial ports and
//! TCP connections that go away are reported ([`SourceEvent::Lost`]) and re-opened with backoff
//! ([`SourceEvent::Back`]) while the session goes on.

mod arrival;
mod decode;
mod emit;
pub(crate) mod file;
mod sim;
pub(crate) mod stream;
mod timebase;

pub use crate::io::line::{RejectSink, RejectedLine};
pub use arrival::{ArrivalClock, RateEstimator};
pub use decode::{LineDecoder, MAX_LINE_BYTES, StampClock};
pub use sim::SimCommand;
pub use timebase::{CLOCK_JITTER_S, ClockRestart};

use crate::profile::{ProfileError, SensorProfile};
use crate::sample::Sample;
use crate::sim::OperatorState;
use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;
use tokio::sync::mpsc;

/// The clock a live source stamps what arrives on: seconds since its reader started, plus the
/// offset of a resumed session. A second source beside it (a GNSS receiver) stamps its lines on
/// the same clock, so the two line up.
#[derive(Clone, Copy, Debug)]
pub struct SourceClock {
    pub origin: Instant,
    pub offset_s: f64,
}

impl SourceClock {
    /// A clock that reads `offset_s` now.
    pub fn starting_now(offset_s: f64) -> SourceClock {
        SourceClock {
            origin: Instant::now(),
            offset_s,
        }
    }

    /// Now on this clock, s.
    pub fn now_s(&self) -> f64 {
        self.offset_s + self.origin.elapsed().as_secs_f64()
    }
}

/// Where samples come from, as given on the command line.
#[derive(Clone, Debug, PartialEq)]
pub enum SourceSpec {
    /// The built-in simulator, driven by the wall clock (times `speed_up`).
    Sim,
    /// A serial port (USB CDC, FTDI, a pty), lines of text.
    Serial { path: String, baud: u32 },
    /// A TCP server that sends lines of text; fluxmap is the client and reconnects.
    Tcp { addr: String },
    /// A recording (CSV or LabVIEW .lvm) replayed as fast as possible or at its recorded rate.
    File {
        path: PathBuf,
        realtime: bool,
        /// Names of the x, y, z columns of a CSV with other columns (`columns=mx,my,mz`).
        columns: Option<[String; 3]>,
    },
    /// Lines on standard input.
    Stdin,
}

/// A source string that cannot be understood.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "source '{spec}': {reason} (use sim, serial:/dev/ttyUSB0?baud=115200, tcp:HOST:PORT, file:PATH[?realtime] or - for stdin)"
)]
pub struct SpecError {
    pub spec: String,
    pub reason: String,
}

impl SourceSpec {
    /// Parses `sim`, `serial:PATH[?baud=N]`, `tcp:HOST:PORT`, `file:PATH[?realtime][&columns=a,b,c]`, `-`.
    pub fn parse(spec: &str) -> Result<SourceSpec, SpecError> {
        let err = |reason: &str| SpecError {
            spec: spec.to_string(),
            reason: reason.to_string(),
        };
        let s = spec.trim();
        if s == "-" || s == "stdin" {
            return Ok(SourceSpec::Stdin);
        }
        if s == "sim" {
            return Ok(SourceSpec::Sim);
        }
        let (kind, rest) = s
            .split_once(':')
            .ok_or_else(|| err("unknown kind of source"))?;
        let (body, query) = match rest.split_once('?') {
            Some((b, q)) => (b, Some(q)),
            None => (rest, None),
        };
        let params: Vec<(&str, &str)> = query
            .map(|q| {
                q.split('&')
                    .filter(|p| !p.is_empty())
                    .map(|p| p.split_once('=').unwrap_or((p, "")))
                    .collect()
            })
            .unwrap_or_default();
        if body.is_empty() {
            return Err(err("nothing after the ':'"));
        }
        match kind {
            "serial" => {
                let mut baud = 115_200;
                for (k, v) in params {
                    match k {
                        "baud" => {
                            baud = v
                                .parse::<u32>()
                                .ok()
                                .filter(|b| *b > 0)
                                .ok_or_else(|| err("baud must be a positive whole number"))?
                        }
                        _ => return Err(err(&format!("unknown serial option '{k}'"))),
                    }
                }
                Ok(SourceSpec::Serial {
                    path: body.to_string(),
                    baud,
                })
            }
            "tcp" => {
                if !params.is_empty() {
                    return Err(err("tcp takes no options"));
                }
                let port_ok = body
                    .rsplit_once(':')
                    .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
                if !port_ok {
                    return Err(err("tcp needs HOST:PORT"));
                }
                Ok(SourceSpec::Tcp {
                    addr: body.to_string(),
                })
            }
            "file" => {
                let mut realtime = false;
                let mut columns = None;
                for (k, v) in params {
                    match k {
                        "realtime" => realtime = true,
                        "columns" => {
                            let names: Vec<String> =
                                v.split(',').map(|n| n.trim().to_string()).collect();
                            columns = Some(<[String; 3]>::try_from(names).map_err(|_| {
                                err("columns needs three names, e.g. columns=mx,my,mz")
                            })?);
                        }
                        _ => return Err(err(&format!("unknown file option '{k}'"))),
                    }
                }
                Ok(SourceSpec::File {
                    path: PathBuf::from(body),
                    realtime,
                    columns,
                })
            }
            _ => Err(err(&format!("unknown kind of source '{kind}'"))),
        }
    }

    /// True for sources whose data cannot wait (they drop when the consumer falls behind).
    pub fn is_live(&self) -> bool {
        !matches!(
            self,
            SourceSpec::File {
                realtime: false,
                ..
            }
        )
    }
}

impl fmt::Display for SourceSpec {
    /// The spec string again (what `parse` reads back).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceSpec::Sim => f.write_str("sim"),
            SourceSpec::Serial { path, baud } => write!(f, "serial:{path}?baud={baud}"),
            SourceSpec::Tcp { addr } => write!(f, "tcp:{addr}"),
            SourceSpec::File {
                path,
                realtime,
                columns,
            } => {
                write!(f, "file:{}", path.display())?;
                let mut sep = '?';
                if *realtime {
                    write!(f, "{sep}realtime")?;
                    sep = '&';
                }
                if let Some([a, b, c]) = columns {
                    write!(f, "{sep}columns={a},{b},{c}")?;
                }
                Ok(())
            }
            SourceSpec::Stdin => f.write_str("-"),
        }
    }
}

/// How a source runs.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceOptions {
    /// Rate to stamp lines without a time column, Hz (`--rate`). `None`: a live sensor's lines
    /// are stamped from their arrival at the rate measured from them; a file's at the profile's
    /// `default_rate_hz`, and without that at their arrival.
    pub rate_hz: Option<f64>,
    /// Time of the first stamped sample, s (a resumed session continues its clock).
    pub time_offset_s: f64,
    /// The session's clock already reached this, s (a resumed session): a source's own time
    /// below it is a clock that restarted, moved on after it ([`SourceEvent::ClockRestarted`]).
    pub clock_floor_s: Option<f64>,
    /// Batches the channel holds before a live source starts dropping.
    pub channel_batches: usize,
    /// The simulator runs this many times faster than the wall clock.
    pub speed_up: f64,
    /// Seed of the simulator.
    pub seed: u64,
}

impl Default for SourceOptions {
    fn default() -> Self {
        SourceOptions {
            rate_hz: None,
            time_offset_s: 0.0,
            clock_floor_s: None,
            channel_batches: 1024,
            speed_up: 1.0,
            seed: 1,
        }
    }
}

/// What a source has done so far. Counts are totals since the source started.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourceStats {
    /// Samples delivered into the channel.
    pub samples: u64,
    /// Lines read (good or bad, without blank and header lines).
    pub lines: u64,
    /// Lines that are no reading (bad numbers, too many fields, binary junk, overlong).
    pub malformed: u64,
    /// Lines cut short (too few fields, a fragment at a reconnect).
    pub partial: u64,
    /// Lines with NaN or infinite values.
    pub non_finite: u64,
    /// Readings at or beyond the sensor's range (left out: a clipped axis would bend a fit).
    pub saturated: u64,
    /// Good samples the consumer had no room for.
    pub dropped: u64,
    /// Header lines the stream began with (its layout: no reject, no line of data).
    pub headers: u64,
    /// Lines of data without their own time waiting in the port when it opened (sent before
    /// the open, at times unknown): kept as rejects, not samples, and no parse error.
    pub before_open: u64,
    /// Samples per second over the last status interval (how fast they are read: for a file
    /// read as fast as it goes, no sensor's rate).
    pub rate_hz: f64,
    /// Rate of the samples' own clock, Hz: one over the median step of their times over the
    /// last status interval (for a file, its recorded rate however fast it is read).
    pub sample_rate_hz: Option<f64>,
    /// How lines without time are stamped (None: no such line yet).
    pub clock: Option<StampClock>,
    /// True while the device or connection is open.
    pub connected: bool,
    /// How many times the source came back after being lost.
    pub reconnects: u64,
    /// The simulator only: seconds simulated, and seconds its speed-up asked for by now.
    pub simulated: Option<(f64, f64)>,
    pub bytes: u64,
}

impl SourceStats {
    /// All lines that were not taken as readings.
    pub fn parse_errors(&self) -> u64 {
        self.malformed + self.partial + self.non_finite + self.saturated
    }
}

/// What a source sends.
#[derive(Clone, Debug, PartialEq)]
pub enum SourceEvent {
    /// A batch of good samples, raw nT, in order.
    Samples(Vec<Sample>),
    /// Counters, a few times a second and at every (re)open.
    Status(SourceStats),
    /// The device or connection went away (the reason); the source keeps trying.
    Lost(String),
    /// It is back after a `Lost`.
    Back,
    /// The source's own clock went back (a sensor power-cycled): its samples from here on are
    /// on the session's clock, moved by the offset said.
    ClockRestarted(ClockRestart),
    /// No more data (end of a file or of stdin, or the source was stopped).
    Ended,
}

/// A source that could not be started.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Profile(#[from] ProfileError),
    #[error("{what}: {reason}")]
    Start { what: String, reason: String },
    #[error("source {0} takes no commands (only sim does)")]
    NoCommands(String),
    #[error("source {0} has stopped")]
    Stopped(String),
}

/// State shared between a reader thread and its handle.
pub(crate) struct Shared {
    pub(crate) stop: AtomicBool,
    pub(crate) stats: Mutex<SourceStats>,
    /// What the simulated operator is doing (sim only).
    pub(crate) operator: Mutex<Option<OperatorState>>,
}

impl Shared {
    pub(crate) fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Controls a running source; dropping it stops the reader.
pub struct SourceHandle {
    spec: SourceSpec,
    clock: SourceClock,
    /// The reader may block in a read that no stop can cut (stdin, a FIFO): not waited for.
    unjoinable: bool,
    shared: Arc<Shared>,
    commands: Option<std::sync::mpsc::Sender<SimCommand>>,
    thread: Option<JoinHandle<()>>,
}

impl SourceHandle {
    pub fn spec(&self) -> &SourceSpec {
        &self.spec
    }

    /// The clock lines arriving without their own time are stamped on (a live sensor's).
    pub fn clock(&self) -> SourceClock {
        self.clock
    }

    /// The latest counters.
    pub fn stats(&self) -> SourceStats {
        match self.shared.stats.lock() {
            Ok(s) => s.clone(),
            Err(poisoned) => poisoned.into_inner().clone(),
        }
    }

    /// What the simulated operator is doing now (`None` for other sources, or before the
    /// first step).
    pub fn operator(&self) -> Option<OperatorState> {
        match self.shared.operator.lock() {
            Ok(o) => o.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    /// Sends a command to the simulator (the only source that takes commands).
    pub fn command(&self, command: SimCommand) -> Result<(), SourceError> {
        let tx = self
            .commands
            .as_ref()
            .ok_or_else(|| SourceError::NoCommands(self.spec.to_string()))?;
        tx.send(command)
            .map_err(|_| SourceError::Stopped(self.spec.to_string()))
    }

    /// Asks the reader to stop; it sends `Ended` when it does.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::Relaxed);
    }

    /// Stops the reader, waits for its thread (a blocking read of stdin or a FIFO is not waited
    /// for) and returns the final counters.
    pub fn join(mut self) -> SourceStats {
        self.stop();
        if let Some(t) = self.thread.take()
            && !self.unjoinable
        {
            let _ = t.join();
        }
        self.stats()
    }
}

impl Drop for SourceHandle {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Starts a source on its own thread; its events arrive on the returned receiver. Lines that are
/// no sample are only counted: [`spawn_source_keeping_rejects`] keeps them too.
pub fn spawn_source(
    spec: SourceSpec,
    profile: &SensorProfile,
    options: SourceOptions,
) -> Result<(mpsc::Receiver<SourceEvent>, SourceHandle), SourceError> {
    spawn_source_keeping_rejects(spec, profile, options, None)
}

/// [`spawn_source`], with every line that is no sample handed to `rejects` (from the reader's
/// thread) as it came.
pub fn spawn_source_keeping_rejects(
    spec: SourceSpec,
    profile: &SensorProfile,
    options: SourceOptions,
    rejects: Option<Box<dyn RejectSink>>,
) -> Result<(mpsc::Receiver<SourceEvent>, SourceHandle), SourceError> {
    let (tx, rx) = mpsc::channel(options.channel_batches.max(2));
    // The reader thread starts its clock a moment after this: microseconds apart.
    let clock = SourceClock::starting_now(options.time_offset_s);
    let shared = Arc::new(Shared {
        stop: AtomicBool::new(false),
        stats: Mutex::new(SourceStats::default()),
        operator: Mutex::new(None),
    });
    // A live sensor's rate, unless stated, is measured: the profile's is a default, and a
    // sensor set to another rate sends at its own.
    let by_arrival = options.rate_hz.is_none();
    let live_decoder = || {
        LineDecoder::for_profile(profile, &options).map(|d| {
            if by_arrival {
                d.clocked_by_arrival()
            } else {
                d
            }
        })
    };
    let decoder = || LineDecoder::for_profile(profile, &options);
    let mut commands = None;
    let thread_shared = Arc::clone(&shared);
    let name = format!("fluxmap-source-{}", kind_name(&spec));
    let builder = std::thread::Builder::new().name(name);
    let emitter = emit::Emitter::new(tx, thread_shared, spec.is_live())
        .with_rejects(rejects)
        .with_clock_floor(options.clock_floor_s, options.time_offset_s);
    let spawned = match &spec {
        SourceSpec::Serial { path, baud } => {
            let opener = stream::SerialOpener {
                path: path.clone(),
                baud: *baud,
            };
            let decoder = live_decoder()?;
            builder.spawn(move || stream::run_reconnecting(opener, decoder, emitter))
        }
        SourceSpec::Tcp { addr } => {
            let opener = stream::TcpOpener { addr: addr.clone() };
            let decoder = live_decoder()?;
            builder.spawn(move || stream::run_reconnecting(opener, decoder, emitter))
        }
        SourceSpec::Stdin => {
            let decoder = live_decoder()?;
            builder.spawn(move || stream::run_stdin(decoder, emitter))
        }
        SourceSpec::File {
            path,
            realtime,
            columns,
        } => {
            let job =
                file::FileJob::new(path.clone(), *realtime, columns.clone(), profile, &options)?;
            let decoder = decoder()?;
            builder.spawn(move || file::run_file(job, decoder, emitter))
        }
        SourceSpec::Sim => {
            let (ctx, crx) = std::sync::mpsc::channel();
            commands = Some(ctx);
            let job = sim::SimJob::new(profile, &options)?;
            builder.spawn(move || sim::run_sim(job, crx, emitter))
        }
    };
    let thread = spawned.map_err(|e| SourceError::Start {
        what: spec.to_string(),
        reason: format!("cannot start the reader thread: {e}"),
    })?;
    let unjoinable = match &spec {
        SourceSpec::Stdin => true,
        SourceSpec::File { path, .. } => file::is_stream(path),
        _ => false,
    };
    Ok((
        rx,
        SourceHandle {
            unjoinable,
            clock,
            spec,
            shared,
            commands,
            thread: Some(thread),
        },
    ))
}

fn kind_name(spec: &SourceSpec) -> &'static str {
    match spec {
        SourceSpec::Sim => "sim",
        SourceSpec::Serial { .. } => "serial",
        SourceSpec::Tcp { .. } => "tcp",
        SourceSpec::File { .. } => "file",
        SourceSpec::Stdin => "stdin",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_print_back() {
        for s in [
            "sim",
            "-",
            "serial:/dev/ttyUSB0?baud=115200",
            "tcp:localhost:5000",
            "tcp:[::1]:5000",
            "file:rec.csv",
            "file:rec.csv?realtime",
            "file:log.csv?realtime&columns=mx,my,mz",
        ] {
            let spec = SourceSpec::parse(s).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(spec.to_string(), s);
            assert_eq!(SourceSpec::parse(&spec.to_string()).unwrap(), spec);
        }
        assert_eq!(
            SourceSpec::parse("serial:/dev/ttyACM0").unwrap(),
            SourceSpec::Serial {
                path: "/dev/ttyACM0".into(),
                baud: 115_200
            }
        );
    }

    #[test]
    fn bad_specs_say_why() {
        for (s, why) in [
            ("usb:/dev/x", "unknown kind"),
            ("tcp:localhost", "HOST:PORT"),
            ("tcp:host:99999", "HOST:PORT"),
            ("serial:/dev/x?baud=fast", "baud"),
            ("serial:/dev/x?parity=odd", "parity"),
            ("file:", "nothing after"),
            ("file:a.csv?columns=a,b", "three names"),
            ("nonsense", "unknown kind"),
        ] {
            let e = SourceSpec::parse(s).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains(s), "{s}: {e}");
        }
    }

    #[test]
    fn only_fast_file_replay_waits_for_the_consumer() {
        assert!(!SourceSpec::parse("file:a.csv").unwrap().is_live());
        assert!(SourceSpec::parse("file:a.csv?realtime").unwrap().is_live());
        assert!(SourceSpec::parse("tcp:h:1").unwrap().is_live());
    }
}
