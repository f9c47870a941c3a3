//! Why a calibration was refused: each a sentence a surveyor understands, with what to do next.

/// A refused calibration. The messages are shown to the surveyor as they are.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibError {
    #[error(
        "no finite values in the data: every reading was empty, NaN or infinite; check the input columns and units"
    )]
    NoFiniteValues,
    #[error("only {got} usable samples, at least {need} are needed: spin the sensor for longer")]
    TooFewSamples { got: usize, need: usize },
    #[error(
        "the sensor hardly moved (its field direction spread over only {spread_deg:.1}°): turn it slowly through every orientation, upside down too"
    )]
    Static { spread_deg: f64 },
    #[error(
        "the spin stayed in one plane (the thinnest direction holds only {thin_pct:.1} % of the spread): tilt the sensor out of that plane: turn it {turn}"
    )]
    Planar { thin_pct: f64, turn: String },
    #[error(
        "only {coverage_pct:.0} % of orientations covered, at least {need_pct:.0} % are needed: turn the sensor upside down too and through the directions not yet visited"
    )]
    TooLittleCoverage { coverage_pct: f64, need_pct: f64 },
    #[error(
        "the spin does not determine the calibration: its directions fix only {observability_pct:.2} % of what a full spin does ({coverage_pct:.0} % of orientations covered); turn it {turn}"
    )]
    Unobservable {
        observability_pct: f64,
        coverage_pct: f64,
        turn: String,
    },
    #[error("{sentence}; spin again in one sensor state, away from moving metal")]
    PoorFit { sentence: String },
    #[error("the spins should not be united: {sentences}")]
    SpinsDiffer { sentences: String },
    #[error(
        "the readings do not lie on an ellipsoid (the fitted surface is {shape}); the data may be several recordings of different sensors, wrong units, or a sensor near iron: spin again away from metal"
    )]
    NotAnEllipsoid { shape: &'static str },
    #[error(
        "the fit is numerically unstable (condition number {condition:.1e}): spin through more orientations"
    )]
    IllConditioned { condition: f64 },
    #[error(
        "too many readings were turned too fast for the sensor ({left_out} of {total} left out): spin more slowly, about one turn in ten seconds"
    )]
    TooFast { left_out: usize, total: usize },
}
