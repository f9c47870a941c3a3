//! Why a simulation could not be set up. Each error names the configuration field at fault.

use crate::survey::plan::PlanError;

/// A simulation configuration that fails its checks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of its range; `field` is the configuration field's name.
    #[error("simulation parameter '{field}': {reason}")]
    Invalid { field: &'static str, reason: String },
    /// The World Magnetic Model refused the place or date.
    #[error("World Magnetic Model: {0}")]
    Wmm(String),
}

/// A walk plan's error keeps the field it names, so the CLI can point at the flag.
impl From<PlanError> for SimError {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Invalid { field, reason } => SimError::Invalid { field, reason },
        }
    }
}

impl SimError {
    pub(crate) fn invalid(field: &'static str, reason: impl Into<String>) -> Self {
        SimError::Invalid {
            field,
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is a finite number above zero.
pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid(
            field,
            format!("must be a positive number, got {}", crate::echo::Num(value)),
        ))
    }
}

/// Checks that `value` is a finite number, zero or more.
pub(crate) fn check_non_negative(field: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid(
            field,
            format!("must be zero or more, got {}", crate::echo::Num(value)),
        ))
    }
}
