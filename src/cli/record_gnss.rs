//! `record --gnss SPEC`: a GNSS receiver recorded beside the sensor. Its fixes go to the
//! session's `positions.csv` as they come (handed to the OS at every fix, fsynced every second,
//! as `samples.csv`), its lines that are no sentence to the session's `rejects.csv` with their
//! reason, its losses and returns to `events.csv`, and its spec, antenna offset, latency and
//! frame to `[gnss]` of `session.toml`.

use crate::io::gnss::recorder::GnssRecorder;
use crate::io::gnss::source::GnssItem;
use crate::io::session::{EventKind, GnssMeta, Session};
use crate::io::source::{SourceHandle, SourceSpec};
use anyhow::bail;

#[derive(Debug, Default, Clone, clap::Args)]
pub struct RecordGnssArgs {
    /// A GNSS receiver beside the sensor, speaking NMEA 0183: serial:/dev/ttyACM0?baud=115200,
    /// tcp:HOST:PORT, file:LOG.nmea[?realtime], - (stdin), or sim (beside --source sim; also
    /// sim?grade=autonomous). Its fixes go to positions.csv in the session. With --resume,
    /// defaults to the session's receiver.
    #[arg(long, value_name = "SPEC")]
    pub gnss: Option<String>,
    /// The sensor ahead of and right of the antenna, m (along the walk, across it).
    #[arg(long, value_name = "ALONG,ACROSS", allow_hyphen_values = true,
          value_parser = super::gnss_args::any_pair)]
    pub antenna_offset_m: Option<(f64, f64)>,
    /// The receiver's latency: a fix tells where the antenna was this long before it came, s.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub gnss_latency_s: Option<f64>,
}

impl RecordGnssArgs {
    /// The `[gnss]` a run records: the flags, else what the session (resumed) had.
    pub fn meta(&self, before: Option<&GnssMeta>) -> anyhow::Result<Option<GnssMeta>> {
        let Some(source) = self
            .gnss
            .clone()
            .or_else(|| before.map(|g| g.source.clone()))
        else {
            if self.antenna_offset_m.is_some() || self.gnss_latency_s.is_some() {
                bail!("--antenna-offset-m and --gnss-latency-s go with --gnss SPEC");
            }
            return Ok(None);
        };
        refuse_a_log_read_at_once(&source)?;
        let latency_s = super::gnss_args::checked_latency(
            "--gnss-latency-s",
            self.gnss_latency_s
                .or(before.map(|g| g.latency_s))
                .unwrap_or(0.0),
        )?;
        let (along, across) = super::gnss_args::checked_offset(
            "--antenna-offset-m",
            self.antenna_offset_m
                .unwrap_or(before.map_or((0.0, 0.0), |g| {
                    (g.antenna_offset_along_m, g.antenna_offset_across_m)
                })),
        )?;
        // The frame stays the session's, so a resumed run's positions are in the same one.
        let same_receiver = before.is_some_and(|g| g.source == source);
        let mut meta = GnssMeta {
            source,
            antenna_offset_along_m: along,
            antenna_offset_across_m: across,
            latency_s,
            ..GnssMeta::default()
        };
        if let Some(b) = before {
            meta.fixes = b.fixes;
            meta.rejects = b.rejects;
            if same_receiver || self.gnss.is_none() {
                meta.zone.clone_from(&b.zone);
                meta.epsg = b.epsg;
                meta.origin_e_m = b.origin_e_m;
                meta.origin_n_m = b.origin_n_m;
                meta.frame_laid_on.clone_from(&b.frame_laid_on);
            }
        }
        Ok(Some(meta))
    }
}

/// `--speed-up` runs the simulator's clock `speed_up` times the wall's: only when every source
/// is simulated. A real receiver stamps its fixes as they arrive, on the wall's time, so beside
/// a simulator sped up they land on another clock than the samples (the map placed by them is
/// wrong without a word); a real sensor's clock cannot be sped up at all. `sensor` is the
/// sensor's spec, `gnss` the receiver's (none: no receiver).
pub fn refuse_speed_up_beside_a_real_source(
    speed_up: f64,
    sensor: &str,
    gnss: Option<&str>,
) -> anyhow::Result<()> {
    if speed_up == 1.0 {
        return Ok(());
    }
    if sensor.trim() != "sim" {
        bail!(
            "--speed-up {speed_up}: only with every source simulated: the sensor {sensor} runs \
             on its own clock, which cannot be sped up (--source sim, or no --speed-up)"
        );
    }
    if let Some(g) = gnss.filter(|g| crate::io::gnss::source::sim_grade(g).is_none()) {
        bail!(
            "--speed-up {speed_up}: only with every source simulated: the receiver --gnss {g} \
             stamps its fixes on the wall clock while the simulated samples run {speed_up}× \
             faster, so the fixes would land on another clock than the samples (--gnss sim, \
             or no --speed-up)"
        );
    }
    Ok(())
}

/// A receiver's log replayed beside a live sensor must come at its own pace: read at once,
/// every fix would be stamped at the same arrival (t ≈ 0) on the sensor's clock and the
/// session's positions would be useless without a word.
fn refuse_a_log_read_at_once(spec: &str) -> anyhow::Result<()> {
    if let Ok(SourceSpec::File {
        path,
        realtime: false,
        ..
    }) = SourceSpec::parse(spec)
    {
        bail!(
            "--gnss file:{}: a log read at once would stamp every fix at the same time; \
             add ?realtime to replay it at its own pace (or map a recorded survey with \
             `fluxmap map FILE --gnss LOG`)",
            path.display()
        );
    }
    Ok(())
}

/// `record`'s receiver: the session's recorder of it, and what it said on the way.
pub struct RecordGnss {
    recorder: GnssRecorder,
    /// Whether the sensor is the simulator (its operator's truth feeds the simulated receiver).
    sim_offset_s: Option<f64>,
    ended: bool,
}

impl RecordGnss {
    /// Opens the receiver `args` (or the resumed session) names, on the sensor source's clock;
    /// None without one.
    pub fn start(
        args: &RecordGnssArgs,
        session: &mut Session,
        sensor: &SourceHandle,
    ) -> anyhow::Result<Option<RecordGnss>> {
        let Some(meta) = args.meta(session.meta().gnss.as_ref())? else {
            return Ok(None);
        };
        if meta.source.trim() == "-" && *sensor.spec() == SourceSpec::Stdin {
            bail!("--gnss -: stdin is the sensor's already (--source -)");
        }
        let is_sim = *sensor.spec() == SourceSpec::Sim;
        let recorder = GnssRecorder::open(
            meta,
            session.dir(),
            session.reject_log(),
            sensor.clock(),
            is_sim,
        )?;
        session.meta_mut().gnss = Some(recorder.meta().clone());
        // On disk at once: a crash before the first rewrite still leaves a session that says
        // what its positions.csv is (and a resume that opens the same receiver).
        session.save_meta()?;
        Ok(Some(RecordGnss {
            recorder,
            sim_offset_s: is_sim.then(|| sensor.clock().offset_s),
            ended: false,
        }))
    }

    pub fn spec(&self) -> &str {
        self.recorder.spec()
    }

    /// Records what came (the simulated receiver fed where the simulated operator is) and logs
    /// the receiver's losses and returns.
    pub fn poll(&mut self, session: &mut Session, sensor: &SourceHandle) -> anyhow::Result<()> {
        let truth = self
            .sim_offset_s
            .and_then(|off| sensor.operator().map(|op| (op.t_s + off, op.x_m, op.y_m)));
        let had_frame = self.recorder.meta().zone.is_some();
        let (items, failure) = self.recorder.poll(truth);
        self.log(items, session)?;
        session.meta_mut().gnss = Some(self.recorder.meta().clone());
        if !had_frame && self.recorder.meta().zone.is_some() {
            // The frame, once the first fix gave it, is kept at once too.
            session.save_meta()?;
        }
        match failure {
            Some(e) => Err(e.into()),
            None => Ok(()),
        }
    }

    fn log(&mut self, items: Vec<GnssItem>, session: &mut Session) -> anyhow::Result<()> {
        let t = session.last_t().unwrap_or(0.0);
        for item in items {
            match item {
                GnssItem::Fix(_) | GnssItem::Reject(_) => {}
                GnssItem::Lost(reason) => {
                    say!("gnss lost: {reason} (retrying)");
                    session.event(t, EventKind::SourceLost, &format!("gnss: {reason}"))?;
                }
                GnssItem::Back => {
                    say!("gnss back");
                    let detail = format!("gnss: {}", self.spec());
                    session.event(t, EventKind::SourceBack, &detail)?;
                }
                GnssItem::Ended if !self.ended => {
                    self.ended = true;
                    let detail = format!("gnss: {} ended", self.spec());
                    session.event(t, EventKind::Note, &detail)?;
                }
                GnssItem::Ended => {}
            }
        }
        Ok(())
    }

    /// Stops the receiver, records what it still had and makes it durable; the counts of the
    /// session's `[gnss]` (fixes, rejects).
    pub fn finish(mut self, session: &mut Session) -> anyhow::Result<(u64, u64)> {
        let (items, meta) = self.recorder.close();
        self.log(items, session)?;
        let meta = meta?;
        let counts = (meta.fixes, meta.rejects);
        session.meta_mut().gnss = Some(meta);
        Ok(counts)
    }
}
