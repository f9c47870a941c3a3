//! NMEA 0183: a real receiver's log (a dashcam's, St Petersburg 2016) parses with every
//! checksum verified, its own `$GSENSORD` lines kept as rejects, and gives a track whose speed
//! from positions matches the log's speed over ground within 5 %; and the parser's properties.

use crate::support::gnss::dashcam_log;
use fluxmap::io::gnss::nmea::{
    Gga, NmeaError, Sentence, format_gga, parse_sentence, with_checksum,
};
use fluxmap::io::gnss::{logged_speeds_m_s, read_nmea_log};
use fluxmap::survey::gnss_track::speeds_m_s;
use proptest::prelude::*;

#[test]
fn the_dashcam_log_parses_with_checksums_verified() {
    let text = std::fs::read_to_string(dashcam_log()).unwrap();
    let (fixes, counts, rejects, frame) = read_nmea_log(&text, None);
    eprintln!(
        "dashcam: {counts:?}, frame {:?}",
        frame.map(|f| f.zone.label())
    );
    assert_eq!(counts.good, 472);
    assert_eq!(counts.bad_checksum, 0);
    assert_eq!(counts.other_rejects, 62);
    assert!(
        rejects
            .iter()
            .all(|r| r.text.starts_with("$GSENSORD") && r.error == NmeaError::NoChecksum)
    );
    assert_eq!(fixes.len(), 61);
    assert_eq!(frame.unwrap().zone.epsg(), 32636);
    // One flipped character is caught.
    let broken = text.replacen("6001.31475,N", "6001.31476,N", 1);
    let (_, c2, _, _) = read_nmea_log(&broken, None);
    assert_eq!(c2.bad_checksum, 1);
}

#[test]
fn speed_from_positions_matches_the_logged_speed_over_ground() {
    let text = std::fs::read_to_string(dashcam_log()).unwrap();
    let (fixes, _, _, _) = read_nmea_log(&text, None);
    let logged: Vec<(f64, f64)> = logged_speeds_m_s(&text)
        .into_iter()
        .filter_map(|(t, v)| Some((t?, v)))
        .collect();
    let from_positions = speeds_m_s(&fixes);
    // Over the whole drive: distance by positions against the logged speed integrated.
    let d_pos: f64 = fixes
        .windows(2)
        .map(|w| (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m))
        .sum();
    let d_log: f64 = logged
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    let whole = (d_pos - d_log).abs() / d_log;
    eprintln!(
        "dashcam: {d_pos:.1} m by positions, {d_log:.1} m by logged speed ({:.2} %)",
        100.0 * whole
    );
    assert!(whole <= 0.05);
    // Second by second while moving (above 3 m/s).
    let mut worst = 0.0f64;
    for (t, v) in &from_positions {
        let near: Vec<f64> = logged
            .iter()
            .filter(|(u, _)| (u - t).abs() <= 0.51)
            .map(|x| x.1)
            .collect();
        if near.len() == 2 && near.iter().all(|v| *v > 3.0) {
            let mean = 0.5 * (near[0] + near[1]);
            worst = worst.max((v - mean).abs() / mean);
        }
    }
    eprintln!(
        "dashcam: worst second-by-second speed disagreement {:.2} %",
        100.0 * worst
    );
    assert!(worst <= 0.05, "{worst}");
}

proptest! {
    #[test]
    fn formatted_gga_round_trips(
        lat in -89.9f64..89.9, lon in -179.9f64..179.9, q in 0u8..9,
        hdop in 0.5f64..20.0, utc in 0.0f64..86_399.0,
    ) {
        let utc = (utc * 100.0).round() / 100.0;
        let hdop = (hdop * 100.0).round() / 100.0;
        let g = Gga { talker: "GN".into(), utc_s: Some(utc), lat_deg: Some(lat), lon_deg: Some(lon),
            quality: q, satellites: Some(9), hdop: Some(hdop), altitude_m: Some(12.5) };
        let s = format_gga(&g);
        let Ok(Sentence::Gga(b)) = parse_sentence(&s) else { panic!("{s}") };
        prop_assert!((b.lat_deg.unwrap() - lat).abs() < 1e-8);
        prop_assert!((b.lon_deg.unwrap() - lon).abs() < 1e-8);
        prop_assert_eq!((b.quality, b.hdop), (q, Some(hdop)));
        prop_assert!((b.utc_s.unwrap() - utc).abs() < 1e-6);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let s = String::from_utf8_lossy(&bytes);
        let _ = parse_sentence(&s);
        let _ = parse_sentence(&format!("$GP{s}"));
        let _ = parse_sentence(&with_checksum(&format!("GPGGA,{s}")));
    }

    #[test]
    fn any_flipped_checksum_bit_is_caught(bit in 0u32..8, lat in -80.0f64..80.0) {
        let g = Gga { talker: "GP".into(), utc_s: Some(1.0), lat_deg: Some(lat), lon_deg: Some(3.0),
            quality: 1, satellites: None, hdop: None, altitude_m: None };
        let s = format_gga(&g);
        let (body, hex) = s.rsplit_once('*').unwrap();
        let flipped = u8::from_str_radix(hex, 16).unwrap() ^ (1 << bit);
        let bad = format!("{body}*{flipped:02X}");
        let is_checksum_error = matches!(parse_sentence(&bad), Err(NmeaError::Checksum { .. }));
        prop_assert!(is_checksum_error);
    }
}
