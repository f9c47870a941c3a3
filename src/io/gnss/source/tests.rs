use super::*;
use crate::io::gnss::NmeaReject;
use crate::io::gnss::nmea::NmeaError;
use crate::survey::gnss_track::FixQuality;

fn items_until_ended(s: &mut GnssSource) -> Vec<GnssItem> {
    let mut out = Vec::new();
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        if let Some(i) = s.next_item(Duration::from_millis(100)) {
            let end = i == GnssItem::Ended;
            out.push(i);
            if end {
                break;
            }
        }
    }
    out
}

#[test]
fn the_simulated_receiver_is_read_back_through_the_parser() {
    let frame = LocalFrame::about(59.8586, 17.6389).unwrap();
    let o = GnssSimOptions {
        dropout_every_s: 4.0,
        ..GnssSimOptions::default()
    };
    let (mut s, feed) = GnssSource::simulated(o, frame, None).unwrap();
    let track: Vec<(f64, f64, f64)> = (0..2000)
        .map(|i| {
            let t = i as f64 * 0.01;
            (t, 1.0 + 0.8 * t, 2.0)
        })
        .collect();
    for &(t, x, y) in &track {
        assert!(feed.push(t, x, y));
    }
    drop(feed);
    let items = items_until_ended(&mut s);
    let fixes: Vec<Fix> = items
        .iter()
        .filter_map(|i| match i {
            GnssItem::Fix(f) => Some(*f),
            _ => None,
        })
        .collect();
    let direct = crate::sim::gnss::simulate_fixes(&track, &frame, &o);
    assert_eq!(fixes.len(), direct.len());
    for (a, b) in fixes.iter().zip(&direct) {
        // Through NMEA's digits: to the millimetre.
        assert!((a.t - b.t).abs() < 1e-9 && (a.x_m - b.x_m).abs() < 1e-3);
        assert!((a.y_m - b.y_m).abs() < 1e-3 && a.quality == b.quality);
    }
    assert!(!items.iter().any(|i| matches!(i, GnssItem::Reject(_))));
    assert_eq!(s.counts().fixes, fixes.len() as u64);
    assert_eq!(items.last(), Some(&GnssItem::Ended));
}

#[test]
fn a_log_read_as_fast_as_it_goes_keeps_every_fix_and_reject() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("log.nmea");
    let text = fix_log(10, FixQuality::RtkFloat, "\r\n", Some("$GPGGA,broken*00"));
    std::fs::write(&p, &text).unwrap();
    let spec = format!("file:{}", p.display());
    let mut s = GnssSource::open(&spec, FixClock::Utc, None).unwrap();
    let items = items_until_ended(&mut s);
    let n_fix = items
        .iter()
        .filter(|i| matches!(i, GnssItem::Fix(_)))
        .count();
    let n_rej = items
        .iter()
        .filter(|i| matches!(i, GnssItem::Reject(_)))
        .count();
    assert_eq!((n_fix, n_rej), (10, 10), "{items:?}");
    assert!(s.frame().is_some());
    assert!(matches!(
        GnssSource::open("file:/nonexistent/x.nmea", FixClock::Utc, None),
        Err(GnssSourceError::Start { .. })
    ));
    assert!(GnssSource::open("sim", FixClock::Utc, None).is_err());
}

#[test]
fn a_receiver_that_sends_no_fix_is_reported_lost_then_back() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let server = std::thread::spawn(move || {
        use std::io::Write;
        let (mut c, _) = listener.accept().unwrap();
        let gsv = nmea::with_checksum("GPGSV,1,1,00") + "\r\n";
        for _ in 0..(2.0 * QUIET_S) as usize * 5 {
            let _ = c.write_all(gsv.as_bytes());
            std::thread::sleep(Duration::from_millis(100));
        }
        // Two fixes: the first goes out once the second confirms it.
        for utc_s in [10.0, 10.2] {
            let gga = nmea::format_gga(&nmea::Gga {
                talker: "GN".into(),
                utc_s: Some(utc_s),
                lat_deg: Some(59.0),
                lon_deg: Some(18.0),
                quality: 4,
                satellites: Some(10),
                hdop: Some(0.7),
                altitude_m: Some(3.0),
            });
            let _ = c.write_all(format!("{gga}\r\n").as_bytes());
            std::thread::sleep(Duration::from_millis(200));
        }
        std::thread::sleep(Duration::from_millis(300));
    });
    let mut s = GnssSource::open(&format!("tcp:{addr}"), FixClock::Arrival, None).unwrap();
    let mut seen = Vec::new();
    let until = Instant::now() + Duration::from_secs(15);
    while Instant::now() < until && !seen.iter().any(|i| matches!(i, GnssItem::Fix(_))) {
        seen.extend(s.next_item(Duration::from_millis(100)));
    }
    let _ = server.join();
    let kinds: Vec<&str> = seen
        .iter()
        .map(|i| match i {
            GnssItem::Fix(_) => "fix",
            GnssItem::Lost(_) => "lost",
            GnssItem::Back => "back",
            GnssItem::Reject(_) => "reject",
            GnssItem::Ended => "ended",
        })
        .collect();
    assert_eq!(kinds, ["lost", "back", "fix"], "{seen:?}");
    let GnssItem::Fix(f) = seen[2] else {
        unreachable!()
    };
    // Stamped at its arrival: after the quiet seconds.
    assert!(f.t > QUIET_S && f.t < 4.0 * QUIET_S, "{f:?}");
}

/// `n` fixes a second apart, walking east from (59°, 18°), each fix's sentences ended by
/// `end` and followed by `after` (a line of its own) when given.
fn fix_log(n: usize, quality: FixQuality, end: &str, after: Option<&str>) -> String {
    let mut text = String::new();
    for k in 0..n {
        let f = Fix {
            t: k as f64,
            utc_s: Some(36_000.0 + k as f64),
            lat_deg: 59.0,
            lon_deg: 18.0 + 1e-5 * k as f64,
            x_m: 0.0,
            y_m: 0.0,
            quality,
            hdop: Some(0.9),
            sigma_m: None,
        };
        for l in fix_sentences(&f, SIM_DATE)
            .iter()
            .map(String::as_str)
            .chain(after)
        {
            text.push_str(l);
            text.push_str(end);
        }
    }
    text
}

/// RTK-fixed fixes ended by `end`.
fn log_line_ends(n: usize, end: &str) -> String {
    fix_log(n, FixQuality::RtkFixed, end, None)
}

fn fixes_and_rejects(text: &[u8]) -> (usize, Vec<NmeaReject>) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("log.nmea");
    std::fs::write(&p, text).unwrap();
    let mut s = GnssSource::open(&format!("file:{}", p.display()), FixClock::Utc, None).unwrap();
    let items = items_until_ended(&mut s);
    let fixes = items
        .iter()
        .filter(|i| matches!(i, GnssItem::Fix(_)))
        .count();
    let rejects = items
        .into_iter()
        .filter_map(|i| match i {
            GnssItem::Reject(r) => Some(r),
            _ => None,
        })
        .collect();
    (fixes, rejects)
}

/// Seen: a receiver that ends its sentences with CR alone had three good fixes merged into one
/// "longer than 200 bytes" reject.
#[test]
fn sentences_ended_by_cr_alone_are_each_a_sentence() {
    for end in ["\r", "\n", "\r\n"] {
        let (fixes, rejects) = fixes_and_rejects(log_line_ends(6, end).as_bytes());
        assert_eq!(fixes, 6, "{end:?}: {rejects:?}");
        assert!(rejects.is_empty(), "{end:?}: {rejects:?}");
    }
}

/// Seen: a 1 MB line without an end became 257 rejects, and the lines after it were numbered
/// wrong.
#[test]
fn an_endless_line_is_one_reject_and_the_next_lines_keep_their_numbers() {
    let good = log_line_ends(4, "\r\n");
    let per_fix = good.lines().count() / 4;
    let mut text = log_line_ends(2, "\r\n").into_bytes();
    text.extend(std::iter::repeat_n(b'A', 1 << 20));
    text.extend(b"\r\n$GPGGA,broken*00\r\n");
    // As a TCP receiver delivers it: in 4 kB reads.
    let (tx, rx) = std::sync::mpsc::sync_channel(1 << 16);
    let assembler = FixAssembler::new(FixClock::Utc, None);
    let clock = SourceClock::starting_now(0.0);
    let mut feeder = Feeder::new(assembler, tx, Arc::new(Shared::default()), clock, false);
    for chunk in text.chunks(4096) {
        feeder.bytes(chunk);
    }
    feeder.flush_epoch();
    drop(feeder);
    let items: Vec<GnssItem> = rx.try_iter().map(|(item, _)| item).collect();
    let fixes = items
        .iter()
        .filter(|i| matches!(i, GnssItem::Fix(_)))
        .count();
    let rejects: Vec<NmeaReject> = items
        .into_iter()
        .filter_map(|i| match i {
            GnssItem::Reject(r) => Some(r),
            _ => None,
        })
        .collect();
    assert_eq!(fixes, 2, "{rejects:?}");
    assert_eq!(rejects.len(), 2, "{:?}", &rejects[..rejects.len().min(3)]);
    assert_eq!(rejects[0].error, NmeaError::TooLong);
    assert_eq!(rejects[0].line_no as usize, 2 * per_fix + 1);
    assert_eq!(rejects[1].line_no as usize, 2 * per_fix + 2);
}

/// Seen: `file:LOG?realtime` over a log whose UTC stops for longer than [`QUIET_S`] went on
/// silently; a live receiver silent that long is `Lost`, then `Back` at its next fix. The
/// replay says the same.
#[test]
fn a_replayed_log_with_a_gap_is_lost_then_back_as_a_receiver() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("gap.nmea");
    let gap_s = QUIET_S + 1.5;
    let utcs = [0.0, 1.0, 2.0, 2.0 + gap_s, 3.0 + gap_s];
    let mut text = String::new();
    for (k, u) in utcs.iter().enumerate() {
        let f = Fix {
            t: *u,
            utc_s: Some(36_000.0 + u),
            lat_deg: 59.0,
            lon_deg: 18.0 + 1e-5 * k as f64,
            x_m: 0.0,
            y_m: 0.0,
            quality: FixQuality::RtkFixed,
            hdop: Some(0.9),
            sigma_m: None,
        };
        for l in fix_sentences(&f, SIM_DATE) {
            text.push_str(&l);
            text.push_str("\r\n");
        }
    }
    std::fs::write(&p, &text).unwrap();
    let spec = format!("file:{}?realtime", p.display());
    let mut s = GnssSource::open(&spec, FixClock::Arrival, None).unwrap();
    let mut seen = Vec::new();
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until && seen.last().is_none_or(|(i, _)| *i != GnssItem::Ended) {
        if let Some(i) = s.next_item(Duration::from_millis(20)) {
            seen.push((i, Instant::now()));
        }
    }
    let kinds: Vec<&str> = seen
        .iter()
        .filter_map(|(i, _)| match i {
            GnssItem::Fix(_) => Some("fix"),
            GnssItem::Lost(_) => Some("lost"),
            GnssItem::Back => Some("back"),
            GnssItem::Reject(_) => None,
            GnssItem::Ended => Some("ended"),
        })
        .collect();
    assert_eq!(
        kinds,
        ["fix", "fix", "fix", "lost", "back", "fix", "fix", "ended"]
    );
    // Lost while the log is silent, as a receiver is: QUIET_S after its last fix, not when
    // the next one comes.
    let at = |k: fn(&GnssItem) -> bool| seen.iter().find(|(i, _)| k(i)).map(|(_, t)| *t).unwrap();
    let early_s = at(|i| *i == GnssItem::Back)
        .duration_since(at(|i| matches!(i, GnssItem::Lost(_))))
        .as_secs_f64();
    assert!(early_s > 1.0, "lost only {early_s:.2} s before back");
}
