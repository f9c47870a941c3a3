//! The workflow's promises that are not about pixels: nothing lost when the source goes away,
//! clean shutdown, and the simulated operator told what each screen asks.

use crate::support::tui::*;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use fluxmap::io::profiles::shipped;
use fluxmap::tui::app::{App, Config, Step};
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::OperatorTask;

fn app_with_log() -> (App, std::rc::Rc<std::cell::RefCell<Log>>) {
    let cfg = Config::new(
        shipped("mag649").unwrap(),
        std::env::temp_dir(),
        fluxmap::tui::plug::adapters(),
    );
    let (rec, log) = MemoryRecorder::new();
    (App::new(cfg, Box::new(rec)), log)
}

#[test]
fn source_lost_and_back_loses_nothing_and_says_so() {
    let (mut app, log) = app_with_log();
    let before = still(0.0, 2.0, 1000.0, 0.0);
    let mut sent = before.clone();
    samples(&mut app, before, 0.0);
    ch(&mut app, 's', 2.0);
    let spin1 = spin(2.0, 10.0, 1000.0, 60.0);
    sent.extend_from_slice(&spin1);
    samples(&mut app, spin1, 3.0);
    send(
        &mut app,
        Event::SourceLost("/dev/ttyUSB0 unplugged".into()).into(),
        4.0,
    );
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("SOURCE LOST"), "{screen}");
    // What the source had buffered arrives after it is back, then the live stream.
    send(&mut app, Event::SourceBack.into(), 9.0);
    assert!(!draw(&app, 80, 24).contains("SOURCE LOST"));
    let spin2 = spin(12.0, 10.0, 1000.0, 60.0);
    sent.extend_from_slice(&spin2);
    samples(&mut app, spin2, 10.0);
    let log = log.borrow();
    assert_eq!(
        log.samples, sent,
        "every sample given was recorded, in order"
    );
    let kinds: Vec<&str> = log.events.iter().map(|e| e.1.as_str()).collect();
    let lost = kinds
        .iter()
        .position(|k| *k == "source-lost")
        .expect("lost");
    let back = kinds
        .iter()
        .position(|k| *k == "source-back")
        .expect("back");
    assert!(lost < back, "{kinds:?}");
    assert_eq!(app.spin.calibrator.samples().len(), 20_000);
}

/// Seen with a serial sensor unplugged for 5 s: `events.csv` had `source-lost` and
/// `source-back` at the same time (the last sample's before the loss), an outage of 0 s. The
/// return is stamped with the first sample that came back.
#[test]
fn source_back_is_stamped_when_the_samples_come_back() {
    let (mut app, log) = app_with_log();
    samples(&mut app, still(0.0, 2.0, 100.0, 0.0), 2.0);
    send(&mut app, Event::SourceLost("unplugged".into()).into(), 2.1);
    send(&mut app, Event::SourceBack.into(), 7.0);
    samples(&mut app, still(7.0, 1.0, 100.0, 0.0), 7.1);
    let log = log.borrow();
    let at = |kind: &str| {
        log.events
            .iter()
            .find(|e| e.1 == kind)
            .map(|e| e.0)
            .unwrap_or_else(|| panic!("no {kind} in {:?}", log.events))
    };
    assert!((at("source-lost") - 1.99).abs() < 1e-9, "{:?}", log.events);
    assert_eq!(at("source-back"), 7.0, "{:?}", log.events);
}

#[test]
fn ctrl_c_flushes_and_quits_without_asking() {
    let (mut app, log) = app_with_log();
    samples(&mut app, still(0.0, 1.0, 1000.0, 0.0), 0.0);
    let k = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
    send(&mut app, Event::Key(k).into(), 1.0);
    assert!(app.should_quit);
    let log = log.borrow();
    assert!(log.flushes >= 1);
    assert!(log.events.iter().any(|e| e.2.contains("ctrl-c")));
}

#[test]
fn the_operator_is_told_what_each_screen_asks() {
    let (mut app, _log) = app_with_log();
    assert_eq!(app.operator_task(), OperatorTask::Rest);
    ch(&mut app, 's', 0.0);
    assert_eq!(app.step, Step::Spin);
    assert_eq!(app.operator_task(), OperatorTask::Spin);
    feed_spin(&mut app, 0.0, 90.0, 500.0, 60.0);
    key(&mut app, KeyCode::Enter, 91.0);
    assert_eq!(app.step, Step::Review);
    assert_eq!(app.operator_task(), OperatorTask::Rest);
}

#[test]
fn garbage_from_the_source_never_panics() {
    let (mut app, _log) = app_with_log();
    let mut bad = still(0.0, 1.0, 100.0, 0.0);
    bad[3].raw[1] = f64::NAN;
    bad[7].t = f64::INFINITY;
    samples(&mut app, bad.clone(), 0.0);
    ch(&mut app, 's', 0.5);
    samples(&mut app, bad, 1.0);
    samples(&mut app, vec![], 1.0);
    tick(&mut app, 2.0);
    for (w, h) in [(80, 24), (120, 40), (60, 20), (1, 1)] {
        let _ = draw(&app, w, h);
    }
}

/// `r` on the spin says what happens to the data and asks; no keeps the spin, yes throws it
/// away as an event (it once redid at once, without a word).
#[test]
fn redo_on_the_spin_asks_and_is_an_event() {
    let (mut app, log) = app_with_log();
    samples(&mut app, still(0.0, 1.0, 500.0, 0.0), 0.0);
    ch(&mut app, 's', 1.0);
    let now = feed_spin(&mut app, 1.0, 10.0, 500.0, 60.0);
    let held = app.spin.calibrator.samples().len();
    assert!(held > 4000);
    ch(&mut app, 'r', now);
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("Throw this spin away?"), "{screen}");
    assert!(screen.contains(&format!("({held} samples)")), "{screen}");
    for (snap, screen) in app_renders(&mut app, "dialog_redo_spin") {
        assert!(screen.contains("Throw this spin away?"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
    ch(&mut app, 'n', now);
    assert_eq!(
        app.spin.calibrator.samples().len(),
        held,
        "n keeps the spin"
    );
    assert!(log.borrow().events.iter().all(|e| e.1 != "spin-discarded"));
    ch(&mut app, 'r', now);
    ch(&mut app, 'y', now);
    assert_eq!(app.step, Step::Spin);
    assert!(app.spin.calibrator.samples().is_empty());
    let log = log.borrow();
    let ev = log.events.iter().find(|e| e.1 == "spin-discarded").unwrap();
    assert_eq!(ev.2, format!("{held} samples"));
    assert_eq!(
        log.samples.len(),
        500 + held,
        "the samples stay in the session"
    );
}

/// `q` asks, says where the session is, and the quit is an event naming the screen.
#[test]
fn quit_is_an_event_naming_the_screen() {
    let (mut app, log) = app_with_log();
    samples(&mut app, still(0.0, 1.0, 500.0, 0.0), 0.0);
    ch(&mut app, 'q', 1.0);
    let screen = draw(&app, 120, 40);
    assert!(
        screen.contains("/data/sessions/2026-12-13T07-00-00Z"),
        "{screen}"
    );
    ch(&mut app, 'y', 1.0);
    assert!(app.should_quit);
    let log = log.borrow();
    let quit = log.events.iter().find(|e| e.1 == "quit").unwrap();
    assert_eq!(quit.2, "quit on warm-up");
}

fn offers() -> [fluxmap::tui::offer::Offer; 2] {
    use fluxmap::tui::offer::{CalibrationOffer, Offer, SessionOffer};
    [
        Offer::Resume(SessionOffer {
            dir: "/data/sessions/2026-12-13T07-00-00Z".into(),
            created_utc: "2026-12-13T07:00:00Z".into(),
            screen: "walk".into(),
            strips: Some((4, 10)),
            samples: 812_345,
            recounted: Vec::new(),
            uncounted: None,
        }),
        Offer::Calibration(CalibrationOffer {
            path: "/data/calibrations/sim-1/2026-12-13T07-02-10Z.toml".into(),
            serial: "sim-1".into(),
            age: "3 h".into(),
            ptp_after_nt: 1.234,
            coverage_pct: 93.0,
        }),
    ]
}

/// The offers made on start: resume the unfinished session, reuse the newest calibration.
#[test]
fn the_start_offers_say_what_they_bring_back() {
    use fluxmap::tui::offer::OfferView;
    use fluxmap::tui::theme::Theme;
    let [resume, calibration] = offers();
    for (name, offer) in [("resume", &resume), ("calibration", &calibration)] {
        let case = format!("offer_{name}");
        for (snap, screen) in themed_renders(&case, |theme, f| {
            f.render_widget(&OfferView { offer, theme }, f.area())
        }) {
            assert!(screen.contains(" y ") && screen.contains(" n "), "{screen}");
            insta::assert_snapshot!(snap, screen);
        }
    }
    let text = draw_widget(
        &OfferView {
            offer: &resume,
            theme: Theme::COLOR,
        },
        80,
        24,
    );
    assert!(text.contains("goes on at strip 5"), "{text}");
}

/// A session quit after its last strip (the walk goes on behind the quit question) has no next
/// strip: the offer says the map comes back, never "goes on at strip 11" of 10.
#[test]
fn the_resume_offer_of_a_walk_with_every_strip_walked_offers_the_map() {
    use fluxmap::tui::offer::{Offer, OfferView, SessionOffer};
    use fluxmap::tui::theme::Theme;
    let offer = Offer::Resume(SessionOffer {
        dir: "/data/sessions/2026-12-13T07-00-00Z".into(),
        created_utc: "2026-12-13T07:00:00Z".into(),
        screen: "walk".into(),
        strips: Some((10, 10)),
        samples: 812_345,
        recounted: Vec::new(),
        uncounted: None,
    });
    let text = draw_widget(
        &OfferView {
            offer: &offer,
            theme: Theme::COLOR,
        },
        80,
        24,
    );
    assert!(!text.contains("strip 11"), "{text}");
    assert!(text.contains("all 10 strips"), "{text}");
    assert!(text.contains("map"), "{text}");
}

/// Seen after a kill -9: the offer said session.toml's stale sample count. It says the
/// files' count, and that session.toml had another, on an 80×24 terminal.
#[test]
fn the_resume_offer_says_the_counts_it_took_from_the_files() {
    use fluxmap::tui::offer::{Offer, OfferView, SessionOffer};
    use fluxmap::tui::theme::Theme;
    let offer = Offer::Resume(SessionOffer {
        dir: "/data/sessions/2026-12-13T07-00-00Z".into(),
        created_utc: "2026-12-13T07:00:00Z".into(),
        screen: "walk".into(),
        strips: Some((4, 10)),
        samples: 812_345,
        recounted: vec![
            "samples 800000 → 812345 (samples.csv)".into(),
            "malformed 0 → 2 (rejects.csv)".into(),
        ],
        uncounted: None,
    });
    let text = draw_widget(
        &OfferView {
            offer: &offer,
            theme: Theme::MONO,
        },
        80,
        24,
    );
    // The box's lines read as one text (its borders and the backend's quotes left out).
    let flat = text
        .lines()
        .map(|l| l.trim_matches(|c: char| c == '"' || c == '│' || c.is_whitespace()))
        .collect::<Vec<_>>()
        .join(" ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    for said in [
        "812345 samples",
        "not session.toml",
        "800000 → 812345",
        "malformed 0 → 2",
        "goes on at strip 5",
    ] {
        assert!(flat.contains(said), "{said}: {text}");
    }
}

#[test]
fn the_start_offers_are_answered_with_y_n_or_q() {
    use fluxmap::tui::offer::{Answer, answer};
    let k = |c| KeyEvent::new(c, KeyModifiers::NONE);
    assert_eq!(answer(&k(KeyCode::Char('y'))), Some(Answer::Yes));
    assert_eq!(answer(&k(KeyCode::Char('N'))), Some(Answer::No));
    assert_eq!(answer(&k(KeyCode::Esc)), Some(Answer::Leave));
    assert_eq!(answer(&k(KeyCode::Char('x'))), None);
    let c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
    assert_eq!(answer(&c), Some(Answer::Leave));
}

/// A session resumed before any walk opens the setup with its calibration and plan.
#[test]
fn a_resume_without_a_walk_opens_the_setup() {
    use fluxmap::tui::ports::{PlanForm, Resume};
    let mut cfg = Config::new(
        shipped("mag649").unwrap(),
        std::env::temp_dir(),
        fluxmap::tui::plug::adapters(),
    );
    let mut form = PlanForm::default();
    form.plan.strips = 7;
    cfg.calibration = Some(crate::support::fixtures::calibration(
        "sim-1",
        "2026-12-13T07:00:00Z",
        &fluxmap::calib::Correction::IDENTITY,
        48_000.0,
    ));
    cfg.resume = Some(Resume {
        step: Step::SurveySetup,
        form: Some(form),
        walk: None,
        last_t: Some(12.5),
    });
    let (rec, _log) = MemoryRecorder::new();
    let app = App::new(cfg, Box::new(rec));
    assert_eq!(app.step, Step::SurveySetup);
    assert_eq!(app.setup.plan.strips, 7);
    assert_eq!(app.last_t, Some(12.5));
}

/// The final fit runs off the loop (issue 15): while the worker holds it, every message is
/// answered at once, frames are drawn saying the fit runs, and the sensor's samples are
/// recorded; the review opens when the fit comes back, with the spin as it was ended.
#[test]
fn the_final_fit_runs_off_the_loop_while_the_screen_draws_and_records() {
    let (mut app, log) = app_with_log();
    ch(&mut app, 's', 0.0);
    let ended = feed_spin(&mut app, 0.0, 90.0, 500.0, 60.0);
    assert!(app.spin_ready());
    let fitted = app.spin.calibrator.samples().len();
    let enter = Event::Key(KeyEvent::new(KeyCode::Enter, KeyModifiers::NONE));
    // A worker that is slow: the job stays queued until the test runs it.
    send_keeping_jobs(&mut app, enter.clone().into(), ended);
    assert_eq!(app.jobs.len(), 1, "the final fit is queued for the worker");
    assert_eq!(app.step, Step::Spin, "no review before the fit is done");
    let recorded = log.borrow().samples.len();
    let mut frames = 0;
    let mut now = ended;
    for chunk in still(ended, 5.0, 500.0, 0.0).chunks(50) {
        send_keeping_jobs(&mut app, Event::Samples(chunk.to_vec()).into(), now);
        now += 0.1;
        send_keeping_jobs(&mut app, Event::Tick.into(), now);
        // Enter again while it runs asks for no second fit.
        send_keeping_jobs(&mut app, enter.clone().into(), now);
        let screen = draw(&app, 80, 24);
        assert!(screen.contains("Fitting the spin"), "{screen}");
        frames += 1;
    }
    assert_eq!(frames, 50);
    assert_eq!(app.jobs.len(), 1, "one fit, however often Enter is pressed");
    assert_eq!(
        log.borrow().samples.len(),
        recorded + 2500,
        "recorded while fitting"
    );
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("samples), 5 s"),
        "the time it has run is shown: {screen}"
    );
    let job = app.jobs.pop().unwrap();
    send(&mut app, Event::JobDone(job.run()).into(), now);
    assert_eq!(app.step, Step::Review);
    let review = app.review.as_ref().expect("a review");
    let report = review.result.as_ref().expect("the spin fits");
    assert!(
        report.samples_used <= fitted,
        "the spin as it was ended is fitted"
    );
    assert!(!app.spin_ready() || app.step == Step::Review);
}

/// Seen after a TUI was killed during the spin: the next start offered nothing (only setup,
/// walk and map were resumable) while `--resume DIR` opened it. A half-done day is offered,
/// and the offer says where it goes on: the spin was not finished, it is done again.
#[test]
fn a_session_killed_during_the_spin_is_offered_saying_so() {
    use fluxmap::io::session::{Session, SessionMeta, SessionStage};
    use fluxmap::tui::offer::{Offer, OfferView, SessionOffer};
    let tmp = tempfile::tempdir().unwrap();
    let data = fluxmap::io::store::DataDir::at(tmp.path());
    let dir = data.sessions_dir().join("2026-12-25T07-00-00Z");
    let meta = SessionMeta {
        created_utc: "2026-12-25T07:00:00Z".into(),
        sensor: "mag649".into(),
        source: "sim".into(),
        rate_hz: Some(1000.0),
        stage: Some(SessionStage {
            screen: "spin".into(),
            ..SessionStage::default()
        }),
        ..SessionMeta::default()
    };
    let mut s = Session::create(&dir, meta).unwrap();
    s.append(&spin(0.0, 20.0, 1000.0, 60.0)).unwrap();
    s.close().unwrap();
    let offer = fluxmap::cli::session_input::session_offer(&data).expect("a resume offered");
    assert_eq!(offer.dir, dir);
    // Snapshotted under a fixed folder (the temporary one differs each run).
    let offer = Offer::Resume(SessionOffer {
        dir: "/data/sessions/2026-12-25T07-00-00Z".into(),
        ..offer
    });
    for (snap, screen) in themed_renders("offer_resume_spin", |theme, f| {
        f.render_widget(
            &OfferView {
                offer: &offer,
                theme,
            },
            f.area(),
        )
    }) {
        let words = screen_words(&screen);
        assert!(
            words.contains("spin was not finished") && words.contains("resumes at the spin"),
            "{snap}: {words}"
        );
        insta::assert_snapshot!(snap, screen);
    }
    // Resumed, the day goes on at the spin (in the same session), as the offer says.
    let resumed = fluxmap::cli::tui::read_resume(&dir).unwrap();
    assert_eq!(resumed.resume.step, Step::Spin);
    let mut cfg = Config::new(
        shipped("mag649").unwrap(),
        tmp.path().to_path_buf(),
        fluxmap::tui::plug::adapters(),
    );
    cfg.resume = Some(resumed.resume);
    let (rec, _log) = MemoryRecorder::new();
    let app = App::new(cfg, Box::new(rec));
    assert_eq!(app.step, Step::Spin);
    assert!(draw(&app, 80, 24).contains("spin again"));
}
