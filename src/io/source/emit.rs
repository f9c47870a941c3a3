//! The reader's end of the channel: batches samples into it, counts what the consumer had no
//! room for, publishes the counters and hands rejected lines to their sink.

use super::decode::LineCounts;
use super::{Shared, SourceEvent, SourceStats};
use crate::io::line::{RejectSink, RejectedLine};
use crate::sample::Sample;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc::{self, error::TrySendError};

/// Largest batch sent at once.
const BATCH_MAX: usize = 4096;
/// A batch is sent when it is this old even if small, so screens stay live.
const BATCH_AGE: Duration = Duration::from_millis(20);
/// How often counters are published.
const STATUS_EVERY: Duration = Duration::from_millis(250);

/// The reader's end of the channel: batches, counts, drops and status.
pub(crate) struct Emitter {
    tx: mpsc::Sender<SourceEvent>,
    shared: Arc<Shared>,
    /// Live sources drop when the channel is full; a file replay waits.
    live: bool,
    batch: Vec<Sample>,
    stats: SourceStats,
    last_batch: Instant,
    last_status: Instant,
    samples_at_status: u64,
    /// The consumer is gone: the reader should end.
    closed: bool,
    /// Where lines that are no sample go (none: they are only counted).
    rejects: Option<Box<dyn RejectSink>>,
    /// When the source started: arrival times count from here.
    started: Instant,
    /// Time of the newest sample sent, and the steps between samples since the last status.
    last_sample_t: Option<f64>,
    steps: Vec<f64>,
    /// Keeps the samples' times increasing when the source's clock restarts.
    time_base: super::timebase::TimeBase,
}

/// Steps kept per status interval for the sample clock's rate (the first ones suffice).
const STEPS_MAX: usize = 4096;
/// Fewer steps than this in an interval leave the rate as it was.
const STEPS_MIN: usize = 8;

impl Emitter {
    pub(crate) fn new(tx: mpsc::Sender<SourceEvent>, shared: Arc<Shared>, live: bool) -> Emitter {
        let now = Instant::now();
        Emitter {
            tx,
            shared,
            live,
            batch: Vec::with_capacity(BATCH_MAX),
            stats: SourceStats::default(),
            last_batch: now,
            last_status: now,
            samples_at_status: 0,
            closed: false,
            rejects: None,
            started: now,
            last_sample_t: None,
            steps: Vec::with_capacity(STEPS_MAX),
            time_base: super::timebase::TimeBase::default(),
        }
    }

    /// The session's clock already reached `floor_s` (a resumed session's last time; its
    /// clock reads `offset_s` at the start): an own time that restarted below it goes on at
    /// the session's clock of its arrival.
    pub(crate) fn with_clock_floor(mut self, floor_s: Option<f64>, offset_s: f64) -> Emitter {
        let floor_wall_s = floor_s.map_or(0.0, |f| f - offset_s);
        self.time_base = super::timebase::TimeBase::starting_after(floor_s, floor_wall_s);
        self
    }

    /// When the source started.
    pub(crate) fn started(&self) -> Instant {
        self.started
    }

    /// Rejected lines go to `sink` from now on.
    pub(crate) fn with_rejects(mut self, sink: Option<Box<dyn RejectSink>>) -> Emitter {
        self.rejects = sink;
        self
    }

    /// Hands the lines the decoder rejected to the sink (they are counted already).
    pub(crate) fn reject(&mut self, lines: Vec<RejectedLine>) {
        if let Some(sink) = self.rejects.as_mut()
            && !lines.is_empty()
        {
            sink.reject(&lines);
        }
    }

    /// True when the reader should stop: asked to, or nobody listens any more.
    pub(crate) fn should_stop(&self) -> bool {
        self.closed || self.shared.stopped()
    }

    pub(crate) fn add_bytes(&mut self, n: usize) {
        self.stats.bytes += n as u64;
    }

    pub(crate) fn set_line_counts(&mut self, c: LineCounts) {
        self.stats.lines = c.lines;
        self.stats.malformed = c.malformed;
        self.stats.partial = c.partial;
        self.stats.non_finite = c.non_finite;
        self.stats.saturated = c.saturated;
        self.stats.headers = c.headers;
        self.stats.before_open = c.before_open;
    }

    /// How lines without time are stamped.
    pub(crate) fn set_clock(&mut self, clock: Option<super::StampClock>) {
        self.stats.clock = clock;
    }

    /// Notes the steps between the samples' own times, for their rate.
    fn note_steps(&mut self, samples: &[Sample]) {
        for s in samples {
            if let Some(prev) = self.last_sample_t
                && self.steps.len() < STEPS_MAX
            {
                let dt = s.t - prev;
                if dt.is_finite() && dt > 0.0 {
                    self.steps.push(dt);
                }
            }
            self.last_sample_t = Some(s.t);
        }
    }

    /// Moves samples into the batch, sending full batches; a restart of the source's clock
    /// among them goes out, in its place, as [`SourceEvent::ClockRestarted`].
    pub(crate) fn push(&mut self, samples: &mut Vec<Sample>) {
        let now_s = self.started.elapsed().as_secs_f64();
        let restarts = self.time_base.rebase(samples, now_s);
        if restarts.is_empty() {
            return self.push_rebased(samples);
        }
        let mut rest = std::mem::take(samples);
        let mut done = 0;
        for (i, restart) in restarts {
            let mut before: Vec<Sample> = rest.drain(..i - done).collect();
            done = i;
            self.push_rebased(&mut before);
            self.control(SourceEvent::ClockRestarted(restart));
        }
        self.push_rebased(&mut rest);
        *samples = rest;
    }

    fn push_rebased(&mut self, samples: &mut Vec<Sample>) {
        self.note_steps(samples);
        let mut drained = samples.drain(..);
        loop {
            let room = BATCH_MAX - self.batch.len();
            self.batch.extend(drained.by_ref().take(room));
            if self.batch.len() < BATCH_MAX {
                break;
            }
            self.send_batch();
        }
    }

    /// Sends an old batch and due counters.
    pub(crate) fn tick(&mut self) {
        let now = Instant::now();
        if !self.batch.is_empty() && now.duration_since(self.last_batch) >= BATCH_AGE {
            self.send_batch();
        }
        if now.duration_since(self.last_status) >= STATUS_EVERY {
            self.send_status();
        }
    }

    pub(crate) fn send_batch(&mut self) {
        self.last_batch = Instant::now();
        if self.batch.is_empty() {
            return;
        }
        let n = self.batch.len() as u64;
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH_MAX));
        if self.live {
            match self.tx.try_send(SourceEvent::Samples(batch)) {
                Ok(()) => self.stats.samples += n,
                Err(TrySendError::Full(_)) => self.stats.dropped += n,
                Err(TrySendError::Closed(_)) => self.closed = true,
            }
        } else {
            match self.tx.blocking_send(SourceEvent::Samples(batch)) {
                Ok(()) => self.stats.samples += n,
                Err(_) => self.closed = true,
            }
        }
    }

    /// Publishes the counters to the handle and, if there is room, to the channel.
    pub(crate) fn send_status(&mut self) {
        let now = Instant::now();
        let dt = now.duration_since(self.last_status).as_secs_f64();
        if dt > 0.0 {
            self.stats.rate_hz = (self.stats.samples - self.samples_at_status) as f64 / dt;
        }
        self.samples_at_status = self.stats.samples;
        self.last_status = now;
        if self.steps.len() >= STEPS_MIN {
            let step = crate::numeric::robust::median_in_place(&mut self.steps);
            self.stats.sample_rate_hz = (step > 0.0).then(|| 1.0 / step);
        }
        self.steps.clear();
        match self.shared.stats.lock() {
            Ok(mut s) => *s = self.stats.clone(),
            Err(poisoned) => *poisoned.into_inner() = self.stats.clone(),
        }
        // Counters never take the room samples need: sent only while the channel is at least
        // half empty (the handle has them anyway).
        if self.tx.is_closed() {
            self.closed = true;
        } else if self.tx.capacity() * 2 >= self.tx.max_capacity() {
            let _ = self.tx.try_send(SourceEvent::Status(self.stats.clone()));
        }
    }

    /// Opened or lost: the state goes out at once with a status.
    pub(crate) fn set_connected(&mut self, connected: bool) {
        self.stats.connected = connected;
    }

    /// The simulator's clock reached `simulated_s` of the `asked_s` its speed-up asked for.
    pub(crate) fn set_sim_progress(&mut self, simulated_s: f64, asked_s: f64) {
        self.stats.simulated = Some((simulated_s, asked_s));
    }

    pub(crate) fn count_reconnect(&mut self) {
        self.stats.reconnects += 1;
    }

    /// `Lost`, `Back` and `Ended` must not be dropped: they wait for room (the data before them
    /// goes first).
    pub(crate) fn control(&mut self, event: SourceEvent) {
        self.send_batch();
        if self.tx.blocking_send(event).is_err() {
            self.closed = true;
        }
        self.send_status();
    }

    /// What the simulated operator does, for the handle.
    pub(crate) fn publish_operator(&mut self, state: crate::sim::OperatorState) {
        match self.shared.operator.lock() {
            Ok(mut o) => *o = Some(state),
            Err(p) => *p.into_inner() = Some(state),
        }
    }

    /// A last event when the consumer may have stopped listening: sent only if there is room.
    pub(crate) fn try_control(&mut self, event: SourceEvent) {
        let _ = self.tx.try_send(event);
    }
}
