//! The GNSS receiver beside the sensor, for the TUI's loop: `io::gnss::recorder` (a receiver
//! from a spec on the sensor source's clock, or with the simulator the simulated receiver fed
//! the walk's truth; every fix into the session's `positions.csv`, every line that is no
//! sentence into its `rejects.csv`), and what the app hears of it as [`Event::GnssFix`] and
//! [`Event::GnssLost`]. The session's `[gnss]` is shared with its [`super::plug::SessionRecorder`],
//! which writes it with the rest of `session.toml`.

use super::event::Event;
use crate::io::gnss::recorder::{GnssRecordError, GnssRecorder};
use crate::io::gnss::source::GnssItem;
use crate::io::session::GnssMeta;
use crate::io::source::SourceClock;
use std::sync::{Arc, Mutex};

/// The receiver being recorded, for the loop.
pub struct GnssLink {
    recorder: GnssRecorder,
    /// The session's `[gnss]`, as its recorder writes it.
    meta: Arc<Mutex<GnssMeta>>,
    /// A write failure was reported (once).
    write_failed: bool,
}

/// Opens the receiver `meta.source` names (`sim` only beside the simulator) for the session
/// `recorder` writes; its lines are stamped on `clock` (the sensor source's; the simulator's
/// receiver is on the walk's own clock).
pub fn open_gnss(
    meta: GnssMeta,
    recorder: &mut super::plug::SessionRecorder,
    clock: Option<SourceClock>,
    with_sim: bool,
) -> Result<GnssLink, GnssRecordError> {
    let rejects = recorder.reject_log().ok_or_else(|| {
        GnssRecordError::Source(crate::io::gnss::source::GnssSourceError::Start {
            spec: meta.source.clone(),
            reason: "the session is closed".into(),
        })
    })?;
    let clock = clock.unwrap_or_else(|| SourceClock::starting_now(0.0));
    let dir = recorder.dir().to_path_buf();
    let gnss = GnssRecorder::open(meta, &dir, rejects, clock, with_sim)?;
    let shared = Arc::new(Mutex::new(gnss.meta().clone()));
    recorder.record_gnss(Arc::clone(&shared));
    Ok(GnssLink {
        recorder: gnss,
        meta: shared,
        write_failed: false,
    })
}

impl GnssLink {
    pub fn spec(&self) -> &str {
        self.recorder.spec()
    }

    /// Feeds the simulated receiver where the sensor truly is (`truth`: t, x, y of the plan),
    /// records what the receiver sent and returns it as the app's events.
    pub fn poll(&mut self, truth: Option<(f64, f64, f64)>) -> Vec<Event> {
        let (items, failure) = self.recorder.poll(truth);
        let mut events = self.events(items);
        if let Some(e) = failure {
            events.extend(self.write_failure(e.to_string()));
        }
        self.share_meta();
        events
    }

    fn events(&self, items: Vec<GnssItem>) -> Vec<Event> {
        items
            .into_iter()
            .filter_map(|i| match i {
                GnssItem::Fix(f) => Some(Event::GnssFix(f)),
                GnssItem::Lost(why) => Some(Event::GnssLost(format!("gnss: {why}"))),
                GnssItem::Ended => Some(Event::GnssLost(format!("gnss: {} ended", self.spec()))),
                // A fix says it is back; rejects are in rejects.csv.
                GnssItem::Back | GnssItem::Reject(_) => None,
            })
            .collect()
    }

    fn write_failure(&mut self, why: String) -> Option<Event> {
        (!std::mem::replace(&mut self.write_failed, true))
            .then(|| Event::GnssLost(format!("gnss: positions.csv not written: {why}")))
    }

    fn share_meta(&self) {
        if let Ok(mut m) = self.meta.lock() {
            m.clone_from(self.recorder.meta());
        }
    }

    /// Stops the receiver, records what it still had and makes the positions durable (before
    /// the session closes, so its `[gnss]` is final).
    pub fn close(&mut self) {
        let (_, meta) = self.recorder.close();
        if let Err(e) = meta {
            tracing::error!(%e, "positions.csv");
        }
        self.share_meta();
    }
}
