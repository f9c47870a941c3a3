//! Reading a session's `samples.csv` back.

use super::error::SessionError;
use super::meta::{SAMPLES_FILE, SAMPLES_HEADER};
use crate::io::row::{RowFormat, parse_row};
use crate::sample::Sample;
use std::path::Path;

/// What a `samples.csv` holds when read back.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SessionSamples {
    pub samples: Vec<Sample>,
    /// The file ended in a torn line (left out).
    pub torn_tail: bool,
}

/// Reads a session's `samples.csv` (a torn last line is left out and reported; any other bad
/// row is an error naming its line).
pub fn read_session_samples(dir: &Path) -> Result<SessionSamples, SessionError> {
    let path = dir.join(SAMPLES_FILE);
    let bytes = std::fs::read(&path).map_err(|e| SessionError::io(&path, "read", &e))?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut out = SessionSamples {
        samples: Vec::new(),
        torn_tail: keep < bytes.len(),
    };
    let text = std::str::from_utf8(&bytes[..keep]).map_err(|e| SessionError::Invalid {
        path: path.clone(),
        reason: format!("not text: {e}"),
    })?;
    let mut lines = text.lines();
    if lines.next() != Some(SAMPLES_HEADER) {
        return Err(SessionError::Invalid {
            path,
            reason: format!("line 1: expected the header '{SAMPLES_HEADER}'"),
        });
    }
    for (i, line) in lines.enumerate() {
        let bad = || SessionError::Invalid {
            path: path.clone(),
            reason: format!("line {}: not t,x,y,z: '{line}'", i + 2),
        };
        out.samples.push(sample_of_row(line).ok_or_else(bad)?);
    }
    Ok(out)
}

/// One `samples.csv` row as the writer leaves it: exactly four comma-separated numbers, read by
/// the shared row parser with nothing trimmed (a NaN is kept as it stands).
fn sample_of_row(line: &str) -> Option<Sample> {
    let mut fields: [&[u8]; 4] = [&[]; 4];
    let mut count = 0;
    for field in line.as_bytes().split(|&b| b == b',') {
        *fields.get_mut(count)? = field;
        count += 1;
    }
    let row = parse_row(&fields[..count], &RowFormat::T_XYZ).ok()?;
    Some(Sample::new(row.t?, row.values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_is_four_numbers_exactly() {
        assert_eq!(
            sample_of_row("0.5,48000.123456789,-0.000123,1e-9"),
            Some(Sample::new(0.5, [48000.123456789, -0.000123, 1e-9]))
        );
        let nan = sample_of_row("1,NaN,2,3").map(|s| s.raw[0]);
        assert!(nan.is_some_and(f64::is_nan));
        for bad in [
            "",
            "1,2,3",
            "1,2,3,4,5",
            "1,2,3,4,",
            " 1,2,3,4",
            "1,2,x,4",
            "1;2;3;4",
        ] {
            assert_eq!(sample_of_row(bad), None, "{bad:?}");
        }
    }
}
