//! The loop: keys (read on a blocking thread), the source's events and a 20 fps ticker arrive
//! as [`Event`]s; the app owns the state; the terminal is redrawn on every tick.
//!
//! This is the only place in the TUI that reads a clock. Ctrl-C, SIGINT, SIGTERM and SIGHUP
//! flush and close the session before the terminal is restored.

use super::app::{App, Config, Msg, update};
use super::event::Event;
use super::ports::{OperatorTask, Recorder, Simulator};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// Redraw period: 20 frames per second.
pub const FRAME: Duration = Duration::from_millis(50);

/// How the loop gets its samples.
pub enum Feed {
    /// The built-in simulator, advanced by the loop's clock times `speed_up`.
    Sim {
        sim: Box<dyn Simulator>,
        speed_up: f64,
    },
    /// An outside source (`io::source`): its events arrive on a channel; dropping the handle
    /// stops it.
    Source {
        rx: mpsc::Receiver<crate::io::source::SourceEvent>,
        handle: crate::io::source::SourceHandle,
    },
}

/// Reads keys and resizes on a blocking thread and forwards them; ends when the loop is gone.
fn spawn_key_reader(tx: mpsc::Sender<Event>) {
    std::thread::Builder::new()
        .name("keys".into())
        .spawn(move || {
            use crossterm::event::{Event as CEvent, read};
            loop {
                let ev = match read() {
                    Ok(CEvent::Key(k)) => Event::Key(k),
                    Ok(CEvent::Resize(w, h)) => Event::Resize(w, h),
                    Ok(_) => continue,
                    Err(e) => {
                        tracing::warn!(%e, "key reader stopped");
                        return;
                    }
                };
                if tx.blocking_send(ev).is_err() {
                    return;
                }
            }
        })
        .map(|_| ())
        .unwrap_or_else(|e| tracing::error!(%e, "cannot start the key reader"));
}

/// Applies a message and every follow-up it asks for.
pub fn apply(app: &mut App, msg: Msg, now: f64) {
    let mut next = Some(msg);
    while let Some(m) = next {
        next = update(app, m, now);
    }
}

/// Runs the jobs the app queued, each on a worker thread of its own; the outcome comes back
/// on `done` as [`Event::JobDone`], so the loop never waits for it.
fn dispatch_jobs(app: &mut App, done: &mpsc::Sender<Event>) {
    for job in app.jobs.drain(..) {
        let tx = done.clone();
        let spawned = spawn_worker("job", move || {
            // The loop may have ended meanwhile: then nobody waits for the outcome.
            let _ = tx.blocking_send(Event::JobDone(job.run()));
        });
        if let Err(e) = spawned {
            tracing::error!(%e, "cannot start a worker thread");
        }
    }
}

/// How many nice steps below the loop a worker runs.
///
/// A field laptop has two cores, and the final fit and a map build split their work across
/// every core: at the loop's own priority they compete with the loop and the session's writer
/// for a scheduler slice at a time. Below it, the scheduler weighs them at about a third of
/// those threads (which use little, so the workers still have every idle core). Ten steps
/// took the frames' p99 from 11–15 ms to 8–9 ms at a load of 10 (`cargo bench --bench tui --
/// --jobs`) but left a fit about ten times slower beside any other busy program at the normal
/// priority; five costs a fit about half again beside four such programs.
pub const WORKER_NICE_STEPS: i32 = 5;

/// Starts `work` on a thread named `name` that runs [`WORKER_NICE_STEPS`] below the
/// priority of the thread that starts it; the threads `work` starts itself (the fit's parallel
/// parts) inherit that priority. Where the priority cannot be lowered the work runs as it is.
pub fn spawn_worker<F>(name: &str, work: F) -> std::io::Result<std::thread::JoinHandle<()>>
where
    F: FnOnce() + Send + 'static,
{
    let loop_nice = rustix::process::getpriority_process(None).unwrap_or(0);
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            lower_this_threads_priority(loop_nice);
            work()
        })
}

/// Sets the calling thread's nice value [`WORKER_NICE_STEPS`] above `loop_nice` (at most 19).
/// On Linux the nice value belongs to each thread and `setpriority(PRIO_PROCESS, 0)` sets
/// the calling thread's alone, so the loop keeps its own.
fn lower_this_threads_priority(loop_nice: i32) {
    let nice = (loop_nice + WORKER_NICE_STEPS).min(19);
    if let Err(e) = rustix::process::setpriority_process(None, nice) {
        tracing::debug!(%e, "a worker runs at the loop's priority");
    }
}

/// Whether this process has a terminal to draw on and read keys from: standard output is one,
/// and keys come from standard input or, where that is redirected, the controlling terminal
/// (as crossterm reads them).
pub fn has_a_terminal() -> bool {
    use std::io::IsTerminal;
    std::io::stdout().is_terminal()
        && (std::io::stdin().is_terminal() || std::fs::File::open("/dev/tty").is_ok())
}

/// The field screens' refusal without a terminal, said before anything is made.
pub fn require_a_terminal() -> anyhow::Result<()> {
    if has_a_terminal() {
        return Ok(());
    }
    anyhow::bail!(
        "the field screens need a terminal (standard output, or the keys' input, is not one); run fluxmap in a terminal, or record headless with `fluxmap record`"
    )
}

/// Opens the terminal for the screens: an error, not a panic, where it cannot be.
pub fn open_terminal() -> anyhow::Result<ratatui::DefaultTerminal> {
    require_a_terminal()?;
    ratatui::try_init().map_err(|e| anyhow::anyhow!("the terminal could not be opened: {e}"))
}

/// Runs the field workflow until the user quits or a signal arrives.
pub fn run(cfg: Config, recorder: Box<dyn Recorder>, feed: Feed) -> anyhow::Result<()> {
    run_with_gnss(cfg, recorder, feed, None)
}

/// [`run`], with a GNSS receiver beside the sensor: its fixes are recorded into the session's
/// `positions.csv` and reach the app as [`Event::GnssFix`] / [`Event::GnssLost`].
pub fn run_with_gnss(
    cfg: Config,
    recorder: Box<dyn Recorder>,
    feed: Feed,
    gnss: Option<super::plug_gnss::GnssLink>,
) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut terminal = open_terminal()?;
    let result = rt.block_on(event_loop(&mut terminal, cfg, recorder, feed, gnss));
    ratatui::restore();
    result
}

async fn event_loop(
    terminal: &mut ratatui::DefaultTerminal,
    cfg: Config,
    recorder: Box<dyn Recorder>,
    feed: Feed,
    mut gnss: Option<super::plug_gnss::GnssLink>,
) -> anyhow::Result<()> {
    use tokio::signal::unix::{SignalKind, signal};
    let start = Instant::now();
    let mut app = App::new(cfg, recorder);
    if let Ok(size) = terminal.size() {
        app.size = (size.width, size.height);
    }
    let (key_tx, mut keys) = mpsc::channel(64);
    spawn_key_reader(key_tx);
    let (job_tx, mut jobs_done) = mpsc::channel::<Event>(4);
    let mut hup = signal(SignalKind::hangup())?;
    let mut term = signal(SignalKind::terminate())?;
    let mut int = signal(SignalKind::interrupt())?;
    let mut ticker = tokio::time::interval(FRAME);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let (mut sim, mut source, handle) = match feed {
        Feed::Sim { sim, speed_up } => (Some((sim, speed_up)), None, None),
        Feed::Source { rx, handle } => (None, Some(rx), Some(handle)),
    };
    let mut task = OperatorTask::Rest;
    if let Some((s, _)) = sim.as_mut() {
        s.set_task(&task);
    }
    let mut batch = Vec::new();
    tracing::info!(source = %app.cfg.source_name, "tui started");
    while !app.should_quit {
        let now_s = || start.elapsed().as_secs_f64();
        tokio::select! {
            Some(ev) = keys.recv() => apply(&mut app, ev.into(), now_s()),
            Some(ev) = jobs_done.recv() => apply(&mut app, ev.into(), now_s()),
            Some(ev) = async {
                match source.as_mut() {
                    Some(rx) => rx.recv().await,
                    None => std::future::pending().await,
                }
            } => apply(&mut app, super::plug::source_event(ev).into(), now_s()),
            _ = hup.recv() => apply(&mut app, Msg::Shutdown("sighup"), now_s()),
            _ = term.recv() => apply(&mut app, Msg::Shutdown("sigterm"), now_s()),
            _ = int.recv() => apply(&mut app, Msg::Shutdown("sigint"), now_s()),
            _ = ticker.tick() => {
                let now = now_s();
                if let Some((s, speed_up)) = sim.as_mut() {
                    let wanted = app.operator_task();
                    if wanted != task {
                        task = wanted;
                        s.set_task(&task);
                    }
                    batch.clear();
                    s.advance_to(now * *speed_up, &mut batch);
                    if !batch.is_empty() {
                        apply(&mut app, Event::Samples(std::mem::take(&mut batch)).into(), now);
                    }
                    if let Some(ready) = s.ready_at_start()
                        && app.walk.operator_ready != Some(ready)
                    {
                        apply(&mut app, Event::OperatorReady(ready).into(), now);
                    }
                }
                if let Some(g) = gnss.as_mut() {
                    let truth = sim.as_ref().and_then(|(s, _)| s.truth());
                    for ev in g.poll(truth) {
                        apply(&mut app, ev.into(), now);
                    }
                }
                apply(&mut app, Event::Tick.into(), now);
                terminal.draw(|f| f.render_widget(&app, f.area()))?;
            }
        }
        dispatch_jobs(&mut app, &job_tx);
    }
    // The source stops before the session closes, so the lines it has rejected so far reach
    // `rejects.csv` ahead of the close.
    // Its last counts too: a status the channel had no room for is still the handle's.
    if let Some(h) = handle.as_ref()
        && let Event::Status(s) =
            super::plug::source_event(crate::io::source::SourceEvent::Status(h.stats()))
    {
        app.recorder.note_counts(&s);
    }
    drop(handle);
    if let Some(g) = gnss.as_mut() {
        g.close();
    }
    if let Err(e) = app.recorder.close() {
        tracing::error!(%e, "closing the session");
    }
    tracing::info!(samples = app.link.samples_total, "tui stopped");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_worker_runs_below_the_loop_and_the_loop_keeps_its_priority() {
        let loop_nice = rustix::process::getpriority_process(None).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        spawn_worker("test-job", move || {
            let own = rustix::process::getpriority_process(None).unwrap();
            // A thread the job starts (as the fit's parallel parts are) inherits it.
            let child = std::thread::spawn(|| rustix::process::getpriority_process(None).unwrap())
                .join()
                .unwrap();
            tx.send((own, child)).unwrap();
        })
        .unwrap()
        .join()
        .unwrap();
        let (own, child) = rx.recv().unwrap();
        let expected = (loop_nice + WORKER_NICE_STEPS).min(19);
        assert_eq!((own, child), (expected, expected));
        assert_eq!(
            rustix::process::getpriority_process(None).unwrap(),
            loop_nice
        );
    }
}
