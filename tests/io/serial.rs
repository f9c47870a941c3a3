//! A serial device emulated by a pseudo-terminal: 3,000 lines/s with 1 % garbage, unplugged and
//! plugged back in. The device appears under a symlink (as udev's /dev/serial/by-id does), so a
//! new pty can take the old one's place.

use crate::support::pty::{self, plug_in};
use fluxmap::Sample;
use fluxmap::io::profiles::resolve_sensor;
use fluxmap::io::source::{SourceEvent, SourceHandle, SourceOptions, SourceSpec, spawn_source};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use serialport::TTYPort;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tokio::sync::mpsc::Receiver;

/// What the emulated device sends, and what of it is a valid reading.
struct Script {
    lines: Vec<Vec<u8>>,
    valid: Vec<[f64; 3]>,
    malformed: u64,
    partial: u64,
    non_finite: u64,
    saturated: u64,
}

/// `n` lines, one in a hundred garbage of a rotating kind, ending with the sentinel reading.
fn script(n: usize, seed: u64, sentinel: f64) -> Script {
    script_with_garbage_every(n, seed, sentinel, 100)
}

/// `n` lines, one in `every` garbage of a rotating kind, ending with the sentinel reading.
fn script_with_garbage_every(n: usize, seed: u64, sentinel: f64, every: usize) -> Script {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut s = Script {
        lines: Vec::new(),
        valid: Vec::new(),
        malformed: 0,
        partial: 0,
        non_finite: 0,
        saturated: 0,
    };
    for i in 0..n {
        if i % every == 57 % every {
            let line: &[u8] = match (i / every) % 5 {
                0 => {
                    s.malformed += 1;
                    b"ERR adc overrun\n"
                }
                1 => {
                    s.malformed += 1;
                    b"\x00\xff\xfe\x13,\x80\n"
                }
                2 => {
                    s.partial += 1;
                    b"-12345.67,890\n"
                }
                3 => {
                    s.non_finite += 1;
                    b"nan,1.0,2.0\n"
                }
                _ => {
                    s.saturated += 1;
                    b"150000.000000,0.5,0.5\n"
                }
            };
            s.lines.push(line.to_vec());
            continue;
        }
        // Six decimals as a 24-bit logger prints them; every digit must survive.
        let texts: Vec<String> = (0..3)
            .map(|_| format!("{:.6}", rng.random_range(-99_999.0..99_999.0)))
            .collect();
        let values = [0, 1, 2].map(|k| texts[k].parse::<f64>().unwrap());
        s.valid.push(values);
        s.lines
            .push(format!("{},{},{}\n", texts[0], texts[1], texts[2]).into_bytes());
    }
    s.valid.push([sentinel; 3]);
    s.lines
        .push(format!("{sentinel:.6},{sentinel:.6},{sentinel:.6}\n").into_bytes());
    s
}

/// Writes the lines at `lines_per_s`, in 10 ms bursts (as a USB CDC device delivers them).
fn stream(mut master: TTYPort, lines: Vec<Vec<u8>>, lines_per_s: f64) -> TTYPort {
    let start = Instant::now();
    let per_burst = (lines_per_s / 100.0).ceil() as usize;
    for (k, burst) in lines.chunks(per_burst).enumerate() {
        let due = start + Duration::from_secs_f64(k as f64 / 100.0);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        pty::write_all(&mut master, &burst.concat());
    }
    master
}

struct Listener {
    rt: tokio::runtime::Runtime,
    rx: Receiver<SourceEvent>,
    samples: Vec<Sample>,
    lost: Vec<String>,
    backs: usize,
}

impl Listener {
    /// Listens to a source's events on a runtime of its own.
    fn new(rx: Receiver<SourceEvent>) -> Listener {
        Listener {
            rt: tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .unwrap(),
            rx,
            samples: Vec::new(),
            lost: Vec::new(),
            backs: 0,
        }
    }

    /// Takes events until `done` says so; a hang guard (not a timing assertion) stops a broken
    /// run. The guard is on the whole wait, not on each event: the source sends its status
    /// every second, so a guard per event never fired and a wait for a line the decoder had
    /// made a reject (a sentinel taken for a torn line) ran for ever.
    fn until(&mut self, what: &str, done: impl FnMut(&SourceEvent, &[Sample]) -> bool) {
        if let Err(e) = self.try_until(what, done) {
            panic!("{e}");
        }
    }

    /// [`Listener::until`], saying what went wrong instead of panicking.
    fn try_until(
        &mut self,
        what: &str,
        mut done: impl FnMut(&SourceEvent, &[Sample]) -> bool,
    ) -> Result<(), String> {
        let deadline = tokio::time::Instant::now() + WAIT_AT_MOST;
        loop {
            let event = self
                .rt
                .block_on(async { tokio::time::timeout_at(deadline, self.rx.recv()).await })
                .map_err(|_| {
                    format!(
                        "not seen in {} s: {what} ({} samples so far)",
                        WAIT_AT_MOST.as_secs(),
                        self.samples.len()
                    )
                })?
                .ok_or_else(|| format!("source closed while waiting for {what}"))?;
            match &event {
                SourceEvent::Samples(batch) => self.samples.extend_from_slice(batch),
                SourceEvent::Lost(reason) => self.lost.push(reason.clone()),
                SourceEvent::Back => self.backs += 1,
                _ => {}
            }
            if done(&event, &self.samples) {
                return Ok(());
            }
        }
    }
}

/// The longest a test waits for what it expects (its lines take a few seconds to send).
const WAIT_AT_MOST: Duration = Duration::from_secs(30);

fn has_sentinel(samples: &[Sample], v: f64) -> bool {
    samples.iter().rev().take(4096).any(|s| s.raw == [v; 3])
}

/// Counts the expected readings found, in order, with every digit equal.
fn kept_in_order(expected: &[[f64; 3]], got: &[Sample]) -> usize {
    let mut i = 0;
    let mut kept = 0;
    for s in got {
        while i < expected.len() && expected[i] != s.raw {
            i += 1;
        }
        assert!(
            i < expected.len(),
            "a received sample was never sent: {:?}",
            s.raw
        );
        kept += 1;
        i += 1;
    }
    kept
}

/// A pty plugged in at `link`, a Mag-649 serial source on it, and its events, once the port is
/// open.
fn open_pty_source(link: &Path) -> (TTYPort, TTYPort, Listener, SourceHandle) {
    let (master, slave) = plug_in(link);
    let profile = resolve_sensor("mag649").unwrap();
    let spec = SourceSpec::parse(&format!("serial:{}?baud=115200", link.display())).unwrap();
    let (rx, handle) = spawn_source(spec, &profile, SourceOptions::default()).unwrap();
    let mut l = Listener::new(rx);
    l.until(
        "the port to open",
        |e, _| matches!(e, SourceEvent::Status(s) if s.connected),
    );
    (master, slave, l, handle)
}

#[test]
fn pty_at_3000_lines_per_s_with_garbage_and_an_unplug() {
    let dir = tempfile::tempdir().unwrap();
    let link: PathBuf = dir.path().join("ttyFLUX0");
    let (master, slave, mut l, handle) = open_pty_source(&link);

    // Two seconds at 3,000 lines/s.
    let first = script(6000, 1, 7.0);
    let writer = std::thread::spawn({
        let lines = first.lines.clone();
        move || stream(master, lines, 3000.0)
    });
    l.until("the first sentinel", |_, s| has_sentinel(s, 7.0));
    let master = writer.join().unwrap();
    let n_first = l.samples.len();

    // Unplug: the port is reported lost and the source keeps trying.
    drop(master);
    drop(slave);
    l.until("the loss", |e, _| matches!(e, SourceEvent::Lost(_)));
    assert!(l.lost[0].contains("ttyFLUX0"), "{:?}", l.lost);

    // Plug a device back in under the same name: reported back, recording resumes.
    let (master, slave) = plug_in(&link);
    l.until("the return", |e, _| matches!(e, SourceEvent::Back));
    let second = script(3000, 2, 8.0);
    let writer = std::thread::spawn({
        let lines = second.lines.clone();
        move || stream(master, lines, 3000.0)
    });
    l.until("the second sentinel", |_, s| has_sentinel(s, 8.0));
    let master = writer.join().unwrap();
    let stats = handle.join();
    drop(master);
    drop(slave);

    let kept_first = kept_in_order(&first.valid, &l.samples[..n_first]);
    let kept_second = kept_in_order(&second.valid, &l.samples[n_first..]);
    let sent = first.valid.len() + second.valid.len();
    let kept = kept_first + kept_second;
    let share = kept as f64 / sent as f64;
    println!(
        "pty: sent {sent} valid lines, kept {kept} ({:.3} %) with every digit exact; \
         malformed {} partial {} non-finite {} saturated {} dropped {}; lost {:?}, back {}",
        100.0 * share,
        stats.malformed,
        stats.partial,
        stats.non_finite,
        stats.saturated,
        stats.dropped,
        l.lost,
        l.backs
    );
    assert!(share >= 0.995, "kept only {kept} of {sent}");
    assert_eq!(stats.malformed, first.malformed + second.malformed);
    assert_eq!(stats.non_finite, first.non_finite + second.non_finite);
    assert_eq!(stats.saturated, first.saturated + second.saturated);
    assert!(stats.partial >= first.partial + second.partial);
    assert_eq!(stats.dropped, 0);
    assert_eq!(stats.reconnects, 1);
    assert_eq!(l.backs, 1);
    // Samples are stamped at the profile's rate and never go back in time.
    assert!(l.samples.windows(2).all(|w| w[1].t > w[0].t));
}

#[test]
fn pty_at_10_percent_garbage_keeps_every_valid_line() {
    let dir = tempfile::tempdir().unwrap();
    let link: PathBuf = dir.path().join("ttyFLUX1");
    let (master, slave, mut l, handle) = open_pty_source(&link);
    let sent = script_with_garbage_every(3000, 3, 9.0, 10);
    let writer = std::thread::spawn({
        let lines = sent.lines.clone();
        move || stream(master, lines, 3000.0)
    });
    l.until("the sentinel", |_, s| has_sentinel(s, 9.0));
    let master = writer.join().unwrap();
    let stats = handle.join();
    drop(master);
    drop(slave);
    let kept = kept_in_order(&sent.valid, &l.samples);
    println!(
        "pty at 10 % garbage: sent {} valid lines, kept {kept}; malformed {} partial {} \
         non-finite {} saturated {}",
        sent.valid.len(),
        stats.malformed,
        stats.partial,
        stats.non_finite,
        stats.saturated
    );
    assert_eq!(kept, sent.valid.len(), "every valid line is kept");
    assert_eq!(stats.malformed, sent.malformed);
    assert_eq!(stats.non_finite, sent.non_finite);
    assert_eq!(stats.saturated, sent.saturated);
    assert!(stats.partial >= sent.partial);
}

#[test]
fn a_missing_port_is_reported_not_fatal() {
    let profile = resolve_sensor("generic").unwrap();
    let spec = SourceSpec::parse("serial:/dev/fluxmap-no-such-port").unwrap();
    let (rx, handle) = spawn_source(spec, &profile, SourceOptions::default()).unwrap();
    let mut l = Listener::new(rx);
    l.until("the report", |e, _| matches!(e, SourceEvent::Lost(_)));
    assert!(l.lost[0].contains("/dev/fluxmap-no-such-port") && l.lost[0].contains("cannot open"));
    assert!(!handle.stats().connected);
    handle.join();
}

/// Seen with an emulated sensor on a pty whose lines end in a lone CR (a logger set to CR, as
/// many terminals send): 1,000 lines gave 0 samples and one reject, "overlong line: no newline
/// within 1024 bytes (first 1024 kept)"; the other 27 KB the sensor sent were in no file. The
/// NMEA reader takes LF, CR and CR LF; the sensor's decoder splits at LF only, so a stream
/// mixing the three lost every CR-ended line to a "more than 4 fields" reject. The decoder now
/// ends a line at LF, CR or CR LF (the CR LF's LF ends a blank line, ignored), however the
/// stream is cut into chunks.
#[test]
fn a_sensor_whose_lines_end_in_cr_loses_none() {
    use fluxmap::io::source::LineDecoder;
    let mut text = Vec::new();
    for k in 0..1000 {
        let end: &[u8] = [&b"\r"[..], b"\r\n", b"\n"][k % 3];
        text.extend_from_slice(format!("{:.3},60.000,47000.000", 17000.0 + k as f64).as_bytes());
        text.extend_from_slice(end);
    }
    let mut d = LineDecoder::new(1.0, None, Some(200.0), 0.0);
    let mut out = Vec::new();
    for chunk in text.chunks(61) {
        d.push(chunk, 0.0, &mut out);
    }
    d.end_of_stream(0.0, &mut out);
    let rejected = d.take_rejected();
    assert_eq!(
        (out.len(), rejected.len()),
        (1000, 0),
        "{:?}",
        rejected.first()
    );
    assert!(
        out.iter()
            .enumerate()
            .all(|(k, s)| s.raw[0] == 17000.0 + k as f64)
    );
}

/// Keeps what the source rejects, for the test to read.
#[derive(Clone, Default)]
struct Kept(std::sync::Arc<std::sync::Mutex<Vec<fluxmap::io::source::RejectedLine>>>);

impl fluxmap::io::source::RejectSink for Kept {
    fn reject(&mut self, lines: &[fluxmap::io::source::RejectedLine]) {
        self.0.lock().unwrap().extend_from_slice(lines);
    }
}

/// Seen with a pty sensor that was sending before the port was opened: the lines waiting in the
/// port were stamped back from their arrival at the open, one period apart, so the recording
/// began at a negative time (before the source started). They were sent at times nobody can
/// know (the port holds what came since it was last read: a second or an hour): they are kept
/// as rejects saying so, and no sample is timed before the open.
#[test]
fn lines_waiting_in_the_port_at_the_open_are_kept_and_none_is_timed_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let link: PathBuf = dir.path().join("ttyFLUX2");
    let (mut master, slave) = plug_in(&link);
    let waiting: String = (0..300)
        .map(|k| format!("{:.3},1.000,2.000\n", 1000.0 + k as f64))
        .collect();
    pty::write_all(&mut master, waiting.as_bytes());
    let kept = Kept::default();
    let profile = resolve_sensor("mag649").unwrap();
    let spec = SourceSpec::parse(&format!("serial:{}?baud=115200", link.display())).unwrap();
    let (rx, handle) = fluxmap::io::source::spawn_source_keeping_rejects(
        spec,
        &profile,
        SourceOptions::default(),
        Some(Box::new(kept.clone())),
    )
    .unwrap();
    let mut l = Listener::new(rx);
    l.until(
        "the port to open",
        |e, _| matches!(e, SourceEvent::Status(s) if s.connected),
    );
    let mut sent: Vec<String> = (0..600)
        .map(|k| format!("{:.3},3.000,4.000\n", 5000.0 + k as f64))
        .collect();
    sent.push("7.000,7.000,7.000\n".into());
    pty::send_paced(&mut master, &sent, 300.0, 100.0);
    let seen = l.try_until("the sentinel", |_, s| has_sentinel(s, 7.0));
    let stats = handle.join();
    if let Err(e) = seen {
        let kept = kept.0.lock().unwrap();
        panic!("{e}; the last line kept: {:?}", kept.last());
    }
    drop(master);
    drop(slave);
    let first_t = l.samples.first().map(|s| s.t);
    println!(
        "waiting at the open: 300 lines; samples {}, first at {first_t:?} s; before_open {}, partial {}",
        l.samples.len(),
        stats.before_open,
        stats.partial
    );
    assert!(
        l.samples.iter().all(|s| s.t >= 0.0),
        "a sample timed before the open: first at {first_t:?} s"
    );
    assert!(
        l.samples
            .iter()
            .all(|s| s.raw[0] >= 5000.0 || s.raw[0] == 7.0),
        "a line that waited in the port became a sample"
    );
    assert_eq!(
        l.samples.len(),
        601,
        "every line sent after the open is a sample"
    );
    let kept = kept.0.lock().unwrap();
    let texts: Vec<String> = kept
        .iter()
        .map(|r| format!("{}\n", String::from_utf8_lossy(&r.line)))
        .collect();
    assert_eq!(
        texts.concat(),
        waiting,
        "every waiting line is kept, in order"
    );
    assert!(kept[0].reason.starts_with("fragment"), "{:?}", kept[0]);
    assert!(
        kept[1..]
            .iter()
            .all(|r| r.reason.starts_with("waiting in the port when it opened")),
        "{:?}",
        kept[1]
    );
    assert_eq!(stats.before_open, 299);
}

/// Seen on main: after each (re)connect of a serial sensor whose every line carries its own
/// `t`, ~71 lines (0.35 s) were rejected as "waiting in the port when it opened: … a time that
/// cannot be known". A line with its own time is not unknowable: it is a sample (the rule is
/// for lines timed by their arrival).
#[test]
fn timed_lines_waiting_in_the_port_at_the_open_are_samples() {
    let dir = tempfile::tempdir().unwrap();
    let link: PathBuf = dir.path().join("ttyFLUX3");
    let (mut master, slave) = plug_in(&link);
    let waiting: String = (0..300)
        .map(|k| format!("{:.3},1000.000,1.000,2.000\n", 10.0 + k as f64 * 0.005))
        .collect();
    pty::write_all(&mut master, waiting.as_bytes());
    let kept = Kept::default();
    let profile = resolve_sensor("mag649").unwrap();
    let spec = SourceSpec::parse(&format!("serial:{}?baud=115200", link.display())).unwrap();
    let (rx, handle) = fluxmap::io::source::spawn_source_keeping_rejects(
        spec,
        &profile,
        SourceOptions::default(),
        Some(Box::new(kept.clone())),
    )
    .unwrap();
    let mut l = Listener::new(rx);
    l.until(
        "the port to open",
        |e, _| matches!(e, SourceEvent::Status(s) if s.connected),
    );
    let mut sent: Vec<String> = (0..600)
        .map(|k| format!("{:.3},5000.000,3.000,4.000\n", 12.0 + k as f64 * 0.005))
        .collect();
    sent.push("15.000,7.000,7.000,7.000\n".into());
    pty::send_paced(&mut master, &sent, 300.0, 100.0);
    let seen = l.try_until("the sentinel", |_, s| has_sentinel(s, 7.0));
    let stats = handle.join();
    drop(master);
    drop(slave);
    seen.unwrap();
    let kept = kept.0.lock().unwrap();
    assert_eq!(stats.before_open, 0, "{:?}", kept.get(1));
    // The first line that waited is taken for a fragment (nothing says it is whole), when
    // the port said bytes were waiting as it opened (a pty may not yet).
    assert!(
        kept.len() <= 1 && kept.iter().all(|r| r.reason.starts_with("fragment")),
        "{kept:?}"
    );
    assert_eq!(l.samples.len(), 300 - kept.len() + 601);
    assert!(l.samples[0].t < 10.01, "{:?}", l.samples[0]);
}
