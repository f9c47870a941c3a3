//! The simulator as a source (waits for `sim::live`).

use super::decode::Emitter;
use super::{SourceError, SourceOptions};
use crate::profile::SensorProfile;

/// A command to the simulator source.
#[derive(Clone, Debug, PartialEq)]
pub enum SimCommand {}

pub(crate) struct SimJob;

impl SimJob {
    pub(crate) fn new(
        _profile: &SensorProfile,
        _options: &SourceOptions,
    ) -> Result<SimJob, SourceError> {
        Err(SourceError::Start {
            what: "sim".into(),
            reason: "the simulator source is not built yet".into(),
        })
    }
}

pub(crate) fn run_sim(
    _job: SimJob,
    _commands: std::sync::mpsc::Receiver<SimCommand>,
    _emitter: Emitter,
) {
}
