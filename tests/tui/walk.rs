//! The whole field day in-process, on the simulator: warm-up skipped, spin to ≥ 90 %, accept,
//! the default plan walked by the simulated operator, the map with the simulated targets.
//! Keys and time are injected; the simulator is advanced by the test's clock (no sleeps).

use crate::support::tui::*;
use crossterm::event::KeyCode;
use fluxmap::io::profiles::shipped;
use fluxmap::sim::live::LiveConfig;
use fluxmap::tui::app::{App, Config, Step};
use fluxmap::tui::event::Event;
use fluxmap::tui::plug::{SimOperator, adapters};
use fluxmap::tui::ports::{OperatorTask, Simulator};

const RATE_HZ: f64 = 3000.0;
const FRAME_S: f64 = 0.05;

/// The simulator of these tests: seed 1 at 3 kHz.
fn sim_config() -> LiveConfig {
    LiveConfig {
        seed: 1,
        rate_hz: Some(RATE_HZ),
        ..LiveConfig::default()
    }
}

/// The app and the simulated sensor, advanced together as the run loop does.
struct Day {
    app: App,
    sim: SimOperator,
    task: OperatorTask,
    now: f64,
    log: std::rc::Rc<std::cell::RefCell<Log>>,
    /// Everything the simulator produced.
    produced: usize,
    /// Samples held back while the source is "lost" (delivered when it is back).
    held: Vec<fluxmap::Sample>,
    lost: bool,
    /// A simulated receiver fed the walker's true track each frame (None: no GNSS).
    gnss: Option<fluxmap::sim::gnss::GnssSim>,
    /// Every fix the receiver gave the app, in order.
    fixes: Vec<fluxmap::survey::gnss_track::Fix>,
    /// The plan as laid on the ground: its y axis (along the strips) this far clockwise from
    /// north, degrees (0: x east, y north).
    ground_azimuth_deg: f64,
}

impl Day {
    fn new(data_dir: &std::path::Path) -> Day {
        let (rec, log) = MemoryRecorder::new();
        let mut d = Day::on(data_dir, Box::new(rec), sim_config(), None);
        d.log = log;
        d
    }

    /// The app on `recorder` (a real session, for the resume tests), the simulator as
    /// configured, and a resumed session's records when there are any (its walk rebuilt at once,
    /// as by a worker that is never slow).
    fn on(
        data_dir: &std::path::Path,
        recorder: Box<dyn fluxmap::tui::ports::Recorder>,
        config: LiveConfig,
        resumed: Option<fluxmap::cli::tui::Resumed>,
    ) -> Day {
        let mut d = Day::resuming(data_dir, recorder, config, resumed);
        run_jobs(&mut d.app, d.now);
        d
    }

    /// As [`Day::on`], the resumed walk's rebuild left queued in `app.jobs`.
    fn resuming(
        data_dir: &std::path::Path,
        recorder: Box<dyn fluxmap::tui::ports::Recorder>,
        config: LiveConfig,
        resumed: Option<fluxmap::cli::tui::Resumed>,
    ) -> Day {
        let profile = shipped("mag649").unwrap();
        let sim = SimOperator::with_config(&profile, config);
        let mut cfg = Config::new(profile, data_dir.to_path_buf(), adapters());
        cfg.sensor_serial = "sim-1".into();
        if let Some(r) = resumed {
            cfg.calibration = r.calibration;
            cfg.resume = Some(r.resume);
        }
        let log = std::rc::Rc::new(std::cell::RefCell::new(Log::default()));
        Day {
            app: App::new(cfg, recorder),
            sim,
            task: OperatorTask::Rest,
            now: 0.0,
            log,
            produced: 0,
            held: Vec::new(),
            lost: false,
            gnss: None,
            fixes: Vec::new(),
            ground_azimuth_deg: 0.0,
        }
    }

    /// One frame: the operator told what the screen asks, the sim advanced, a tick.
    fn frame(&mut self) {
        self.frame_with(send);
    }

    /// A frame while a worker is still busy: the jobs queued stay in `app.jobs`.
    fn frame_keeping_jobs(&mut self) {
        self.frame_with(send_keeping_jobs);
    }

    fn frame_with(&mut self, send: fn(&mut App, fluxmap::tui::app::Msg, f64)) {
        let wanted = self.app.operator_task();
        if wanted != self.task {
            self.task = wanted;
            self.sim.set_task(&self.task);
        }
        self.now += FRAME_S;
        let mut batch = Vec::new();
        self.sim.advance_to(self.now, &mut batch);
        self.produced += batch.len();
        if self.lost {
            self.held.extend(batch);
        } else {
            send(&mut self.app, Event::Samples(batch).into(), self.now);
        }
        // As the run loop does: on a walk by markers, whether the operator stands ready.
        if let Some(ready) = self.sim.ready_at_start() {
            send(&mut self.app, Event::OperatorReady(ready).into(), self.now);
        }
        if let (Some(g), Some((t, x, y))) = (self.gnss.as_mut(), self.sim.truth()) {
            let (sin, cos) = self.ground_azimuth_deg.to_radians().sin_cos();
            let (east, north) = (x * cos + y * sin, y * cos - x * sin);
            let mut fixes = Vec::new();
            g.push(t, east, north, &mut fixes);
            for f in fixes {
                self.fixes.push(f);
                send(&mut self.app, Event::GnssFix(f).into(), self.now);
            }
        }
        send(&mut self.app, Event::Tick.into(), self.now);
    }

    /// A frame whose samples are lost on the way (a sensor unplugged while the walk goes on):
    /// the simulator moves on, nothing reaches the app but the tick.
    fn frame_dropping_samples(&mut self) {
        self.now += FRAME_S;
        let mut lost = Vec::new();
        self.sim.advance_to(self.now, &mut lost);
        send(&mut self.app, Event::Tick.into(), self.now);
    }

    fn run_until(&mut self, max_s: f64, done: impl Fn(&App) -> bool) {
        let end = self.now + max_s;
        while !done(&self.app) {
            assert!(
                self.now < end,
                "not done after {max_s} s on {:?} (survey {}): {:?}, operator {:?}",
                self.app.step,
                self.app.walk.survey.is_some(),
                self.app.walk.progress,
                self.sim.operator()
            );
            self.frame();
        }
    }

    fn key(&mut self, code: KeyCode) {
        key(&mut self.app, code, self.now);
    }

    /// A person reads the screen before the next key: a few seconds pass.
    fn read(&mut self, seconds: f64) {
        for _ in 0..(seconds / FRAME_S).round() as usize {
            self.frame();
        }
    }
}

#[test]
fn a_field_day_on_the_simulator() {
    let dir = tempfile::tempdir().unwrap();
    // The memory log's session directory is in the temporary one: the export writes there
    // (it once went to the recorder's made-up /data/sessions/… on the machine itself).
    let (mut rec, log) = MemoryRecorder::new();
    rec.dir = dir.path().join("session");
    let mut d = Day::on(dir.path(), Box::new(rec), sim_config(), None);
    d.log = log;
    d.run_until(5.0, |a| a.last_t.is_some_and(|t| t > 3.0));
    d.app.size = (120, 40);
    d.key(KeyCode::Char('s'));
    assert_eq!(d.app.step, Step::Spin);
    d.run_until(400.0, |a| a.spin_ready());
    d.key(KeyCode::Enter);
    d.read(5.0);
    assert_eq!(d.app.step, Step::Review);
    let report = d.app.review.as_ref().unwrap().result.as_ref().expect("fit");
    assert!(report.quality_after.ptp_nt < 0.05 * report.quality_before.ptp_nt);
    d.key(KeyCode::Enter);
    d.read(5.0);
    assert_eq!(d.app.step, Step::SurveySetup);
    let saved = saved_profile(&d.app);
    assert!(saved.starts_with(dir.path()) && saved.exists());
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Walk);
    assert!(matches!(d.app.operator_task(), OperatorTask::Walk { .. }));

    d.run_until(300.0, |a| a.walk.progress.strips_done >= 6);
    d.run_until(10.0, |a| {
        a.walk.progress.orientation == fluxmap::tui::ports::Orientation::Scan
    });
    d.run_until(30.0, |a| {
        a.walk
            .progress
            .strip_started_t
            .zip(a.last_t)
            .is_some_and(|(s, t)| t - s > 8.0)
    });
    insta::assert_snapshot!("walk_strip7_120x40", masked(draw(&d.app, 120, 40)));
    insta::assert_snapshot!("walk_strip7_80x24", masked(draw(&d.app, 80, 24)));
    d.app.cfg.theme = fluxmap::tui::theme::Theme::MONO;
    assert!(
        colourless(&d.app, 80, 24),
        "a colour on the NO_COLOR walk screen"
    );
    d.app.cfg.theme = fluxmap::tui::theme::Theme::COLOR;

    // The source goes away mid-strip: the screen says so; what it buffered arrives when it is back.
    d.lost = true;
    send(
        &mut d.app,
        Event::SourceLost("connection reset".into()).into(),
        d.now,
    );
    for _ in 0..40 {
        d.frame();
    }
    let screen = masked(draw(&d.app, 80, 24));
    assert!(screen.contains("SOURCE LOST"), "{screen}");
    insta::assert_snapshot!("walk_source_lost_80x24", screen);
    d.lost = false;
    send(&mut d.app, Event::SourceBack.into(), d.now);
    let held = std::mem::take(&mut d.held);
    samples(&mut d.app, held, d.now);

    d.run_until(400.0, |a| a.walk.progress.strips_done >= 10);
    for _ in 0..25 {
        d.frame(); // the map is re-gridded once a second
    }
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    // The map screen wraps its text too (axes, legend, target list, cursor line).
    assert_no_cut_words(&d.app, "map");
    let screen = draw(&d.app, 80, 24);
    assert!(
        screen.contains("0m") && screen.contains("┤") && screen.contains("N"),
        "{screen}"
    );
    // The samples held while the source was lost arrived: no hole to heed.
    assert!(!screen.contains("Heed:"), "{screen}");
    insta::assert_snapshot!("map_120x40", masked(draw(&d.app, 120, 40)));
    insta::assert_snapshot!("map_80x24", masked(draw(&d.app, 80, 24)));
    d.app.cfg.theme = fluxmap::tui::theme::Theme::MONO;
    insta::assert_snapshot!("map_mono_120x40", masked(draw(&d.app, 120, 40)));
    assert!(colourless(&d.app, 120, 40), "a colour on the NO_COLOR map");
    d.app.cfg.theme = fluxmap::tui::theme::Theme::COLOR;
    assert!(!colourless(&d.app, 120, 40));

    // A map with targets (how close they are to the truth is `targets_match_the_simulated_site`).
    let survey = d.app.walk.survey.as_ref().unwrap();
    assert!(!survey.targets().is_empty());
    // The cursor reads the map.
    let (c, r) = d.app.map.cursor;
    assert!(survey.reading(c, r).and_then(|rd| rd.value_nt).is_some());

    // Export: grid, targets, PNG into the session's directory.
    d.key(KeyCode::Enter);
    let files = d.app.map.exported.clone().unwrap().expect("export");
    assert_eq!(files.len(), 3);
    assert_no_cut_words(&d.app, "map exported");
    for f in &files {
        assert!(std::fs::metadata(f).unwrap().len() > 0, "{}", f.display());
        assert!(
            f.starts_with(dir.path()),
            "written outside the test's directory: {}",
            f.display()
        );
    }

    // Nothing was lost: every sample the simulator made is in the session log, in order.
    let log = d.log.borrow();
    assert_eq!(log.samples.len(), d.produced);
    assert!(log.samples.windows(2).all(|w| w[0].t < w[1].t));
    let kinds: Vec<&str> = log.events.iter().map(|e| e.1.as_str()).collect();
    for k in [
        "warm-up",
        "spin-start",
        "spin-stop",
        "calibration-accepted",
        "strip-start",
        "strip-end",
        "source-lost",
        "source-back",
    ] {
        assert!(kinds.contains(&k), "no {k} event in {kinds:?}");
    }
    assert_eq!(
        kinds.iter().filter(|k| **k == "strip-end").count(),
        10,
        "{:?}",
        log.events
    );
}

#[test]
fn undo_drops_the_last_strip() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Day::new(dir.path());
    d.app.calibration =
        Some(fluxmap::calib::Calibration::from_toml_str(IDENTITY, "identity").unwrap());
    d.frame();
    d.key(KeyCode::Char('s'));
    assert_eq!(d.app.step, Step::SurveySetup);
    d.key(KeyCode::Enter);
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 2);
    d.key(KeyCode::Char('u'));
    assert_eq!(d.app.walk.progress.strips_done, 2, "u only asks");
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("Undo strip 2?"), "{screen}");
    d.key(KeyCode::Char('y'));
    assert_eq!(d.app.walk.progress.strips_done, 1);
    assert!(
        d.app
            .notice
            .as_deref()
            .unwrap_or("")
            .contains("strip 2 again")
    );
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("Strips 1/10"), "{screen}");
    assert!(
        d.log
            .borrow()
            .events
            .iter()
            .any(|e| e.1 == "strip-undone" && e.2 == "2")
    );
}

/// A quality block of a calibration that was never measured: all zeros.
macro_rules! zero_quality {
    () => {
        r#"mean_nt = 0.0
ptp_nt = 0.0
variance_nt2 = 0.0
std_nt = 0.0
window_s = 0.0
ptp_avg_nt = 0.0
variance_avg_nt2 = 0.0
std_avg_nt = 0.0
"#
    };
}

const IDENTITY: &str = concat!(
    r#"
sensor_model = "Bartington Mag-649"
created_utc = "2026-12-13T07:00:00Z"
method = "identity"
normalize = "rms"
matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
offset_nt = [0.0, 0.0, 0.0]
field_nt = 45000.0
samples_used = 0
samples_left_out = 0
coverage_pct = 0.0
condition_number = 1.0
fluxmap_version = "test"
"#,
    "[quality_before]\n",
    zero_quality!(),
    "[quality_after]\n",
    zero_quality!(),
);

/// Every simulated target is found within 0.75 m (the survey issue's bar for peaks alone).
/// This walk (3 kHz, seed 1, 50 ms batches) once placed the (6.6, 13.5) target 1.8 m off: the
/// live tracker took the turn from rest and the lead-in at the start of the walk for strip 1
/// and shifted every later strip by one.
#[test]
fn targets_match_the_simulated_site() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Day::new(dir.path());
    d.read(3.0);
    d.key(KeyCode::Char('s'));
    d.run_until(400.0, |a| a.spin_ready());
    d.key(KeyCode::Enter);
    d.read(5.0);
    d.key(KeyCode::Enter);
    d.read(5.0);
    d.key(KeyCode::Enter);
    d.run_until(600.0, |a| a.walk.progress.strips_done >= 10);
    d.read(2.0);
    d.key(KeyCode::Enter);
    let survey = d.app.walk.survey.as_ref().unwrap();
    for (x, y) in d.sim.target_positions() {
        let nearest = survey
            .targets()
            .iter()
            .map(|t| ((t.x_m - x).powi(2) + (t.y_m - y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 0.75, "target at ({x}, {y}) missed by {nearest} m");
    }
}

/// Distance from each simulated target to the nearest target on the app's map, m.
fn misses(d: &Day) -> Vec<f64> {
    let survey = d.app.walk.survey.as_ref().expect("a survey");
    d.sim
        .target_positions()
        .into_iter()
        .map(|(x, y)| {
            survey
                .targets()
                .iter()
                .map(|t| ((t.x_m - x).powi(2) + (t.y_m - y).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// Warm-up skipped, a spin to ≥ 90 %, accepted (saved in the data dir), the walk begun on the
/// setup's plan, or on one of `strips` when given.
fn calibrate_and_walk(d: &mut Day, strips: Option<usize>) {
    d.read(3.0);
    d.key(KeyCode::Char('s'));
    d.run_until(400.0, |a| a.spin_ready());
    d.key(KeyCode::Enter);
    d.read(5.0);
    d.key(KeyCode::Enter);
    d.read(5.0);
    assert_eq!(d.app.step, Step::SurveySetup);
    if let Some(n) = strips {
        d.app.setup.plan.strips = n;
    }
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Walk);
}

/// A real session on the simulator, written to files in `data` as the TUI writes them (for
/// the resume tests), and the session's folder.
fn recorded_day(data: &std::path::Path) -> (Day, std::path::PathBuf) {
    let profile = shipped("mag649").unwrap();
    let opened =
        fluxmap::tui::plug::open_session(data, "mag649", &profile, "sim-1", "sim", None, None)
            .unwrap();
    let session = fluxmap::tui::ports::Recorder::path(&opened.recorder)
        .unwrap()
        .to_path_buf();
    (
        Day::on(data, Box::new(opened.recorder), sim_config(), None),
        session,
    )
}

/// `session` (closed) resumed as `fluxmap tui --resume` does, the simulator going on `gap_s`
/// after the session's last sample, the walk's rebuild left queued in `app.jobs`
/// ([`Day::resuming`]).
fn resumed_queued(data: &std::path::Path, session: &std::path::Path, gap_s: f64) -> Day {
    let resumed = fluxmap::cli::tui::read_resume(session).unwrap();
    let opened = fluxmap::tui::plug::resume_session(session).unwrap();
    let config = LiveConfig {
        time_offset_s: resumed.resume.last_t.unwrap() + gap_s,
        cold_start: false,
        ..sim_config()
    };
    Day::resuming(data, Box::new(opened.recorder), config, Some(resumed))
}

/// As [`resumed_queued`], the walk rebuilt at once ([`Day::on`]).
fn resumed_day(data: &std::path::Path, session: &std::path::Path, gap_s: f64) -> Day {
    let mut d = resumed_queued(data, session, gap_s);
    run_jobs(&mut d.app, d.now);
    d
}

/// The app with the identity calibration on the setup screen, walking a plan of `strips`.
fn walking_identity(dir: &std::path::Path, strips: usize) -> Day {
    identity_walk(Day::new(dir), strips)
}

/// `d` with the identity calibration on the setup screen, walking a plan of `strips`.
fn identity_walk(mut d: Day, strips: usize) -> Day {
    d.app.calibration =
        Some(fluxmap::calib::Calibration::from_toml_str(IDENTITY, "identity").unwrap());
    d.frame();
    d.key(KeyCode::Char('s'));
    d.app.setup.plan.strips = strips;
    d.key(KeyCode::Enter);
    d
}

fn kinds(d: &Day) -> Vec<String> {
    d.log.borrow().events.iter().map(|e| e.1.clone()).collect()
}

mod field_day_fixes;
mod gnss_map;
mod holes;
mod jobs;
mod map_room;
mod markers_sim;
mod outside;
mod resume;
mod undo_window;

/// How many distinct columns of colours the colour map's half blocks show at `w`×`h` (a map
/// drawn from one column repeated would give 1).
fn distinct_map_columns(app: &App, w: u16, h: u16) -> usize {
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    let buf = t.backend().buffer();
    let mut columns = std::collections::BTreeMap::<u16, Vec<String>>::new();
    for y in 0..h {
        for x in 0..w {
            let c = &buf[(x, y)];
            if c.symbol() == "▀" {
                columns
                    .entry(x)
                    .or_default()
                    .push(format!("{:?}{:?}", c.fg, c.bg));
            }
        }
    }
    let distinct: std::collections::BTreeSet<_> = columns.values().collect();
    distinct.len()
}

/// `screen` with a temporary directory's random part (`.tmp` and six characters, the same
/// length each run) shown as `.tmpXXXXXX`: a snapshot of a screen that names a session in a
/// temporary directory compares its layout, not the name.
fn masked(screen: String) -> String {
    let mut out = String::with_capacity(screen.len());
    let mut rest = screen.as_str();
    while let Some(i) = rest.find(".tmp") {
        let tail = &rest[i + 4..];
        let random: String = tail.chars().take(6).collect();
        out.push_str(&rest[..i + 4]);
        if random.len() == 6 && random.chars().all(|c| c.is_ascii_alphanumeric()) {
            out.push_str("XXXXXX");
            rest = &tail[6..];
        } else {
            rest = tail;
        }
    }
    out.push_str(rest);
    out
}

/// After `u` on the last strip the operator walks it again (it once never walked again:
/// "behind plan"); the map stops the walk, and Esc on the map does not start it anew
/// (it once went on to "Strips 4/2").
#[test]
fn an_undone_last_strip_is_walked_again_and_the_map_stops_the_walk() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 3);
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 2);
    d.key(KeyCode::Char('q'));
    for (snap, screen) in app_renders(&mut d.app, "dialog_quit_walk") {
        assert!(screen.contains("goes on at strip"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
    d.key(KeyCode::Char('x'));
    assert!(
        d.app.dialog.is_none() && !d.app.should_quit,
        "any other key stays"
    );
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 3);
    d.read(3.0);
    d.key(KeyCode::Char('u'));
    // In colour every map cell is a half block ("▀▀▀▀" in a text snapshot): the colours
    // differ from column to column, one strip's data is not drawn across the whole map.
    let columns = distinct_map_columns(&d.app, 120, 40);
    assert!(
        columns >= 4,
        "the map's columns carry {columns} distinct colourings"
    );
    // Every strip walked: quitting now leaves the map to come back to, not a strip 4 of 3.
    d.key(KeyCode::Char('x'));
    d.key(KeyCode::Char('q'));
    let screen = draw(&d.app, 120, 40);
    assert!(!screen.contains("strip 4"), "{screen}");
    assert!(screen.contains("All 3 strips are walked"), "{screen}");
    d.key(KeyCode::Char('x'));
    d.key(KeyCode::Char('u'));
    for (snap, screen) in app_renders(&mut d.app, "dialog_undo") {
        assert!(screen.contains("Undo strip 3?"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
    d.key(KeyCode::Char('y'));
    assert_eq!(d.app.walk.progress.strips_done, 2);
    d.run_until(120.0, |a| a.walk.progress.strips_done >= 3);
    d.read(2.0);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    assert_eq!(d.app.operator_task(), OperatorTask::Rest);
    d.key(KeyCode::Esc);
    assert_eq!(d.app.step, Step::Walk);
    assert_eq!(
        d.app.operator_task(),
        OperatorTask::Rest,
        "every strip walked"
    );
    d.read(60.0);
    assert_eq!(d.app.walk.progress.strips_done, 3);
    let k = kinds(&d);
    for want in ["strip-undone", "survey-end", "walk-continued"] {
        assert!(k.iter().any(|x| x == want), "no {want} in {k:?}");
    }
}

/// Esc on the walk keeps it: Enter on the setup goes on with it (it once began again at
/// Strip 1 with an empty map); another plan asks before the strips leave the map.
#[test]
fn esc_on_the_walk_keeps_it_and_a_new_plan_asks() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 10);
    // Without Space at the start, strip 1 may be announced together with strip 2 (once a
    // second strip tells scan from idle): the walk kept is whatever was walked at Esc.
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 1);
    let kept = d.app.walk.progress.strips_done;
    d.key(KeyCode::Esc);
    assert_eq!(d.app.step, Step::SurveySetup);
    d.read(2.0);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Walk);
    assert_eq!(d.app.walk.progress.strips_done, kept);
    assert_eq!(
        d.app.operator_task(),
        OperatorTask::Walk {
            plan: d.app.setup.plan.clone(),
            first_strip: kept
        }
    );
    d.run_until(200.0, |a| a.walk.progress.strips_done > kept);
    let kept = d.app.walk.progress.strips_done;
    d.key(KeyCode::Esc);
    d.key(KeyCode::Right); // one more strip
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::SurveySetup);
    for (snap, screen) in app_renders(&mut d.app, "dialog_new_walk") {
        assert!(
            screen.contains("Start a new walk with this plan?"),
            "{screen}"
        );
        insta::assert_snapshot!(snap, screen);
    }
    d.key(KeyCode::Char('n'));
    assert_eq!(d.app.walk.progress.strips_done, kept, "n keeps the walk");
    d.key(KeyCode::Enter);
    d.key(KeyCode::Char('y'));
    assert_eq!(d.app.step, Step::Walk);
    assert_eq!(d.app.walk.progress.strips_done, 0);
    let k = kinds(&d);
    for want in [
        "walk-left",
        "walk-continued",
        "walk-restarted",
        "survey-start",
    ] {
        assert!(k.iter().any(|x| x == want), "no {want} in {k:?}");
    }
}

/// A real sensor keeps recording behind a dialog, and so does the simulated operator: the
/// quit and undo dialogs say what `y` does now, not when they were opened (the quit dialog
/// once kept the strip count of the moment `q` was pressed while strips went on behind it).
#[test]
fn dialogs_show_live_figures_while_the_walk_goes_on_behind() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 10);
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 2);
    let quit_says = |n: usize| format!("({n} of 10 strips) goes on at strip {}", n + 1);
    let undo_says = |n: usize| format!("Undo strip {n}?");
    let cases: [(char, &dyn Fn(usize) -> String); 2] = [('q', &quit_says), ('u', &undo_says)];
    for (key, says) in cases {
        let opened = d.app.walk.progress.strips_done;
        let recorded = d.log.borrow().samples.len();
        d.key(KeyCode::Char(key));
        assert!(d.app.dialog.is_some());
        let screen = draw(&d.app, 120, 40);
        assert!(screen.contains(&says(opened)), "{screen}");
        // The operator walks on behind the dialog: samples recorded, a strip finished.
        d.run_until(120.0, |a| a.walk.progress.strips_done > opened);
        assert!(d.app.dialog.is_some(), "the dialog stays open");
        assert!(d.log.borrow().samples.len() > recorded, "still recording");
        let now = d.app.walk.progress.strips_done;
        let screen = draw(&d.app, 120, 40);
        assert!(screen.contains(&says(now)), "{screen}");
        if key == 'u' {
            d.key(KeyCode::Char('y'));
            assert_eq!(
                d.app.walk.progress.strips_done,
                now - 1,
                "the strip named was undone"
            );
            let undone = d
                .log
                .borrow()
                .events
                .iter()
                .rev()
                .find(|e| e.1 == "strip-undone")
                .cloned();
            assert_eq!(undone.map(|e| e.2), Some(now.to_string()));
        } else {
            d.key(KeyCode::Char('y'));
            let quit = d
                .log
                .borrow()
                .events
                .iter()
                .rev()
                .find(|e| e.1 == "quit")
                .cloned();
            assert!(
                quit.as_ref()
                    .is_some_and(|e| e.2.contains(&format!("{now} strips kept"))),
                "{quit:?}"
            );
            d.app.should_quit = false; // the same walk goes on for the undo dialog
        }
    }
}
