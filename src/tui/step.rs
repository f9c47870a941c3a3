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

    /// The name `session.toml` records the screen reached by (a resume reads it back).
    pub fn slug(&self) -> &'static str {
        match self {
            Step::Warmup => "warm-up",
            Step::Spin => "spin",
            Step::Review => "review",
            Step::SurveySetup => "survey-setup",
            Step::Walk => "walk",
            Step::Map => "map",
        }
    }

    pub fn from_slug(slug: &str) -> Option<Step> {
        Step::ALL.into_iter().find(|s| s.slug() == slug)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_read_back() {
        for s in Step::ALL {
            assert_eq!(Step::from_slug(s.slug()), Some(s));
        }
        assert_eq!(Step::from_slug("lunch"), None);
    }
}
