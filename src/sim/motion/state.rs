//! What the sensor is doing at an instant, as the truth file and the live operator report it.

/// What the sensor is doing at a sample, as the truth file reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OrientationState {
    /// Held in the scan orientation, walking a strip.
    Scan,
    /// Held in the idle orientation (between strips, before and after the survey).
    Idle,
    /// Turning between scan and idle, or between static holds.
    Turning,
    /// The hand spin of a calibration.
    Spin,
    /// Held still (a static hold, or resting on a table).
    Static,
}

impl OrientationState {
    pub fn as_str(&self) -> &'static str {
        match self {
            OrientationState::Scan => "scan",
            OrientationState::Idle => "idle",
            OrientationState::Turning => "turning",
            OrientationState::Spin => "spin",
            OrientationState::Static => "static",
        }
    }
}
