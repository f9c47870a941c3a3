//! Readers for recordings: CSV (header `t,x,y,z`, extra columns ignored, optional `marker`;
//! or headerless with 3 or 4 numeric columns) and LabVIEW `.lvm` text files.

use crate::profile::Units;
use crate::sample::{Marker, Sample};
use std::path::{Path, PathBuf};

/// How to read a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// Units of the field columns.
    pub units: Units,
    /// mV/uT, needed for volts.
    pub scaling_mv_per_ut: Option<f64>,
    /// Names of the x, y, z columns (default `x`, `y`, `z`).
    pub columns: Option<[String; 3]>,
    /// Sample rate to stamp rows with when the file has no time column, Hz.
    pub rate_hz: Option<f64>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            units: Units::NanoTesla,
            scaling_mv_per_ut: None,
            columns: None,
            rate_hz: None,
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
    /// False when times were made up from the rate (no time column).
    pub has_time: bool,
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

/// Reads a CSV or `.lvm` recording (by extension, or by its first line).
pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let _ = (path, options);
    unimplemented!("readers land in the next commit")
}
