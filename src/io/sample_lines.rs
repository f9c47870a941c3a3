//! The file line each sample of a recording came from, so that a check made on the samples
//! (a time that jumps, a value that overflows) can name the user's own line.
//!
//! Kept as runs of consecutive lines: a file of plain rows is one run, whatever its length, so
//! an hour at 3 kHz costs a few bytes instead of 4–8 bytes a sample.

/// A run of samples on consecutive lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Run {
    first_sample: usize,
    first_line: usize,
}

/// Line numbers (1-based, as the reader numbers them) of a recording's samples, in order.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SampleLines {
    runs: Vec<Run>,
    len: usize,
}

impl SampleLines {
    /// Notes that the next sample came from `line`.
    #[inline]
    pub fn push(&mut self, line: usize) {
        let continues = self
            .runs
            .last()
            .is_some_and(|r| r.first_line + (self.len - r.first_sample) == line);
        if !continues {
            self.runs.push(Run {
                first_sample: self.len,
                first_line: line,
            });
        }
        self.len += 1;
    }

    /// Number of samples noted.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The line of sample `index` (None past the end, or for a recording that kept no lines).
    pub fn line_of(&self, index: usize) -> Option<usize> {
        if index >= self.len {
            return None;
        }
        let k = self.runs.partition_point(|r| r.first_sample <= index);
        let r = self.runs.get(k.checked_sub(1)?)?;
        Some(r.first_line + (index - r.first_sample))
    }

    /// Adds `by` to every line (a part of a file numbered from 0, placed in the file).
    pub fn shift(&mut self, by: usize) {
        self.runs.iter_mut().for_each(|r| r.first_line += by);
    }

    /// Appends the samples of `other`, whose lines are numbered `line_offset` lower than here.
    pub fn append(&mut self, other: &SampleLines, line_offset: usize) {
        for (k, r) in other.runs.iter().enumerate() {
            let end = other.runs.get(k + 1).map_or(other.len, |n| n.first_sample);
            // The run's first sample may go on from our last run; the rest follow it.
            self.push(r.first_line + line_offset);
            self.len += end - r.first_sample - 1;
        }
    }

    /// The lines of the samples `keep` says yes to (sample indices in order).
    pub fn retained(&self, mut keep: impl FnMut(usize) -> bool) -> SampleLines {
        let mut out = SampleLines::default();
        for i in 0..self.len {
            if keep(i)
                && let Some(line) = self.line_of(i)
            {
                out.push(line);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn of(lines: &[usize]) -> SampleLines {
        let mut s = SampleLines::default();
        lines.iter().for_each(|&l| s.push(l));
        s
    }

    #[test]
    fn consecutive_lines_are_one_run_and_gaps_start_another() {
        let s = of(&[2, 3, 4, 7, 8, 10]);
        assert_eq!(s.runs.len(), 3);
        let got: Vec<_> = (0..7).map(|i| s.line_of(i)).collect();
        assert_eq!(
            got,
            [Some(2), Some(3), Some(4), Some(7), Some(8), Some(10), None]
        );
    }

    #[test]
    fn append_and_shift_number_parts_into_the_file() {
        let mut a = of(&[0, 1, 3]);
        a.shift(2);
        a.append(&of(&[0, 1, 2]), 2 + 4);
        let got: Vec<_> = (0..6).filter_map(|i| a.line_of(i)).collect();
        assert_eq!(got, [2, 3, 5, 6, 7, 8]);
        assert_eq!(
            a.runs.len(),
            2,
            "a part that goes on from the last line joins its run"
        );
    }

    #[test]
    fn retained_keeps_the_lines_of_the_kept_samples() {
        let s = of(&[2, 3, 4, 5]).retained(|i| i != 1);
        let got: Vec<_> = (0..3).filter_map(|i| s.line_of(i)).collect();
        assert_eq!(got, [2, 4, 5]);
    }
}
