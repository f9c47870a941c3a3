//! Byte-stream sources: serial ports and TCP connections that are re-opened with backoff when
//! they go away, and stdin, read until its end.

use super::SourceEvent;
use super::decode::LineDecoder;
use super::emit::Emitter;
use std::io::{ErrorKind, Read};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// A blocking read returns at least this often, so a stop request is seen.
pub(crate) const READ_TIMEOUT: Duration = Duration::from_millis(50);
pub(crate) const BACKOFF_FIRST: Duration = Duration::from_millis(100);
pub(crate) const BACKOFF_MAX: Duration = Duration::from_secs(2);
const READ_CHUNK: usize = 64 * 1024;

/// Something that can be (re)opened into a byte stream.
pub(crate) trait Opener: Send + 'static {
    type Stream: Read;
    fn describe(&self) -> String;
    /// The stream, and how many bytes were already waiting in it (then the first line is most
    /// likely a fragment, and the lines after it were sent before the open).
    fn open(&self) -> Result<(Self::Stream, usize), String>;
    /// Reads what was waiting in a stream just opened (for a link that sets it aside): nothing
    /// but for a serial port.
    fn drain_waiting(&self, _stream: &mut Self::Stream) -> Vec<u8> {
        Vec::new()
    }
}

/// Most bytes read as waiting at an open (a tty holds a few tens of kilobytes at most).
const DRAIN_MAX_BYTES: usize = 1 << 20;
/// What a tty's buffer refills with at once from the bytes it holds behind it; less than this
/// after a pause is fresh data, or the last of what waited.
const DRAIN_REFILL_BYTES: usize = 1024;

pub(crate) struct SerialOpener {
    pub(crate) path: String,
    pub(crate) baud: u32,
}

impl Opener for SerialOpener {
    type Stream = serialport::TTYPort;

    fn describe(&self) -> String {
        format!("serial {}", self.path)
    }

    fn open(&self) -> Result<(Self::Stream, usize), String> {
        use serialport::SerialPort;
        let port = serialport::new(&self.path, self.baud)
            .timeout(READ_TIMEOUT)
            .open_native()
            .map_err(|e| e.to_string())?;
        let waiting = port.bytes_to_read().map_or(0, |n| n as usize);
        Ok((port, waiting))
    }

    /// A port reports only what its line discipline holds (4 KB on Linux); the rest of what
    /// waited moves in as that is read, at memory speed, while a sensor's fresh lines trickle in
    /// at its line rate. So: read what is reported, pause a millisecond, and go on while a
    /// buffer's refill is there; a last short remainder is taken as the tail of what waited
    /// (at most [`DRAIN_REFILL_BYTES`] of fresh lines may be among it: kept, as waiting).
    fn drain_waiting(&self, port: &mut Self::Stream) -> Vec<u8> {
        use serialport::SerialPort;
        let mut drained = Vec::new();
        let available = |p: &Self::Stream| p.bytes_to_read().map_or(0, |n| n as usize);
        let mut n = available(port);
        while n > 0 && drained.len() < DRAIN_MAX_BYTES {
            let start = drained.len();
            drained.resize(start + n, 0);
            match port.read(&mut drained[start..]) {
                Ok(got) => drained.truncate(start + got),
                Err(_) => {
                    drained.truncate(start);
                    break;
                }
            }
            std::thread::sleep(Duration::from_millis(1));
            let refill = available(port);
            n = if refill >= DRAIN_REFILL_BYTES || n >= DRAIN_REFILL_BYTES {
                refill
            } else {
                0
            };
        }
        drained
    }
}

pub(crate) struct TcpOpener {
    pub(crate) addr: String,
}

impl Opener for TcpOpener {
    type Stream = TcpStream;

    fn describe(&self) -> String {
        format!("tcp {}", self.addr)
    }

    fn open(&self) -> Result<(Self::Stream, usize), String> {
        let addrs = self
            .addr
            .to_socket_addrs()
            .map_err(|e| format!("cannot resolve: {e}"))?;
        let mut last = String::from("no address");
        for addr in addrs {
            match TcpStream::connect_timeout(&addr, Duration::from_secs(2)) {
                Ok(s) => {
                    s.set_read_timeout(Some(READ_TIMEOUT))
                        .map_err(|e| e.to_string())?;
                    return Ok((s, 0));
                }
                Err(e) => last = e.to_string(),
            }
        }
        Err(last)
    }
}

/// What a reconnecting reader does with the stream it is given: the magnetometer's line
/// decoder, or a GNSS receiver's fix assembler (`io::gnss::source`). [`reconnect`] owns the
/// opening, the backoff and the `Lost`/`Back` bookkeeping; a link only reads.
pub(crate) trait Link {
    fn should_stop(&self) -> bool;
    /// The stream is open (`stale`: data was already waiting; `reopened`: after a loss).
    fn opened(&mut self, stale: bool, reopened: bool);
    /// True for a link that sets aside what waited in a port when it opened (given to
    /// [`Link::opened_waiting`], read); else it reads it as any other bytes.
    fn sets_aside_waiting(&self) -> bool {
        false
    }
    /// The stream is open with `waiting_bytes` already in it; `waited`: those bytes, read, for a
    /// link that [`Link::sets_aside_waiting`] (else empty).
    fn opened_waiting(&mut self, waiting_bytes: usize, waited: Vec<u8>, reopened: bool) {
        let _ = waited;
        self.opened(waiting_bytes > 0, reopened);
    }
    /// Reads until the stream ends or fails (the reason) or a stop is asked (`None`).
    fn read_until_broken<R: Read>(&mut self, stream: &mut R) -> Option<String>;
    /// The stream was closed (after a break or a stop).
    fn closed(&mut self);
    /// The stream went away or cannot be opened (the reason, naming it).
    fn lost(&mut self, reason: String);
    /// Waits `d` unless stopped.
    fn wait(&mut self, d: Duration);
}

/// Opens, reads until the stream breaks, reports `Lost`, waits, re-opens and reports `Back`,
/// until stopped or the stream ends of itself.
pub(crate) fn reconnect<O: Opener, L: Link>(opener: &O, link: &mut L) {
    let mut backoff = BACKOFF_FIRST;
    let mut lost = false;
    while !link.should_stop() {
        match opener.open() {
            Ok((mut stream, waiting)) => {
                let waited = if waiting > 0 && link.sets_aside_waiting() {
                    opener.drain_waiting(&mut stream)
                } else {
                    Vec::new()
                };
                link.opened_waiting(waiting, waited, std::mem::take(&mut lost));
                let opened_at = Instant::now();
                let broken = link.read_until_broken(&mut stream);
                drop(stream);
                link.closed();
                match broken {
                    Some(reason) => {
                        lost = true;
                        link.lost(format!("{}: {reason}", opener.describe()));
                        // A link that held is re-opened at once; a peer that accepts and hangs
                        // up straight away is not hammered.
                        if opened_at.elapsed() >= Duration::from_secs(1) {
                            backoff = BACKOFF_FIRST;
                        } else {
                            link.wait(backoff);
                            backoff = (backoff * 2).min(BACKOFF_MAX);
                        }
                    }
                    None => break,
                }
            }
            Err(reason) => {
                if !lost {
                    lost = true;
                    link.lost(format!("{}: cannot open: {reason}", opener.describe()));
                }
                link.wait(backoff);
                backoff = (backoff * 2).min(BACKOFF_MAX);
            }
        }
    }
}

/// The magnetometer's side of a reconnecting stream.
struct SampleLink {
    decoder: LineDecoder,
    emitter: Emitter,
    start: Instant,
    opened_before: bool,
    first_open_s: f64,
    buf: Vec<u8>,
}

impl Link for SampleLink {
    fn should_stop(&self) -> bool {
        self.emitter.should_stop()
    }

    fn opened(&mut self, stale: bool, reopened: bool) {
        self.opened_waiting(usize::from(stale), Vec::new(), reopened);
    }

    fn sets_aside_waiting(&self) -> bool {
        true
    }

    fn opened_waiting(&mut self, waiting_bytes: usize, waited: Vec<u8>, reopened: bool) {
        let open_s = self.start.elapsed().as_secs_f64();
        // What waited in the port was sent before the open, when nobody can say: its lines are
        // kept as such (read already, or to come first when the port could not be drained).
        self.decoder.not_before(open_s);
        if waited.is_empty() {
            self.decoder.set_aside_waiting(waiting_bytes);
        } else {
            self.decoder.set_aside_waiting(waited.len());
            let mut out = Vec::new();
            self.emitter.add_bytes(waited.len());
            self.decoder.push(&waited, open_s, &mut out);
            self.emitter.push(&mut out);
            self.emitter.reject(self.decoder.take_rejected());
            self.emitter.set_line_counts(self.decoder.counts());
        }
        // The stamped clock starts at the first opening and jumps over later outages.
        if self.opened_before {
            self.decoder.resync_clock(open_s - self.first_open_s);
        } else {
            self.opened_before = true;
            self.first_open_s = open_s;
        }
        self.emitter.set_connected(true);
        if reopened {
            self.emitter.count_reconnect();
            self.emitter.control(SourceEvent::Back);
        } else {
            self.emitter.send_status();
        }
    }

    fn read_until_broken<R: Read>(&mut self, stream: &mut R) -> Option<String> {
        read_until_broken(
            stream,
            &mut self.buf,
            self.start,
            &mut self.decoder,
            &mut self.emitter,
        )
    }

    fn closed(&mut self) {
        end_stream(&mut self.decoder, &mut self.emitter, self.start);
        self.emitter.set_connected(false);
    }

    fn lost(&mut self, reason: String) {
        self.emitter.set_connected(false);
        self.emitter.control(SourceEvent::Lost(reason));
    }

    fn wait(&mut self, d: Duration) {
        wait_unless_stopped(d, &mut self.emitter);
    }
}

/// The magnetometer's serial port or TCP connection, re-opened whenever it goes away.
pub(crate) fn run_reconnecting<O: Opener>(opener: O, decoder: LineDecoder, emitter: Emitter) {
    let mut link = SampleLink {
        decoder,
        emitter,
        start: Instant::now(),
        opened_before: false,
        first_open_s: 0.0,
        buf: vec![0u8; READ_CHUNK],
    };
    reconnect(&opener, &mut link);
    finish(&mut link.decoder, &mut link.emitter, false);
}

/// Reads stdin until its end.
pub(crate) fn run_stdin(mut decoder: LineDecoder, mut emitter: Emitter) {
    let start = Instant::now();
    let stdin = std::io::stdin();
    let mut lock = stdin.lock();
    let mut buf = vec![0u8; READ_CHUNK];
    // What a pipe held before the reading began is not stamped back to before the start.
    decoder.not_before(0.0);
    emitter.set_connected(true);
    emitter.send_status();
    let broken = read_until_broken(&mut lock, &mut buf, start, &mut decoder, &mut emitter);
    emitter.set_connected(false);
    if let Some(reason) = broken.filter(|r| r != END_OF_STREAM) {
        emitter.control(SourceEvent::Lost(format!("stdin: {reason}")));
    }
    finish(&mut decoder, &mut emitter, true);
}

const END_OF_STREAM: &str = "end of stream";

/// Sends the last counts and `Ended`; `natural` ends (end of a file) wait for room.
pub(crate) fn finish(decoder: &mut LineDecoder, emitter: &mut Emitter, natural: bool) {
    // The stream's end was judged already, unless it was cut by a stop.
    end_stream(decoder, emitter, emitter.started());
    emitter.set_connected(false);
    if natural && !emitter.should_stop() {
        emitter.control(SourceEvent::Ended);
    } else {
        emitter.send_batch();
        emitter.send_status();
        emitter.try_control(SourceEvent::Ended);
    }
}

/// The stream broke or ended: its unfinished and held lines are judged; what comes of them goes
/// out with the counts.
pub(crate) fn end_stream(decoder: &mut LineDecoder, emitter: &mut Emitter, start: Instant) {
    let mut out = Vec::new();
    decoder.end_of_stream(start.elapsed().as_secs_f64(), &mut out);
    emitter.push(&mut out);
    emitter.reject(decoder.take_rejected());
    emitter.set_line_counts(decoder.counts());
    emitter.set_clock(decoder.clock());
}

/// The end of a source without lines (the simulator): last batch, counters, `Ended`.
pub(crate) fn finish_without_lines(emitter: &mut Emitter) {
    emitter.set_connected(false);
    emitter.send_batch();
    emitter.send_status();
    emitter.try_control(SourceEvent::Ended);
}

/// Reads and decodes until the stream ends or fails (the reason) or a stop is asked (`None`).
fn read_until_broken<R: Read>(
    stream: &mut R,
    buf: &mut [u8],
    start: Instant,
    decoder: &mut LineDecoder,
    emitter: &mut Emitter,
) -> Option<String> {
    let mut out = Vec::with_capacity(4096);
    loop {
        if emitter.should_stop() {
            return None;
        }
        match stream.read(buf) {
            Ok(0) => return Some(END_OF_STREAM.to_string()),
            Ok(n) => {
                emitter.add_bytes(n);
                decoder.push(&buf[..n], start.elapsed().as_secs_f64(), &mut out);
                emitter.push(&mut out);
                emitter.reject(decoder.take_rejected());
            }
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                decoder.idle(start.elapsed().as_secs_f64(), &mut out);
                emitter.push(&mut out);
            }
            Err(e) => return Some(e.to_string()),
        }
        emitter.set_line_counts(decoder.counts());
        emitter.set_clock(decoder.clock());
        emitter.tick();
    }
}

/// Sleeps for `d` in short steps, publishing status, unless a stop is asked.
fn wait_unless_stopped(d: Duration, emitter: &mut Emitter) {
    let until = Instant::now() + d;
    while !emitter.should_stop() {
        let now = Instant::now();
        if now >= until {
            break;
        }
        std::thread::sleep((until - now).min(Duration::from_millis(50)));
        emitter.tick();
    }
}
