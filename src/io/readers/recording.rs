//! What the readers are asked and what they give back: the options, the recording, its bad
//! rows and the errors of a file that cannot be read at all.

use crate::profile::Units;
use crate::sample::{Marker, Sample};
use std::path::PathBuf;

/// How to read a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// Units of the field columns.
    pub units: Units,
    /// mV/uT, needed for volts.
    pub scaling_mv_per_ut: Option<f64>,
    /// Names of the x, y, z columns (default `x`, `y`, `z`).
    pub columns: Option<[String; 3]>,
    /// Sample rate to stamp rows with when the file has no time column, Hz (an explicit
    /// `--rate`: it wins over a LabVIEW file's own `Delta_X`).
    pub rate_hz: Option<f64>,
    /// The sensor profile's usual rate: used for a file without time only when neither
    /// `rate_hz` nor the file itself says.
    pub default_rate_hz: Option<f64>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            units: Units::NanoTesla,
            scaling_mv_per_ut: None,
            columns: None,
            rate_hz: None,
            default_rate_hz: None,
        }
    }
}

/// A row that was not taken, with its 1-based line number in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct BadRow {
    pub line: usize,
    pub reason: String,
}

/// What a file held: the good samples (finite, in nT), the markers and the rows refused.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Recording {
    pub path: PathBuf,
    pub samples: Vec<Sample>,
    pub markers: Vec<Marker>,
    pub bad_rows: Vec<BadRow>,
    /// The file line of each sample (for checks that name the user's line).
    pub lines: crate::io::sample_lines::SampleLines,
    /// False when times were made up from the rate (no time column).
    pub has_time: bool,
    /// The rate the rows were stamped at when the file had no time column, Hz.
    pub assumed_rate_hz: Option<f64>,
    /// Where that rate came from, for the note that tells the user.
    pub assumed_rate_from: RateFrom,
    /// Lines before the header that were skipped (a logger's preamble), for the report.
    pub preamble_lines: usize,
}

/// Where the rate of a file without time came from, in the order they are taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RateFrom {
    /// `--rate`.
    Flag,
    /// The file itself: a LabVIEW `Delta_X`, a logger preamble's `Fs,50.00`.
    File,
    /// The sensor profile's `default_rate_hz`.
    Profile,
    /// Nothing said: 1 Hz.
    #[default]
    Guess,
}

/// A file that cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Format { path: String, reason: String },
    #[error("{path}: no valid rows ({bad} rows refused{first})")]
    NoValidRows {
        path: String,
        bad: usize,
        first: String,
    },
}
