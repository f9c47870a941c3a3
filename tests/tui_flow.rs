//! The workflow's promises that are not about pixels: nothing lost when the source goes away,
//! clean shutdown, and the simulated operator told what each screen asks.

mod support;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use fluxmap::io::profiles::shipped;
use fluxmap::tui::app::{App, Config, Step};
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::OperatorTask;
use support::tui::*;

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
