//! `map --base BASE.csv`: the base-station file read and judged by
//! [`crate::survey::base_check`] before it corrects anything: times that do not increase and a
//! base not in nT are refused, rows its field cannot have moved to are left out by line, and
//! the survey's samples outside its span are counted ([`Base::coverage`]); a base that covers
//! none of them is refused.

use crate::survey::base_check::{BaseCoverage, BaseRefused, BaseRow, screen_base};
use crate::survey::process::BaseStation;
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

/// A base station read and screened.
#[derive(Clone, Debug)]
pub struct Base {
    pub path: PathBuf,
    pub station: BaseStation,
    /// What the map's report says of it: the rows left out (the first by line, then a count).
    pub notes: Vec<String>,
}

/// Reads a base-station CSV: columns `t` and `total` (or the first two columns), nT. Rows
/// that are not a number pair are left out with a warning by line, as before.
pub fn read_base_station(path: &Path) -> anyhow::Result<Base> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .with_context(|| format!("cannot read base station {}", path.display()))?;
    let headers = rdr
        .headers()
        .with_context(|| format!("{}: no header", path.display()))?
        .clone();
    let col = |name: &str, fallback: usize| {
        headers
            .iter()
            .position(|h| h.trim().eq_ignore_ascii_case(name))
            .unwrap_or(fallback)
    };
    let (ct, cv) = (col("t", 0), col("total", 1));
    let mut rows = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.with_context(|| format!("{}:{line}", path.display()))?;
        let get = |c: usize| rec.get(c).and_then(|s| s.trim().parse::<f64>().ok());
        match (get(ct), get(cv)) {
            (Some(t), Some(v)) if t.is_finite() && v.is_finite() => rows.push(BaseRow {
                line,
                t,
                total_nt: v,
            }),
            _ => eprintln!(
                "warning: {}:{line}: not a number pair (t, total); row left out",
                path.display()
            ),
        }
    }
    if rows.is_empty() {
        bail!("base station {}: no valid (t, total) rows", path.display());
    }
    let screened = screen_base(&rows).map_err(|e| refusal(path, &e))?;
    let shown = super::common::SHOWN_BAD_ROWS;
    let mut notes: Vec<String> = screened
        .left_out
        .iter()
        .take(shown)
        .map(|l| {
            format!(
                "{}:{}: base reading {} nT left out: {}",
                path.display(),
                l.line,
                l.total_nt,
                l.why.describe()
            )
        })
        .collect();
    if screened.left_out.len() > shown {
        notes.push(format!(
            "{}: {} more base readings left out",
            path.display(),
            screened.left_out.len() - shown
        ));
    }
    Ok(Base {
        path: path.to_path_buf(),
        station: screened.station,
        notes,
    })
}

/// The refusal by file (and line, when it is of one).
fn refusal(path: &Path, e: &BaseRefused) -> anyhow::Error {
    match e.line() {
        Some(line) => anyhow::anyhow!("{}:{line}: {e}", path.display()),
        None => anyhow::anyhow!("{}: {e}", path.display()),
    }
}

impl Base {
    /// The station alone, its notes said on stderr (for the maps whose report has no place
    /// for them: a positioned file's, a GNSS session's).
    pub fn warned(self) -> BaseStation {
        for n in &self.notes {
            eprintln!("warning: {n}");
        }
        self.station
    }

    /// The survey's sample times against the base's span: refused when none lies in it; the
    /// warning for those outside it, if any.
    pub fn coverage(&self, times: impl IntoIterator<Item = f64>) -> anyhow::Result<Option<String>> {
        let mut c = BaseCoverage::new(&self.station);
        times.into_iter().for_each(|t| c.push(t));
        self.verdict(&c)
    }

    /// The verdict of a coverage fed elsewhere (a pass over the samples), by file.
    pub fn verdict(&self, c: &BaseCoverage) -> anyhow::Result<Option<String>> {
        let w = c.verdict().map_err(|e| refusal(&self.path, &e))?;
        Ok(w.map(|w| format!("{}: {w}", self.path.display())))
    }
}
