//! The workflow's screens as one enum: the key table, the app and the screens all name them,
//! so it stands apart from all three.

/// The workflow's screens, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Step {
    Warmup,
    Spin,
    Review,
    SurveySetup,
    Walk,
    Map,
}

impl Step {
    pub const ALL: [Step; 6] = [
        Step::Warmup,
        Step::Spin,
        Step::Review,
        Step::SurveySetup,
        Step::Walk,
        Step::Map,
    ];

    pub fn title(&self) -> &'static str {
        match self {
            Step::Warmup => "Warm-up",
            Step::Spin => "Spin",
            Step::Review => "Review",
            Step::SurveySetup => "Survey setup",
            Step::Walk => "Walk",
            Step::Map => "Map",
        }
    }
}
