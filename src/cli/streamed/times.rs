//! The time check of a streamed file, judged as a whole read judges it.
//!
//! A whole read judges every row by the file's typical step (`survey::times`: the median of
//! ~100,000 steps taken evenly over the whole file), and which steps those are depends on the
//! file's length, known only at its end. So a step cannot be had in the one pass that reads
//! the text: the times go by into a spool (t and line, 16 bytes a row, an unnamed temporary
//! file in `TMPDIR`, or beside the file where that is held in memory: see [`crate::cli::spool`];
//! gone when closed), and at the end two passes of the spool (a few hundred
//! MB/s, far cheaper than the text's parsing) take the typical step
//! ([`StepPicks`]: the same steps) and then judge the rows window by window by that step. A
//! window's own step judged a file whose rate fell from 3 kHz to 10 Hz by 0.1 s in its slow
//! part (a 5 s step kept by the rows after it went unsaid) where the whole read judges by
//! 1/3000 s and tells it. Memory holds a block of the spool and the picked steps.

use crate::io::readers::Recording;
use crate::survey::times::StepPicks;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::PathBuf;

/// Rows of the window before that a window's time check starts from, so a jump at the seam
/// between two windows is seen.
const TIME_SEAM_ROWS: usize = 256;

/// Last rows of a window whose times are judged only with the next window's (or at the end):
/// whether a row off the track is a wild stamp or a step the rows after keep is told by the
/// rows after it (`survey::times` looks 8 ahead), which a window's last rows do not have.
const TIME_HOLD_ROWS: usize = 64;

/// Bytes a row takes in the spool: its time (f64) and its line (u64, `NO_LINE` for none).
const ROW_BYTES: usize = 16;
const NO_LINE: u64 = u64::MAX;
/// Rows read back from the spool at a time (1 MB).
const BLOCK_ROWS: usize = 1 << 16;

/// The times of a streamed file as they go by, and the check of them at its end.
pub(super) struct StreamTimes {
    path: PathBuf,
    /// None until the first row (and for a file without a time column, never made).
    spool: Option<BufWriter<std::fs::File>>,
    /// Where the spool is (or was to be made): for the message if it cannot be kept.
    spool_dir: PathBuf,
    len: usize,
    bytes: Vec<u8>,
    error: Option<std::io::Error>,
}

impl StreamTimes {
    pub(super) fn new(path: PathBuf) -> StreamTimes {
        StreamTimes {
            path,
            spool: None,
            spool_dir: std::env::temp_dir(),
            len: 0,
            bytes: Vec::new(),
            error: None,
        }
    }

    /// Keeps the part's times and lines for the check at the end.
    pub(super) fn add(&mut self, part: &Recording) {
        if self.error.is_some() || part.samples.is_empty() {
            return;
        }
        if self.spool.is_none() {
            match crate::cli::spool::spool_file(&self.path) {
                Ok((f, dir)) => {
                    self.spool = Some(BufWriter::with_capacity(1 << 20, f));
                    self.spool_dir = dir;
                }
                Err(e) => {
                    self.error = Some(e);
                    return;
                }
            }
        }
        self.bytes.clear();
        for (k, s) in part.samples.iter().enumerate() {
            let line = part.lines.line_of(k).map_or(NO_LINE, |l| l as u64);
            self.bytes.extend_from_slice(&s.t.to_le_bytes());
            self.bytes.extend_from_slice(&line.to_le_bytes());
        }
        self.len += part.samples.len();
        if let Some(out) = self.spool.as_mut()
            && let Err(e) = out.write_all(&self.bytes)
        {
            self.error = Some(e);
        }
    }

    /// Judges every row kept by the whole file's typical step; `told` gets the faults of
    /// each window, in the order of their lines (as the whole read tells them).
    pub(super) fn judge(&mut self, mut told: impl FnMut(Vec<String>)) -> anyhow::Result<()> {
        let result = self.judge_spool(&mut told);
        result.map_err(|e| {
            anyhow::anyhow!(
                "{}: cannot keep its times in {} for the time check ({e}): set TMPDIR to a directory with room for 16 bytes a row",
                self.path.display(),
                crate::cli::spool::spool_dir_named(&self.spool_dir)
            )
        })
    }

    fn judge_spool(&mut self, told: &mut dyn FnMut(Vec<String>)) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let Some(out) = self.spool.take() else {
            return Ok(());
        };
        let mut file = out.into_inner().map_err(|e| e.into_error())?;
        let mut picks = StepPicks::new(self.len);
        read_rows(&mut file, self.len, &mut |times, _| {
            times.iter().for_each(|&t| picks.push(t));
        })?;
        let mut window = Window::new(self.path.display().to_string(), picks.typical_step_s());
        read_rows(&mut file, self.len, &mut |times, lines| {
            told(window.block(times, lines));
        })?;
        told(window.finish());
        Ok(())
    }
}

/// What gets each block of the spool read back: its times and their lines.
type OnBlock<'a> = dyn FnMut(&[f64], &[Option<usize>]) + 'a;

/// Reads the spool's `len` rows back in blocks: `f` gets each block's times and lines.
fn read_rows(file: &mut std::fs::File, len: usize, f: &mut OnBlock<'_>) -> std::io::Result<()> {
    file.seek(SeekFrom::Start(0))?;
    let mut bytes = vec![0u8; BLOCK_ROWS * ROW_BYTES];
    let (mut times, mut lines) = (Vec::new(), Vec::new());
    let mut left = len;
    while left > 0 {
        let k = left.min(BLOCK_ROWS);
        let buf = &mut bytes[..k * ROW_BYTES];
        file.read_exact(buf)?;
        times.clear();
        lines.clear();
        for row in buf.chunks_exact(ROW_BYTES) {
            let (t, line) = row.split_at(8);
            times.push(f64::from_le_bytes(t.try_into().unwrap_or([0; 8])));
            let line = u64::from_le_bytes(line.try_into().unwrap_or([0xff; 8]));
            lines.push((line != NO_LINE).then_some(line as usize));
        }
        f(&times, &lines);
        left -= k;
    }
    Ok(())
}

/// The check over the stream: each block judged with a few rows of the one before (so a jump
/// at the seam is seen), its last rows held for the rows after them.
struct Window {
    file: String,
    step_s: f64,
    /// The last rows of the blocks before (times and lines); the last `unjudged` of them
    /// wait for the rows after them.
    seam_t: Vec<f64>,
    seam_lines: Vec<Option<usize>>,
    unjudged: usize,
    /// The seam's rows and a block's, checked together (kept for its room).
    window_t: Vec<f64>,
    window_lines: Vec<Option<usize>>,
}

impl Window {
    fn new(file: String, step_s: f64) -> Window {
        Window {
            file,
            step_s,
            seam_t: Vec::new(),
            seam_lines: Vec::new(),
            unjudged: 0,
            window_t: Vec::new(),
            window_lines: Vec::new(),
        }
    }

    /// The faults at the rows not judged before, but for the block's last
    /// [`TIME_HOLD_ROWS`], judged with the next block (or by [`Window::finish`]).
    fn block(&mut self, times: &[f64], lines: &[Option<usize>]) -> Vec<String> {
        let seam_len = self.seam_t.len();
        self.window_t.clear();
        self.window_t.extend_from_slice(&self.seam_t);
        self.window_t.extend_from_slice(times);
        self.window_lines.clear();
        self.window_lines.extend_from_slice(&self.seam_lines);
        self.window_lines.extend_from_slice(lines);
        let from = seam_len - self.unjudged;
        let to = self.window_t.len().saturating_sub(TIME_HOLD_ROWS).max(from);
        let faults = self.faults(from..to);
        self.unjudged = self.window_t.len() - to;
        let keep_from = to.saturating_sub(TIME_SEAM_ROWS);
        self.seam_t.clear();
        self.seam_t.extend_from_slice(&self.window_t[keep_from..]);
        self.seam_lines.clear();
        self.seam_lines
            .extend_from_slice(&self.window_lines[keep_from..]);
        faults
    }

    /// The faults at the rows still waiting for rows after them: the file has ended.
    fn finish(&mut self) -> Vec<String> {
        std::mem::swap(&mut self.window_t, &mut self.seam_t);
        std::mem::swap(&mut self.window_lines, &mut self.seam_lines);
        let len = self.window_t.len();
        let faults = self.faults(len - self.unjudged..len);
        self.unjudged = 0;
        faults
    }

    /// The time faults at the window's rows `judged`, by the file's typical step.
    fn faults(&self, judged: std::ops::Range<usize>) -> Vec<String> {
        if judged.is_empty() {
            return Vec::new();
        }
        let at = |i: usize| {
            self.window_lines[i].map_or(self.file.clone(), |l| format!("{}:{l}", self.file))
        };
        crate::io::time_rows::time_faults_by(&self.window_t, judged, self.step_s, at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blocks judged by the whole file's step tell what the whole check tells, in the order
    /// of the lines, wherever a block's seam falls; a file whose rate falls mid-way too (its
    /// slow part's own step would hide a kept 5 s step).
    #[test]
    fn blocks_judged_by_the_file_step_tell_what_the_whole_check_tells() {
        let steady: Vec<f64> = (0..3000)
            .map(|i| i as f64 * 0.01 - if i >= 1999 { 7.0 } else { 0.0 })
            .map(|t| if t > 29.9 { f64::NAN } else { t })
            .collect();
        let slowing: Vec<f64> = (0..3000)
            .map(|i| match i {
                0..2000 => i as f64 / 3000.0,
                _ => 2000.0 / 3000.0 + (i - 2000) as f64 * 0.1 + if i >= 2800 { 5.0 } else { 0.0 },
            })
            .collect();
        for times in [&steady, &slowing] {
            let whole =
                crate::io::time_rows::time_faults_in(times, 0, |i| format!("spin.csv:{}", i + 2));
            assert!(!whole.is_empty());
            let lines: Vec<Option<usize>> = (0..times.len()).map(|i| Some(i + 2)).collect();
            let mut picks = StepPicks::new(times.len());
            times.iter().for_each(|&t| picks.push(t));
            let step_s = picks.typical_step_s();
            for block in [1000, 999, 70, 3000] {
                let mut window = Window::new("spin.csv".into(), step_s);
                let mut told = Vec::new();
                for (t, l) in times.chunks(block).zip(lines.chunks(block)) {
                    told.extend(window.block(t, l));
                }
                told.extend(window.finish());
                assert_eq!(told, whole, "blocks of {block}");
            }
        }
    }
}
