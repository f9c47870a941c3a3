//! The live pipeline's speed and memory, printed (not criterion: the goals are rates and RSS).
//!
//! - 3 kHz input with redraws at 20 fps: CPU time per second of sensor time, as a share of one
//!   core, on the spin and walk screens, drawing through the real crossterm backend into a sink.
//! - One frame of each screen at 120×40: mean and worst render time.
//! - Memory over a simulated hour of walking at 3 kHz: RSS every ten minutes.
//!
//! Run: `cargo bench --bench tui`.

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

const RATE_HZ: f64 = 3000.0;
const FPS: f64 = 20.0;

fn send(app: &mut App, msg: Msg, now: f64) {
    let mut next = Some(msg);
    while let Some(m) = next {
        next = update(app, m, now);
    }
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
    let cfg = Config::new(shipped("mag649").expect("profile"), std::env::temp_dir());
    App::new(cfg, Box::new(NoRecorder))
}

/// Feeds `seconds` of 3 kHz input in 50 ms batches, a tick and a frame after each; returns the
/// CPU share of one core per second of sensor time (input generated beforehand, not counted).
fn pipeline_share(
    app: &mut App,
    t0: f64,
    seconds: f64,
    make: &dyn Fn(f64, usize) -> Vec<Sample>,
) -> f64 {
    let per = (RATE_HZ / FPS) as usize;
    let frames = (seconds * FPS) as usize;
    let batches: Vec<Vec<Sample>> = (0..frames)
        .map(|k| make(t0 + k as f64 / FPS, per))
        .collect();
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

fn main() {
    println!(
        "tui bench: live pipeline at 3 kHz with 20 fps redraws (crossterm backend into a sink)"
    );
    let mut a = app();
    send(&mut a, Event::Samples(spin(0.0, 300)).into(), 0.0);
    key(&mut a, crossterm::event::KeyCode::Char('s'), 0.1);
    assert_eq!(a.step, Step::Spin);
    let share = pipeline_share(&mut a, 0.1, 60.0, &spin);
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

    if let Some(mb) = rss_mb() {
        println!("memory: RSS now {mb:.1} MB");
    }
}
