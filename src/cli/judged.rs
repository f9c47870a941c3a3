//! The readings `evaluate` rates (and `apply` writes), screened by the calibration's own test
//! (`calib::plausible`): what `calibrate` would throw out (a sentinel, a saturated reading) is
//! left out here too and named by its line with the reason, and a file with too few readings
//! left to judge is refused rather than rated at a p-p of 0.

use crate::calib::plausible::ReadingCheck;
use crate::calib::report::LeftOutReason;
use crate::echo::Num;
use crate::io::readers::Recording;
use crate::sample::Sample;
use anyhow::bail;
use std::path::{Path, PathBuf};

/// Rows left out printed by line (the rest counted).
const SHOWN_LEFT_OUT: usize = 10;

/// The rows of one file left out as implausible: the first few by line, and how many in all.
pub(super) struct LeftOutRows {
    path: PathBuf,
    shown: Vec<String>,
    total: usize,
}

impl LeftOutRows {
    pub(super) fn new(path: &Path) -> LeftOutRows {
        LeftOutRows {
            path: path.to_path_buf(),
            shown: Vec::new(),
            total: 0,
        }
    }

    /// One more row left out, at file line `line` (when known).
    pub(super) fn add(&mut self, line: Option<usize>, s: &Sample, reason: LeftOutReason) {
        self.total += 1;
        if self.shown.len() < SHOWN_LEFT_OUT {
            let at = line.map_or(String::new(), |l| format!(":{l}"));
            self.shown.push(format!(
                "{}{at}: reading ({}, {}, {}) left out: {}",
                self.path.display(),
                Num(s.raw[0]),
                Num(s.raw[1]),
                Num(s.raw[2]),
                reason.describe()
            ));
        }
    }

    /// How many rows were left out.
    pub(super) fn total(&self) -> usize {
        self.total
    }

    /// What is said: the first rows by line, then how many more.
    pub(super) fn notes(&self) -> Vec<String> {
        let mut notes = self.shown.clone();
        if self.total > self.shown.len() {
            notes.push(format!(
                "{}: {} more readings left out",
                self.path.display(),
                self.total - self.shown.len()
            ));
        }
        notes
    }

    /// The notes as warnings on stderr.
    pub(super) fn warn(&self) {
        for n in self.notes() {
            eprintln!("warning: {n}");
        }
    }
}

/// The finite readings of `rec` the calibration's screening keeps (`range_nt`: the sensor's
/// full-scale range, nT), and the ones it left out.
pub(super) fn judged_samples(rec: &Recording, range_nt: Option<f64>) -> (Vec<Sample>, LeftOutRows) {
    let finite: Vec<(usize, Sample)> = rec
        .samples
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, s)| s.is_finite())
        .collect();
    let plain: Vec<Sample> = finite.iter().map(|(_, s)| *s).collect();
    let check = ReadingCheck::of(&plain, range_nt);
    let mut left = LeftOutRows::new(&rec.path);
    let mut kept = Vec::with_capacity(plain.len());
    for (i, s) in finite {
        match check.verdict(&s) {
            None => kept.push(s),
            Some(why) => left.add(rec.lines.line_of(i), &s, why),
        }
    }
    (kept, left)
}

/// Refuses a file with fewer than `need` readings left to judge (the fewest a calibration
/// takes): its p-p and variance would say nothing of the calibration.
pub(super) fn ensure_enough(path: &Path, kept: usize, need: usize) -> anyhow::Result<()> {
    if kept < need {
        bail!(
            "{}: {kept} readings left to judge, too few to rate a calibration on (at least {need}, as calibrate asks)",
            path.display()
        );
    }
    Ok(())
}
