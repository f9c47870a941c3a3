//! Replay of a recording: plain `x,y,z` / `t,x,y,z` text is streamed through the line decoder
//! (no need to hold a long file in memory); LabVIEW `.lvm` files and CSVs with named columns go
//! through `io::readers`. As fast as the consumer takes it, or `?realtime` at the recorded rate.

use super::decode::LineDecoder;
use super::emit::Emitter;
use super::stream::finish;
use super::{SourceError, SourceEvent, SourceOptions};
use crate::io::readers::{ReadOptions, read_recording};
use crate::profile::SensorProfile;
use crate::sample::Sample;
use std::io::Read;
use std::path::PathBuf;
use std::time::{Duration, Instant};

pub(crate) struct FileJob {
    path: PathBuf,
    realtime: bool,
    /// Read whole through `io::readers` (LVM, named columns) instead of line by line.
    via_readers: Option<ReadOptions>,
    range_nt: Option<f64>,
    time_offset_s: f64,
}

impl FileJob {
    pub(crate) fn new(
        path: PathBuf,
        realtime: bool,
        columns: Option<[String; 3]>,
        profile: &SensorProfile,
        options: &SourceOptions,
    ) -> Result<FileJob, SourceError> {
        check_readable(&path)?;
        let is_lvm = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("lvm"));
        let via_readers = (is_lvm || columns.is_some()).then_some(ReadOptions {
            units: profile.units,
            scaling_mv_per_ut: profile.scaling_mv_per_ut,
            columns,
            rate_hz: options.rate_hz,
            default_rate_hz: profile.default_rate_hz,
        });
        Ok(FileJob {
            path,
            realtime,
            via_readers,
            range_nt: profile.range_nt,
            time_offset_s: options.time_offset_s,
        })
    }
}

/// A file source may be anything that can be read as a stream of bytes: a regular file, and
/// also a FIFO, a character device or a socket (read until its end). Only what is missing or a
/// directory is refused, before the session starts.
pub(crate) fn check_readable(path: &std::path::Path) -> Result<(), SourceError> {
    let refuse = |reason: String| SourceError::Start {
        what: path.display().to_string(),
        reason,
    };
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(refuse("is a directory, not a recording".into())),
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(refuse("no such file".into())),
        Err(e) => Err(refuse(e.to_string())),
    }
}

/// True for what is not a regular file (a FIFO, a device): its reader may block without end,
/// so it is not waited for when the source stops.
pub(crate) fn is_stream(path: &std::path::Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file())
}

pub(crate) fn run_file(job: FileJob, mut decoder: LineDecoder, mut emitter: Emitter) {
    emitter.set_connected(true);
    emitter.send_status();
    let mut pacer = Pacer::new(job.realtime);
    if let Some(options) = &job.via_readers {
        replay_recording(&job, options, &mut pacer, &mut emitter);
    } else {
        stream_lines(&job, &mut decoder, &mut pacer, &mut emitter);
    }
    finish(&mut decoder, &mut emitter, true);
}

fn stream_lines(
    job: &FileJob,
    decoder: &mut LineDecoder,
    pacer: &mut Pacer,
    emitter: &mut Emitter,
) {
    let mut file = match std::fs::File::open(&job.path) {
        Ok(f) => f,
        Err(e) => {
            emitter.control(SourceEvent::Lost(format!("{}: {e}", job.path.display())));
            return;
        }
    };
    let mut buf = vec![0u8; 256 * 1024];
    let mut out = Vec::with_capacity(16 * 1024);
    let start = Instant::now();
    while !emitter.should_stop() {
        match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                emitter.add_bytes(n);
                decoder.push(&buf[..n], start.elapsed().as_secs_f64(), &mut out);
                emitter.reject(decoder.take_rejected());
                emitter.set_line_counts(decoder.counts());
                emitter.set_clock(decoder.clock());
                pacer.emit(&mut out, emitter);
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => {
                emitter.control(SourceEvent::Lost(format!("{}: {e}", job.path.display())));
                return;
            }
        }
        emitter.tick();
    }
}

fn replay_recording(
    job: &FileJob,
    options: &ReadOptions,
    pacer: &mut Pacer,
    emitter: &mut Emitter,
) {
    let recording = match read_recording(&job.path, options) {
        Ok(r) => r,
        Err(e) => {
            emitter.control(SourceEvent::Lost(e.to_string()));
            return;
        }
    };
    let mut samples = recording.samples;
    let mut saturated = 0;
    if let Some(range) = job.range_nt {
        samples.retain(|s| {
            let ok = s.raw.iter().all(|v| v.abs() < range);
            saturated += u64::from(!ok);
            ok
        });
    }
    if !recording.has_time {
        for s in &mut samples {
            s.t += job.time_offset_s;
        }
    }
    emitter.set_line_counts(super::decode::LineCounts {
        lines: (samples.len() + recording.bad_rows.len()) as u64 + saturated,
        malformed: recording.bad_rows.len() as u64,
        saturated,
        ..Default::default()
    });
    for chunk in samples.chunks(16 * 1024) {
        if emitter.should_stop() {
            return;
        }
        pacer.emit(&mut chunk.to_vec(), emitter);
        emitter.tick();
    }
}

/// Lets samples out as fast as possible, or when their time has come (realtime).
struct Pacer {
    realtime: bool,
    start: Instant,
    /// Time of the first sample.
    t0: Option<f64>,
}

impl Pacer {
    fn new(realtime: bool) -> Pacer {
        Pacer {
            realtime,
            start: Instant::now(),
            t0: None,
        }
    }

    fn emit(&mut self, samples: &mut Vec<Sample>, emitter: &mut Emitter) {
        if !self.realtime {
            emitter.push(samples);
            return;
        }
        while !samples.is_empty() && !emitter.should_stop() {
            let t0 = *self.t0.get_or_insert(samples[0].t);
            let now_s = self.start.elapsed().as_secs_f64();
            let due = samples
                .iter()
                .position(|s| s.t - t0 > now_s)
                .unwrap_or(samples.len());
            let mut ready: Vec<Sample> = samples.drain(..due).collect();
            emitter.push(&mut ready);
            emitter.tick();
            if let Some(next) = samples.first() {
                let wait_s = (next.t - t0 - now_s).clamp(0.001, 0.05);
                std::thread::sleep(Duration::from_secs_f64(wait_s));
            }
        }
    }
}
