//! A writer for outputs of gigabytes (`apply`'s corrected CSV): the bytes are gathered into
//! large page-aligned chunks and written by a thread of their own, so the formatting goes on
//! while a chunk is written, and the chunks bypass the page cache (`O_DIRECT`) where the file
//! system allows it.
//!
//! Why not the page cache: on a machine whose memory is full of cache (a laptop after a day's
//! copying, or this shared build machine), every buffered write must first reclaim pages; a
//! 900 MB file measured 100–400 MB/s and seconds of system time buffered, 1.1–1.7 GB/s and
//! 0.1 s direct (`dd`, the same disk). A file system that refuses `O_DIRECT` (tmpfs, some
//! network or FUSE ones) is written buffered, as any other output; the bytes are the same.
//!
//! The last chunk's tail (shorter than a block) cannot go direct: the flag is taken off and it
//! is written buffered; the caller's fsync makes the whole durable as before.

use std::fs::File;
use std::io::{self, Write};
use std::os::fd::AsFd;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

/// The alignment direct I/O asks of buffer addresses, lengths and file offsets (a page: what
/// 4 KiB-sector disks need; more than 512-byte ones do).
const ALIGN: usize = 4096;

/// Bytes a chunk holds: large enough that a write costs little beside its bytes, small enough
/// that the chunks in flight stay a few megabytes.
pub const CHUNK_BYTES: usize = 4 << 20;

/// Chunks in flight: one being filled, one queued, one being written.
const CHUNKS: usize = 3;

/// A chunk whose bytes start at a page-aligned address inside its vector (found with
/// `align_offset`, so no unsafe allocation is needed).
struct Chunk {
    raw: Vec<u8>,
    start: usize,
    len: usize,
}

impl Chunk {
    fn new() -> Chunk {
        let raw = vec![0u8; CHUNK_BYTES + ALIGN];
        let start = raw.as_ptr().align_offset(ALIGN).min(ALIGN);
        Chunk { raw, start, len: 0 }
    }

    fn room(&self) -> usize {
        CHUNK_BYTES - self.len
    }

    fn push(&mut self, bytes: &[u8]) -> usize {
        let n = bytes.len().min(self.room());
        let at = self.start + self.len;
        self.raw[at..at + n].copy_from_slice(&bytes[..n]);
        self.len += n;
        n
    }

    fn bytes(&self) -> &[u8] {
        &self.raw[self.start..self.start + self.len]
    }
}

/// The writing side: fills chunks and hands full ones to the writer thread.
pub struct ChunkWriter {
    current: Option<Chunk>,
    to_writer: Option<SyncSender<Chunk>>,
    spare: Receiver<Chunk>,
    made: usize,
    thread: Option<JoinHandle<io::Result<()>>>,
}

impl ChunkWriter {
    /// Starts the writer thread on `file` (positioned at its start); `direct` asks for
    /// `O_DIRECT` (taken when the file system allows it).
    pub fn start(file: File, direct: bool) -> io::Result<ChunkWriter> {
        let (to_writer, chunks) = sync_channel::<Chunk>(1);
        let (give_back, spare) = sync_channel::<Chunk>(CHUNKS);
        let thread = std::thread::Builder::new()
            .name("output-writer".into())
            .spawn(move || write_chunks(file, direct, chunks, give_back))?;
        Ok(ChunkWriter {
            current: Some(Chunk::new()),
            to_writer: Some(to_writer),
            spare,
            made: 1,
            thread: Some(thread),
        })
    }

    /// Sends the full chunk and takes an empty one: a new one while fewer than [`CHUNKS`]
    /// exist, else the next the writer gives back.
    fn send_full(&mut self) -> io::Result<()> {
        let Some(full) = self.current.take() else {
            return Ok(());
        };
        let sent = self.to_writer.as_ref().map(|t| t.send(full));
        if !matches!(sent, Some(Ok(()))) {
            return Err(self.writer_error());
        }
        let next = match self.spare.try_recv() {
            Ok(c) => c,
            Err(_) if self.made < CHUNKS => {
                self.made += 1;
                Chunk::new()
            }
            Err(_) => match self.spare.recv() {
                Ok(c) => c,
                Err(_) => return Err(self.writer_error()),
            },
        };
        self.current = Some(Chunk { len: 0, ..next });
        Ok(())
    }

    /// The writer thread's error, once it has stopped.
    fn writer_error(&mut self) -> io::Error {
        self.to_writer = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            _ => io::Error::other("the output's writer thread stopped"),
        }
    }

    /// Writes the last chunk and waits until every byte is in the file.
    pub fn finish(mut self) -> io::Result<()> {
        if self.current.as_ref().is_some_and(|c| c.len > 0) {
            self.send_full()?;
        }
        self.to_writer = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(io::Error::other("the output's writer thread panicked")),
            None => Ok(()),
        }
    }
}

/// A writer dropped without [`ChunkWriter::finish`] (the run was refused) stops its thread
/// before the temporary is removed.
impl Drop for ChunkWriter {
    fn drop(&mut self) {
        self.to_writer = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Write for ChunkWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.write_all(buf)?;
        Ok(buf.len())
    }

    fn write_all(&mut self, mut buf: &[u8]) -> io::Result<()> {
        while !buf.is_empty() {
            let Some(chunk) = self.current.as_mut() else {
                return Err(self.writer_error());
            };
            let n = chunk.push(buf);
            buf = &buf[n..];
            if chunk.room() == 0 {
                self.send_full()?;
            }
        }
        Ok(())
    }

    /// Nothing to do before the end: a chunk goes when full (a short one would break the
    /// alignment of those after it); [`ChunkWriter::finish`] writes the rest.
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// The writer thread: each chunk written whole, in order, and given back to be filled again.
fn write_chunks(
    mut file: File,
    direct: bool,
    chunks: Receiver<Chunk>,
    give_back: SyncSender<Chunk>,
) -> io::Result<()> {
    let mut direct = direct && set_direct(&file, true);
    for chunk in chunks {
        let bytes = chunk.bytes();
        let whole = bytes.len() - bytes.len() % ALIGN;
        if direct && whole > 0 {
            match file.write_all(&bytes[..whole]) {
                Ok(()) => {}
                // Refused only now (a file system that takes the flag but not the writes):
                // nothing of this chunk was written; write it buffered.
                Err(e) if e.raw_os_error() == Some(EINVAL) => {
                    direct = false;
                    set_direct(&file, false);
                    file.write_all(&bytes[..whole])?;
                }
                Err(e) => return Err(e),
            }
        } else if whole > 0 {
            file.write_all(&bytes[..whole])?;
        }
        if whole < bytes.len() {
            // A tail shorter than a block ends the file: written buffered.
            if direct {
                direct = false;
                set_direct(&file, false);
            }
            file.write_all(&bytes[whole..])?;
        }
        let _ = give_back.try_send(chunk);
    }
    // The file is left as it was opened, so whoever reads it back reads it plainly.
    if direct {
        set_direct(&file, false);
    }
    Ok(())
}

/// Linux's EINVAL: what a direct read or write the file system cannot do is refused with.
pub(crate) const EINVAL: i32 = 22;

/// Sets or clears `O_DIRECT` on `file`; false when the file system refuses it (tmpfs: the file
/// is then read or written plainly, through the page cache).
pub(crate) fn set_direct(file: &File, on: bool) -> bool {
    use rustix::fs::{OFlags, fcntl_getfl, fcntl_setfl};
    let Ok(flags) = fcntl_getfl(file.as_fd()) else {
        return false;
    };
    let flags = if on {
        flags | OFlags::DIRECT
    } else {
        flags - OFlags::DIRECT
    };
    fcntl_setfl(file.as_fd(), flags).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes `text` in pieces of `piece` bytes and reads the file back.
    fn written(text: &[u8], piece: usize, direct: bool) -> Vec<u8> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let file = File::create(&path).unwrap();
        let mut w = ChunkWriter::start(file, direct).unwrap();
        for p in text.chunks(piece) {
            w.write_all(p).unwrap();
        }
        w.flush().unwrap();
        w.finish().unwrap();
        std::fs::read(&path).unwrap()
    }

    #[test]
    fn every_byte_arrives_in_order_direct_or_not() {
        let text: Vec<u8> = (0..3 * CHUNK_BYTES + 12_345)
            .map(|i| (i * 7919 % 251) as u8)
            .collect();
        for direct in [true, false] {
            for piece in [1 << 20, 4093, CHUNK_BYTES, 3 * CHUNK_BYTES + 12_345] {
                assert!(
                    written(&text, piece, direct) == text,
                    "piece {piece} direct {direct}"
                );
            }
            assert_eq!(written(b"", 10, direct), b"");
            assert_eq!(written(b"t,x\n", 10, direct), b"t,x\n");
            let exact = &text[..CHUNK_BYTES];
            assert!(written(exact, 1000, direct) == exact);
        }
    }

    #[test]
    fn a_chunk_starts_on_a_page() {
        let c = Chunk::new();
        assert_eq!(c.bytes().as_ptr().align_offset(ALIGN), 0);
        assert_eq!(c.room(), CHUNK_BYTES);
    }
}
