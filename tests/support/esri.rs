//! An ESRI ASCII grid (`--grid-out`, the default format) read back, to compare two maps cell
//! by cell.

use std::path::Path;

/// A grid as written: its header and its rows (north first), blank cells as NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct EsriGrid {
    pub ncols: usize,
    pub nrows: usize,
    pub xll_m: f64,
    pub yll_m: f64,
    pub cell_m: f64,
    pub rows: Vec<Vec<f64>>,
}

/// Reads the ESRI ASCII grid at `path` (panics on a malformed one: the tests wrote it).
pub fn read_esri(path: &Path) -> EsriGrid {
    let text = std::fs::read_to_string(path).expect("the grid written");
    let mut head = std::collections::HashMap::new();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let mut w = line.split_whitespace();
        let first = w.next().expect("a word");
        if first.starts_with(|c: char| c.is_ascii_alphabetic()) {
            let v: f64 = w.next().and_then(|v| v.parse().ok()).expect("a number");
            head.insert(first.to_ascii_lowercase(), v);
        } else {
            rows.push(
                line.split_whitespace()
                    .map(|v| v.parse().expect("a number"))
                    .collect(),
            );
        }
    }
    let h = |k: &str| {
        *head
            .get(k)
            .unwrap_or_else(|| panic!("no {k} in {}", path.display()))
    };
    let nodata = head.get("nodata_value").copied();
    for r in &mut rows {
        for v in r.iter_mut() {
            if Some(*v) == nodata {
                *v = f64::NAN;
            }
        }
    }
    EsriGrid {
        ncols: h("ncols") as usize,
        nrows: h("nrows") as usize,
        xll_m: h("xllcorner"),
        yll_m: h("yllcorner"),
        cell_m: h("cellsize"),
        rows,
    }
}
