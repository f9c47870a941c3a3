//! The live pipeline's speed and memory, printed (not criterion: the goals are rates and RSS).
//!
//! - 3 kHz input with redraws at 20 fps: CPU time per second of sensor time, as a share of one
//!   core, on the spin and walk screens, drawing through the real crossterm backend into a sink.
//! - One frame of each screen at 120×40: mean and worst render time.
//! - Memory over a simulated hour of walking at 3 kHz: RSS every ten minutes.
//!
//! - A simulated day (8 h at 3 kHz, `FLUXMAP_BENCH_HOURS` to change), into a real session on
//!   disk: per hour the RSS, the session's growth, the loop thread's CPU per finished strip (all
//!   updates of the hour over its strips, and the update that put a strip on the map), and the
//!   wall and CPU time of a 120×40 frame drawn into a TestBackend each simulated second; then
//!   the frames while the final fit (at the start) and the map's last build (a rebuild of the
//!   whole day, at the end) run on a worker. Accelerated: the app's update loop is driven with
//!   the simulator's samples in 50 ms batches as fast as it goes (no sleeping).
//!
//! - A resume at the end of a simulated day (`-- --resume`, `FLUXMAP_BENCH_HOURS` to change):
//!   a day walked into a session on disk, quit, then in a fresh process the session read back
//!   and the walk rebuilt (the replay streams the file into the live survey): the time of the
//!   read and of the replay, the strips rebuilt, RSS and max RSS (goal ≤ 150 MB).
//!
//! Run: `cargo bench --bench tui` (the day alone: `cargo bench --bench tui -- --day`; the
//! resume: `cargo bench --bench tui -- --resume`, with `--map` also `fluxmap map SESSION_DIR`
//! of the walked day, streamed and held). Big files go under `$TMPDIR`.

use fluxmap::Sample;
use fluxmap::io::profiles::shipped;
use fluxmap::tui::app::{App, Config, Msg, Step, update};
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::NoRecorder;
use ratatui::backend::CrosstermBackend;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::Widget;
use ratatui::{Terminal, TerminalOptions, Viewport};
use std::time::{Duration, Instant};

#[path = "support/session_files.rs"]
mod session_files;
#[path = "support/timed.rs"]
mod timed;
#[path = "support/tui_resume.rs"]
mod tui_resume;
use session_files::{dir_bytes, print_session_files};
use tui_resume::{resume_day, resume_from};

const RATE_HZ: f64 = 3000.0;
const FPS: f64 = 20.0;

/// Applies a message; the jobs it queues run at once (as a worker would, only sooner).
fn send(app: &mut App, msg: Msg, now: f64) {
    send_keeping_jobs(app, msg, now);
    while !app.jobs.is_empty() {
        for job in std::mem::take(&mut app.jobs) {
            send_keeping_jobs(app, Event::JobDone(job.run()).into(), now);
        }
    }
}

fn send_keeping_jobs(app: &mut App, msg: Msg, now: f64) {
    let mut next = Some(msg);
    while let Some(m) = next {
        next = update(app, m, now);
    }
}

/// Runs the queued jobs on a worker thread while frames of `app` are drawn into a 120×40
/// TestBackend every 5 ms (the loop goes on); returns each frame's wall and thread CPU time, ms,
/// then hands the outcomes to the app. The worker is started as the TUI starts its workers
/// (below the loop's priority).
fn frames_while_job_runs(app: &mut App, now: f64) -> (Vec<f64>, Vec<f64>) {
    frames_while_job_runs_at(app, now, true)
}

/// [`frames_while_job_runs`], the worker below the loop's priority or (`lowered` false, the
/// baseline `--jobs` compares with) at it.
fn frames_while_job_runs_at(app: &mut App, now: f64, lowered: bool) -> (Vec<f64>, Vec<f64>) {
    let jobs = std::mem::take(&mut app.jobs);
    let (tx, rx) = std::sync::mpsc::channel();
    let work = move || {
        for job in jobs {
            let _ = tx.send(job.run());
        }
    };
    let worker = if lowered {
        fluxmap::tui::run::spawn_worker("job", work).expect("a worker thread")
    } else {
        std::thread::spawn(work)
    };
    let mut term = Terminal::new(ratatui::backend::TestBackend::new(120, 40)).expect("terminal");
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    while !worker.is_finished() || wall.len() < 20 {
        let (s, c) = (Instant::now(), thread_cpu_s());
        term.draw(|f| f.render_widget(&*app, f.area()))
            .expect("draw");
        cpu.push((thread_cpu_s() - c) * 1e3);
        wall.push(s.elapsed().as_secs_f64() * 1e3);
        send_keeping_jobs(app, Event::Tick.into(), now);
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = worker.join();
    let done: Vec<_> = rx.try_iter().collect();
    for d in done {
        send(app, Event::JobDone(d).into(), now);
    }
    (wall, cpu)
}

fn vm_hwm_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn key(app: &mut App, c: crossterm::event::KeyCode, now: f64) {
    let k = crossterm::event::KeyEvent::new(c, crossterm::event::KeyModifiers::NONE);
    send(app, Event::Key(k).into(), now);
}

/// A spinning, slightly distorted sensor (as in the TUI tests).
fn spin(t0: f64, n: usize) -> Vec<Sample> {
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 / RATE_HZ;
            let a = 60f64.to_radians() * t;
            let ph = (t % 120.0) / 60.0;
            let z = if ph <= 1.0 {
                1.0 - 2.0 * ph
            } else {
                2.0 * ph - 3.0
            }
            .clamp(-1.0, 1.0);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let h = [r * a.cos(), r * a.sin(), z].map(|v| v * 48_000.0);
            Sample::new(
                t,
                [
                    1.004 * h[0] + 120.0,
                    0.997 * h[1] - 80.0,
                    1.002 * h[2] + 45.0,
                ],
            )
        })
        .collect()
}

/// CPU time of this process so far (user + system), from /proc/self/stat.
fn cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    // USER_HZ is 100 on Linux.
    Some(Duration::from_millis(ticks * 10))
}

fn rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn app() -> App {
    let cfg = Config::new(
        shipped("mag649").expect("profile"),
        std::env::temp_dir(),
        fluxmap::tui::plug::adapters(),
    );
    App::new(cfg, Box::new(NoRecorder))
}

/// Feeds `seconds` of 3 kHz input in 50 ms batches, a tick and a frame after each; returns the
/// CPU share of one core per second of sensor time (input generated beforehand, not counted).
fn pipeline_share(app: &mut App, t0: f64, batches: Vec<Vec<Sample>>) -> f64 {
    let frames = batches.len();
    let seconds = frames as f64 / FPS;
    let mut term = Terminal::with_options(
        CrosstermBackend::new(std::io::sink()),
        TerminalOptions {
            viewport: Viewport::Fixed(Rect::new(0, 0, 120, 40)),
        },
    )
    .expect("terminal");
    let cpu0 = cpu_time();
    let wall0 = Instant::now();
    for (k, b) in batches.into_iter().enumerate() {
        let now = t0 + k as f64 / FPS;
        send(app, Event::Samples(b).into(), now);
        send(app, Event::Tick.into(), now);
        term.draw(|f| f.render_widget(&*app, f.area()))
            .expect("draw");
    }
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_time()) {
        (Some(a), Some(b)) => (b - a).as_secs_f64(),
        _ => wall,
    };
    println!(
        "  {:?}: {seconds:.0} s of 3 kHz input, {frames} frames: cpu {cpu:.3} s, wall {wall:.3} s → {:.1} % of one core",
        app.step,
        100.0 * cpu / seconds
    );
    cpu / seconds
}

fn frame_times(app: &App, label: &str) {
    let area = Rect::new(0, 0, 120, 40);
    let mut buf = Buffer::empty(area);
    let n = 1000;
    let mut times: Vec<f64> = (0..n)
        .map(|_| {
            buf.reset();
            let s = Instant::now();
            app.render(area, &mut buf);
            s.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / n as f64;
    println!(
        "  {label:<14} 120×40 frame: mean {mean:>7.1} µs, median {:>7.1} µs, p99 {:>7.1} µs, max {:>7.1} µs",
        times[n / 2],
        times[n * 99 / 100],
        times[n - 1]
    );
}

/// A 3 kHz simulated sensor walking a plan (the simulated operator), pre-generated in frames.
fn walk_frames(
    sim: &mut fluxmap::tui::plug::SimOperator,
    t0: f64,
    seconds: f64,
) -> Vec<Vec<Sample>> {
    use fluxmap::tui::ports::Simulator;
    (1..=(seconds * FPS) as usize)
        .map(|k| {
            let mut b = Vec::new();
            sim.advance_to(t0 + k as f64 / FPS, &mut b);
            b
        })
        .collect()
}

fn enter_key() -> Event {
    Event::Key(crossterm::event::KeyEvent::new(
        crossterm::event::KeyCode::Enter,
        crossterm::event::KeyModifiers::NONE,
    ))
}

/// `--jobs`: frames drawn while the final fit runs on a worker, the worker at the loop's
/// priority and below it, in turn over several rounds (so a busy spell of the shared machine
/// falls on both): the fit splits its work over every core, as it does on a field laptop.
fn jobs_in_turn() {
    let rounds: usize = std::env::var("FLUXMAP_BENCH_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    println!(
        "frames while the final fit runs on a worker ({} cores), {rounds} rounds in turn:",
        std::thread::available_parallelism().map_or(1, |c| c.get())
    );
    let mut all = [(Vec::new(), Vec::new()), (Vec::new(), Vec::new())];
    for _ in 0..rounds {
        for (k, lowered) in [false, true].into_iter().enumerate() {
            let (mut round, _, t) = spin_ready_app(Box::new(fluxmap::tui::ports::NoRecorder));
            send_keeping_jobs(&mut round, enter_key().into(), t);
            let (w, c) = frames_while_job_runs_at(&mut round, t, lowered);
            all[k].0.extend(w);
            all[k].1.extend(c);
        }
    }
    for (k, name) in ["at the loop's priority", "below it (the TUI's)"]
        .iter()
        .enumerate()
    {
        let (w, c) = (all[k].0.clone(), all[k].1.clone());
        let n = w.len();
        let ((w50, w99), (c50, c99)) = (p50_p99(w), p50_p99(c));
        println!(
            "  worker {name}: {n} frames: wall p50 {w50:.2} ms p99 {w99:.2} ms, CPU p50 {c50:.2} ms p99 {c99:.2} ms"
        );
    }
}

/// An app whose simulated spin is ready for the final fit, its simulator, and the time they
/// stand at.
fn spin_ready_app(
    recorder: Box<dyn fluxmap::tui::ports::Recorder>,
) -> (App, fluxmap::tui::plug::SimOperator, f64) {
    use fluxmap::tui::ports::Simulator;
    let profile = shipped("mag649").expect("profile");
    let mut sim = fluxmap::tui::plug::SimOperator::new(&profile, 3);
    let mut a = App::new(
        Config::new(
            profile,
            std::env::temp_dir(),
            fluxmap::tui::plug::adapters(),
        ),
        recorder,
    );
    let mut b = Vec::new();
    sim.advance_to(1.0, &mut b);
    send(&mut a, Event::Samples(std::mem::take(&mut b)).into(), 1.0);
    key(&mut a, crossterm::event::KeyCode::Char('s'), 1.0);
    sim.set_task(&a.operator_task());
    let mut t = 1.0;
    while !a.spin_ready() && t < 400.0 {
        t += 0.5;
        sim.advance_to(t, &mut b);
        send(&mut a, Event::Samples(std::mem::take(&mut b)).into(), t);
        send(&mut a, Event::Tick.into(), t);
    }
    (a, sim, t)
}

/// A real session on disk in `dir`, on the simulator, as the TUI opens one.
fn bench_session(dir: &std::path::Path) -> fluxmap::tui::plug::OpenedSession {
    let profile = shipped("mag649").expect("profile");
    fluxmap::tui::plug::open_session(dir, "mag649", &profile, "bench", "sim", None, None)
        .expect("session")
}

/// The example site's plan with `strips` strips of 100 m.
fn strips_of_100_m(strips: usize) -> fluxmap::tui::ports::PlanForm {
    fluxmap::tui::ports::PlanForm {
        plan: fluxmap::survey::plan::Plan {
            strips,
            length_m: Some(100.0),
            ..fluxmap::survey::plan::Plan::example_site()
        },
        ..fluxmap::tui::ports::PlanForm::default()
    }
}

/// An app on the walk screen with a calibration from a real (simulated) spin.
fn walking_app(
    form: fluxmap::tui::ports::PlanForm,
    recorder: Box<dyn fluxmap::tui::ports::Recorder>,
) -> (App, fluxmap::tui::plug::SimOperator, f64) {
    use fluxmap::tui::ports::Simulator;
    let (mut a, mut sim, mut t) = spin_ready_app(recorder);
    let mut b = Vec::new();
    send_keeping_jobs(&mut a, enter_key().into(), t);
    let (wall_ms, cpu_ms) = frames_while_job_runs(&mut a, t);
    let (n, (w50, w99), (c50, c99)) = (wall_ms.len(), p50_p99(wall_ms), p50_p99(cpu_ms));
    println!(
        "  while the final fit runs: {n} frames 120×40 (TestBackend): wall p50 {w50:.2} ms p99 {w99:.2} ms, CPU p50 {c50:.2} ms p99 {c99:.2} ms (goal p99 ≤ 16 ms: {})",
        if w99 <= 16.0 { "met" } else { "NOT met" }
    );
    key(&mut a, crossterm::event::KeyCode::Enter, t);
    sim.set_task(&a.operator_task());
    t += 5.0;
    sim.advance_to(t, &mut b);
    send(&mut a, Event::Samples(std::mem::take(&mut b)).into(), t);
    a.setup = form;
    key(&mut a, crossterm::event::KeyCode::Enter, t);
    assert_eq!(a.step, Step::Walk, "walk screen");
    sim.set_task(&a.operator_task());
    (a, sim, t)
}

fn main() {
    if std::env::args().any(|a| a == "--hour") {
        hour();
        return;
    }
    if std::env::args().any(|a| a == "--day") {
        day();
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--resume-from") {
        let dir = args.get(i + 1).expect("--resume-from DIR");
        resume_from(std::path::Path::new(dir));
        return;
    }
    if args.iter().any(|a| a == "--resume") {
        resume_day();
        return;
    }
    if args.iter().any(|a| a == "--jobs") {
        jobs_in_turn();
        return;
    }
    println!(
        "tui bench: live pipeline at 3 kHz with 20 fps redraws (crossterm backend into a sink)"
    );
    let mut a = app();
    send(&mut a, Event::Samples(spin(0.0, 300)).into(), 0.0);
    key(&mut a, crossterm::event::KeyCode::Char('s'), 0.1);
    assert_eq!(a.step, Step::Spin);
    let per = (RATE_HZ / FPS) as usize;
    let batches = (0..(60.0 * FPS) as usize)
        .map(|k| spin(0.1 + k as f64 / FPS, per))
        .collect();
    let share = pipeline_share(&mut a, 0.1, batches);
    println!(
        "  goal < 10 % of one core: {}",
        if share < 0.10 { "met" } else { "NOT met" }
    );

    println!("frame render times");
    frame_times(&a, "spin");
    let mut w = app();
    send(&mut w, Event::Samples(spin(0.0, 3000 * 70)).into(), 0.0);
    frame_times(&w, "warm-up");
    key(&mut a, crossterm::event::KeyCode::Enter, 61.0);
    frame_times(&a, "review");
    key(&mut a, crossterm::event::KeyCode::Enter, 62.0);
    frame_times(&a, "survey setup");

    // The walk screen at 3 kHz: the strip tracker, the map re-gridded as strips finish.
    let (mut w, mut sim, t0) = walking_app(
        fluxmap::tui::ports::PlanForm::default(),
        Box::new(NoRecorder),
    );
    let frames = walk_frames(&mut sim, t0, 120.0);
    let share = pipeline_share(&mut w, t0, frames);
    println!(
        "  goal < 10 % of one core: {}",
        if share < 0.10 { "met" } else { "NOT met" }
    );
    frame_times(&w, "walk");
    key(&mut w, crossterm::event::KeyCode::Enter, t0 + 121.0);
    frame_times(&w, "map");

    // The hour runs in a fresh process of this bench, so its RSS is the pipeline's alone.
    let exe = std::env::current_exe().expect("bench executable");
    let status = std::process::Command::new(exe).arg("--hour").status();
    if !status.as_ref().is_ok_and(|s| s.success()) {
        println!("  the hour run failed: {status:?}");
    }
    let exe = std::env::current_exe().expect("bench executable");
    let status = std::process::Command::new(exe).arg("--day").status();
    if !status.as_ref().is_ok_and(|s| s.success()) {
        println!("  the day run failed: {status:?}");
    }
}

/// CPU time of the calling thread (user + system), s: what a frame or an update cost, however
/// loaded the machine (wall time there includes waiting for a core).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the one given.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The (p50, p99) of some values (NaN when there are none).
fn p50_p99(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    (v[n / 2], v[(n * 99 / 100).min(n - 1)])
}

/// What one hour of the day measured.
#[derive(Default)]
struct HourFigures {
    /// Thread CPU of each update that put newly finished strips on the map, per strip, s.
    mapping_cpu: Vec<f64>,
    /// Thread CPU of all updates in the hour, s, and the strips finished in it.
    update_cpu: f64,
    strips: usize,
    /// Each frame drawn: wall and thread CPU, s.
    frame_wall: Vec<f64>,
    frame_cpu: Vec<f64>,
}

/// A day of walking at 3 kHz into a real session on disk, accelerated (see the top).
fn day() {
    let hours = bench_hours();
    println!(
        "a simulated day: {hours} h of walking at 3 kHz (strips of 100 m), session on disk; accelerated: \
         50 ms batches through the app's update as fast as it goes, a 120×40 frame (TestBackend) \
         each simulated second; CPU = the loop thread's own (CLOCK_THREAD_CPUTIME_ID)"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let opened = bench_session(dir.path());
    let form = strips_of_100_m(40 * hours + 10);
    let (mut h, mut sim, t0) = walking_app(form, Box::new(opened.recorder));
    let mut term = Terminal::new(ratatui::backend::TestBackend::new(120, 40)).expect("terminal");
    let mut samples_fed = 0usize;
    let cpu0 = cpu_time();
    let wall = Instant::now();
    let frames_per_hour = (3600.0 * FPS) as usize;
    let mut figures: Vec<HourFigures> = (0..hours).map(|_| HourFigures::default()).collect();
    let mut gridded_strips = h.walk.progress.strips_done;
    let mut strips_at_hour = gridded_strips;
    let mut session_at_hour = dir_bytes(dir.path());
    let mut samples_before_hour = samples_fed;
    let mut worst_hour_mb = 0.0f64;
    println!(
        "  hour   samples  strips  RSS MB  session MB/h  B/sample  update CPU/strip ms  mapping CPU/strip µs p50 (mean)  frame wall p50/p99 ms  frame CPU p50/p99 ms"
    );
    for k in 1..=hours * frames_per_hour {
        use fluxmap::tui::ports::Simulator;
        let hour = (k - 1) / frames_per_hour;
        let now = t0 + k as f64 / FPS;
        let mut b = Vec::new();
        sim.advance_to(now, &mut b);
        samples_fed += b.len();
        let c = thread_cpu_s();
        send(&mut h, Event::Samples(b).into(), now);
        send(&mut h, Event::Tick.into(), now);
        let took = thread_cpu_s() - c;
        let f = &mut figures[hour];
        f.update_cpu += took;
        let on_map = h.walk.progress.strips_done;
        if h.walk.last_regrid_at == Some(now) && on_map > gridded_strips {
            f.mapping_cpu.push(took / (on_map - gridded_strips) as f64);
            gridded_strips = on_map;
        }
        if k % FPS as usize == 0 {
            let (w, c) = (Instant::now(), thread_cpu_s());
            term.draw(|fr| fr.render_widget(&h, fr.area()))
                .expect("draw");
            f.frame_cpu.push(thread_cpu_s() - c);
            f.frame_wall.push(w.elapsed().as_secs_f64());
        }
        if k % frames_per_hour == 0 {
            let done = h.walk.progress.strips_done;
            f.strips = done - strips_at_hour;
            strips_at_hour = done;
            let session = dir_bytes(dir.path());
            let session_mb = (session - session_at_hour) as f64 / 1e6;
            session_at_hour = session;
            let samples_at_hour = std::mem::replace(&mut samples_before_hour, samples_fed);
            worst_hour_mb = worst_hour_mb.max(session_mb);
            let (m50, _) = p50_p99(f.mapping_cpu.clone());
            let m_mean = f.mapping_cpu.iter().sum::<f64>() / f.mapping_cpu.len().max(1) as f64;
            let (fw50, fw99) = p50_p99(f.frame_wall.clone());
            let (fc50, fc99) = p50_p99(f.frame_cpu.clone());
            println!(
                "  {:>4} {:>9} {:>7} {:>7.1} {:>13.1} {:>9.2} {:>20.2} {:>17.0} ({:>6.0}) {:>15.2}/{:<6.2} {:>13.2}/{:<6.2}",
                hour + 1,
                samples_fed,
                done,
                rss_mb().unwrap_or(f64::NAN),
                session_mb,
                session_mb * 1e6 / (samples_fed - samples_at_hour).max(1) as f64,
                1e3 * f.update_cpu / f.strips.max(1) as f64,
                1e6 * m50,
                1e6 * m_mean,
                1e3 * fw50,
                1e3 * fw99,
                1e3 * fc50,
                1e3 * fc99,
            );
        }
    }
    let ratio = |g: &dyn Fn(&HourFigures) -> f64| g(&figures[hours - 1]) / g(&figures[0]);
    let per_strip = |f: &HourFigures| f.update_cpu / f.strips.max(1) as f64;
    let mapping = |f: &HourFigures| p50_p99(f.mapping_cpu.clone()).0;
    let (r_update, r_map) = (ratio(&per_strip), ratio(&mapping));
    println!(
        "  work per finished strip, hour {hours} / hour 1: update CPU per strip {r_update:.2}, CPU of the update that maps a strip (p50) {r_map:.2} (goal ≤ 1.5: {})",
        if r_update <= 1.5 && r_map <= 1.5 {
            "met"
        } else {
            "NOT met"
        }
    );
    // The walk's end: the map's last build on a worker while frames are drawn.
    let now = t0 + (hours * frames_per_hour) as f64 / FPS;
    h.walk.last_regrid_at = Some(f64::INFINITY);
    let enter = Event::Key(crossterm::event::KeyEvent::new(
        crossterm::event::KeyCode::Enter,
        crossterm::event::KeyModifiers::NONE,
    ));
    // Strips finished since the last regrid would be all the build has to do: a rebuild of the
    // whole day (as after an undo) is the worst case, so the last strip is undone first.
    key(&mut h, crossterm::event::KeyCode::Char('u'), now);
    key(&mut h, crossterm::event::KeyCode::Char('y'), now);
    send_keeping_jobs(&mut h, enter.into(), now);
    let queued = h.jobs.len();
    let s = Instant::now();
    let (wall_ms, cpu_ms) = frames_while_job_runs(&mut h, now);
    let took = s.elapsed().as_secs_f64();
    let (n, (w50, w99), (c50, c99)) = (wall_ms.len(), p50_p99(wall_ms), p50_p99(cpu_ms));
    println!(
        "  while the map's last build runs ({queued} job, a rebuild of {} strips, {took:.2} s): {n} frames: wall p50 {w50:.2} ms p99 {w99:.2} ms, CPU p50 {c50:.2} ms p99 {c99:.2} ms (goal p99 ≤ 16 ms: {})",
        h.walk.progress.strips_done,
        if w99 <= 16.0 { "met" } else { "NOT met" }
    );
    let _ = h.recorder.close();
    let cpu = match (cpu0, cpu_time()) {
        (Some(a), Some(b)) => (b - a).as_secs_f64(),
        _ => f64::NAN,
    };
    let hwm = vm_hwm_mb().unwrap_or(f64::NAN);
    let rss = rss_mb().unwrap_or(f64::NAN);
    let session = dir_bytes(dir.path()) as f64 / 1e6;
    if let Some(session_dir) = h.recorder.path() {
        print_session_files(session_dir);
    }
    println!(
        "  RSS at the end {rss:.1} MB (goal ≤ 150 MB: {}), max RSS (VmHWM) {hwm:.1} MB; session {session:.0} MB ({:.0} MB/h, the worst hour {worst_hour_mb:.1} MB, goal ≤ 450 every hour: {}); {samples_fed} samples, process cpu {cpu:.0} s, wall {:.0} s",
        if rss <= 150.0 { "met" } else { "NOT met" },
        session / hours as f64,
        if worst_hour_mb <= 450.0 {
            "met"
        } else {
            "NOT met"
        },
        wall.elapsed().as_secs_f64()
    );
}

/// An hour of walking at 3 kHz into a real session on disk: RSS every ten simulated minutes.
fn hour() {
    println!(
        "memory over a simulated hour of walking at 3 kHz (36 strips of 100 m), session on disk"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let opened = bench_session(dir.path());
    let rec = Box::new(opened.recorder);
    let form = strips_of_100_m(36);
    let (mut h, mut sim, t0) = walking_app(form, rec);
    let area = Rect::new(0, 0, 120, 40);
    let mut buf = Buffer::empty(area);
    let mut samples_fed = 0usize;
    let mut worst_rss = 0.0f64;
    let start_rss = rss_mb().unwrap_or(0.0);
    let wall = Instant::now();
    let hour_frames = (3600.0 * FPS) as usize;
    for k in 1..=hour_frames {
        use fluxmap::tui::ports::Simulator;
        let now = t0 + k as f64 / FPS;
        let mut b = Vec::new();
        sim.advance_to(now, &mut b);
        samples_fed += b.len();
        send(&mut h, Event::Samples(b).into(), now);
        send(&mut h, Event::Tick.into(), now);
        buf.reset();
        (&h).render(area, &mut buf);
        if k % (600 * FPS as usize) == 0 {
            let rss = rss_mb().unwrap_or(f64::NAN);
            worst_rss = worst_rss.max(rss);
            println!(
                "  t = {:>4.0} min: {:>9} samples, strips {:>2}, RSS {rss:6.1} MB",
                (k as f64 / FPS) / 60.0,
                samples_fed,
                h.walk.progress.strips_done
            );
        }
    }
    let _ = h.recorder.close();
    println!(
        "  RSS at the start of the hour {start_rss:.1} MB, highest {worst_rss:.1} MB (goal < 100 MB: {}); {:.0} s wall",
        if worst_rss < 100.0 { "met" } else { "NOT met" },
        wall.elapsed().as_secs_f64()
    );
}

/// Hours the day runs (`FLUXMAP_BENCH_HOURS`, 8 unless said).
fn bench_hours() -> usize {
    std::env::var("FLUXMAP_BENCH_HOURS")
        .ok()
        .and_then(|h| h.parse().ok())
        .unwrap_or(8)
        .max(1)
}
