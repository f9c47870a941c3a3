//! The other sources behind the same interface: the simulator (with commands), file replay
//! (line by line, through `io::readers` with named columns, at the recorded rate) and stdin.

use crate::support::cmd::record;
use crate::support::data::real_spin;
use fluxmap::Sample;
use fluxmap::io::profiles::resolve_sensor;
use fluxmap::io::source::{
    SimCommand, SourceEvent, SourceOptions, SourceSpec, SourceStats, spawn_source,
};
use fluxmap::profile::SensorProfile;
use fluxmap::sim::Activity;
use std::io::Write;
use std::process::Stdio;
use std::time::Duration;
use tokio::sync::mpsc::Receiver;

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}

/// Collects samples until `enough` or the end; a hang guard stops a broken source.
fn collect(
    rx: &mut Receiver<SourceEvent>,
    mut enough: impl FnMut(&[Sample]) -> bool,
) -> (Vec<Sample>, bool) {
    let rt = runtime();
    let mut samples = Vec::new();
    loop {
        let event = rt
            .block_on(async { tokio::time::timeout(Duration::from_secs(30), rx.recv()).await })
            .expect("the source went quiet");
        match event {
            Some(SourceEvent::Samples(b)) => samples.extend(b),
            Some(SourceEvent::Ended) | None => return (samples, true),
            Some(SourceEvent::Lost(r)) => panic!("lost: {r}"),
            _ => {}
        }
        if enough(&samples) {
            return (samples, false);
        }
    }
}

#[test]
fn sim_streams_at_the_profile_rate_and_takes_commands() {
    let profile = resolve_sensor("mag648").unwrap();
    let options = SourceOptions {
        speed_up: 20.0,
        time_offset_s: 100.0,
        ..SourceOptions::default()
    };
    let (mut rx, handle) = spawn_source(SourceSpec::Sim, &profile, options).unwrap();
    let (rest, _) = collect(&mut rx, |s| s.len() >= 2000);
    let dt = 1.0 / profile.default_rate_hz.unwrap();
    assert!(
        (rest[0].t - 100.0).abs() <= dt + 1e-9,
        "the clock starts at the offset: {}",
        rest[0].t
    );
    for w in rest.windows(2) {
        assert!(
            (w[1].t - w[0].t - dt).abs() < 1e-6,
            "spacing {}",
            w[1].t - w[0].t
        );
    }
    let mean = rest.iter().map(|s| s.magnitude_nt()).sum::<f64>() / rest.len() as f64;
    assert!((30_000.0..70_000.0).contains(&mean), "|B| {mean}");

    handle
        .command(SimCommand::SetActivity(Activity::Spin))
        .unwrap();
    handle.command(SimCommand::SetSpeedUp(40.0)).unwrap();
    // Spinning turns the axes through the field: x takes both signs within a few seconds.
    let (spin, _) = collect(&mut rx, |s| {
        s.iter().any(|v| v.raw[0] > 20_000.0) && s.iter().any(|v| v.raw[0] < -20_000.0)
    });
    assert!(spin.windows(2).all(|w| w[1].t > w[0].t));
    assert_eq!(handle.operator().map(|o| o.activity), Some(Activity::Spin));
    let stats = handle.join();
    assert_eq!(stats.dropped, 0);
}

#[test]
fn commands_go_only_to_the_simulator() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.csv");
    std::fs::write(&p, "1,2,3\n").unwrap();
    let spec = SourceSpec::parse(&format!("file:{}", p.display())).unwrap();
    let (_rx, handle) = spawn_source(
        spec,
        &resolve_sensor("generic").unwrap(),
        SourceOptions::default(),
    )
    .unwrap();
    let e = handle
        .command(SimCommand::SetActivity(Activity::Rest))
        .unwrap_err();
    assert!(e.to_string().contains("only sim"), "{e}");
    assert!(handle.operator().is_none());
}

fn replay(spec: &str, profile: &SensorProfile) -> (Vec<Sample>, SourceStats) {
    let spec = SourceSpec::parse(spec).unwrap();
    let (mut rx, handle) = spawn_source(spec, profile, SourceOptions::default()).unwrap();
    let (samples, ended) = collect(&mut rx, |_| false);
    assert!(ended);
    (samples, handle.join())
}

#[test]
fn file_replay_fast_and_realtime_give_the_same_samples() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rec.csv");
    let mut text = String::from("t,x,y,z\n");
    for i in 0..300 {
        text.push_str(&format!(
            "{},{}.25,{},-7.125\n",
            i as f64 * 0.001,
            i,
            1e4 - i as f64
        ));
    }
    text.push_str("0.3,1,2\n");
    std::fs::write(&p, &text).unwrap();
    let profile = resolve_sensor("generic").unwrap();
    let (fast, fast_stats) = replay(&format!("file:{}", p.display()), &profile);
    let (slow, slow_stats) = replay(&format!("file:{}?realtime", p.display()), &profile);
    assert_eq!(fast.len(), 300);
    assert_eq!(fast, slow);
    assert_eq!(fast[299], Sample::new(0.299, [299.25, 9701.0, -7.125]));
    assert_eq!((fast_stats.partial, slow_stats.partial), (1, 1));
    assert_eq!(fast_stats.dropped, 0);
}

#[test]
fn named_columns_go_through_the_readers_with_the_profile_units() {
    // The real MEMS spin: mx,my,mz in gauss, no time column, logged at a steady rate.
    let path = real_spin();
    if !path.exists() {
        eprintln!("NOTE: the real recording is not here; skipping");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let prof = dir.path().join("mems.toml");
    std::fs::write(
        &prof,
        "name = \"mems\"\nmodel = \"MEMS\"\nunits = \"G\"\ndefault_rate_hz = 100.0\n",
    )
    .unwrap();
    let profile = resolve_sensor(prof.to_str().unwrap()).unwrap();
    let (samples, stats) = replay(
        &format!("file:{}?columns=mx,my,mz", path.display()),
        &profile,
    );
    assert_eq!(samples.len(), 12_000);
    assert_eq!(stats.malformed, 0);
    let first = samples[0];
    for (got, want) in first.raw.iter().zip([-13_622.0, 27_370.0, -17_024.0]) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    assert!((samples[100].t - 1.0).abs() < 1e-9);
}

#[test]
fn stdin_records_to_its_end() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let mut child = record("-", "generic", &dir, tmp.path())
        .args(["--rate", "10"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    for i in 0..100 {
        writeln!(stdin, "{i}\t-1.5\t2e3").unwrap();
    }
    writeln!(stdin, "garbage here").unwrap();
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.contains("100 samples") && stdout.contains("malformed 1"),
        "{stdout}"
    );
    let s = fluxmap::io::session::read_session_samples(&dir).unwrap();
    assert_eq!(s.samples[99], Sample::new(9.9, [99.0, -1.5, 2000.0]));
}

#[test]
fn a_burst_never_blocks_the_reader_and_drops_are_counted() {
    use std::net::TcpListener;
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let spec = SourceSpec::parse(&format!("tcp:{addr}")).unwrap();
    let options = SourceOptions {
        channel_batches: 2,
        rate_hz: Some(1000.0),
        ..SourceOptions::default()
    };
    let (mut rx, handle) =
        spawn_source(spec, &resolve_sensor("generic").unwrap(), options).unwrap();
    let (mut conn, _) = listener.accept().unwrap();
    const N: u64 = 100_000;
    let burst: String = (0..N).map(|i| format!("{i},1,2\n")).collect();
    conn.write_all(burst.as_bytes()).unwrap();
    // Nobody reads the channel: the reader must still take the whole burst off the socket.
    let guard = std::time::Instant::now() + Duration::from_secs(30);
    while handle.stats().lines < N {
        assert!(
            std::time::Instant::now() < guard,
            "the reader stalled: {:?}",
            handle.stats()
        );
        std::thread::yield_now();
    }
    drop(conn);
    let rt = runtime();
    let mut samples = Vec::new();
    loop {
        match rt.block_on(async { tokio::time::timeout(Duration::from_secs(30), rx.recv()).await })
        {
            Ok(Some(SourceEvent::Samples(b))) => samples.extend(b),
            Ok(Some(SourceEvent::Lost(_))) => break,
            Ok(Some(_)) => {}
            other => panic!("no loss reported: {other:?}"),
        }
    }
    let stats = handle.join();
    println!(
        "burst of {N}: delivered {}, dropped {}",
        stats.samples, stats.dropped
    );
    assert!(stats.dropped > 0);
    assert_eq!(stats.samples + stats.dropped, N);
    assert_eq!(samples.len() as u64, stats.samples);
    // What was delivered is in order and exact.
    assert!(samples.windows(2).all(|w| w[1].raw[0] > w[0].raw[0]));
}
