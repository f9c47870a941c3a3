//! A calibration profile checked as it is loaded: the one gate every loader (the commands, the
//! TUI, the store's history) passes through, so a profile that cannot be a magnetometer
//! correction is refused by name and field instead of giving a perfect 0.000 nT p-p (a zero
//! matrix) or `inf` corrected values (a 1e308 entry).
//!
//! What a correction `h_c = M (h_r − b)` of a fluxgate can be: M is 3 × 3 and finite, close to
//! a rotation times a scale near 1 (the raw readings are already in nT), so its condition
//! number is small (a real sensor's axes differ in gain by a few percent: cond ≈ 1.0–1.2; 100
//! leaves room) and its volume scale det(M)^(1/3) is within a factor of 10 of 1; b is finite
//! and within a fluxgate's range. (`condition_number` in the file is the fit's, not M's.)

use super::calibration::Calibration;
use nalgebra::Matrix3;

/// The largest condition number of M a profile may have.
pub const MAX_CONDITION: f64 = 100.0;
/// The range of det(M)^(1/3), M's volume scale (raw nT to corrected nT).
pub const SCALE_RANGE: (f64, f64) = (0.1, 10.0);
/// The range of det(M)^(1/3) of a profile fitted on counts: the matrix then carries the
/// sensor's sensitivity (nT per count: 0.01 for a 16-bit MEMS at ±8 G, 100 for a coarse
/// 8-bit converter), so the band is that of the scale's, around it, not around 1.
pub const COUNTS_SCALE_RANGE: (f64, f64) = (1e-4, 1e4);
/// The largest |b| per axis, nT: 1 mT, ten times the ±100 µT range of common fluxgates.
pub const MAX_OFFSET_NT: f64 = 1e6;
/// The largest corrected field a profile may name, nT (1 mT, as the offset).
pub const MAX_FIELD_NT: f64 = 1e6;

/// Why a profile was refused: the file, the field and what is wrong with it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("calibration {file}: {field}: {reason}")]
pub struct ProfileRefused {
    pub file: String,
    pub field: &'static str,
    pub reason: String,
}

/// A profile that passed, with what the user should hear about it.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedProfile {
    pub calibration: Calibration,
    /// Unknown keys, a newer `fluxmap_version`: each a line naming the file.
    pub warnings: Vec<String>,
}

/// Parses and checks a calibration profile's TOML; `file` names it in errors and warnings.
pub fn check_profile(text: &str, file: &str) -> Result<CheckedProfile, ProfileRefused> {
    let refuse = |field: &'static str, reason: String| ProfileRefused {
        file: file.to_string(),
        field,
        reason,
    };
    let table: toml::Table =
        toml::from_str(text).map_err(|e| refuse("toml", toml_reason(text, &e)))?;
    check_shape(&table, "matrix", 3, 3).map_err(|r| refuse("matrix", r))?;
    check_shape(&table, "offset_nt", 1, 3).map_err(|r| refuse("offset_nt", r))?;
    let calibration: Calibration = table
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| refuse("toml", toml_reason(text, &e)))?;
    let scale_range = match calibration.units {
        Some(crate::profile::Units::Counts) => COUNTS_SCALE_RANGE,
        _ => SCALE_RANGE,
    };
    check_matrix(&calibration.matrix, scale_range).map_err(|r| refuse("matrix", r))?;
    check_offset(&calibration.offset_nt).map_err(|r| refuse("offset_nt", r))?;
    let f = calibration.field_nt;
    if !(f.is_finite() && f > 0.0 && f <= MAX_FIELD_NT) {
        return Err(refuse(
            "field_nt",
            format!("{f} is not a field a sensor measures (0 < field_nt ≤ {MAX_FIELD_NT} nT)"),
        ));
    }
    let mut warnings = unknown_keys(&table, &calibration)
        .into_iter()
        .map(|k| format!("calibration {file}: unknown key '{k}' left unread"))
        .collect::<Vec<_>>();
    if is_newer(&calibration.fluxmap_version, crate::VERSION) {
        warnings.push(format!(
            "calibration {file}: made by fluxmap {}, newer than this {}; fields it added are not read",
            calibration.fluxmap_version,
            crate::VERSION
        ));
    }
    Ok(CheckedProfile {
        calibration,
        warnings,
    })
}

/// A TOML error as its line and message, without the file's text (which could be anything).
fn toml_reason(text: &str, e: &toml::de::Error) -> String {
    match e.span() {
        Some(span) => {
            let line = text.as_bytes()[..span.start.min(text.len())]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            format!("line {line}: {}", e.message())
        }
        None => e.message().to_string(),
    }
}

/// Checks that `key` is `rows` arrays of `cols` numbers (`rows == 1`: one flat array), since
/// the typed read would cut a longer array short without a word.
fn check_shape(table: &toml::Table, key: &str, rows: usize, cols: usize) -> Result<(), String> {
    let Some(value) = table.get(key) else {
        return Err("missing".into());
    };
    let is_number = |v: &toml::Value| v.is_float() || v.is_integer();
    let count = |v: &toml::Value| v.as_array().map(|a| a.len());
    if rows == 1 {
        return match value.as_array() {
            Some(a) if a.len() == cols && a.iter().all(is_number) => Ok(()),
            Some(a) => Err(format!("needs {cols} numbers, has {} entries", a.len())),
            None => Err(format!("needs {cols} numbers")),
        };
    }
    let Some(outer) = value.as_array() else {
        return Err(format!("needs {rows} × {cols} numbers"));
    };
    if outer.len() != rows {
        return Err(format!("needs {rows} rows, has {}", outer.len()));
    }
    for (k, row) in outer.iter().enumerate() {
        match (count(row), row.as_array()) {
            (Some(n), Some(a)) if n == cols && a.iter().all(is_number) => {}
            (Some(n), _) if n != cols => {
                return Err(format!("row {} needs {cols} numbers, has {n}", k + 1));
            }
            _ => return Err(format!("row {} needs {cols} numbers", k + 1)),
        }
    }
    Ok(())
}

/// The condition number (largest over smallest singular value) and determinant of M.
pub fn condition_and_determinant(m: &[[f64; 3]; 3]) -> (f64, f64) {
    let a = Matrix3::from_fn(|i, j| m[i][j]);
    let s = a.singular_values();
    let (hi, lo) = (s.max(), s.min());
    let cond = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    (cond, a.determinant())
}

fn check_matrix(m: &[[f64; 3]; 3], (lo, hi): (f64, f64)) -> Result<(), String> {
    if !m.iter().flatten().all(|v| v.is_finite()) {
        return Err("has an entry that is not a finite number".into());
    }
    let (cond, det) = condition_and_determinant(m);
    // NaN (from an overflowing SVD) is refused too.
    if cond.is_nan() || cond >= MAX_CONDITION {
        return Err(format!(
            "condition number {cond:.3e} is not that of a magnetometer correction (< {MAX_CONDITION}); a singular or degenerate matrix"
        ));
    }
    let scale = det.cbrt();
    if !(scale > lo && scale < hi) {
        return Err(format!(
            "det^(1/3) = {scale:.3e} is outside {lo}…{hi} (the matrix scales the raw readings to corrected nT{})",
            if det < 0.0 {
                "; a negative determinant mirrors the axes"
            } else {
                ""
            }
        ));
    }
    Ok(())
}

fn check_offset(b: &[f64; 3]) -> Result<(), String> {
    match b
        .iter()
        .find(|v| !(v.is_finite() && v.abs() <= MAX_OFFSET_NT))
    {
        Some(v) => Err(format!(
            "{} nT is not an offset of a fluxgate (finite, |b| ≤ {MAX_OFFSET_NT} nT)",
            crate::echo::Num(*v)
        )),
        None => Ok(()),
    }
}

/// Keys of `table` (and of its tables) that the calibration does not read: those missing
/// from the calibration written back.
fn unknown_keys(table: &toml::Table, calibration: &Calibration) -> Vec<String> {
    let Ok(known) = toml::Table::try_from(calibration) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    collect_unknown(table, &known, "", &mut out);
    out
}

fn collect_unknown(given: &toml::Table, known: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in given {
        let path = format!("{prefix}{k}");
        match (v, known.get(k)) {
            (_, None) => out.push(path),
            (toml::Value::Table(g), Some(toml::Value::Table(kn))) => {
                collect_unknown(g, kn, &format!("{path}."), out)
            }
            _ => {}
        }
    }
}

/// True when version `a` ("x.y.z") is newer than `b`; a version that is not numbers is not.
fn is_newer(a: &str, b: &str) -> bool {
    let parse = |v: &str| -> Option<Vec<u64>> {
        v.split(['.', '-', '+'])
            .take(3)
            .map(|p| p.parse().ok())
            .collect()
    };
    match (parse(a), parse(b)) {
        (Some(a), Some(b)) => a > b,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn condition_and_determinant_known_answers() {
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let (c, d) = condition_and_determinant(&id);
        assert!((c - 1.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        let diag = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.5]];
        let (c, d) = condition_and_determinant(&diag);
        assert!((c - 4.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        let rank1 = [[1.0; 3]; 3];
        assert!(condition_and_determinant(&rank1).0 > 1e12);
    }

    #[test]
    fn implausible_matrices_and_offsets_are_named() {
        let r = SCALE_RANGE;
        assert!(check_matrix(&[[0.0; 3]; 3], r).is_err());
        assert!(check_matrix(&[[1e308, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], r).is_err());
        let mirror = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(check_matrix(&mirror, r).unwrap_err().contains("mirrors"));
        let small = [[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]];
        assert!(check_matrix(&small, r).is_err());
        assert!(check_offset(&[0.0, f64::NAN, 0.0]).is_err());
        assert!(check_offset(&[52.0, -7.0, 1e7]).is_err());
        assert!(check_offset(&[52.0, -7.0, -45.0]).is_ok());
    }

    #[test]
    fn a_profile_fitted_on_counts_may_scale_them_to_nt_and_old_ones_still_load() {
        use crate::calib::Calibration;
        use crate::profile::Units;
        // 1,100 counts to 45,000 nT: a scale of ~41, refused for nT readings, taken for counts.
        let cal = Calibration {
            sensor_model: "QMC5883L".into(),
            sensor_serial: "SN1".into(),
            created_utc: "2026-01-01T00:00:00Z".into(),
            method: "ellipsoid-rms".into(),
            normalize: "field".into(),
            units: Some(Units::Counts),
            matrix: [[41.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 42.0]],
            offset_nt: [12.0, -30.0, 4.0],
            field_nt: 45_000.0,
            smear_s2: 0.0,
            samples_used: 1000,
            samples_left_out: 0,
            left_out: Vec::new(),
            coverage_pct: 90.0,
            condition_number: 1.2,
            quality_before: Default::default(),
            quality_after: Default::default(),
            fit_quality: String::new(),
            observability_pct: 0.0,
            fluxmap_version: crate::VERSION.into(),
        };
        let text = cal.to_toml_string().unwrap();
        assert!(text.contains("units = \"counts\""), "{text}");
        let checked = check_profile(&text, "qmc.toml").unwrap();
        assert_eq!(checked.calibration.units, Some(Units::Counts));
        assert!(checked.warnings.is_empty(), "{:?}", checked.warnings);
        let as_nt = text.replace("units = \"counts\"", "units = \"nT\"");
        let e = check_profile(&as_nt, "qmc.toml").unwrap_err();
        assert_eq!(e.field, "matrix");
        // A profile written before units were kept: no units, still loads.
        let old = text
            .replace("units = \"counts\"\n", "")
            .replace("41.0", "1.0")
            .replace("40.0", "1.0")
            .replace("42.0", "1.0");
        assert_eq!(
            check_profile(&old, "old.toml").unwrap().calibration.units,
            None
        );
    }

    #[test]
    fn shapes_are_checked_before_the_typed_read_cuts_them() {
        let t: toml::Table = toml::from_str("m = [[1, 0, 0], [0, 1.0, 0], [0, 0, 1, 0]]").unwrap();
        assert_eq!(
            check_shape(&t, "m", 3, 3).unwrap_err(),
            "row 3 needs 3 numbers, has 4"
        );
        let t: toml::Table = toml::from_str("b = [1.0, 2.0]").unwrap();
        assert!(check_shape(&t, "b", 1, 3).is_err());
        assert!(check_shape(&t, "c", 1, 3).unwrap_err().contains("missing"));
    }

    #[test]
    fn versions_compare_by_number() {
        assert!(is_newer("0.2.0", "0.1.9"));
        assert!(is_newer("0.10.0", "0.9.0"));
        assert!(!is_newer("0.1.0", "0.1.0"));
        assert!(!is_newer("test", "0.1.0"));
    }
}
