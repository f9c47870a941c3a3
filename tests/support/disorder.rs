//! Recordings with small faults of time order or units, made from a clean one: two rows
//! swapped, every row written twice, pairs of rows sharing one stamp, one axis in another
//! unit. The faults an attacker found passing with no word (the time check tolerates a step
//! back of one typical step and takes a repeated stamp as none; the |B| band takes a file
//! whose z is in µT beside x and y in nT).

use std::path::{Path, PathBuf};

/// A narrow-band sensor (30 Hz, first order, 250 Hz), whose calibration undoes the filter's
/// smear from turn rates taken along the rows' times, written as a profile in `dir`.
pub fn narrow_band_profile(dir: &Path) -> PathBuf {
    narrow_band_profile_at(dir, 250)
}

/// The narrow-band sensor of [`narrow_band_profile`] sampled at `rate_hz` (its own file in
/// `dir`, `nb30.toml` at 250 Hz, else `nb30-<rate>hz.toml`).
pub fn narrow_band_profile_at(dir: &Path, rate_hz: u32) -> PathBuf {
    let p = match rate_hz {
        250 => dir.join("nb30.toml"),
        r => dir.join(format!("nb30-{r}hz.toml")),
    };
    std::fs::write(
        &p,
        format!(
            "name = \"nb30\"\nmodel = \"30 Hz test fluxgate\"\ndescription = \"narrow band\"\nunits = \"nT\"\nbandwidth_hz = 30.0\nfilter_order = 1\ndefault_rate_hz = {rate_hz}.0\ninternal_avg = 1\n"
        ),
    )
    .unwrap();
    p
}

/// Rewrites the data rows of a CSV (the header, line 1, kept): `edit` gets the rows' texts
/// and gives the new ones.
pub fn edit_rows(path: &Path, edit: impl FnOnce(Vec<String>) -> Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().map(str::to_string);
    let header = lines.next().unwrap();
    let rows = edit(lines.collect());
    let mut out = header;
    out.push('\n');
    for r in rows {
        out.push_str(&r);
        out.push('\n');
    }
    std::fs::write(path, out).unwrap();
}

/// The data rows at `line` and `line + 1` (file lines, the header on line 1) swapped.
pub fn swap_rows_at_line(path: &Path, line: usize) {
    edit_rows(path, |mut rows| {
        rows.swap(line - 2, line - 1);
        rows
    });
}

/// Every data row written twice, one after the other (a log joined onto itself row by row).
pub fn duplicate_every_row(path: &Path) {
    edit_rows(path, |rows| {
        rows.into_iter().flat_map(|r| [r.clone(), r]).collect()
    });
}

/// Every second data row given the time stamp of the row before it (distinct readings, one
/// stamp a pair: a clock ticking at half the rate the rows come).
pub fn pair_stamps(path: &Path) {
    edit_rows(path, |rows| {
        let mut out: Vec<String> = Vec::with_capacity(rows.len());
        for (i, r) in rows.iter().enumerate() {
            if i % 2 == 1 {
                let t = out[i - 1].split(',').next().unwrap().to_string();
                let rest = r.split_once(',').unwrap().1;
                out.push(format!("{t},{rest}"));
            } else {
                out.push(r.clone());
            }
        }
        out
    });
}

/// Every data row's stamp cut down to its whole millisecond (a steady sampler stamped by a
/// millisecond clock: above 1 kHz most steps zero, the rest one tick), written with three
/// decimals; only the rows `keep` says yes to (by data row, 0-based) are kept.
pub fn millisecond_stamps(path: &Path, keep: impl Fn(usize) -> bool) {
    edit_rows(path, |rows| {
        rows.into_iter()
            .enumerate()
            .filter(|(i, _)| keep(*i))
            .map(|(_, r)| {
                let (t, rest) = r.split_once(',').unwrap();
                let t: f64 = t.parse().unwrap();
                format!("{:.3},{rest}", (t * 1000.0 + 1e-6).floor() / 1000.0)
            })
            .collect()
    });
}

/// Field column `axis` (0 = x) of every data row divided by `factor` (1000: that axis in µT,
/// the others in nT).
pub fn rescale_axis(path: &Path, axis: usize, factor: f64) {
    edit_rows(path, |rows| {
        rows.into_iter()
            .map(|r| {
                let mut f: Vec<String> = r.split(',').map(str::to_string).collect();
                let v: f64 = f[1 + axis].parse().unwrap();
                f[1 + axis] = format!("{}", v / factor);
                f.join(",")
            })
            .collect()
    });
}

/// Every data row's time written in milliseconds (a logger's `t` column in ms, the header
/// still `t`).
pub fn times_in_ms(path: &Path) {
    edit_rows(path, |rows| {
        rows.into_iter()
            .map(|r| {
                let (t, rest) = r.split_once(',').unwrap();
                let t: f64 = t.parse().unwrap();
                format!("{},{rest}", t * 1000.0)
            })
            .collect()
    });
}
