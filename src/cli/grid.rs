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
    /// Column with x, m (name, or 1-based number; default: found by name — x, easting, E,
    /// or lat/lon projected to UTM).
    #[arg(long, value_name = "COL")]
    pub x: Option<String>,
    /// Column with y, m (default: found by name — y, northing, N).
    #[arg(long, value_name = "COL")]
    pub y: Option<String>,
    /// Column with the value, nT (default: found by name — value_nt, TF, MAG, TOP_RDG, …, or a
    /// gradient such as VRT_GRAD).
    #[arg(long, value_name = "COL")]
    pub value: Option<String>,
    /// Column with the line (default: found by name, or `Line` headers).
    #[arg(long, value_name = "COL")]
    pub line: Option<String>,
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
    let (Some(x), Some(y), Some(value)) = (args.x.clone(), args.y.clone(), args.value.clone()) else {
        // Columns found by their names: the positioned reader's way.
        let columns = crate::io::positioned::ColumnArgs {
            x: args.x.clone(),
            y: args.y.clone(),
            value: args.value.clone(),
            line: args.line.clone(),
        };
        return super::positioned::run_grid(&args.file, columns, &args.out);
    };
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
    let mut pts = read_points(&args.file, &x, &y, &value)?;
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
    // An absolute total field is reduced to an anomaly before anything is picked from it.
    let mut background = Vec::new();
    if crate::survey::positioned::looks_absolute(&pts.vs) {
        let m = crate::survey::process::median(&pts.vs);
        pts.vs.iter_mut().for_each(|v| *v -= m);
        background.push(format!(
            "the values look like the absolute total field (median {m:.1} nT): reduced to an anomaly by the survey's median"
        ));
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
    let mut targets = find_targets(&grid, &triples, &topt);
    let outside = crate::survey::targets::keep_within_hull(
        &mut targets,
        &crate::survey::hull::Hull::of(&pts.xs, &pts.ys),
        0.0,
    );
    let written = write_outputs(&args.out, &grid, &targets)?;
    let mut warnings = background;
    if outside > 0 {
        warnings.push(format!("{outside} targets outside the surveyed area dropped"));
    }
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
