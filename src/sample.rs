//! The one sample type: a time and a raw field vector, in nT.

/// One reading of the three axes.
///
/// `raw` is the sensor's own (uncorrected) field vector converted to nT; `t` is seconds from the
/// start of the recording.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Sample {
    pub t: f64,
    pub raw: [f64; 3],
}

impl Sample {
    pub fn new(t: f64, raw: [f64; 3]) -> Self {
        Self { t, raw }
    }

    /// |B| of the raw vector, nT.
    pub fn magnitude_nt(&self) -> f64 {
        norm3(self.raw)
    }

    /// True when the time and all three axes are finite numbers.
    pub fn is_finite(&self) -> bool {
        self.t.is_finite() && self.raw.iter().all(|v| v.is_finite())
    }
}

/// Euclidean norm of a 3-vector.
pub fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// An operator mark in a recording (a `marker` column, a key press, a session event).
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// Seconds, on the same clock as the samples.
    pub t: f64,
    /// Index of the first sample at or after the mark.
    pub index: usize,
    pub label: String,
}
