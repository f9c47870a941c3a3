//! Pass 1's compact copy of the samples for pass 2 (see [`super`]): written by a thread of its
//! own past the page cache (`O_DIRECT`, [`ChunkWriter`]), and read back the same way by a
//! thread of its own while pass 2 bins what it read before.
//!
//! Why direct both ways: the copy is written past the cache, so none of it is cached when pass
//! 2 comes; a plain read then goes through the cache again (each page allocated, and on a
//! machine whose memory is full of cache, reclaimed first) in the kernel's small read-ahead
//! steps. Measured here on a 512 MB copy: 220 MB/s read plainly, 1.3 GB/s read direct in
//! 4 MiB steps. That read was what made the 30 M map cost more per sample than the 10 M one
//! (its pass 2 took 3.3× the time for 3× the samples, and most of it waiting).

use crate::calib::Correction;
use crate::io::output::{ChunkWriter, EINVAL, set_direct};
use crate::sample::Sample;
use crate::survey::bounded::{StripPass, strip_value};
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

/// Pass 1's copy of what pass 2 takes of each sample ([`strip_value`]: time and corrected
/// |B|, two native `f64`s), written in large chunks by a thread of its own.
pub(super) struct Spill {
    correction: Correction,
    file: File,
    writer: Option<ChunkWriter>,
    bytes: Vec<u8>,
}

/// Bytes a read-back step holds: a whole number of samples (16 bytes) and of pages (what a
/// direct read's length and offset must be).
const REPLAY_BYTES: usize = 4 << 20;

/// Read-back steps in flight: one being binned, one read ahead, one being read.
const REPLAY_STEPS: usize = 3;

/// The alignment a direct read asks of the buffer's address, its length and the offset.
const ALIGN: usize = 4096;

/// Bytes of one sample in the copy: its time and its |B|, native `f64`s.
const SAMPLE_BYTES: usize = 16;

impl Spill {
    /// An unnamed temporary file in `dir` for the copy; `None` (pass 2 reads the recording
    /// again) when the directory takes none.
    /// A copy of `recording`'s samples, in a spool ([`crate::cli::spool`]); `None` where no
    /// file can be made (pass 2 then reads the recording again).
    pub(super) fn create(correction: Correction, recording: &Path) -> Option<Spill> {
        let (file, _) = crate::cli::spool::spool_file(recording).ok()?;
        let writer = ChunkWriter::start(file.try_clone().ok()?, true).ok()?;
        Some(Spill {
            correction,
            file,
            writer: Some(writer),
            bytes: Vec::new(),
        })
    }

    pub(super) fn push(&mut self, samples: &[Sample]) {
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        self.bytes.clear();
        for s in samples {
            let (t, total) = strip_value(&self.correction, s);
            self.bytes.extend_from_slice(&t.to_ne_bytes());
            self.bytes.extend_from_slice(&total.to_ne_bytes());
        }
        if w.write_all(&self.bytes).is_err() {
            // The disk filled: the copy is given up and pass 2 reads the recording again.
            self.writer = None;
        }
    }

    /// The whole copy, or `None` when a write failed.
    pub(super) fn finish(mut self) -> Option<File> {
        self.writer.take()?.finish().ok()?;
        Some(self.file)
    }
}

/// Pass 2 over the copy: every sample's values, in order, a step at a time; the next step is
/// read while this one is binned.
pub(super) fn replay(file: &File, pass: &mut StripPass<'_>) -> std::io::Result<()> {
    replay_values(file, &mut |values| pass.push_values(values))
}

/// The copy's times, in order, a step at a time (for the time check by the whole file's step).
pub(super) fn replay_times(file: &File, on_times: &mut dyn FnMut(&[f64])) -> std::io::Result<()> {
    let mut times = Vec::new();
    replay_values(file, &mut |values| {
        times.clear();
        times.extend(values.iter().map(|&(t, _)| t));
        on_times(&times);
    })
}

/// What takes each step of the copy read back: its samples' (time s, |B| nT).
type OnValues<'a> = dyn FnMut(&[(f64, f64)]) + 'a;

/// Every sample's (time, |B|) in the copy, in order, a step at a time; the next step is read
/// while `on_values` takes this one.
fn replay_values(file: &File, on_values: &mut OnValues<'_>) -> std::io::Result<()> {
    let direct = set_direct(file, true);
    std::thread::scope(|scope| {
        let (to_pass, steps) = sync_channel::<std::io::Result<Step>>(1);
        let (give_back, spare) = sync_channel::<Step>(REPLAY_STEPS);
        scope.spawn(move || read_steps(file, direct, &to_pass, &spare));
        let mut values = Vec::with_capacity(REPLAY_BYTES / SAMPLE_BYTES);
        for step in steps {
            let step = step?;
            values.clear();
            values.extend(step.bytes().chunks_exact(SAMPLE_BYTES).map(|p| {
                let (t, total) = p.split_at(8);
                (f64_of(t), f64_of(total))
            }));
            on_values(&values);
            // The reader may have stopped at the end: then the step is not needed back.
            let _ = give_back.try_send(step);
        }
        Ok(())
    })
}

/// One read-back step: a page-aligned stretch inside its vector (found with `align_offset`,
/// so no unsafe allocation is needed) and how much of it the read filled.
struct Step {
    raw: Vec<u8>,
    start: usize,
    len: usize,
}

impl Step {
    fn new() -> Step {
        let raw = vec![0u8; REPLAY_BYTES + ALIGN];
        let start = raw.as_ptr().align_offset(ALIGN).min(ALIGN);
        Step { raw, start, len: 0 }
    }

    fn room(&mut self) -> &mut [u8] {
        &mut self.raw[self.start..self.start + REPLAY_BYTES]
    }

    fn bytes(&self) -> &[u8] {
        let whole = self.len - self.len % SAMPLE_BYTES;
        &self.raw[self.start..self.start + whole]
    }
}

/// The reading thread: the copy from its start, a step at a time, until a step comes back
/// short (the end) or pass 2 stops taking them.
fn read_steps(
    file: &File,
    mut direct: bool,
    to_pass: &SyncSender<std::io::Result<Step>>,
    spare: &Receiver<Step>,
) {
    let mut made = 0;
    let mut at = 0u64;
    loop {
        let mut step = match spare.try_recv() {
            Ok(s) => s,
            Err(_) if made < REPLAY_STEPS => {
                made += 1;
                Step::new()
            }
            Err(_) => match spare.recv() {
                Ok(s) => s,
                Err(_) => return,
            },
        };
        let got = match read_full(file, step.room(), at, &mut direct) {
            Ok(n) => n,
            Err(e) => {
                let _ = to_pass.send(Err(e));
                return;
            }
        };
        step.len = got;
        at += got as u64;
        if to_pass.send(Ok(step)).is_err() || got < REPLAY_BYTES {
            return;
        }
    }
}

/// Reads `buf` full from `at`, or up to the end. A direct read the file system refuses
/// (`EINVAL`: it takes the flag but not the read, or a short read left the offset unaligned)
/// is read again plainly, and so is the rest.
fn read_full(file: &File, buf: &mut [u8], at: u64, direct: &mut bool) -> std::io::Result<usize> {
    use std::os::unix::fs::FileExt;
    let mut got = 0;
    while got < buf.len() {
        match file.read_at(&mut buf[got..], at + got as u64) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) if *direct && e.raw_os_error() == Some(EINVAL) => {
                *direct = false;
                set_direct(file, false);
            }
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

fn f64_of(bytes: &[u8]) -> f64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(bytes);
    f64::from_ne_bytes(b)
}
