//! The simulator as a source: the pure stepper `sim::LiveSim` driven by the wall clock (times a
//! speed-up), on its own thread, taking commands (what the simulated operator should do) from
//! the screens.

use super::emit::Emitter;
use super::stream::finish_without_lines;
use super::{SourceError, SourceOptions};
use crate::profile::SensorProfile;
use crate::sim::{Activity, LiveConfig, LiveSim};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// A command to the simulator source.
#[derive(Clone, Debug, PartialEq)]
pub enum SimCommand {
    /// Rest, spin or walk from now on.
    SetActivity(Activity),
    /// Run this many times faster than the wall clock from now on (> 0).
    SetSpeedUp(f64),
}

/// Most samples a second the simulator is asked for (its rate times the speed-up): one core
/// simulates and a session writes well under this; beyond it every sample would be dropped.
pub const MAX_SIM_SAMPLES_PER_S: f64 = 5.0e6;

/// How often the simulator is stepped.
const STEP: Duration = Duration::from_millis(10);
/// Most simulated time one step may cover, in wall seconds of the speed-up: a machine too slow
/// for the speed-up falls behind the clock instead of stalling its commands.
const MAX_STEP_WALL_S: f64 = 0.1;

pub(crate) struct SimJob {
    sim: LiveSim,
    speed_up: f64,
    time_offset_s: f64,
}

impl SimJob {
    pub(crate) fn new(
        profile: &SensorProfile,
        options: &SourceOptions,
    ) -> Result<SimJob, SourceError> {
        if !(options.speed_up.is_finite() && options.speed_up > 0.0) {
            return Err(SourceError::Start {
                what: "sim".into(),
                reason: format!(
                    "speed-up must be a positive number, got {}",
                    crate::echo::Num(options.speed_up)
                ),
            });
        }
        let config = LiveConfig {
            seed: options.seed,
            rate_hz: options.rate_hz,
            ..LiveConfig::default()
        };
        let sim = LiveSim::try_new(profile, config).map_err(|e| SourceError::Start {
            what: "sim".into(),
            reason: e.to_string(),
        })?;
        let asked = sim.rate_hz() * options.speed_up;
        if asked > MAX_SIM_SAMPLES_PER_S {
            return Err(SourceError::Start {
                what: "sim".into(),
                reason: format!(
                    "--speed-up {} asks the simulator for {asked:.3e} samples a second (at its {} Hz); at most {MAX_SIM_SAMPLES_PER_S:.0e} can be simulated and recorded: give --speed-up {:.0} or less",
                    options.speed_up,
                    sim.rate_hz(),
                    (MAX_SIM_SAMPLES_PER_S / sim.rate_hz()).floor()
                ),
            });
        }
        Ok(SimJob {
            sim,
            speed_up: options.speed_up,
            time_offset_s: options.time_offset_s,
        })
    }
}

pub(crate) fn run_sim(mut job: SimJob, commands: Receiver<SimCommand>, mut emitter: Emitter) {
    emitter.set_connected(true);
    emitter.send_status();
    // The simulated clock is `sim_base_s + (now − wall_base) · speed_up`.
    let mut wall_base = Instant::now();
    let mut sim_base_s = 0.0;
    let mut out = Vec::with_capacity(4096);
    while !emitter.should_stop() {
        loop {
            match commands.try_recv() {
                Ok(SimCommand::SetActivity(a)) => job.sim.set_activity(a),
                Ok(SimCommand::SetSpeedUp(k)) if k.is_finite() && k > 0.0 => {
                    sim_base_s += wall_base.elapsed().as_secs_f64() * job.speed_up;
                    wall_base = Instant::now();
                    job.speed_up = k;
                }
                Ok(SimCommand::SetSpeedUp(_)) => {}
                Err(TryRecvError::Empty) | Err(TryRecvError::Disconnected) => break,
            }
        }
        let clock_s = sim_base_s + wall_base.elapsed().as_secs_f64() * job.speed_up;
        let horizon_s = job.sim.operator().t_s;
        let target_s = clock_s.min(horizon_s + MAX_STEP_WALL_S * job.speed_up);
        job.sim.advance_to(target_s, &mut out);
        for s in &mut out {
            s.t += job.time_offset_s;
        }
        emitter.push(&mut out);
        // How far the simulated clock got against the one asked for (a machine too slow for
        // the speed-up falls behind: said, not hidden).
        emitter.set_sim_progress(job.sim.operator().t_s, clock_s);
        emitter.publish_operator(job.sim.operator());
        emitter.tick();
        std::thread::sleep(STEP);
    }
    finish_without_lines(&mut emitter);
}
