//! How a session writes its numbers: a simulated session to a fixed 1 µs / 0.001 nT (compact:
//! a 3 kHz session within 450 MB an hour), a sensor's exactly (the digits it sent), and the
//! sessions written before (17 significant digits) still read and resume.

use fluxmap::io::session::{
    EVENTS_FILE, EventKind, SAMPLES_FILE, SAMPLES_HEADER, Session, SessionMeta,
    read_session_samples,
};
use fluxmap::sample::Sample;
use std::path::Path;

fn meta(source: &str) -> SessionMeta {
    SessionMeta {
        created_utc: "2026-12-16T07:00:00Z".into(),
        sensor: "mag649".into(),
        source: source.into(),
        ..SessionMeta::default()
    }
}

/// A minute at 3 kHz from `t0_s`, with a field's arithmetic digits (17 significant).
fn minute_at_3khz(t0_s: f64) -> Vec<Sample> {
    (0..180_000)
        .map(|i| {
            let t = t0_s + i as f64 / 3000.0;
            let a = (i as f64 * 1e-3).sin();
            Sample::new(
                t,
                [
                    21_034.567_891_234 + 30.0 * a,
                    -3_012.345_678_912 * a,
                    43_210.987_654_321 - 5.0 * a,
                ],
            )
        })
        .collect()
}

fn written(dir: &Path, source: &str, samples: &[Sample]) -> Vec<Sample> {
    let mut s = Session::create(dir, meta(source)).unwrap();
    s.append(samples).unwrap();
    s.close().unwrap();
    read_session_samples(dir).unwrap().samples
}

#[test]
fn a_simulated_session_keeps_1_us_and_0_001_nt_and_stays_within_450_mb_an_hour() {
    let dir = tempfile::tempdir().unwrap();
    // The eighth hour: its times have the most digits.
    let a = minute_at_3khz(7.0 * 3600.0);
    let back = written(dir.path(), "sim", &a);
    assert_eq!(back.len(), a.len());
    for (w, b) in a.iter().zip(&back) {
        assert!((w.t - b.t).abs() <= 0.5e-6 + 1e-9, "{} {}", w.t, b.t);
        for k in 0..3 {
            assert!((w.raw[k] - b.raw[k]).abs() <= 0.0005 + 1e-9, "{w:?} {b:?}");
        }
    }
    let bytes = std::fs::metadata(dir.path().join(SAMPLES_FILE))
        .unwrap()
        .len();
    let per_hour_mb = (bytes - SAMPLES_HEADER.len() as u64 - 1) as f64 * 60.0 / 1e6;
    eprintln!("a simulated 3 kHz session at hour 8: {per_hour_mb:.0} MB an hour");
    assert!(per_hour_mb <= 450.0, "{per_hour_mb:.0} MB an hour");
    let text = std::fs::read_to_string(dir.path().join(SAMPLES_FILE)).unwrap();
    let row = text.lines().nth(2).unwrap();
    assert_eq!(row, "25200.000333,21034.598,-3.012,43210.983", "{row}");
}

#[test]
fn a_sensors_session_keeps_the_digits_it_sent() {
    let dir = tempfile::tempdir().unwrap();
    let sent = [
        "0.000333,48000.123456,-12.5,0.000001",
        "1234.5,-45012.34567891,7,1e-9",
        "3600.0003333333334,0.30000000000000004,48000,-0",
    ];
    let samples: Vec<Sample> = sent
        .iter()
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
            Sample::new(v[0], [v[1], v[2], v[3]])
        })
        .collect();
    let back = written(dir.path(), "serial:/dev/ttyUSB0?baud=115200", &samples);
    assert_eq!(back, samples);
    let text = std::fs::read_to_string(dir.path().join(SAMPLES_FILE)).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(
        rows,
        [
            "0.000333,48000.123456,-12.5,0.000001",
            "1234.5,-45012.34567891,7,0.000000001",
            "3600.0003333333334,0.30000000000000004,48000,-0",
        ]
    );
}

#[test]
fn an_event_at_a_sample_reads_back_at_that_samples_time() {
    let dir = tempfile::tempdir().unwrap();
    let a = minute_at_3khz(100.0);
    let mut s = Session::create(dir.path(), meta("sim")).unwrap();
    s.append(&a).unwrap();
    s.event(a[12_345].t, EventKind::Marker, "stake").unwrap();
    s.close().unwrap();
    let back = read_session_samples(dir.path()).unwrap().samples;
    let events = std::fs::read_to_string(dir.path().join(EVENTS_FILE)).unwrap();
    let t: f64 = events
        .lines()
        .find(|l| l.contains("marker"))
        .and_then(|l| l.split(',').next())
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(t, back[12_345].t);
}

#[test]
fn a_session_written_before_reads_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let a = minute_at_3khz(10.0);
    // As sessions were written: every number as `Display` writes it, up to 17 digits.
    let mut text = format!("{SAMPLES_HEADER}\n");
    for s in &a[..1000] {
        text.push_str(&format!("{},{},{},{}\n", s.t, s.raw[0], s.raw[1], s.raw[2]));
    }
    let s = Session::create(dir.path(), meta("sim")).unwrap();
    s.close().unwrap();
    std::fs::write(dir.path().join(SAMPLES_FILE), &text).unwrap();
    assert_eq!(read_session_samples(dir.path()).unwrap().samples, a[..1000]);
    let mut s = Session::resume(dir.path()).unwrap();
    assert_eq!(s.meta().counts.samples, 1000);
    assert_eq!(s.last_t(), Some(a[999].t));
    s.append(&a[1000..2000]).unwrap();
    s.close().unwrap();
    let back = read_session_samples(dir.path()).unwrap().samples;
    assert_eq!(back.len(), 2000);
    assert_eq!(back[..1000], a[..1000]);
    assert!((back[1999].t - a[1999].t).abs() <= 0.5e-6 + 1e-9);
}
