//! Shared helpers of the TUI tests: drive the app with keys and time, draw it on a TestBackend.
#![allow(dead_code)]

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use fluxmap::Sample;
use fluxmap::tui::app::{App, Msg, update};
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::Recorder;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Applies a message and its follow-ups at time `now`.
pub fn send(app: &mut App, msg: Msg, now: f64) {
    let mut next = Some(msg);
    while let Some(m) = next {
        next = update(app, m, now);
    }
}

pub fn key(app: &mut App, code: KeyCode, now: f64) {
    send(
        app,
        Event::Key(KeyEvent::new(code, KeyModifiers::NONE)).into(),
        now,
    );
}

pub fn ch(app: &mut App, c: char, now: f64) {
    key(app, KeyCode::Char(c), now);
}

pub fn tick(app: &mut App, now: f64) {
    send(app, Event::Tick.into(), now);
}

pub fn samples(app: &mut App, batch: Vec<Sample>, now: f64) {
    send(app, Event::Samples(batch).into(), now);
}

/// The screen as text.
pub fn draw(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| f.render_widget(app, f.area())).expect("draw");
    format!("{}", t.backend())
}

/// True when no cell of the drawn screen carries a colour (what `NO_COLOR` asks for).
pub fn colourless(app: &App, w: u16, h: u16) -> bool {
    use ratatui::style::Color;
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| f.render_widget(app, f.area())).expect("draw");
    t.backend()
        .buffer()
        .content()
        .iter()
        .all(|c| c.fg == Color::Reset && c.bg == Color::Reset)
}

/// A held sensor: a fixed raw vector with a slow linear drift of |B| (nT/s) and no noise.
pub fn still(t0: f64, seconds: f64, rate_hz: f64, drift_nt_s: f64) -> Vec<Sample> {
    let n = (seconds * rate_hz).round() as usize;
    let dir: [f64; 3] = [0.4, 0.1, 0.91];
    let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 / rate_hz;
            let b = 48_000.0 + drift_nt_s * t;
            Sample::new(t, dir.map(|d| d / norm * b))
        })
        .collect()
}

/// What a session log received.
#[derive(Default, Debug)]
pub struct Log {
    pub samples: Vec<Sample>,
    pub events: Vec<(f64, String, String)>,
    pub flushes: u32,
}

/// A session log in memory, shared with the test.
pub struct MemoryRecorder {
    pub log: Rc<RefCell<Log>>,
    pub dir: PathBuf,
}

impl MemoryRecorder {
    pub fn new() -> (MemoryRecorder, Rc<RefCell<Log>>) {
        let log = Rc::new(RefCell::new(Log::default()));
        (
            MemoryRecorder {
                log: Rc::clone(&log),
                dir: PathBuf::from("/data/sessions/2026-12-13T07-00-00Z"),
            },
            log,
        )
    }
}

impl Recorder for MemoryRecorder {
    fn append(&mut self, s: &[Sample]) -> Result<(), String> {
        self.log.borrow_mut().samples.extend_from_slice(s);
        Ok(())
    }
    fn event(&mut self, t: f64, kind: &str, detail: &str) -> Result<(), String> {
        self.log
            .borrow_mut()
            .events
            .push((t, kind.to_string(), detail.to_string()));
        Ok(())
    }
    fn flush(&mut self) -> Result<(), String> {
        self.log.borrow_mut().flushes += 1;
        Ok(())
    }
    fn path(&self) -> Option<&Path> {
        Some(&self.dir)
    }
    fn samples_written(&self) -> u64 {
        self.log.borrow().samples.len() as u64
    }
}

/// A hand spin of a distorted sensor (offset, scale errors, 1° skew), deterministic: the
/// direction spirals about z at `deg_s` while its z goes from pole to pole and back every 120 s,
/// so about a minute covers the sphere.
pub fn spin(t0: f64, seconds: f64, rate_hz: f64, deg_s: f64) -> Vec<Sample> {
    let n = (seconds * rate_hz).round() as usize;
    let field = 48_000.0;
    let skew = 1.0f64.to_radians();
    let half_period_s = 60.0;
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 / rate_hz;
            let a = deg_s.to_radians() * t;
            let ph = (t % (2.0 * half_period_s)) / half_period_s;
            let z = if ph <= 1.0 {
                1.0 - 2.0 * ph
            } else {
                2.0 * ph - 3.0
            }
            .clamp(-1.0, 1.0);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let h = [r * a.cos(), r * a.sin(), z].map(|v| v * field);
            let raw = [
                1.004 * h[0] + 120.0 + noise(3 * i),
                0.997 * (h[1] + skew * h[0]) - 80.0 + noise(3 * i + 1),
                1.002 * h[2] + 45.0 + noise(3 * i + 2),
            ];
            Sample::new(t, raw)
        })
        .collect()
}

/// Feeds `seconds` of a spin in 0.1 s batches with a tick after each; returns the end time.
pub fn feed_spin(app: &mut App, t0: f64, seconds: f64, rate_hz: f64, deg_s: f64) -> f64 {
    let all = spin(t0, seconds, rate_hz, deg_s);
    let per = (rate_hz * 0.1).round().max(1.0) as usize;
    let mut now = t0;
    for chunk in all.chunks(per) {
        samples(app, chunk.to_vec(), now);
        now += 0.1;
        tick(app, now);
    }
    now
}

/// Deterministic noise, uniform in ±0.5 nT (a Weyl sequence: no generator state to carry).
pub fn noise(i: usize) -> f64 {
    let x = (i as f64 * 0.754_877_666_246_692_8).fract();
    x - 0.5
}
