//! The one calibration type, as saved to a calibration profile (TOML).

use super::quality::Quality;
use serde::{Deserialize, Serialize};

/// The correction itself: `h_c = M (h_r − b)`, everything in nT.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Correction {
    /// Row-major 3×3 matrix M (de-rotation and de-scaling).
    pub matrix: [[f64; 3]; 3],
    /// Offset b, nT, in the sensor's raw frame.
    pub offset_nt: [f64; 3],
}

impl Correction {
    /// The correction that changes nothing.
    pub const IDENTITY: Correction = Correction {
        matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        offset_nt: [0.0; 3],
    };

    /// Corrected field vector of one raw reading, nT.
    #[inline]
    pub fn apply(&self, raw_nt: [f64; 3]) -> [f64; 3] {
        let d = [
            raw_nt[0] - self.offset_nt[0],
            raw_nt[1] - self.offset_nt[1],
            raw_nt[2] - self.offset_nt[2],
        ];
        let m = &self.matrix;
        [
            m[0][0] * d[0] + m[0][1] * d[1] + m[0][2] * d[2],
            m[1][0] * d[0] + m[1][1] * d[1] + m[1][2] * d[2],
            m[2][0] * d[0] + m[2][1] * d[1] + m[2][2] * d[2],
        ]
    }

    /// Corrected |B| of one raw reading, nT.
    #[inline]
    pub fn magnitude_nt(&self, raw_nt: [f64; 3]) -> f64 {
        crate::sample::norm3(self.apply(raw_nt))
    }

    /// The same correction with M multiplied by `k` (a change of the target sphere's radius).
    pub fn scaled(&self, k: f64) -> Correction {
        let mut c = *self;
        for row in &mut c.matrix {
            for v in row {
                *v *= k;
            }
        }
        c
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.matrix.iter().flatten().all(|v| v.is_finite())
            && self.offset_nt.iter().all(|v| v.is_finite())
    }
}

/// How many samples a fit left out, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeftOutCount {
    pub reason: String,
    pub count: usize,
}

/// A calibration profile: the correction plus everything needed to trust and trace it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub sensor_model: String,
    #[serde(default)]
    pub sensor_serial: String,
    /// RFC 3339 UTC time the calibration was made (time comes in from the caller).
    pub created_utc: String,
    /// How the correction was found, e.g. "ellipsoid-rms + lm-refine + dynamics".
    pub method: String,
    /// How the corrected sphere's radius was chosen: "rms", "volume" or "field".
    pub normalize: String,
    /// Units of the raw readings the fit was made on; `None` in profiles written before
    /// fluxmap recorded them. They are the default units where the profile is applied, and
    /// `counts` says the matrix carries the scale from the sensor's counts to nT.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<crate::profile::Units>,
    /// Row-major M.
    pub matrix: [[f64; 3]; 3],
    /// b, nT.
    pub offset_nt: [f64; 3],
    /// Radius of the corrected sphere, nT.
    pub field_nt: f64,
    /// Second-order smear of the sensor's filter and converter averaging, s² (see
    /// `calib::dynamics`): raw readings were compensated by −smear·d²h/dt² before the fit.
    #[serde(default)]
    pub smear_s2: f64,
    pub samples_used: usize,
    pub samples_left_out: usize,
    #[serde(default)]
    pub left_out: Vec<LeftOutCount>,
    /// Share of equal-area sphere cells the spin visited, percent.
    pub coverage_pct: f64,
    pub condition_number: f64,
    pub quality_before: Quality,
    pub quality_after: Quality,
    /// The fit-quality gate's verdict, e.g. "good (1.2× what noise and smear explain)" or
    /// "poor (accepted by --accept-poor-fit)" (empty in profiles made before the gate).
    #[serde(default)]
    pub fit_quality: String,
    /// What the spin's directions determine, percent of a full spin (0 in older profiles).
    #[serde(default)]
    pub observability_pct: f64,
    pub fluxmap_version: String,
}

impl Calibration {
    pub fn correction(&self) -> Correction {
        Correction {
            matrix: self.matrix,
            offset_nt: self.offset_nt,
        }
    }

    /// Corrected field vector of one raw reading, nT.
    #[inline]
    pub fn apply(&self, raw_nt: [f64; 3]) -> [f64; 3] {
        self.correction().apply(raw_nt)
    }

    /// Serialises to TOML text.
    pub fn to_toml_string(&self) -> Result<String, toml::ser::Error> {
        toml::to_string_pretty(self)
    }

    /// Parses and checks a calibration profile; `source_name` goes into errors. Warnings (unknown
    /// keys, a newer version) are dropped: loaders that can show them use
    /// [`super::profile_check::check_profile`].
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, String> {
        super::profile_check::check_profile(text, source_name)
            .map(|p| p.calibration)
            .map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_changes_nothing() {
        let v = [1.0, -2.0, 3.0];
        assert_eq!(Correction::IDENTITY.apply(v), v);
    }

    #[test]
    fn apply_subtracts_offset_then_multiplies() {
        let c = Correction {
            matrix: [[2.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]],
            offset_nt: [1.0, 1.0, 1.0],
        };
        assert_eq!(c.apply([2.0, 3.0, 4.0]), [2.0, 5.0, 3.0]);
    }
}
