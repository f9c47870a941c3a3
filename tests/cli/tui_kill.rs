//! The real `fluxmap tui` under a pseudo-terminal, killed with SIGKILL mid-walk and resumed: at
//! most 1 s of samples lost, the walk goes on at the next strip, and the finished day maps the
//! simulated targets as an uninterrupted one does (issue 13).

use crate::support::pty::{PtyChild, spawn_in_pty};
use crate::support::tui::{exported_targets, remapped, target_disagreements};
use crate::support::{cmd, session};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// As fast as the simulator goes while the session writer keeps up on a shared machine: the
/// writer flushes on a wall-clock tick, so the loss in simulated seconds grows with it and is
/// judged in the wall seconds a real-time day would lose.
const SPEED_UP: f64 = 20.0;
const STRIPS: usize = 10;
/// Generous: the machine is shared; each wait polls and ends as soon as its condition holds.
const LONG: Duration = Duration::from_secs(120);

/// `fluxmap tui` on the simulator with the data dir `data` at 80×24, plus `extra` arguments.
fn tui(data: &Path, extra: &[&str]) -> PtyChild {
    let mut c = cmd::fluxmap(["tui", "--data-dir"]);
    c.arg(data)
        .args(["--speed-up", &SPEED_UP.to_string(), "--seed", "1"])
        .args(extra)
        .env("TERM", "xterm-256color")
        .env("LANG", "C.UTF-8")
        .env_remove("NO_COLOR");
    spawn_in_pty(c, 80, 24)
}

/// Polls `f` every 20 ms until it gives a value; panics saying `what` after `timeout`, or when
/// the program under test has ended.
fn wait_for<T>(what: &str, tui: &mut PtyChild, mut f: impl FnMut(&PtyChild) -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f(tui) {
            return v;
        }
        let ended = tui.child.try_wait().expect("wait for fluxmap");
        assert!(
            ended.is_none() && start.elapsed() < LONG,
            "no {what} after {:?} (ended: {ended:?}); the screen said:\n{}",
            start.elapsed(),
            tail(&tui.text())
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn tail(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    chars[chars.len().saturating_sub(3000)..].iter().collect()
}

/// The time of the first event of `kind` (whose detail begins with the word `detail`, when
/// given: a strip's end says `3 start_s=…`) after `after`.
fn event(s: &Path, kind: &str, detail: Option<&str>, after: f64) -> Option<f64> {
    session::events(s)
        .into_iter()
        .find(|(t, k, d)| {
            *t > after && k == kind && detail.is_none_or(|x| d.split_whitespace().next() == Some(x))
        })
        .map(|e| e.0)
}

/// The newest strip ended in `events.csv`, 0 before the first.
fn strips_ended(s: &Path) -> usize {
    session::events(s)
        .iter()
        .filter(|e| e.1 == "strip-end")
        .filter_map(|e| e.2.split_whitespace().next()?.parse().ok())
        .max()
        .unwrap_or(0)
}

/// Warm-up skipped, a spin long enough for ≥ 90 % coverage, the fit accepted, the walk begun,
/// typed as a person would; the session directory.
fn calibrate_and_walk(t: &mut PtyChild, data: &Path) -> PathBuf {
    let s = wait_for("session with samples", t, |_| {
        let s = session::only_session(data)?;
        (session::last_sample_t(&s)? > 2.0).then_some(s)
    });
    t.keys("s");
    let spin = wait_for("spin-start", t, |_| event(&s, "spin-start", None, -1.0));
    // The simulated operator covers the sphere well within 200 s of turning.
    wait_for("200 s of spin", t, |_| {
        (session::last_sample_t(&s)? > spin + 200.0).then_some(())
    });
    t.keys("\r");
    wait_for("the review", t, |t| {
        t.text().contains("Enter accepts").then_some(())
    });
    t.keys("\r");
    wait_for("calibration-accepted", t, |_| {
        event(&s, "calibration-accepted", None, spin)
    });
    wait_for("the setup", t, |t| {
        t.text().contains("Plan the survey").then_some(())
    });
    t.keys("\r");
    wait_for("survey-start", t, |_| event(&s, "survey-start", None, spin));
    s
}

/// The simulated clock at `killed_at` from the newest samples seen in the file just before: the
/// simulator runs at SPEED_UP × the wall clock, and each look at the file's end bounds its
/// clock from below (a sample cannot be newer than the clock); the tightest bound is taken.
fn sim_clock_at(seen: &[(Instant, f64)], killed_at: Instant) -> f64 {
    seen.iter()
        .map(|(at, t)| t + SPEED_UP * killed_at.duration_since(*at).as_secs_f64())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// How far the nearest of `found` is from each simulated target, m.
fn misses_of(found: &[(f64, f64)]) -> Vec<f64> {
    let profile = fluxmap::io::profiles::shipped("mag649").unwrap();
    fluxmap::tui::plug::SimOperator::new(&profile, 1)
        .target_positions()
        .into_iter()
        .map(|(x, y)| {
            found
                .iter()
                .map(|(a, b)| ((a - x).powi(2) + (b - y).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// SIGKILL mid-walk at strip 4; `fluxmap tui --resume` goes on at the next strip; finished, the
/// day has its exports and the simulated targets within 0.25 m; `events.csv` shows the resume
/// and the quit; at most 1 s (of a real-time day) of samples was lost.
#[test]
fn sigkill_mid_walk_then_resume_finishes_the_day() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let mut first = tui(data, &[]);
    let s = calibrate_and_walk(&mut first, data);
    // Strip 4 is under way 10 s after strip 3 ends (a turn of about 5 s, then 20 s of walk);
    // its strip-start event is written once the tracker is sure, later than the samples.
    let strip3 = wait_for("strip-end 3", &mut first, |_| {
        event(&s, "strip-end", Some("3"), -1.0)
    });
    eprintln!(
        "strip 3 ended at {strip3:.3} s, seen with samples up to {:?} s",
        session::last_sample_t(&s)
    );
    // Mid-strip 4, watching the file's end closely for a moment (5 simulated s) before the kill.
    wait_for("strip 4 under way", &mut first, |_| {
        (session::last_sample_t(&s)? > strip3 + 8.0).then_some(())
    });
    let mut seen = Vec::new();
    let watch = Instant::now();
    while watch.elapsed() < Duration::from_millis(250) {
        if let Some(t) = session::last_sample_t(&s) {
            seen.push((Instant::now(), t));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let killed_at = Instant::now();
    first.child.kill().expect("SIGKILL fluxmap");
    let status = first.wait_exit(LONG).expect("the killed fluxmap ends");
    assert!(!status.success(), "{status:?}");
    let clock = sim_clock_at(&seen, killed_at);
    drop(first);

    let kept = session::last_sample_t(&s).expect("samples kept");
    let lost_s = clock - kept;
    let lost_wall_s = lost_s / SPEED_UP;
    let done = strips_ended(&s);
    eprintln!("events at the kill: {:?}", session::events(&s));
    eprintln!(
        "SIGKILL at simulated {clock:.3} s: last sample kept {kept:.3} s, lost {lost_s:.3} \
         simulated s = {lost_wall_s:.3} s of a real-time day; {done} strips ended"
    );
    assert!(lost_wall_s <= 1.0, "lost {lost_wall_s} s");
    assert!(
        (3..=4).contains(&done),
        "killed at strip 4, {done} strips ended"
    );

    let mut second = tui(data, &["--resume"]);
    let resumed = wait_for("resumed", &mut second, |_| event(&s, "resumed", None, -1.0));
    let next = done + 1;
    let restart = wait_for("the next strip begun", &mut second, |_| {
        session::events(&s)
            .into_iter()
            .find(|(t, k, _)| *t > resumed && k == "strip-start")
    });
    eprintln!(
        "resumed at simulated {resumed:.3} s, walking strip {}",
        restart.2
    );
    assert_eq!(
        restart.2,
        next.to_string(),
        "the walk goes on at the next strip"
    );
    assert!(
        resumed >= kept,
        "the resumed clock goes on after the kept samples"
    );
    let screen = second.text();
    // The raw terminal stream: ratatui sends only the cells that changed, so a space already on
    // the screen from the resume notice's frame is not sent again; compare without spaces.
    let unspaced: String = screen.split_whitespace().collect();
    assert!(
        unspaced.contains(&format!("strips1-{done}")),
        "{}",
        tail(&screen)
    );
    wait_for("the last strip ended", &mut second, |_| {
        (strips_ended(&s) >= STRIPS).then_some(())
    });
    second.keys("\r");
    wait_for("the map", &mut second, |t| {
        t.text().contains("Targets").then_some(())
    });
    second.keys("\r");
    wait_for("the exports", &mut second, |_| {
        ["map.asc", "targets.csv", "map.png"]
            .iter()
            .all(|f| s.join(f).is_file())
            .then_some(())
    });
    second.keys("q");
    wait_for("the quit dialog", &mut second, |t| {
        t.text().contains("fluxmap?").then_some(())
    });
    second.keys("y");
    let status = second.wait_exit(LONG).expect("fluxmap quits");
    assert!(status.success(), "{status:?}\n{}", tail(&second.text()));
    drop(second);

    let kinds: Vec<String> = session::events(&s).into_iter().map(|e| e.1).collect();
    for kind in ["resumed", "walk-continued", "quit"] {
        assert!(kinds.iter().any(|k| k == kind), "no {kind} in {kinds:?}");
    }
    // The day's own outcome: the targets the TUI exported.
    let exported = exported_targets(&s);
    let misses = misses_of(&exported);
    eprintln!("after SIGKILL and resume: targets missed by {misses:.3?} m");
    assert!(misses.iter().all(|m| *m < 0.25), "{misses:?}");
    // The same day mapped again by `fluxmap map SESSION_DIR` gives the same targets (after a
    // resume it once missed one by 0.41 m: a strip whose start event lagged was cut short).
    let (report, remapped) = remapped("map", &s);
    assert_eq!(report["strips_found"], STRIPS, "{report}");
    eprintln!("the session mapped again by `fluxmap map`: {remapped:.3?}, the TUI {exported:.3?}");
    let wrong = target_disagreements(&exported, &remapped);
    assert!(wrong.is_empty(), "{}", wrong.join("; "));
}
