//! The one sensor profile type: what fluxmap knows about a sensor model before it calibrates it.
//!
//! Parsing and validation are pure (a string in, a checked profile or an error naming the field
//! out); finding a profile by short name or path lives in `io::profiles`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Units of a raw stream, converted to nT on the way in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Units {
    #[default]
    #[serde(rename = "nT")]
    NanoTesla,
    #[serde(rename = "uT")]
    MicroTesla,
    #[serde(rename = "mG")]
    MilliGauss,
    #[serde(rename = "G")]
    Gauss,
    /// Volts at the sensor's analogue output; needs the profile's `scaling_mv_per_ut`.
    #[serde(rename = "V")]
    Volt,
    /// A digital sensor's raw counts (LSB): read as they are; the calibration scales them to
    /// nT by a known field (`--field` or the World Magnetic Model), so its corrected output is
    /// in nT.
    #[serde(rename = "counts")]
    Counts,
}

impl Units {
    /// Factor that turns a value in these units into nT. Volts need the sensor's scaling.
    pub fn to_nt_factor(self, scaling_mv_per_ut: Option<f64>) -> Result<f64, ProfileError> {
        Ok(match self {
            Units::NanoTesla => 1.0,
            Units::MicroTesla => 1_000.0,
            Units::MilliGauss => 100.0,
            Units::Gauss => 100_000.0,
            Units::Volt => {
                let s = scaling_mv_per_ut.ok_or_else(|| ProfileError::Field {
                    field: "scaling_mv_per_ut".into(),
                    reason: "input in volts needs the sensor's scaling in mV/uT".into(),
                })?;
                // 1 V = 1000 mV = 1000/s uT = 1e6/s nT
                1.0e6 / s
            }
            // Counts have no fixed factor: the fit's matrix carries the scale to nT.
            Units::Counts => 1.0,
        })
    }

    /// Units with a fixed factor to nT: the readings' magnitude can be checked against an
    /// Earth field before any fit (counts are scaled by the fit, so they cannot be).
    pub fn is_physical(self) -> bool {
        self != Units::Counts
    }
}

impl FromStr for Units {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "nT" | "nt" => Ok(Units::NanoTesla),
            "uT" | "ut" | "µT" => Ok(Units::MicroTesla),
            "mG" | "mg" => Ok(Units::MilliGauss),
            "G" | "g" | "gauss" => Ok(Units::Gauss),
            "V" | "v" => Ok(Units::Volt),
            "counts" | "Counts" | "count" | "LSB" | "lsb" => Ok(Units::Counts),
            other => Err(format!(
                "unknown unit '{other}': use nT, uT, mG, G, V or counts"
            )),
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Units::NanoTesla => "nT",
            Units::MicroTesla => "uT",
            Units::MilliGauss => "mG",
            Units::Gauss => "G",
            Units::Volt => "V",
            Units::Counts => "counts",
        })
    }
}

/// What a sensor model is: its specs as the data sheet gives them. Every physical field is
/// optional so that a `generic` profile can make no assumptions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorProfile {
    /// Short name used on the command line (`mag649`).
    pub name: String,
    /// Maker and model as printed on the sensor.
    pub model: String,
    #[serde(default)]
    pub description: String,
    /// Units of the raw stream this sensor's logger produces.
    #[serde(default)]
    pub units: Units,
    /// Analogue output scaling, mV per uT (needed when `units = "V"`).
    pub scaling_mv_per_ut: Option<f64>,
    /// −3 dB bandwidth of the sensor's own low-pass, Hz.
    pub bandwidth_hz: Option<f64>,
    /// Order of that low-pass (1 = single pole).
    #[serde(default = "default_filter_order")]
    pub filter_order: u32,
    /// Full-scale range, ± nT.
    pub range_nt: Option<f64>,
    /// Offset error in zero field, ± nT.
    pub offset_error_nt: Option<f64>,
    /// Scale error at DC, as a fraction (0.005 = 0.5 %).
    pub scale_error: Option<f64>,
    /// Largest non-orthogonality between axes, degrees.
    pub orthogonality_deg: Option<f64>,
    /// White noise, rms nT over the output band.
    pub noise_white_nt: Option<f64>,
    /// Noise floor at 1 Hz, pT rms per sqrt(Hz) (the 1/f^alpha part).
    pub noise_pt_per_rthz_at_1hz: Option<f64>,
    /// Exponent of the 1/f^alpha noise.
    #[serde(default = "default_pink_alpha")]
    pub pink_alpha: f64,
    /// Warm-up time before the offset settles, s.
    pub warmup_s: Option<f64>,
    /// Sampling rate of the usual logger, Hz.
    pub default_rate_hz: Option<f64>,
    /// Samples averaged inside the converter before output (1 = none).
    #[serde(default = "default_internal_avg")]
    pub internal_avg: u32,
    /// Converter resolution, bits.
    pub adc_bits: Option<u32>,
    /// How far a warm sensor's offset wanders between two spins of one session, ± nT (the
    /// calibration refuses to unite spins whose offsets differ by more than this explains).
    #[serde(default)]
    pub offset_stability_nt: Option<f64>,
    /// Offset drift of a warm sensor with time (temperature included), nT per hour.
    #[serde(default)]
    pub offset_drift_nt_per_h: Option<f64>,
}

fn default_filter_order() -> u32 {
    1
}
fn default_pink_alpha() -> f64 {
    0.75
}
fn default_internal_avg() -> u32 {
    1
}

/// A profile that could not be read or that fails its checks.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ProfileError {
    #[error("sensor profile {source_name}: {reason}")]
    Parse { source_name: String, reason: String },
    #[error("sensor profile field '{field}': {reason}")]
    Field { field: String, reason: String },
}

/// A measured rate further than this share from the profile's is worth a warning.
pub const RATE_WARN_SHARE: f64 = 0.05;

/// What the warning of a rate off its profile's says.
pub fn rate_warning(measured_hz: f64, profile_hz: f64) -> String {
    format!(
        "the sensor sends {measured_hz:.0} Hz, its profile says {profile_hz:.0} Hz: samples are timed at the measured rate (--rate states one)"
    )
}

impl SensorProfile {
    /// The profile's rate, when `measured_hz` differs from it by more than [`RATE_WARN_SHARE`]
    /// (a sensor set to another rate than its profile says: turn rates and distances would be
    /// off by as much if its lines were timed by the profile).
    pub fn rate_differs(&self, measured_hz: f64) -> Option<f64> {
        let p = self.default_rate_hz.filter(|p| p.is_finite() && *p > 0.0)?;
        (measured_hz.is_finite() && (measured_hz / p - 1.0).abs() > RATE_WARN_SHARE).then_some(p)
    }

    /// Parses and validates a profile; `source_name` (a path or short name) goes into errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ProfileError> {
        let p: SensorProfile = toml::from_str(text).map_err(|e| ProfileError::Parse {
            source_name: source_name.to_string(),
            reason: crate::echo::toml_error(&e, text),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every physical field once, at the edge, so the core can trust the profile.
    pub fn validate(&self) -> Result<(), ProfileError> {
        fn positive(field: &str, v: Option<f64>) -> Result<(), ProfileError> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => Err(ProfileError::Field {
                    field: field.into(),
                    reason: format!("must be a positive number, got {}", crate::echo::Num(x)),
                }),
                _ => Ok(()),
            }
        }
        fn non_negative(field: &str, v: Option<f64>) -> Result<(), ProfileError> {
            match v {
                Some(x) if !(x.is_finite() && x >= 0.0) => Err(ProfileError::Field {
                    field: field.into(),
                    reason: format!("must be zero or more, got {}", crate::echo::Num(x)),
                }),
                _ => Ok(()),
            }
        }
        if self.name.trim().is_empty() {
            return Err(ProfileError::Field {
                field: "name".into(),
                reason: "must not be empty".into(),
            });
        }
        positive("scaling_mv_per_ut", self.scaling_mv_per_ut)?;
        positive("bandwidth_hz", self.bandwidth_hz)?;
        positive("range_nt", self.range_nt)?;
        positive("default_rate_hz", self.default_rate_hz)?;
        non_negative("offset_error_nt", self.offset_error_nt)?;
        non_negative("scale_error", self.scale_error)?;
        non_negative("orthogonality_deg", self.orthogonality_deg)?;
        non_negative("noise_white_nt", self.noise_white_nt)?;
        non_negative("noise_pt_per_rthz_at_1hz", self.noise_pt_per_rthz_at_1hz)?;
        non_negative("warmup_s", self.warmup_s)?;
        non_negative("offset_stability_nt", self.offset_stability_nt)?;
        non_negative("offset_drift_nt_per_h", self.offset_drift_nt_per_h)?;
        if !(1..=8).contains(&self.filter_order) {
            return Err(ProfileError::Field {
                field: "filter_order".into(),
                reason: format!("must be 1 to 8, got {}", self.filter_order),
            });
        }
        if self.internal_avg == 0 {
            return Err(ProfileError::Field {
                field: "internal_avg".into(),
                reason: "must be at least 1 (1 = no averaging)".into(),
            });
        }
        if !(self.pink_alpha.is_finite() && (0.0..=2.0).contains(&self.pink_alpha)) {
            return Err(ProfileError::Field {
                field: "pink_alpha".into(),
                reason: format!("must be between 0 and 2, got {}", self.pink_alpha),
            });
        }
        if let Some(b) = self.adc_bits
            && !(8..=32).contains(&b)
        {
            return Err(ProfileError::Field {
                field: "adc_bits".into(),
                reason: format!("must be 8 to 32, got {b}"),
            });
        }
        if self.units == Units::Volt && self.scaling_mv_per_ut.is_none() {
            return Err(ProfileError::Field {
                field: "scaling_mv_per_ut".into(),
                reason: "a sensor that outputs volts needs its scaling in mV/uT".into(),
            });
        }
        Ok(())
    }

    /// The −3 dB bandwidth, or a wide-band assumption when the profile does not say.
    pub fn bandwidth_or_wide_hz(&self) -> f64 {
        self.bandwidth_hz.unwrap_or(f64::INFINITY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rate_five_percent_off_the_profile_is_flagged() {
        let mut p = SensorProfile::from_toml_str(
            "name = \"x\"\nmodel = \"x\"\nunits = \"nT\"\ndefault_rate_hz = 3000.0\n",
            "x",
        )
        .unwrap();
        assert_eq!(p.rate_differs(500.0), Some(3000.0));
        assert_eq!(p.rate_differs(2900.0), None);
        assert_eq!(p.rate_differs(3200.0), Some(3000.0));
        p.default_rate_hz = None;
        assert_eq!(p.rate_differs(500.0), None);
    }

    #[test]
    fn units_convert_to_nt() {
        assert_eq!(Units::Gauss.to_nt_factor(None).unwrap(), 100_000.0);
        assert_eq!(Units::MicroTesla.to_nt_factor(None).unwrap(), 1_000.0);
        // 30 mV/uT: 1 V is 33.3 uT
        let f = Units::Volt.to_nt_factor(Some(30.0)).unwrap();
        assert!((f - 33_333.333).abs() < 0.01);
        assert!(Units::Volt.to_nt_factor(None).is_err());
        assert_eq!(Units::Counts.to_nt_factor(None).unwrap(), 1.0);
    }

    #[test]
    fn units_read_and_write_by_their_names() {
        for u in [
            Units::NanoTesla,
            Units::MicroTesla,
            Units::MilliGauss,
            Units::Gauss,
            Units::Volt,
            Units::Counts,
        ] {
            assert_eq!(u.to_string().parse::<Units>(), Ok(u));
        }
        let p = SensorProfile::from_toml_str(
            "name = \"qmc\"\nmodel = \"QMC5883L\"\nunits = \"counts\"\n",
            "qmc.toml",
        )
        .unwrap();
        assert_eq!(p.units, Units::Counts);
        assert!(!Units::Counts.is_physical() && Units::Gauss.is_physical());
    }

    #[test]
    fn bad_field_is_named() {
        let text = "name = \"x\"\nmodel = \"y\"\nbandwidth_hz = -3\n";
        let err = SensorProfile::from_toml_str(text, "x.toml").unwrap_err();
        assert!(err.to_string().contains("bandwidth_hz"), "{err}");
    }

    #[test]
    fn unknown_field_is_refused_with_its_name() {
        let text = "name = \"x\"\nmodel = \"y\"\nbandwith_hz = 3\n";
        let err = SensorProfile::from_toml_str(text, "x.toml").unwrap_err();
        assert!(err.to_string().contains("bandwith_hz"), "{err}");
    }
}
