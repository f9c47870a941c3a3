//! NMEA 0183 sentences a GNSS receiver sends: GGA (position, fix quality, HDOP), RMC (position,
//! validity, speed and course over ground), VTG (speed and course) and GST (position σ); every
//! other well-formed sentence (GSA, GSV, TXT...) is recognised and passed over. Talkers GP, GN,
//! GL, GA, GB, BD and GQ. The checksum is always verified: a line without one or with a wrong one
//! is a reject with its reason, never a position.
//!
//! A parser of our own rather than the `nmea` crate: the four sentences take ~300 lines, the
//! crate brings `nom` and a sentence set far wider than a survey needs, and the project keeps a
//! lean tree. Property tests (tests/io) cover it: formatted sentences round-trip, arbitrary bytes
//! never panic, any flipped checksum bit is caught.

/// Talkers accepted (GPS, any GNSS, GLONASS, Galileo, BeiDou twice, QZSS).
pub const TALKERS: [&str; 7] = ["GP", "GN", "GL", "GA", "GB", "BD", "GQ"];

/// Longest sentence taken (the standard's 82 characters, with room for receivers that exceed it).
pub const MAX_SENTENCE_BYTES: usize = 200;

#[derive(Clone, Debug, PartialEq)]
pub struct Gga {
    pub talker: String,
    pub utc_s: Option<f64>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub quality: u8,
    pub satellites: Option<u32>,
    pub hdop: Option<f64>,
    pub altitude_m: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Rmc {
    pub talker: String,
    pub utc_s: Option<f64>,
    /// Status 'A' (valid) rather than 'V'.
    pub valid: bool,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub speed_knots: Option<f64>,
    pub course_deg: Option<f64>,
    /// (day, month, year two digits).
    pub date: Option<(u32, u32, u32)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Vtg {
    pub talker: String,
    pub course_true_deg: Option<f64>,
    pub speed_knots: Option<f64>,
    pub speed_kmh: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Gst {
    pub talker: String,
    pub utc_s: Option<f64>,
    pub rms_m: Option<f64>,
    pub sigma_lat_m: Option<f64>,
    pub sigma_lon_m: Option<f64>,
    pub sigma_alt_m: Option<f64>,
}

impl Gst {
    /// Horizontal σ: the root sum of squares of the latitude and longitude σ.
    pub fn horizontal_sigma_m(&self) -> Option<f64> {
        Some(self.sigma_lat_m?.hypot(self.sigma_lon_m?))
    }
}

/// One checked sentence.
#[derive(Clone, Debug, PartialEq)]
pub enum Sentence {
    Gga(Gga),
    Rmc(Rmc),
    Vtg(Vtg),
    Gst(Gst),
    /// A valid sentence of another kind (GSA, GSV, ...), by its talker and type.
    Other {
        talker: String,
        kind: String,
    },
}

/// Why a line is no sentence.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NmeaError {
    #[error("not an NMEA sentence (no leading '$')")]
    NoDollar,
    #[error("longer than {MAX_SENTENCE_BYTES} bytes")]
    TooLong,
    #[error("not printable ASCII")]
    NotAscii,
    #[error("no checksum ('*hh' at the end)")]
    NoChecksum,
    #[error("checksum '{0}' is not two hex digits")]
    BadHex(String),
    #[error("checksum mismatch: the line says {stated:02X}, its bytes give {computed:02X}")]
    Checksum { stated: u8, computed: u8 },
    #[error("unknown talker '{0}' (GP, GN, GL, GA, GB, BD, GQ are read)")]
    Talker(String),
    /// A well-formed epoch that gives no usable fix (no fix, a stale or repeated time, a
    /// position no receiver on foot or vehicle could reach): the reason.
    #[error("{0}")]
    Unusable(String),
    #[error("{kind}: field {field} ('{value}'): {reason}")]
    Field {
        kind: String,
        field: usize,
        value: String,
        reason: &'static str,
    },
}

/// XOR of the bytes between '$' and '*'.
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |a, b| a ^ b)
}

/// `$body*HH` with its checksum.
pub fn with_checksum(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body))
}

/// Checks and parses one line (trailing CR/LF and spaces allowed).
pub fn parse_sentence(line: &str) -> Result<Sentence, NmeaError> {
    let line = line.trim_end_matches(['\r', '\n', ' ']);
    if line.len() > MAX_SENTENCE_BYTES {
        return Err(NmeaError::TooLong);
    }
    if !line.bytes().all(|b| (0x20..0x7f).contains(&b)) {
        return Err(NmeaError::NotAscii);
    }
    let rest = line.strip_prefix('$').ok_or(NmeaError::NoDollar)?;
    let (body, hex) = rest.rsplit_once('*').ok_or(NmeaError::NoChecksum)?;
    let stated = (hex.len() == 2)
        .then(|| u8::from_str_radix(hex, 16).ok())
        .flatten()
        .ok_or_else(|| NmeaError::BadHex(hex.to_string()))?;
    let computed = checksum(body);
    if stated != computed {
        return Err(NmeaError::Checksum { stated, computed });
    }
    let fields: Vec<&str> = body.split(',').collect();
    let address = fields[0];
    if address.len() < 5 || !address.is_char_boundary(2) {
        return Err(NmeaError::Talker(address.to_string()));
    }
    let (talker, kind) = address.split_at(2);
    if !TALKERS.contains(&talker) {
        return Err(NmeaError::Talker(talker.to_string()));
    }
    let f = Fields {
        kind,
        fields: &fields,
    };
    let talker = talker.to_string();
    Ok(match kind {
        "GGA" => Sentence::Gga(Gga {
            talker,
            utc_s: f.time(1)?,
            lat_deg: f.angle(2, 3, 2, ('N', 'S'))?,
            lon_deg: f.angle(4, 5, 3, ('E', 'W'))?,
            quality: f.number::<u8>(6)?.unwrap_or(0),
            satellites: f.number(7)?,
            hdop: f.dilution(8)?,
            altitude_m: f.real(9)?,
        }),
        "RMC" => Sentence::Rmc(Rmc {
            talker,
            utc_s: f.time(1)?,
            valid: f.get(2) == "A",
            lat_deg: f.angle(3, 4, 2, ('N', 'S'))?,
            lon_deg: f.angle(5, 6, 3, ('E', 'W'))?,
            speed_knots: f.real(7)?,
            course_deg: f.real(8)?,
            date: f.date(9)?,
        }),
        "VTG" => Sentence::Vtg(Vtg {
            talker,
            course_true_deg: f.real(1)?,
            speed_knots: f.real(5)?,
            speed_kmh: f.real(7)?,
        }),
        "GST" => Sentence::Gst(Gst {
            talker,
            utc_s: f.time(1)?,
            rms_m: f.deviation(2)?,
            sigma_lat_m: f.deviation(6)?,
            sigma_lon_m: f.deviation(7)?,
            sigma_alt_m: f.deviation(8)?,
        }),
        _ => Sentence::Other {
            talker,
            kind: kind.to_string(),
        },
    })
}

struct Fields<'a> {
    kind: &'a str,
    fields: &'a [&'a str],
}

impl Fields<'_> {
    fn get(&self, i: usize) -> &str {
        self.fields.get(i).copied().unwrap_or("")
    }

    fn bad(&self, i: usize, reason: &'static str) -> NmeaError {
        NmeaError::Field {
            kind: self.kind.to_string(),
            field: i,
            value: self.get(i).to_string(),
            reason,
        }
    }

    fn real(&self, i: usize) -> Result<Option<f64>, NmeaError> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(self.bad(i, "not a number")),
        }
    }

    /// A dilution of precision: a ratio of σ's, never below zero. A negative one is no
    /// measurement but a corrupt field (its checksum may still hold), as a bad number is.
    fn dilution(&self, i: usize) -> Result<Option<f64>, NmeaError> {
        match self.real(i)? {
            Some(v) if v < 0.0 => Err(self.bad(i, "a dilution of precision below zero")),
            v => Ok(v),
        }
    }

    /// A standard deviation or an RMS (GST's): never below zero. A negative one is a corrupt
    /// field, not a σ whose sign the root sum of squares would hide.
    fn deviation(&self, i: usize) -> Result<Option<f64>, NmeaError> {
        match self.real(i)? {
            Some(v) if v < 0.0 => Err(self.bad(i, "a standard deviation below zero")),
            v => Ok(v),
        }
    }

    fn number<T: std::str::FromStr>(&self, i: usize) -> Result<Option<T>, NmeaError> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        s.parse()
            .map(Some)
            .map_err(|_| self.bad(i, "not a whole number"))
    }

    /// hhmmss[.ss] → seconds of the day.
    fn time(&self, i: usize) -> Result<Option<f64>, NmeaError> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        let bad = || self.bad(i, "not a time hhmmss.ss");
        if s.len() < 6 || !s.is_char_boundary(6) || !s[..6].bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        let h: f64 = s[0..2].parse().map_err(|_| bad())?;
        let m: f64 = s[2..4].parse().map_err(|_| bad())?;
        let sec: f64 = s[4..].parse().map_err(|_| bad())?;
        if h >= 24.0 || m >= 60.0 || !(0.0..61.0).contains(&sec) {
            return Err(bad());
        }
        Ok(Some(h * 3600.0 + m * 60.0 + sec))
    }

    /// (d)ddmm.mmmm and a hemisphere letter → signed degrees.
    fn angle(
        &self,
        i: usize,
        hemi: usize,
        deg_digits: usize,
        letters: (char, char),
    ) -> Result<Option<f64>, NmeaError> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        let bad = || self.bad(i, "not an angle (d)ddmm.mmmm");
        let dot = s.find('.').unwrap_or(s.len());
        if dot != deg_digits + 2 || !s.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
            return Err(bad());
        }
        let deg: f64 = s[..deg_digits].parse().map_err(|_| bad())?;
        let min: f64 = s[deg_digits..].parse().map_err(|_| bad())?;
        let limit = if deg_digits == 2 { 90.0 } else { 180.0 };
        let v = deg + min / 60.0;
        if min >= 60.0 || v > limit {
            return Err(bad());
        }
        let h = self.get(hemi);
        let sign = if h == letters.0.to_string() {
            1.0
        } else if h == letters.1.to_string() {
            -1.0
        } else {
            return Err(self.bad(hemi, "not a hemisphere letter"));
        };
        Ok(Some(sign * v))
    }

    fn date(&self, i: usize) -> Result<Option<(u32, u32, u32)>, NmeaError> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        let bad = || self.bad(i, "not a date ddmmyy");
        if s.len() != 6 || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        let p = |a: usize| s[a..a + 2].parse::<u32>().map_err(|_| bad());
        let (d, m, y) = (p(0)?, p(2)?, p(4)?);
        if !(1..=31).contains(&d) || !(1..=12).contains(&m) {
            return Err(bad());
        }
        Ok(Some((d, m, y)))
    }
}

/// hhmmss.ss of seconds of the day.
pub fn format_time(utc_s: f64) -> String {
    let cs = (utc_s.rem_euclid(86_400.0) * 100.0).round() as u64 % 8_640_000;
    let (h, m, s) = (cs / 360_000, (cs / 6000) % 60, (cs % 6000) as f64 / 100.0);
    format!("{h:02}{m:02}{s:05.2}")
}

/// (d)ddmm.mmmmmmm and the hemisphere letter (7 decimals of a minute: 0.2 mm).
pub fn format_angle(v_deg: f64, deg_digits: usize, letters: (char, char)) -> (String, char) {
    let a = v_deg.abs();
    let mut deg = a.floor();
    let mut min = ((a - deg) * 60.0 * 1e7).round() / 1e7;
    if min >= 60.0 {
        deg += 1.0;
        min -= 60.0;
    }
    let letter = if v_deg < 0.0 { letters.1 } else { letters.0 };
    (
        format!("{:0w$}{:010.7}", deg as u32, min, w = deg_digits),
        letter,
    )
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map(|x| format!("{x:.decimals$}")).unwrap_or_default()
}

/// A GGA sentence with its checksum.
pub fn format_gga(g: &Gga) -> String {
    let (lat, ns) = g
        .lat_deg
        .map(|v| format_angle(v, 2, ('N', 'S')))
        .map_or((String::new(), String::new()), |(a, l)| (a, l.to_string()));
    let (lon, ew) = g
        .lon_deg
        .map(|v| format_angle(v, 3, ('E', 'W')))
        .map_or((String::new(), String::new()), |(a, l)| (a, l.to_string()));
    with_checksum(&format!(
        "{}GGA,{},{lat},{ns},{lon},{ew},{},{},{},{},M,0.0,M,,",
        g.talker,
        g.utc_s.map(format_time).unwrap_or_default(),
        g.quality,
        g.satellites.map(|n| format!("{n:02}")).unwrap_or_default(),
        opt(g.hdop, 2),
        opt(g.altitude_m, 3),
    ))
}

/// An RMC sentence with its checksum.
pub fn format_rmc(r: &Rmc) -> String {
    let (lat, ns) = r
        .lat_deg
        .map(|v| format_angle(v, 2, ('N', 'S')))
        .map_or((String::new(), String::new()), |(a, l)| (a, l.to_string()));
    let (lon, ew) = r
        .lon_deg
        .map(|v| format_angle(v, 3, ('E', 'W')))
        .map_or((String::new(), String::new()), |(a, l)| (a, l.to_string()));
    with_checksum(&format!(
        "{}RMC,{},{},{lat},{ns},{lon},{ew},{},{},{},,,{}",
        r.talker,
        r.utc_s.map(format_time).unwrap_or_default(),
        if r.valid { 'A' } else { 'V' },
        opt(r.speed_knots, 3),
        opt(r.course_deg, 2),
        r.date
            .map(|(d, m, y)| format!("{d:02}{m:02}{y:02}"))
            .unwrap_or_default(),
        if r.valid { 'A' } else { 'N' },
    ))
}

/// A GST sentence with its checksum (the ellipse's axes and orientation left empty).
pub fn format_gst(g: &Gst) -> String {
    with_checksum(&format!(
        "{}GST,{},{},,,,{},{},{}",
        g.talker,
        g.utc_s.map(format_time).unwrap_or_default(),
        opt(g.rms_m, 3),
        opt(g.sigma_lat_m, 3),
        opt(g.sigma_lon_m, 3),
        opt(g.sigma_alt_m, 3),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_real_gga_parses() {
        let s = "$GPGGA,141917.00,6001.31475,N,03013.95043,E,1,08,1.06,1.5,M,15.9,M,,*58";
        let Sentence::Gga(g) = parse_sentence(s).unwrap() else {
            panic!()
        };
        assert_eq!(g.quality, 1);
        assert_eq!(g.hdop, Some(1.06));
        assert!((g.lat_deg.unwrap() - (60.0 + 1.31475 / 60.0)).abs() < 1e-12);
        assert!((g.utc_s.unwrap() - (14.0 * 3600.0 + 19.0 * 60.0 + 17.0)).abs() < 1e-9);
    }

    #[test]
    fn rejects_say_why() {
        let e = |s: &str| parse_sentence(s).unwrap_err();
        assert_eq!(e("$GSENSORD,-0.120,-0.060,0.060"), NmeaError::NoChecksum);
        assert!(matches!(
            e("$GPGGA,141917.00,6001.31475,N,03013.95043,E,1,08,1.06,1.5,M,15.9,M,,*59"),
            NmeaError::Checksum {
                stated: 0x59,
                computed: 0x58
            }
        ));
        assert!(matches!(e(&with_checksum("XXGGA,1")), NmeaError::Talker(_)));
        assert!(matches!(
            e(&with_checksum("GPGGA,99")),
            NmeaError::Field { field: 1, .. }
        ));
        assert_eq!(e("GPGGA*00"), NmeaError::NoDollar);
        assert!(matches!(
            e(&with_checksum(
                "GPGGA,141917.00,6001.31475,N,03013.95043,E,1,08,-1.06,1.5,M,15.9,M,,"
            )),
            NmeaError::Field {
                field: 8,
                reason: "a dilution of precision below zero",
                ..
            }
        ));
        // A GST σ below zero (its root sum of squares would have hidden the sign).
        assert!(matches!(
            e(&with_checksum(
                "GPGST,141917.00,0.006,,,,-0.011,0.013,0.020"
            )),
            NmeaError::Field {
                field: 6,
                reason: "a standard deviation below zero",
                ..
            }
        ));
        assert!(
            parse_sentence(&with_checksum("GPGST,141917.00,0.006,,,,0.011,0.013,0.020")).is_ok()
        );
    }

    #[test]
    fn south_and_west_are_negative_and_format_round_trips() {
        let g = Gga {
            talker: "GN".into(),
            utc_s: Some(36_000.25),
            lat_deg: Some(-33.912_345_678),
            lon_deg: Some(-70.5),
            quality: 4,
            satellites: Some(14),
            hdop: Some(0.7),
            altitude_m: Some(512.25),
        };
        let s = format_gga(&g);
        let Sentence::Gga(back) = parse_sentence(&s).unwrap() else {
            panic!("{s}")
        };
        assert!(
            (back.lat_deg.unwrap() - g.lat_deg.unwrap()).abs() < 1e-8,
            "{s}"
        );
        assert_eq!(back.lon_deg, g.lon_deg);
        assert_eq!(
            (back.quality, back.hdop, back.utc_s),
            (4, Some(0.7), Some(36_000.25))
        );
    }
}
