//! The TUI bench's resume at the end of a simulated day (`-- --resume`, see the bench's top).

use super::*;

/// A day walked into a session, quit; then its resume measured in a fresh process.
pub(crate) fn resume_day() {
    use fluxmap::tui::ports::Simulator;
    let hours = bench_hours();
    println!(
        "a resume at hour {hours}: {hours} h of walking at 3 kHz into a session on disk (under $TMPDIR), quit, \
         then read back and rebuilt in a fresh process"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let opened = bench_session(dir.path());
    let session = fluxmap::tui::ports::Recorder::path(&opened.recorder)
        .expect("a session dir")
        .to_path_buf();
    let form = strips_of_100_m(40 * hours + 10);
    let (mut h, mut sim, t0) = walking_app(form, Box::new(opened.recorder));
    let wall = Instant::now();
    let frames = hours * (3600.0 * FPS) as usize;
    let mut b = Vec::new();
    for k in 1..=frames {
        let now = t0 + k as f64 / FPS;
        sim.advance_to(now, &mut b);
        send(&mut h, Event::Samples(std::mem::take(&mut b)).into(), now);
        send(&mut h, Event::Tick.into(), now);
    }
    let now = t0 + frames as f64 / FPS;
    let strips = h.walk.progress.strips_done;
    key(&mut h, crossterm::event::KeyCode::Char('q'), now);
    key(&mut h, crossterm::event::KeyCode::Char('y'), now);
    let closed = h.recorder.close();
    drop(h);
    let samples_mb =
        std::fs::metadata(session.join("samples.csv")).map_or(0.0, |m| m.len() as f64 / 1e6);
    println!(
        "  walked {hours} h ({strips} strips) in {:.0} s wall; samples.csv {samples_mb:.0} MB; closed: {}",
        wall.elapsed().as_secs_f64(),
        if closed.is_ok() { "ok" } else { "FAILED" }
    );
    let exe = std::env::current_exe().expect("bench executable");
    let status = std::process::Command::new(exe)
        .arg("--resume-from")
        .arg(&session)
        .status();
    if !status.as_ref().is_ok_and(|s| s.success()) {
        println!("  the resume run failed: {status:?}");
    }
    if std::env::args().any(|a| a == "--map") {
        map_session(&session);
    }
}

/// `fluxmap map SESSION_DIR` of the walked day, streamed (`--bounded`) and held
/// (`--in-memory`), each a child under `/usr/bin/time -v`: wall, CPU, max RSS, targets.
fn map_session(session: &std::path::Path) {
    for how in ["--bounded", "--in-memory"] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_fluxmap"));
        cmd.arg("map").arg(session).args(["--json", how]);
        let (f, out) = timed::under_time(&cmd);
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
        println!(
            "  map SESSION_DIR {how:<12} wall {:>6.2} s  CPU {:>6.2} s  max RSS {:>7.1} MB  ({} samples, {} strips, {} targets){}",
            f.wall_s,
            f.cpu_s,
            f.max_rss_mb,
            report["samples"],
            report["strips_found"],
            report["targets"].as_array().map_or(0, Vec::len),
            if out.status.success() { "" } else { "  FAILED" }
        );
        for line in &f.stages {
            println!("    {line}");
        }
    }
}

/// `fluxmap tui --resume DIR` as far as the rebuilt walk: the session read back, the resumed
/// session opened, the walk replayed on a worker while frames are drawn; its figures printed.
pub(crate) fn resume_from(session: &std::path::Path) {
    let (wall, cpu0) = (Instant::now(), cpu_time());
    let resumed = fluxmap::cli::tui::read_resume(session).expect("the session reads back");
    let read_s = wall.elapsed().as_secs_f64();
    let rss_read = rss_mb().unwrap_or(f64::NAN);
    let samples = resumed.resume.walk.as_ref().map_or(0, |w| w.samples.count);
    let opened = fluxmap::tui::plug::resume_session(session).expect("the session resumes");
    let profile = shipped("mag649").expect("profile");
    let mut cfg = Config::new(
        profile,
        std::env::temp_dir(),
        fluxmap::tui::plug::adapters(),
    );
    cfg.calibration = resumed.calibration;
    cfg.resume = Some(resumed.resume);
    let mut app = App::new(cfg, Box::new(opened.recorder));
    let now = app.last_t.unwrap_or(0.0);
    let replay = Instant::now();
    let (wall_ms, _) = frames_while_job_runs(&mut app, now);
    let replay_s = replay.elapsed().as_secs_f64();
    let strips = app.walk.progress.strips_done;
    let (n, (w50, w99)) = (wall_ms.len(), p50_p99(wall_ms));
    let _ = app.recorder.close();
    let cpu = match (cpu0, cpu_time()) {
        (Some(a), Some(b)) => (b - a).as_secs_f64(),
        _ => f64::NAN,
    };
    let (rss, hwm) = (
        rss_mb().unwrap_or(f64::NAN),
        vm_hwm_mb().unwrap_or(f64::NAN),
    );
    println!(
        "  read back {samples} walk samples in {read_s:.1} s (RSS {rss_read:.1} MB); replayed on a worker in {replay_s:.1} s ({:.2} M samples/s), {strips} strips rebuilt; {n} frames meanwhile: wall p50 {w50:.2} ms p99 {w99:.2} ms",
        samples as f64 / replay_s.max(1e-9) / 1e6
    );
    println!(
        "  RSS after the resume {rss:.1} MB, max RSS (VmHWM) {hwm:.1} MB (goal ≤ 150 MB: {}); process cpu {cpu:.0} s, wall {:.0} s",
        if hwm <= 150.0 { "met" } else { "NOT met" },
        wall.elapsed().as_secs_f64()
    );
}
