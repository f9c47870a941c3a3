//! `fluxmap grid`: grid data that are already positioned (x, y, value columns) — GPS-tagged
//! loggers, other instruments, or `fluxmap map --points-out`.

use super::map::{
    GridSummary, OutputArgs, Report, ascii_map, grid_summary, print_report, target_rows,
    write_outputs,
};
use crate::survey::grid::{GridOptions, grid_points};
use crate::survey::targets::find_targets;
use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// The points file (CSV with a header), or a session directory (its walk is mapped with
    /// its plan and calibration, as `map SESSION_DIR` does).
    #[arg(value_name = "POINTS.csv|SESSION_DIR")]
    pub file: PathBuf,
    /// Column with x, m (name, or 1-based number).
    #[arg(long, default_value = "x", value_name = "COL")]
    pub x: String,
    /// Column with y, m.
    #[arg(long, default_value = "y", value_name = "COL")]
    pub y: String,
    /// Column with the value, nT.
    #[arg(long, default_value = "value_nt", value_name = "COL")]
    pub value: String,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Columns of x, y and value, and the rows refused (line, reason).
pub struct Points {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub vs: Vec<f64>,
    pub bad: Vec<(usize, String)>,
}

fn column(headers: &csv::StringRecord, want: &str, path: &Path) -> anyhow::Result<usize> {
    if let Some(i) = headers.iter().position(|h| h.trim() == want) {
        return Ok(i);
    }
    if let Ok(k) = want.parse::<usize>()
        && k >= 1
        && k <= headers.len()
    {
        return Ok(k - 1);
    }
    let names: Vec<&str> = headers.iter().collect();
    bail!(
        "{}: no column '{want}' (columns: {})",
        path.display(),
        names.join(", ")
    )
}

/// Reads x, y and value columns; rows that are not three finite numbers are refused with their
/// line numbers.
pub fn read_points(path: &Path, x: &str, y: &str, v: &str) -> anyhow::Result<Points> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let headers = rdr
        .headers()
        .with_context(|| format!("{}: cannot read the header", path.display()))?
        .clone();
    let (cx, cy, cv) = (
        column(&headers, x, path)?,
        column(&headers, y, path)?,
        column(&headers, v, path)?,
    );
    let mut p = Points {
        xs: Vec::new(),
        ys: Vec::new(),
        vs: Vec::new(),
        bad: Vec::new(),
    };
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                p.bad.push((line, e.to_string()));
                continue;
            }
        };
        let get = |c: usize| {
            rec.get(c)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        match (get(cx), get(cy), get(cv)) {
            (Some(a), Some(b), Some(c)) => {
                p.xs.push(a);
                p.ys.push(b);
                p.vs.push(c);
            }
            _ => p
                .bad
                .push((line, "x, y and value must be finite numbers".into())),
        }
    }
    Ok(p)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if super::session_input::is_session_dir(&args.file) {
        return grid_session(args);
    }
    super::common::check_outputs(
        &[
            args.out.grid_out.as_deref(),
            args.out.png.as_deref(),
            args.out.targets_out.as_deref(),
        ],
        &[&args.file],
    )?;
    args.out.check_cell()?;
    let topt = args.out.target_options()?;
    let pts = read_points(&args.file, &args.x, &args.y, &args.value)?;
    for (line, reason) in pts.bad.iter().take(10) {
        eprintln!(
            "warning: {}:{line}: {reason} (row left out)",
            args.file.display()
        );
    }
    if pts.bad.len() > 10 {
        eprintln!(
            "warning: {}: {} more rows left out",
            args.file.display(),
            pts.bad.len() - 10
        );
    }
    if pts.xs.is_empty() {
        bail!(
            "{}: no rows with finite x, y and value",
            args.file.display()
        );
    }
    let opts = GridOptions {
        cell_m: args.out.cell.unwrap_or(0.25),
        max_edge_m: args.out.max_edge,
    };
    let grid = grid_points(&pts.xs, &pts.ys, &pts.vs, &opts)
        .with_context(|| format!("{}", args.file.display()))?;
    let triples: Vec<(f64, f64, f64)> = (0..pts.xs.len())
        .map(|i| (pts.xs[i], pts.ys[i], pts.vs[i]))
        .collect();
    let targets = find_targets(&grid, &triples, &topt);
    let written = write_outputs(&args.out, &grid, &targets)?;
    let mut warnings = Vec::new();
    if !pts.bad.is_empty() {
        warnings.push(format!("{} rows left out", pts.bad.len()));
    }
    let g: GridSummary = grid_summary(&grid);
    if g.filled_pct < 1.0 {
        warnings.push(
            "almost nothing could be gridded: are x and y in metres, and the cell right?".into(),
        );
    }
    let report = Report {
        file: args.file.display().to_string(),
        samples: pts.xs.len(),
        rows_left_out: pts.bad.len(),
        strips_found: 0,
        strips_planned: 0,
        warnings,
        grid: g,
        noise_sigma_nt: targets.noise_sigma_nt,
        threshold_nt: targets.threshold_nt,
        targets: target_rows(&targets.targets),
        stagger_m: None,
        written,
    };
    if args.out.ascii && !args.out.json {
        say_part!(
            "{}",
            ascii_map(&grid, &targets.targets, args.out.ascii_width)
        );
    }
    print_report(&report, args.out.json)
}

/// `grid SESSION_DIR`: the session's walk gridded as `map SESSION_DIR` grids it.
fn grid_session(args: Args) -> anyhow::Result<()> {
    super::map::run(super::map::Args {
        file: args.file,
        sensor: "generic".into(),
        out: args.out,
        ..super::map::Args::default()
    })
}
