//! A GNSS receiver read live, beside the magnetometer: opened from the same specs as `--source`
//! (`serial:/dev/ttyACM0?baud=115200`, `tcp:HOST:PORT`, `file:LOG.nmea[?realtime]`, `-`), read
//! on its own thread, every line stamped on the magnetometer source's clock as it arrives and
//! fed through [`FixAssembler`]; what comes of it waits in a channel for [`GnssSource::try_items`].
//!
//! - Serial ports and TCP connections are opened and re-opened by `io::source`'s own
//!   [`reconnect`] (the same openers, the same backoff): a receiver unplugged is `Lost`, plugged
//!   back `Back`, and the session goes on.
//! - A receiver that stays connected but sends no fix for [`QUIET_S`] is `Lost` too (a cable
//!   that carries only GSV lines, an antenna under a tarpaulin), `Back` at its next fix.
//! - `file:LOG?realtime` is let out at the pace of the log's own UTC (GGA/RMC/GST times); a log
//!   read as fast as possible waits for its consumer and loses nothing.
//! - [`GnssSource::simulated`]: the built-in receiver on the simulator's walk, its fixes written
//!   as NMEA text and read back through the same parser, so a day without hardware runs the
//!   same code as a day with it.

use super::{FixAssembler, FixClock, NmeaCounts, fix_sentences, nmea};
use crate::io::source::stream::{Link, Opener, READ_TIMEOUT, SerialOpener, TcpOpener, reconnect};
use crate::io::source::{SourceClock, SourceSpec, SpecError};
use crate::sim::gnss::{GnssSim, GnssSimOptions};
use crate::survey::geo::LocalFrame;
use crate::survey::gnss_track::Fix;
use std::io::{BufRead, ErrorKind, Read};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the receiver gave.
#[derive(Clone, Debug, PartialEq)]
pub enum GnssItem {
    /// A fix (one epoch's GGA/RMC/GST), on the clock asked for.
    Fix(crate::survey::gnss_track::Fix),
    /// A line that is no sentence, and why (kept: nothing the receiver sent is lost).
    Reject(super::NmeaReject),
    /// The receiver went quiet or its link went away (the reason); the source keeps trying.
    Lost(String),
    /// Fixes (or the link) are back after a `Lost`.
    Back,
    /// No more lines (the end of a file or of stdin, the simulator's walk, or a stop).
    Ended,
}

/// A receiver that could not be started.
#[derive(Debug, thiserror::Error)]
pub enum GnssSourceError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("GNSS source '{spec}': {reason}")]
    Start { spec: String, reason: String },
}

/// The simulated receiver a spec asks for: `sim` (RTK-like, 2 cm) or `sim?grade=rtk|autonomous`;
/// None when the spec is no simulator's.
pub fn sim_grade(spec: &str) -> Option<Result<crate::sim::gnss::GnssGrade, GnssSourceError>> {
    use crate::sim::gnss::GnssGrade;
    let rest = spec.trim().strip_prefix("sim")?;
    Some(match rest {
        "" | "?grade=rtk" => Ok(GnssGrade::Rtk),
        "?grade=autonomous" => Ok(GnssGrade::Autonomous),
        _ => Err(GnssSourceError::Start {
            spec: spec.to_string(),
            reason: "the simulated receiver is sim, sim?grade=rtk or sim?grade=autonomous".into(),
        }),
    })
}

/// A connected receiver without a fix for this long is reported lost, s.
pub const QUIET_S: f64 = 3.0;
/// Items the channel holds before a live receiver's are dropped (minutes of fixes at 10 Hz).
const CHANNEL_ITEMS: usize = 16_384;
/// A line longer than this without a newline is cut and judged (the parser rejects it).
const MAX_LINE_BYTES: usize = 1024;
/// The date the simulated receiver's RMC states (day, month, year two digits).
const SIM_DATE: (u32, u32, u32) = (1, 1, 26);

/// State shared between the reader thread and its handle.
#[derive(Default)]
struct Shared {
    stop: AtomicBool,
    counts: Mutex<NmeaCounts>,
    frame: Mutex<Option<LocalFrame>>,
    dropped: AtomicU64,
    /// The session's `gnss.nmea`, when the stream is kept (the reader appends to it).
    raw: Mutex<Option<super::raw::RawLog>>,
}

impl Shared {
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// What the reader sends: an item, and a fix's UTC date (days since 1970) when it is known
/// ([`FixAssembler::take_days`]), for `positions.csv`.
type Sent = (GnssItem, Option<i64>);

/// A running receiver; dropping it stops the reader.
pub struct GnssSource {
    spec: String,
    rx: Receiver<Sent>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    /// The reader may block in a read no stop can cut (stdin, a FIFO): not waited for.
    unjoinable: bool,
}

/// The simulated receiver's input: where the sensor truly is, as the walk goes.
pub struct TruthFeed(Sender<(f64, f64, f64)>);

impl TruthFeed {
    /// The sensor was at (x, y) m of the plan at `t_s` (ascending). False once the source is gone.
    pub fn push(&self, t_s: f64, x_m: f64, y_m: f64) -> bool {
        self.0.send((t_s, x_m, y_m)).is_ok()
    }
}

impl GnssSource {
    /// Opens a receiver from a spec, its lines stamped on a clock that starts now.
    pub fn open(
        spec: &str,
        clock: FixClock,
        frame: Option<LocalFrame>,
    ) -> Result<GnssSource, GnssSourceError> {
        GnssSource::open_on(spec, clock, frame, SourceClock::starting_now(0.0), None)
    }

    /// Opens a receiver from a spec, its lines stamped on `arrivals` (the magnetometer source's
    /// clock, [`crate::io::source::SourceHandle::clock`]), its fixes in `frame` (None: the
    /// first fix's).
    pub fn open_on(
        spec: &str,
        clock: FixClock,
        frame: Option<LocalFrame>,
        arrivals: SourceClock,
        raw: Option<super::raw::RawLog>,
    ) -> Result<GnssSource, GnssSourceError> {
        let parsed = SourceSpec::parse(spec)?;
        let start_err = |reason: String| GnssSourceError::Start {
            spec: spec.to_string(),
            reason,
        };
        let live = parsed.is_live();
        let (tx, rx) = std::sync::mpsc::sync_channel(CHANNEL_ITEMS);
        let shared = Arc::new(Shared {
            raw: Mutex::new(raw),
            ..Shared::default()
        });
        let feeder = Feeder::new(
            FixAssembler::new(clock, frame),
            tx,
            Arc::clone(&shared),
            arrivals,
            live,
        );
        let builder = std::thread::Builder::new().name("fluxmap-gnss".into());
        let mut unjoinable = false;
        let spawned = match parsed {
            SourceSpec::Sim => {
                return Err(start_err(
                    "the simulated receiver walks with the simulator: use --gnss sim beside --source sim".into(),
                ));
            }
            SourceSpec::Serial { path, baud } => {
                let opener = SerialOpener { path, baud };
                builder.spawn(move || run_link(opener, feeder))
            }
            SourceSpec::Tcp { addr } => {
                let opener = TcpOpener { addr };
                builder.spawn(move || run_link(opener, feeder))
            }
            SourceSpec::Stdin => {
                unjoinable = true;
                builder.spawn(move || run_stdin(feeder))
            }
            SourceSpec::File {
                path,
                realtime,
                columns,
            } => {
                if columns.is_some() {
                    return Err(start_err(
                        "an NMEA log has no columns to name (columns= is for a magnetometer CSV)"
                            .into(),
                    ));
                }
                crate::io::source::file::check_readable(&path)
                    .map_err(|e| start_err(e.to_string()))?;
                unjoinable = crate::io::source::file::is_stream(&path);
                builder.spawn(move || run_file(path, realtime, feeder))
            }
        };
        let thread = spawned.map_err(|e| start_err(format!("cannot start its reader: {e}")))?;
        Ok(GnssSource {
            spec: spec.to_string(),
            rx,
            shared,
            thread: Some(thread),
            unjoinable,
        })
    }

    /// The built-in receiver on the simulator's walk: feed it the sensor's true track (plan
    /// metres, laid on the globe by `frame`) through the [`TruthFeed`]; its fixes, with the
    /// grade's noise and dropouts, come out as NMEA read back by the parser, in `frame` (the
    /// plan's metres again), their `t` the simulator's time. It ends when the feed is dropped.
    pub fn simulated(
        options: GnssSimOptions,
        frame: LocalFrame,
        raw: Option<super::raw::RawLog>,
    ) -> Result<(GnssSource, TruthFeed), GnssSourceError> {
        let (tx, rx) = std::sync::mpsc::sync_channel(CHANNEL_ITEMS);
        let (truth_tx, truth_rx) = std::sync::mpsc::channel();
        let shared = Arc::new(Shared {
            raw: Mutex::new(raw),
            ..Shared::default()
        });
        // The simulator's receiver shares the walk's clock: arrival is its UTC is the sample time.
        let feeder = Feeder::new(
            FixAssembler::new(FixClock::Arrival, Some(frame)),
            tx,
            Arc::clone(&shared),
            SourceClock::starting_now(0.0),
            true,
        );
        let sim = GnssSim::new(frame, options);
        let thread = std::thread::Builder::new()
            .name("fluxmap-gnss-sim".into())
            .spawn(move || run_sim(sim, truth_rx, feeder))
            .map_err(|e| GnssSourceError::Start {
                spec: "sim".into(),
                reason: format!("cannot start its reader: {e}"),
            })?;
        Ok((
            GnssSource {
                spec: "sim".into(),
                rx,
                shared,
                thread: Some(thread),
                unjoinable: false,
            },
            TruthFeed(truth_tx),
        ))
    }

    /// Makes the kept stream (`gnss.nmea`) durable.
    pub fn sync_raw(&self) -> std::io::Result<()> {
        match self.shared.raw.lock() {
            Ok(mut raw) => raw.as_mut().map_or(Ok(()), super::raw::RawLog::sync),
            Err(_) => Ok(()),
        }
    }

    pub fn spec(&self) -> &str {
        &self.spec
    }

    /// Everything that came since the last call, in order; never waits.
    pub fn try_items(&mut self) -> Vec<GnssItem> {
        self.rx.try_iter().map(|(item, _)| item).collect()
    }

    /// [`Self::try_items`], each fix with its UTC date (days since 1970) when the receiver
    /// gave one (an RMC's, run on across midnight to the epochs without one).
    pub fn try_items_dated(&mut self) -> Vec<(GnssItem, Option<i64>)> {
        self.rx.try_iter().collect()
    }

    /// Waits up to `timeout` for the next item (None: nothing came, or the reader is gone).
    pub fn next_item(&mut self, timeout: Duration) -> Option<GnssItem> {
        self.rx.recv_timeout(timeout).ok().map(|(item, _)| item)
    }

    /// The sentences, rejects and fixes so far.
    pub fn counts(&self) -> NmeaCounts {
        match self.shared.counts.lock() {
            Ok(c) => c.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    /// The frame the fixes are in (the one given, else the first fix's once there is one).
    pub fn frame(&self) -> Option<LocalFrame> {
        match self.shared.frame.lock() {
            Ok(f) => *f,
            Err(p) => *p.into_inner(),
        }
    }

    /// Items a live receiver sent while the channel was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Asks the reader to stop; it sends `Ended` when it does.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::Relaxed);
    }

    /// Stops the reader and returns what it sent after the last [`GnssSource::try_items`]
    /// (a reader blocked on stdin or a FIFO is not waited for).
    pub fn close(&mut self) -> Vec<GnssItem> {
        self.close_dated()
            .into_iter()
            .map(|(item, _)| item)
            .collect()
    }

    /// [`Self::close`], each fix with its date ([`Self::try_items_dated`]).
    pub fn close_dated(&mut self) -> Vec<(GnssItem, Option<i64>)> {
        self.stop();
        let mut rest = Vec::new();
        if let Some(t) = self.thread.take() {
            if self.unjoinable {
                rest.extend(self.rx.try_iter());
            } else {
                // Drained while it finishes, so a reader waiting for room is not stuck.
                while !t.is_finished() {
                    rest.extend(self.rx.try_iter());
                    std::thread::sleep(Duration::from_millis(5));
                }
                let _ = t.join();
                rest.extend(self.rx.try_iter());
            }
        }
        rest
    }
}

impl Drop for GnssSource {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The reader's side: lines in, items out.
struct Feeder {
    assembler: FixAssembler,
    tx: SyncSender<Sent>,
    shared: Arc<Shared>,
    clock: SourceClock,
    /// Items are dropped rather than waited for (everything but a file read as fast as it goes).
    live: bool,
    pending: Vec<u8>,
    /// The last byte seen ended a line with CR (a LF right after it ends nothing more).
    after_cr: bool,
    /// The line being received was judged already as too long; the rest of it is passed over.
    overlong: bool,
    /// Arrival of the last fix (or of the start), on `clock`.
    last_fix_t: f64,
    /// A `Lost` was sent and no `Back` yet.
    lost: bool,
    /// The `Lost` was for silence (cleared by a fix) rather than for the link.
    quiet: bool,
}

impl Feeder {
    fn new(
        assembler: FixAssembler,
        tx: SyncSender<Sent>,
        shared: Arc<Shared>,
        clock: SourceClock,
        live: bool,
    ) -> Feeder {
        if let Ok(mut f) = shared.frame.lock() {
            *f = assembler.frame();
        }
        Feeder {
            assembler,
            tx,
            shared,
            last_fix_t: clock.now_s(),
            clock,
            live,
            pending: Vec::new(),
            after_cr: false,
            overlong: false,
            lost: false,
            quiet: false,
        }
    }

    fn stopped(&self) -> bool {
        self.shared.stopped()
    }

    fn send(&mut self, item: GnssItem) {
        self.send_dated(item, None);
    }

    fn send_dated(&mut self, item: GnssItem, day: Option<i64>) {
        if self.live {
            if let Err(TrySendError::Full(_)) = self.tx.try_send((item, day)) {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            }
        } else {
            let _ = self.tx.send((item, day));
        }
    }

    /// Bytes as they came: whole lines are judged, stamped with their arrival now. A line ends
    /// at LF, CR or CR LF (some receivers end sentences with CR alone). A line past
    /// [`MAX_LINE_BYTES`] is judged once, as it began, and the rest of it up to its end is
    /// passed over, so it is one reject and the lines after it keep their numbers.
    fn bytes(&mut self, mut bytes: &[u8]) {
        self.keep_raw(bytes);
        let now = self.clock.now_s();
        while let Some(end) = bytes.iter().position(|&b| b == b'\n' || b == b'\r') {
            let cr_lf_tail = bytes[end] == b'\n' && self.after_cr && end == 0;
            self.after_cr = bytes[end] == b'\r';
            if !cr_lf_tail {
                self.keep_pending(&bytes[..end]);
                if !std::mem::take(&mut self.overlong) {
                    self.take_pending(now);
                }
            }
            bytes = &bytes[end + 1..];
        }
        if !bytes.is_empty() {
            self.after_cr = false;
        }
        self.keep_pending(bytes);
        if self.pending.len() > MAX_LINE_BYTES && !self.overlong {
            self.take_pending(now);
            self.overlong = true;
        }
        if self.live {
            self.check_quiet(now);
        }
    }

    /// Appends what the receiver sent to the session's `gnss.nmea`, when it is kept.
    fn keep_raw(&self, bytes: &[u8]) {
        if let Ok(mut raw) = self.shared.raw.lock()
            && let Some(r) = raw.as_mut()
        {
            r.write(bytes);
        }
    }

    /// Keeps `bytes` of the line being received (none of a line already judged as too long).
    fn keep_pending(&mut self, bytes: &[u8]) {
        if !self.overlong {
            self.pending.extend_from_slice(bytes);
        }
    }

    fn take_pending(&mut self, arrival_t: f64) {
        let raw = std::mem::take(&mut self.pending);
        let text = escaped_text(&raw);
        self.line(&text, arrival_t);
    }

    /// One line that arrived at `arrival_t`.
    fn line(&mut self, line: &str, arrival_t: f64) {
        let fixes = self
            .assembler
            .push_line(line.trim_end_matches('\r'), arrival_t);
        self.publish(fixes);
    }

    /// The epoch under way is complete (the line after it is late in coming): its fix goes out.
    fn flush_epoch(&mut self) {
        let fixes = self.assembler.flush();
        self.publish(fixes);
    }

    fn publish(&mut self, fixes: Vec<Fix>) {
        for r in self.assembler.take_rejects() {
            self.send(GnssItem::Reject(r));
        }
        if let Ok(mut c) = self.shared.counts.lock() {
            c.clone_from(&self.assembler.counts);
        }
        let days = self.assembler.take_days();
        for (k, f) in fixes.into_iter().enumerate() {
            if let Ok(mut fr) = self.shared.frame.lock()
                && fr.is_none()
            {
                *fr = self.assembler.frame();
            }
            self.last_fix_t = self.clock.now_s();
            if self.quiet {
                self.back();
            }
            self.send_dated(GnssItem::Fix(f), days.get(k).copied().flatten());
        }
    }

    /// Nothing arrived for a while (at `now_t`): the epoch under way is let out, and a receiver
    /// silent for [`QUIET_S`] is reported.
    fn idle(&mut self, now_t: f64) {
        self.flush_epoch();
        self.check_quiet(now_t);
    }

    /// A receiver that has sent no fix for [`QUIET_S`] by `now_t` is reported, once.
    fn check_quiet(&mut self, now_t: f64) {
        if !self.lost && now_t - self.last_fix_t > QUIET_S {
            self.quiet = true;
            self.lost(format!("no fix for {QUIET_S:.0} s"));
        }
    }

    fn lost(&mut self, reason: String) {
        self.lost = true;
        self.send(GnssItem::Lost(reason));
    }

    fn back(&mut self) {
        if std::mem::take(&mut self.lost) {
            self.quiet = false;
            self.send(GnssItem::Back);
        }
    }

    /// The stream ended or broke: a last line without its newline is judged, the last epoch
    /// let out.
    fn end_of_stream(&mut self) {
        if !self.pending.is_empty() {
            self.take_pending(self.clock.now_s());
        }
        let fixes = self.assembler.finish();
        self.publish(fixes);
    }

    fn finish(mut self) {
        self.end_of_stream();
        // `Ended` always goes out, even when the channel was full.
        self.live = false;
        if self.stopped() {
            let _ = self.tx.try_send((GnssItem::Ended, None));
        } else {
            self.send(GnssItem::Ended);
        }
    }

    /// As [`wait`](Self::wait), a silence longer than [`QUIET_S`] reported while it lasts (a
    /// replayed log's gap is `Lost` when a receiver's would be, not when the next fix comes).
    fn wait_watching(&mut self, d: Duration) {
        let until = Instant::now() + d;
        while !self.stopped() {
            let now = Instant::now();
            if now >= until {
                break;
            }
            self.wait((until - now).min(Duration::from_millis(100)));
            self.check_quiet(self.clock.now_s());
        }
    }

    /// Sleeps `d` in short steps unless stopped.
    fn wait(&self, d: Duration) {
        let until = Instant::now() + d;
        while !self.stopped() {
            let now = Instant::now();
            if now >= until {
                break;
            }
            std::thread::sleep((until - now).min(Duration::from_millis(50)));
        }
    }
}

/// A line's bytes as text: bytes that are no UTF-8 are written `\xNN` (not U+FFFD), so a
/// reject keeps what the receiver sent, recoverably.
pub fn escaped_text(raw: &[u8]) -> std::borrow::Cow<'_, str> {
    if let Ok(s) = std::str::from_utf8(raw) {
        return std::borrow::Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(raw.len() + 8);
    for chunk in raw.utf8_chunks() {
        out.push_str(chunk.valid());
        for b in chunk.invalid() {
            out.push_str(&format!("\\x{b:02X}"));
        }
    }
    std::borrow::Cow::Owned(out)
}

/// The receiver's side of a reconnecting serial port or TCP connection.
struct ReceiverLink {
    feeder: Feeder,
    buf: Vec<u8>,
}

impl Link for ReceiverLink {
    fn should_stop(&self) -> bool {
        self.feeder.stopped()
    }

    fn opened(&mut self, _stale: bool, reopened: bool) {
        // A fragment waiting at the open is one rejected line, as any other that is no sentence.
        self.feeder.last_fix_t = self.feeder.clock.now_s();
        if reopened {
            self.feeder.back();
        }
    }

    fn read_until_broken<R: Read>(&mut self, stream: &mut R) -> Option<String> {
        read_stream(stream, &mut self.buf, &mut self.feeder)
    }

    fn closed(&mut self) {
        self.feeder.end_of_stream();
    }

    fn lost(&mut self, reason: String) {
        self.feeder.quiet = false;
        self.feeder.lost(reason);
    }

    fn wait(&mut self, d: Duration) {
        self.feeder.wait(d);
    }
}

/// Reads until the stream ends or fails (the reason) or a stop is asked (None).
fn read_stream<R: Read>(stream: &mut R, buf: &mut [u8], feeder: &mut Feeder) -> Option<String> {
    loop {
        if feeder.stopped() {
            return None;
        }
        match stream.read(buf) {
            Ok(0) => return Some("end of stream".into()),
            Ok(n) => feeder.bytes(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                let now = feeder.clock.now_s();
                feeder.idle(now);
            }
            Err(e) => return Some(e.to_string()),
        }
    }
}

fn run_link<O: Opener>(opener: O, feeder: Feeder) {
    let mut link = ReceiverLink {
        feeder,
        buf: vec![0u8; 4096],
    };
    reconnect(&opener, &mut link);
    link.feeder.finish();
}

fn run_stdin(mut feeder: Feeder) {
    let stdin = std::io::stdin();
    let mut lock = stdin.lock();
    let mut buf = vec![0u8; 4096];
    if let Some(reason) = read_stream(&mut lock, &mut buf, &mut feeder)
        && reason != "end of stream"
    {
        feeder.lost(format!("stdin: {reason}"));
    }
    feeder.finish();
}

/// A log replayed: as fast as the consumer takes it, or (`realtime`) each line when the log's
/// own UTC says it came.
fn run_file(path: std::path::PathBuf, realtime: bool, mut feeder: Feeder) {
    let file = match std::fs::File::open(&path) {
        Ok(f) => f,
        Err(e) => {
            feeder.lost(format!("{}: {e}", path.display()));
            feeder.finish();
            return;
        }
    };
    let mut reader = std::io::BufReader::new(file);
    let mut pacer = UtcPacer::default();
    let mut line = Vec::new();
    while !feeder.stopped() {
        line.clear();
        match reader.read_until(b'\n', &mut line) {
            Ok(0) => break,
            Ok(_) => {
                if realtime {
                    let text = String::from_utf8_lossy(&line);
                    if let Some(wait) = pacer.wait_for(&text) {
                        // The epoch before this line is complete: out with it before waiting.
                        feeder.flush_epoch();
                        feeder.wait_watching(wait);
                        if feeder.stopped() {
                            // Stopped before its time came: the line was never "received".
                            break;
                        }
                    }
                }
                feeder.bytes(&line);
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => {
                feeder.lost(format!("{}: {e}", path.display()));
                break;
            }
        }
    }
    feeder.finish();
}

/// Paces a log by its own UTC: the first time seen is now, every later one that far after it.
#[derive(Default)]
struct UtcPacer {
    start: Option<(Instant, f64)>,
    /// The last UTC seen, s of the day, and the days added for midnights passed.
    last_utc_s: Option<f64>,
    days_s: f64,
}

impl UtcPacer {
    /// How long to wait before letting `line` out (None: at once).
    fn wait_for(&mut self, line: &str) -> Option<Duration> {
        let utc = match nmea::parse_sentence(line).ok()? {
            nmea::Sentence::Gga(g) => g.utc_s,
            nmea::Sentence::Rmc(r) => r.utc_s,
            nmea::Sentence::Gst(g) => g.utc_s,
            _ => None,
        }?;
        if let Some(last) = self.last_utc_s
            && utc + 43_200.0 < last
        {
            // Past midnight.
            self.days_s += 86_400.0;
        }
        self.last_utc_s = Some(utc);
        let t = utc + self.days_s;
        let (wall0, t0) = *self.start.get_or_insert((Instant::now(), t));
        let due = Duration::try_from_secs_f64(t - t0).ok()?;
        let waited = wall0.elapsed();
        (due > waited).then(|| due - waited)
    }
}

/// The simulated receiver: the truth in, its fixes written as NMEA and read back.
fn run_sim(mut sim: GnssSim, truth: Receiver<(f64, f64, f64)>, mut feeder: Feeder) {
    let mut fixes = Vec::new();
    let mut last_t = None;
    while !feeder.stopped() {
        match truth.recv_timeout(READ_TIMEOUT) {
            Ok((t, x, y)) => {
                if last_t.is_none() {
                    // Silence is counted on the walk's clock from its first point.
                    feeder.last_fix_t = t;
                }
                sim.push(t, x, y, &mut fixes);
                for f in fixes.drain(..) {
                    for line in fix_sentences(&f, SIM_DATE) {
                        feeder.keep_raw(format!("{line}\r\n").as_bytes());
                        feeder.line(&line, f.t);
                    }
                    // The epoch's sentences are all in: its fix goes out now, not an epoch late.
                    feeder.flush_epoch();
                    feeder.last_fix_t = f.t;
                }
                if last_t.is_none_or(|l| t > l) {
                    last_t = Some(t);
                    feeder.check_quiet(t);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    feeder.finish();
}

#[cfg(test)]
mod tests;
