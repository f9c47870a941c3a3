//! Shared helpers of the TUI tests: drive the app with keys and time, draw it on a TestBackend.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use fluxmap::Sample;
use fluxmap::tui::app::{App, Msg, update};
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::{DiskRoom, EventKind, RecordError, Recorder};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

pub use super::spin::{noise, spin, still};

/// Applies a message and its follow-ups at time `now`, and runs the jobs it queued at once
/// (as a worker that is never slow), their outcomes applied at `now` too.
pub fn send(app: &mut App, msg: Msg, now: f64) {
    send_keeping_jobs(app, msg, now);
    run_jobs(app, now);
}

/// Runs the jobs queued in `app.jobs` (a worker done with them), their outcomes applied at
/// `now`, with the jobs those queue.
pub fn run_jobs(app: &mut App, now: f64) {
    while !app.jobs.is_empty() {
        for job in std::mem::take(&mut app.jobs) {
            send_keeping_jobs(app, Event::JobDone(job.run()).into(), now);
        }
    }
}

/// Applies a message and its follow-ups at time `now`; the jobs it queues stay in `app.jobs`
/// (a worker still busy with them).
pub fn send_keeping_jobs(app: &mut App, msg: Msg, now: f64) {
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

/// What a session log received.
#[derive(Default, Debug)]
pub struct Log {
    pub samples: Vec<Sample>,
    pub events: Vec<(f64, String, String)>,
    pub flushes: u32,
    /// The rates noted for the session's description (rate, measured).
    pub rates: Vec<(f64, bool)>,
}

/// A session log in memory, shared with the test.
pub struct MemoryRecorder {
    pub log: Rc<RefCell<Log>>,
    pub dir: PathBuf,
    /// The room the status bar is told is left on the disk.
    pub disk: Option<DiskRoom>,
}

impl MemoryRecorder {
    pub fn new() -> (MemoryRecorder, Rc<RefCell<Log>>) {
        let log = Rc::new(RefCell::new(Log::default()));
        (
            MemoryRecorder {
                log: Rc::clone(&log),
                dir: PathBuf::from("/data/sessions/2026-12-13T07-00-00Z"),
                disk: None,
            },
            log,
        )
    }
}

impl Recorder for MemoryRecorder {
    fn append(&mut self, s: &[Sample]) -> Result<(), RecordError> {
        self.log.borrow_mut().samples.extend_from_slice(s);
        Ok(())
    }
    fn event(&mut self, t: f64, kind: EventKind, detail: &str) -> Result<(), RecordError> {
        self.log
            .borrow_mut()
            .events
            .push((t, kind.to_string(), detail.to_string()));
        Ok(())
    }
    fn flush(&mut self) -> Result<(), RecordError> {
        self.log.borrow_mut().flushes += 1;
        Ok(())
    }
    fn path(&self) -> Option<&Path> {
        Some(&self.dir)
    }
    fn samples_written(&self) -> u64 {
        self.log.borrow().samples.len() as u64
    }
    fn note_rate(&mut self, rate_hz: f64, measured: bool) {
        self.log.borrow_mut().rates.push((rate_hz, measured));
    }
    fn disk(&self) -> Option<DiskRoom> {
        self.disk
    }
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

/// Where the review saved the calibration it accepted (panics if it has not saved one).
pub fn saved_profile(app: &App) -> PathBuf {
    app.review
        .as_ref()
        .expect("a review")
        .saved
        .clone()
        .expect("a save")
        .expect("saved")
}

/// Any widget drawn alone, as text (the start offers are drawn before the app exists).
pub fn draw_widget<W>(widget: W, w: u16, h: u16) -> String
where
    W: ratatui::widgets::Widget,
{
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| f.render_widget(widget, f.area())).expect("draw");
    format!("{}", t.backend())
}

/// True when no cell of the widget drawn alone carries a colour.
pub fn widget_colourless<W>(widget: W, w: u16, h: u16) -> bool
where
    W: ratatui::widgets::Widget,
{
    use ratatui::style::Color;
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| f.render_widget(widget, f.area())).expect("draw");
    t.backend()
        .buffer()
        .content()
        .iter()
        .all(|c| c.fg == Color::Reset && c.bg == Color::Reset)
}

/// The words of a drawn screen (as `draw` returns it) in reading order, one space between
/// them: a sentence wrapped over rows reads as one (the rows' quotes taken off).
pub fn screen_words(screen: &str) -> String {
    screen
        .lines()
        .flat_map(|l| l.trim_matches('"').split_whitespace())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Rows of a drawn screen (as `draw` returns it) where text runs into the right edge mid-word:
/// the last column inside any border holds a letter or digit and so does the one before it, so a
/// sentence was cut where it could have wrapped. The status bar (the last row), which
/// shortens a path on purpose, is left out.
pub fn cut_rows(screen: &str) -> Vec<String> {
    let rows: Vec<Vec<char>> = screen
        .lines()
        .filter(|l| l.starts_with('"'))
        .map(|l| l.trim_matches('"').chars().collect())
        .collect();
    let n = rows.len();
    rows.iter()
        .take(n.saturating_sub(1))
        .filter(|r| {
            let mut end = r.len();
            while end > 0 && matches!(r[end - 1], '│' | '|' | '▏' | '┐' | '┘' | '┤') {
                end -= 1;
            }
            end >= 2 && r[end - 1].is_alphanumeric() && r[end - 2].is_alphanumeric()
        })
        .map(|r| r.iter().collect())
        .collect()
}

/// Draws `app` at 80×24 and 120×40 and fails naming the rows cut mid-word.
pub fn assert_no_cut_words(app: &App, what: &str) {
    for (w, h) in [(80, 24), (120, 40)] {
        let screen = draw(app, w, h);
        let cut = cut_rows(&screen);
        assert!(
            cut.is_empty(),
            "{what} at {w}x{h}: text cut at the edge:\n{}",
            cut.join("\n")
        );
    }
}

/// Targets within this of each other are the same target, m (the acceptance: a survey gives
/// the same targets as headless `map` on the same recording within 0.25 m).
pub const SAME_TARGET_M: f64 = 0.25;

/// The session in `dir` mapped again by `fluxmap COMMAND SESSION_DIR --json` (`map` or
/// `grid`): the report and its targets (x, y), m.
pub fn remapped(command: &str, dir: &Path) -> (serde_json::Value, Vec<(f64, f64)>) {
    remapped_with(command, dir, &[])
}

/// [`remapped`] with more arguments (`--bounded`, `--in-memory`).
pub fn remapped_with(
    command: &str,
    dir: &Path,
    more: &[&str],
) -> (serde_json::Value, Vec<(f64, f64)>) {
    let mut args = vec![command.as_ref(), dir.as_os_str(), "--json".as_ref()];
    args.extend(more.iter().map(|m| std::ffi::OsStr::new(*m)));
    let o = super::cmd::run(&args);
    assert!(o.status.success(), "{}", super::cmd::text(&o));
    let report = super::cmd::json(&o);
    let targets = report["targets"]
        .as_array()
        .map(|ts| {
            ts.iter()
                .filter_map(|t| Some((t["x"].as_f64()?, t["y"].as_f64()?)))
                .collect()
        })
        .unwrap_or_default();
    (report, targets)
}

/// The targets of `targets.csv` the TUI exported into the session `dir` (x, y), m.
pub fn exported_targets(dir: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("targets.csv")).expect("targets.csv");
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',').map(|v| v.trim().parse::<f64>());
            Some((f.next()?.ok()?, f.next()?.ok()?))
        })
        .collect()
}

/// How two target lists disagree: a different count, or a target of either with none of the
/// other within [`SAME_TARGET_M`]. Empty when they are the same targets.
pub fn target_disagreements(tui: &[(f64, f64)], remap: &[(f64, f64)]) -> Vec<String> {
    let nearest = |p: (f64, f64), among: &[(f64, f64)]| {
        among
            .iter()
            .map(|q| ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min)
    };
    let mut out = Vec::new();
    if tui.len() != remap.len() {
        out.push(format!(
            "the TUI found {} targets, the re-map {}",
            tui.len(),
            remap.len()
        ));
    }
    for (what, from, other) in [("TUI", tui, remap), ("re-map", remap, tui)] {
        for &p in from {
            let d = nearest(p, other);
            if d > SAME_TARGET_M {
                out.push(format!(
                    "the {what}'s target ({:.2}, {:.2}) has none of the other within {d:.2} m",
                    p.0, p.1
                ));
            }
        }
    }
    out
}

/// The three renderings every new screen, banner and dialog is snapshotted in: colour,
/// `NO_COLOR` and ASCII-only (`--ascii` or a locale without UTF-8, on a colour terminal).
pub const THEMES: [(&str, fluxmap::tui::theme::Theme); 3] = [
    ("colour", fluxmap::tui::theme::Theme::COLOR),
    ("mono", fluxmap::tui::theme::Theme::MONO),
    (
        "ascii",
        fluxmap::tui::theme::Theme {
            ascii: true,
            ..fluxmap::tui::theme::Theme::COLOR
        },
    ),
];

/// The two sizes every screen is checked at: the smallest supported and a common one.
pub const SIZES: [(u16, u16); 2] = [(80, 24), (120, 40)];

/// How a drawn buffer breaks its theme's promise: a colour on a `NO_COLOR` render, no colour
/// at all on a colour one, a byte ≥ 0x80 on an ASCII-only one, text cut mid-word at the edge.
/// Empty when it keeps it.
fn theme_faults(
    theme: fluxmap::tui::theme::Theme,
    buffer: &ratatui::buffer::Buffer,
    screen: &str,
) -> Vec<String> {
    use ratatui::style::Color;
    let coloured = buffer
        .content()
        .iter()
        .filter(|c| c.fg != Color::Reset || c.bg != Color::Reset)
        .count();
    let mut out = Vec::new();
    if theme.color && coloured == 0 {
        out.push("no colour on a colour render".to_string());
    }
    if !theme.color && coloured > 0 {
        out.push(format!("{coloured} coloured cells on a NO_COLOR render"));
    }
    if theme.ascii {
        let wide: String = screen.chars().filter(|c| !c.is_ascii()).collect();
        if !wide.is_empty() {
            out.push(format!("non-ASCII on an ASCII render: {wide:?}"));
        }
    }
    for row in cut_rows(screen) {
        out.push(format!("text cut at the edge: {row}"));
    }
    out
}

/// Draws whatever `draw_one(theme, terminal)` draws in every theme of [`THEMES`] at every size
/// of [`SIZES`], fails naming `case` and the broken promise (see `theme_faults`), and returns
/// each screen as text with its snapshot name `{case}_{theme}_{w}x{h}`.
pub fn themed_renders(
    case: &str,
    mut draw_one: impl FnMut(fluxmap::tui::theme::Theme, &mut ratatui::Frame),
) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (name, theme) in THEMES {
        for (w, h) in SIZES {
            let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
            t.draw(|f| draw_one(theme, f)).expect("draw");
            let screen = format!("{}", t.backend());
            let faults = theme_faults(theme, t.backend().buffer(), &screen);
            assert!(
                faults.is_empty(),
                "{case} ({name}, {w}x{h}):\n{}\n{screen}",
                faults.join("\n")
            );
            out.push((format!("{case}_{name}_{w}x{h}"), screen));
        }
    }
    // A glyph the ASCII pass did not foresee becomes `?`: more of them than in colour is one.
    let queries = |theme: &str, w: u16| {
        out.iter()
            .find(|(n, _)| n.ends_with(&format!("_{theme}_{w}x{}", if w == 80 { 24 } else { 40 })))
            .map_or(0, |(_, s)| s.matches('?').count())
    };
    for (w, _) in SIZES {
        assert_eq!(
            queries("ascii", w),
            queries("colour", w),
            "{case} at width {w}: a glyph the ASCII rendering turned into '?'"
        );
    }
    out
}

/// [`themed_renders`] of the whole app, its theme set for each render and put back after.
pub fn app_renders(app: &mut App, case: &str) -> Vec<(String, String)> {
    let was = app.cfg.theme;
    let renders = themed_renders(case, |theme, f| {
        app.cfg.theme = theme;
        f.render_widget(&*app, f.area());
    });
    app.cfg.theme = was;
    renders
}

// ---------------------------------------------------------------------------------------------
// The walk with a GNSS receiver: synthetic fixes along the plan's strips, delivered as
// `Event::GnssFix` between the samples, as the run loop does.
// ---------------------------------------------------------------------------------------------

use fluxmap::survey::geo::Placement;
use fluxmap::survey::gnss_track::{Fix, FixQuality};

/// Step of the synthetic walk, s: a batch of samples, a fix (5 Hz) and a tick each.
pub const FIX_STEP_S: f64 = 0.2;
/// Sample rate of the synthetic walk, Hz.
pub const FIX_WALK_RATE_HZ: f64 = 3000.0;

/// A fix at (east, north) of the receiver's local frame at sensor time `t`.
pub fn gnss_fix(t: f64, e: f64, n: f64, quality: FixQuality, hdop: f64) -> Fix {
    Fix {
        t,
        utc_s: Some(t),
        lat_deg: 59.8586,
        lon_deg: 17.6389,
        x_m: e,
        y_m: n,
        quality,
        hdop: Some(hdop),
        sigma_m: None,
    }
}

/// How the synthetic receiver reports the walk: the plan laid on its frame by `placement`, the
/// operator `right_m` right of each strip's line (facing its walking direction).
#[derive(Clone, Copy, Debug)]
pub struct FixWalk {
    pub placement: Placement,
    pub quality: FixQuality,
    pub hdop: f64,
    pub right_m: f64,
}

impl FixWalk {
    /// RTK fixed on the strips' lines, the plan laid 30° east of north far from the frame's origin.
    pub fn rtk() -> FixWalk {
        FixWalk {
            placement: Placement {
                origin_e_m: 212.0,
                origin_n_m: 87.0,
                azimuth_deg: 30.0,
            },
            quality: FixQuality::RtkFixed,
            hdop: 0.7,
            right_m: 0.0,
        }
    }

    /// The fix at `along_m` of strip `k` (0-based) of `plan` at time `t`.
    pub fn on_strip(
        &self,
        plan: &fluxmap::survey::plan::Plan,
        k: usize,
        along_m: f64,
        t: f64,
    ) -> Fix {
        let up = plan.strip_goes_up(k);
        let l = plan.length_m.unwrap_or(0.0);
        let x = plan.strip_x_m(k) + if up { self.right_m } else { -self.right_m };
        let y = if up { along_m } else { l - along_m };
        let (e, n) = self.placement.place(x, y);
        gnss_fix(t, e, n, self.quality, self.hdop)
    }
}

/// One step at time `t`: samples, the fix (if any), a tick.
fn fix_step(app: &mut App, t: f64, fix: Option<Fix>) {
    samples(app, still(t, FIX_STEP_S, FIX_WALK_RATE_HZ, 0.0), t);
    if let Some(f) = fix {
        send(app, Event::GnssFix(f).into(), t + FIX_STEP_S);
    }
    tick(app, t + FIX_STEP_S);
}

/// Walks strips `strips` (0-based) of the walk's plan at its pace by markers (Space at each
/// start and end, the walk on the walk screen in markers mode), 3 s standing between strips,
/// a fix each step from `fixes` (None: no receiver). Starts at `t0`; returns the time after.
pub fn walk_by_markers(
    app: &mut App,
    t0: f64,
    strips: std::ops::Range<usize>,
    fixes: Option<&FixWalk>,
) -> f64 {
    let mut t = t0;
    for k in strips {
        let l = app.setup.length_m();
        t = walk_into_strip(app, t, k, l, fixes);
        ch(app, ' ', t);
        t = stand(app, t, 3.0, k, l, fixes);
    }
    t
}

/// Presses Space at `t0` and walks `along_m` of strip `k`; returns the time after.
pub fn walk_into_strip(
    app: &mut App,
    t0: f64,
    k: usize,
    along_m: f64,
    fixes: Option<&FixWalk>,
) -> f64 {
    let plan = app.setup.plan.clone();
    let fix_at =
        |t: f64| fixes.map(|f| f.on_strip(&plan, k, ((t - t0) * plan.speed_m_s).min(along_m), t));
    // The first fix is where the strip starts, just as Space is pressed (after the last fix
    // where the previous strip ended).
    if let Some(f) = fix_at(t0).map(|f| Fix { t: t0 + 1e-3, ..f }) {
        send(app, Event::GnssFix(f).into(), t0);
    }
    ch(app, ' ', t0);
    let steps = (along_m / plan.speed_m_s / FIX_STEP_S).round() as usize;
    for i in 0..steps {
        let t = t0 + i as f64 * FIX_STEP_S;
        fix_step(app, t, fix_at(t + FIX_STEP_S));
    }
    t0 + steps as f64 * FIX_STEP_S
}

/// Stands still for `seconds` at `along_m` of strip `k` (fixes from `fixes`); returns the time.
pub fn stand(
    app: &mut App,
    t0: f64,
    seconds: f64,
    k: usize,
    along_m: f64,
    fixes: Option<&FixWalk>,
) -> f64 {
    let plan = app.setup.plan.clone();
    let steps = (seconds / FIX_STEP_S).round() as usize;
    for i in 0..steps {
        let t = t0 + i as f64 * FIX_STEP_S;
        fix_step(
            app,
            t,
            fixes.map(|f| f.on_strip(&plan, k, along_m, t + FIX_STEP_S)),
        );
    }
    t0 + steps as f64 * FIX_STEP_S
}
