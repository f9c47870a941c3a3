//! How a session writes its numbers: a simulated session to a fixed 10 µs (at 3 kHz: 1/30 of a
//! sample period) / 0.001 nT (compact: a 3 kHz session within 450 MB an hour), a sensor's
//! exactly (the digits it sent; a time it did not send, stamped from the arrivals, at the same
//! 10 µs), the calibration of a session replayed the same as of the samples it was written
//! from, and the sessions written before (17 significant digits, 1 µs) still read and resume.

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
        // As the TUI opens a session: the profile's rate.
        rate_hz: Some(3000.0),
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
fn a_simulated_session_keeps_10_us_and_0_001_nt_and_stays_within_450_mb_an_hour() {
    let dir = tempfile::tempdir().unwrap();
    // The eighth hour: its times have the most digits.
    let a = minute_at_3khz(7.0 * 3600.0);
    let back = written(dir.path(), "sim", &a);
    assert_eq!(back.len(), a.len());
    for (w, b) in a.iter().zip(&back) {
        assert!((w.t - b.t).abs() <= 5e-6 + 1e-9, "{} {}", w.t, b.t);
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
    assert_eq!(row, "25200.00033,21034.598,-3.012,43210.983", "{row}");
}

#[test]
fn a_sensors_session_keeps_the_digits_it_sent() {
    let dir = tempfile::tempdir().unwrap();
    let sent = [
        "0.000333,48000.123456,-12.5,0.000001",
        "1234.5,-45012.34567891,7,1e-9",
        "1234.500000001,0.30000000000000004,48000,-0",
    ];
    let parse = |line: &str| {
        let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        Sample::new(v[0], [v[1], v[2], v[3]])
    };
    let mut samples: Vec<Sample> = sent.iter().map(|l| parse(l)).collect();
    // A line without a time, stamped from its arrival: the clock's arithmetic, not the sensor's.
    let stamped = 3600.0 + 1.0 / 3000.0;
    samples.push(Sample::new(stamped, [1.25, -2.5, 3.0]));
    let back = written(dir.path(), "serial:/dev/ttyUSB0?baud=115200", &samples);
    assert_eq!(back[..3], samples[..3], "every digit sent comes back");
    assert_eq!(back[3], Sample::new(3600.00033, [1.25, -2.5, 3.0]));
    let text = std::fs::read_to_string(dir.path().join(SAMPLES_FILE)).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(
        rows,
        [
            "0.000333,48000.123456,-12.5,0.000001",
            "1234.5,-45012.34567891,7,0.000000001",
            "1234.500000001,0.30000000000000004,48000,-0",
            // Not 3600.0003333333334: 17 digits of a clock with no µs-level truth.
            "3600.00033,1.25,-2.5,3",
        ]
    );
}

#[test]
fn a_sensors_3_khz_session_stamped_by_arrival_stays_within_450_mb_an_hour() {
    // A 24-bit sensor at 3 kHz sending x,y,z to 0.001 nT, stamped by the arrival clock (a
    // smooth clock: first + n periods, each time 17 significant digits of arithmetic).
    let dir = tempfile::tempdir().unwrap();
    let t0 = 7.0 * 3600.0 + 0.123_456_7;
    let sent: Vec<Sample> = minute_at_3khz(0.0)
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let thousandths = s.raw.map(|v| (v * 1000.0).round() / 1000.0);
            Sample::new(t0 + i as f64 * (1.0 / 2999.7), thousandths)
        })
        .collect();
    let back = written(dir.path(), "tcp:192.168.1.20:4001", &sent);
    for (w, b) in sent.iter().zip(&back) {
        assert_eq!(w.raw, b.raw, "the sensor's digits");
        assert!((w.t - b.t).abs() <= 5e-6 + 1e-9, "{} {}", w.t, b.t);
    }
    let bytes = std::fs::metadata(dir.path().join(SAMPLES_FILE))
        .unwrap()
        .len();
    let per_hour_mb = (bytes - SAMPLES_HEADER.len() as u64 - 1) as f64 * 60.0 / 1e6;
    eprintln!("a sensor's 3 kHz session stamped by arrival, hour 8: {per_hour_mb:.0} MB an hour");
    assert!(per_hour_mb <= 450.0, "{per_hour_mb:.0} MB an hour");
}

#[test]
fn a_replayed_simulated_session_calibrates_as_its_samples_do() {
    use crate::support::sim::{heading_error_nt, hold_for, hold_means, sim_spin, spec_errors};
    use fluxmap::calib::{CalibOptions, calibrate};
    use fluxmap::io::profiles::shipped;
    use fluxmap::sim::run::Scenario;
    use fluxmap::sim::sensor::SensorModel;
    // The time written at 10 µs moves the median sample step (333.3 µs written as 330 and
    // 340): the calibration takes its derivatives and its smear from it. Its result on the
    // session read back must be the one on the samples as simulated.
    let profile = shipped("mag649").unwrap();
    let sensor = SensorModel::with_errors(&profile, spec_errors());
    let spin = sim_spin(
        &sensor,
        3000.0,
        1,
        crate::support::sim::spin_for(60.0, 90.0),
        21,
    );
    let dir = tempfile::tempdir().unwrap();
    let back = written(dir.path(), "sim", &spin);
    assert_eq!(back.len(), spin.len());
    let opts = CalibOptions::for_profile(&profile);
    let (exact, replayed) = (
        calibrate(&spin, &opts).unwrap(),
        calibrate(&back, &opts).unwrap(),
    );
    let mut held = Scenario::new(sensor.clone(), hold_for(100.0 * 0.6, 100), 22);
    held.chain.rate_hz = 3000.0;
    let holds = hold_means(held, 0.05);
    // Every held orientation's corrected |B|, by the one and by the other.
    let worst_nt = holds
        .iter()
        .map(|h| (exact.correction.magnitude_nt(*h) - replayed.correction.magnitude_nt(*h)).abs())
        .fold(0.0, f64::max);
    let offsets_nt =
        [0, 1, 2].map(|k| (exact.correction.offset_nt[k] - replayed.correction.offset_nt[k]).abs());
    eprintln!(
        "a replayed session's calibration: |B| of {} holds within {worst_nt:.1e} nT of the samples', offsets within {:.1e} nT; heading error {:.3} / {:.3} nT",
        holds.len(),
        offsets_nt.iter().fold(0.0f64, |m, d| m.max(*d)),
        heading_error_nt(&exact.correction, &holds),
        heading_error_nt(&replayed.correction, &holds),
    );
    // Stated tolerance: 0.01 nT on any corrected |B| (the sensor's noise is 0.1 nT).
    assert!(worst_nt <= 0.01, "{worst_nt} nT");
    assert!(offsets_nt.iter().all(|d| *d <= 0.01), "{offsets_nt:?}");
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
    assert!((back[1999].t - a[1999].t).abs() <= 5e-6 + 1e-9);
}

#[test]
fn every_reader_reads_a_session_old_and_new_alike() {
    use fluxmap::io::readers::{ReadOptions, read_recording};
    use fluxmap::io::session::{SampleRows, session_last_t};
    let a = minute_at_3khz(3.0 * 3600.0);
    // New: the simulator's 10 µs / 0.001 nT; old: every number as `Display` writes it.
    let new = tempfile::tempdir().unwrap();
    let new_back = written(new.path(), "sim", &a[..5000]);
    let old = tempfile::tempdir().unwrap();
    Session::create(old.path(), meta("sim"))
        .unwrap()
        .close()
        .unwrap();
    let mut text = format!("{SAMPLES_HEADER}\n");
    for s in &a[..5000] {
        text.push_str(&format!("{},{},{},{}\n", s.t, s.raw[0], s.raw[1], s.raw[2]));
    }
    std::fs::write(old.path().join(SAMPLES_FILE), &text).unwrap();
    for (dir, want) in [(new.path(), &new_back[..]), (old.path(), &a[..5000])] {
        // The command line's reader, the session's whole and streamed, the resume's last time.
        let rec = read_recording(&dir.join(SAMPLES_FILE), &ReadOptions::default()).unwrap();
        assert_eq!(rec.samples, want);
        assert_eq!(read_session_samples(dir).unwrap().samples, want);
        let streamed: Vec<Sample> = SampleRows::open(dir).unwrap().map(|s| s.unwrap()).collect();
        assert_eq!(streamed, want);
        assert_eq!(session_last_t(dir).unwrap(), Some(want[4999].t));
    }
}

/// Seen (a new user truncating a copy of a session's `samples.csv` while `map SESSION --bounded`
/// read it): the map said "no strips found", the part left passing for the whole walk. A
/// session's rows cut short under the reader are refused, naming the file and saying it shrank,
/// as the command line's reader refuses a file.
#[test]
fn session_rows_cut_short_while_read_are_refused_saying_it_shrank() {
    use fluxmap::io::session::SampleRows;
    let dir = tempfile::tempdir().unwrap();
    let mut text = format!("{SAMPLES_HEADER}\n");
    // Over the reader's 1 MB buffer, so the cut is met by a later read.
    for i in 0..100_000 {
        text.push_str(&format!("{},1.5,2.5,45000.125\n", i as f64 * 0.001));
    }
    let path = dir.path().join(SAMPLES_FILE);
    std::fs::write(&path, &text).unwrap();
    let mut rows = SampleRows::open(dir.path()).unwrap();
    assert!(rows.next().unwrap().is_ok());
    let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    f.set_len(text.len() as u64 / 2).unwrap();
    let err = rows
        .find_map(|r| r.err())
        .expect("rows cut short under the reader are refused");
    let e = err.to_string();
    assert!(e.contains(SAMPLES_FILE) && e.contains("shrank"), "{e}");
}
