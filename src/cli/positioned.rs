//! `fluxmap map FILE` / `grid FILE` on a survey that carries its own positions: read (columns
//! by name), process (diurnal, background, levelling, despike, destagger), place, grid, pick
//! targets inside the surveyed hull, write the georeferenced bundle, report.

use super::map::{GridSummary, OutputArgs, Shown, ascii_map, bundle_files, grid_summary};
use crate::calib::Correction;
use crate::io::export::{BundlePart, MapBundle, write_map_bundle_with};
use crate::io::export_geo::{
    Crs, depth_note, sidecar, targets_geo_csv, targets_geojson, wkt, world_file_text,
};
use crate::io::map_png::PngOptions;
use crate::io::positioned::{ColumnArgs, ColumnChoice, PositionedFile, ValueKind, read_positioned};
use crate::survey::geo::Placement;
use crate::survey::gnss_screen::{MAX_JUMP_SLACK_M, ScreenReason, screen_points};
use crate::survey::grid::{GridOptions, grid_points};
use crate::survey::hull::Hull;
use crate::survey::lines::{lines_from_labels, lines_from_turns};
use crate::survey::positioned::{
    Background, LineLevelling, PositionedOptions, ProcessedTrack, Track, process_track,
};
use crate::survey::process::BaseStation;
use crate::survey::targets::{Target, TargetReport, find_targets, keep_within_hull};
use anyhow::Context;

mod bounded;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// `map`'s flags for positioned files.
#[derive(Debug, Default, Clone, clap::Args)]
pub struct PositionedArgs {
    /// Positioned file: the x (easting) column, name or 1-based number (default: found by name).
    #[arg(long, value_name = "COL")]
    pub x: Option<String>,
    /// Positioned file: the y (northing) column.
    #[arg(long, value_name = "COL")]
    pub y: Option<String>,
    /// Positioned file: the value column (a total field, or a gradient).
    #[arg(long, value_name = "COL")]
    pub value: Option<String>,
    /// Positioned file: the line column (default: found by name, or from `Line` headers, or
    /// from the track's turns).
    #[arg(long, value_name = "COL")]
    pub line: Option<String>,
    /// Positioned file: how each line is levelled.
    #[arg(long, value_enum, default_value_t = LineLevelling::Median)]
    pub level: LineLevelling,
    /// Positioned file: keep the stagger (it is measured and removed by default).
    #[arg(long)]
    pub no_destagger: bool,
}

impl PositionedArgs {
    pub fn columns(&self) -> ColumnArgs {
        ColumnArgs {
            x: self.x.clone(),
            y: self.y.clone(),
            value: self.value.clone(),
            line: self.line.clone(),
        }
    }

    /// True when a flag only a positioned file takes was given.
    pub fn asked(&self) -> bool {
        self.x.is_some() || self.y.is_some() || self.value.is_some() || self.line.is_some()
    }
}

/// One positioned run's inputs.
pub struct PositionedRun<'a> {
    pub file: &'a Path,
    pub columns: ColumnArgs,
    pub processing: PositionedOptions,
    /// For a raw vector: its calibration (`None`: the raw |B|).
    pub correction: Option<Correction>,
    pub base: Option<BaseStation>,
    pub out: &'a OutputArgs,
    pub inputs: Vec<&'a Path>,
    /// `Some(true)`: read in two passes, in bounded memory; `Some(false)`: whole; `None`: by
    /// the file's size ([`bounded::BOUNDED_FROM_BYTES`]).
    pub bounded: Option<bool>,
    /// The strips a plan on the command line has (`map FILE --strips N`): lines found off it
    /// are said.
    pub planned_strips: Option<usize>,
}

/// A positioned file read and processed, whole or in bounded memory.
pub(crate) struct Reading {
    pub track: ProcessedTrack,
    pub columns: ColumnChoice,
    pub samples: usize,
    pub rows_left_out: usize,
    /// The first rows left out, by line.
    pub bad_rows: Vec<(usize, String)>,
    /// Points screened as jumps (far from both neighbours), left out.
    pub points_screened: usize,
    /// The points the grid is triangulated from (x, y, value), before any placement: the
    /// track's folded into sub-cells. Held and bounded alike, so one file makes one grid.
    pub grid_points: (Vec<f64>, Vec<f64>, Vec<f64>),
}

/// The points of a positioned file screened as jumps ([`screen_points`]), said in one line:
/// how many, the first by its line and its neighbour's (`line_of`: a point's line).
pub(crate) fn screened_points_warning(
    file: &Path,
    count: usize,
    first: Option<(usize, usize, f64)>,
) -> Option<String> {
    let (line, neighbour, distance_m) = first?;
    (count > 0).then(|| {
        format!(
            "{}: {count} {} screened as {} (over {MAX_JUMP_SLACK_M:.0} m from the points either side, which agree) and left out, first at line {line}: {distance_m:.0} m from the point at line {neighbour}",
            file.display(),
            if count == 1 { "point" } else { "points" },
            if count == 1 { "a jump" } else { "jumps" },
        )
    })
}

/// The whole file read and processed; its grid's points folded into sub-cells of `cell_m`'s
/// rule, as the bounded read folds them.
fn read_whole(r: &PositionedRun<'_>, cell_m: f64) -> anyhow::Result<Reading> {
    let mut f = read_positioned(r.file, &r.columns)?;
    let mut warnings = Vec::new();
    // A point far from both its neighbours (a glitch of the logger's GNSS, a typo) is left
    // out and said, not gridded into an empty map.
    let s = screen_points(&f.x_m, &f.y_m);
    let first = s.screened.first().and_then(|x| match x.reason {
        ScreenReason::Jump {
            distance_m,
            neighbour,
            ..
        } => Some((f.row_lines[x.index], f.row_lines[neighbour], distance_m)),
        _ => None,
    });
    let points_screened = s.screened.len();
    warnings.extend(screened_points_warning(r.file, points_screened, first));
    if points_screened > 0 {
        f.retain_rows(|i| !s.is_screened(i));
    }
    let values = values_of(&f, r.correction.as_ref(), &mut warnings);
    let track = track_of(&f, values);
    let mut processed = process_track(&track, r.base.as_ref(), &r.processing);
    warnings.append(&mut processed.warnings);
    processed.warnings = warnings;
    let grid_points = crate::survey::positioned::folded_for_grid(
        &processed,
        crate::survey::positioned::grid_sub_cell_m(cell_m),
    );
    Ok(Reading {
        track: processed,
        columns: f.columns,
        samples: f.x_m.len(),
        rows_left_out: f.bad_rows.len(),
        bad_rows: f.bad_rows,
        points_screened,
        grid_points,
    })
}

#[derive(Debug, Serialize)]
pub struct TargetRow {
    pub x: f64,
    pub y: f64,
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    pub amplitude_nt: f64,
    /// None when unresolved (see `depth_note`) or not fitted.
    pub depth_m: Option<f64>,
    pub depth_note: String,
    pub sigma_x_m: Option<f64>,
    pub sigma_y_m: Option<f64>,
    pub sigma_depth_m: Option<f64>,
    pub moment_am2: Option<f64>,
    pub quality: f64,
    pub lobes: usize,
}

/// The report of a positioned map.
#[derive(Debug, Serialize)]
pub struct PositionedReport {
    pub file: String,
    pub samples: usize,
    pub rows_left_out: usize,
    /// Points screened as jumps (far from both neighbours, which agree), left out.
    pub points_screened: usize,
    pub columns: ColumnChoice,
    pub lines: usize,
    pub background: Background,
    pub stagger_m: Option<f64>,
    pub destaggered: bool,
    /// Whether the stagger was looked for (`map`: unless --no-destagger; `grid`: never).
    pub stagger_asked: bool,
    pub spikes: usize,
    pub diurnal_range_nt: Option<f64>,
    pub frame: Option<String>,
    pub placement: Option<Placement>,
    pub warnings: Vec<String>,
    pub grid: GridSummary,
    pub noise_sigma_nt: f64,
    pub threshold_nt: f64,
    pub targets_outside_hull: usize,
    pub targets: Vec<TargetRow>,
    pub written: Vec<String>,
}

/// Said when a raw vector is mapped without a calibration.
const RAW_VECTOR_WARNING: &str =
    "no calibration: the raw |B| of the vector is mapped (heading errors stay)";

/// The values to map: the file's, or the |B| of its vectors through the calibration.
fn values_of(
    f: &PositionedFile,
    correction: Option<&Correction>,
    warnings: &mut Vec<String>,
) -> Vec<f64> {
    match &f.vector {
        Some(v) => {
            let c = correction.copied().unwrap_or(Correction::IDENTITY);
            if correction.is_none() {
                warnings.push(RAW_VECTOR_WARNING.into());
            }
            v.iter()
                .map(|b| crate::sample::norm3(c.apply(*b)))
                .collect()
        }
        None => f.value.clone(),
    }
}

fn track_of(f: &PositionedFile, value: Vec<f64>) -> Track {
    let line = match &f.line_label {
        Some(l) => lines_from_labels(l),
        None => lines_from_turns(&f.x_m, &f.y_m),
    };
    Track {
        x_m: f.x_m.clone(),
        y_m: f.y_m.clone(),
        value,
        line,
        t_s: f.t_s.clone(),
    }
}

/// Runs the positioned map and prints its report.
pub fn run(r: PositionedRun<'_>) -> anyhow::Result<()> {
    let out = r.out;
    let mut outputs = vec![
        out.grid_out.as_deref(),
        out.png.as_deref(),
        out.targets_out.as_deref(),
        out.georef.targets_geojson.as_deref(),
    ];
    let prj = out.grid_out.as_deref().map(|p| sidecar(p, "prj"));
    let pgw = out.png.as_deref().map(|p| sidecar(p, "pgw"));
    outputs.push(prj.as_deref());
    outputs.push(pgw.as_deref());
    super::common::check_outputs(&outputs, &r.inputs)?;
    refuse_directories(&outputs)?;
    out.check_cell()?;
    let mut topt = out.target_options()?;
    let placement = out.georef.placement()?;
    let cell_m = out.cell.unwrap_or(0.25);
    let reading = if bounded::wants_bounded(&r) {
        bounded::read(&r, cell_m)?
    } else {
        read_whole(&r, cell_m)?
    };
    let Reading {
        track: processed,
        columns,
        samples,
        rows_left_out,
        bad_rows,
        points_screened,
        grid_points: folded,
    } = reading;
    let crs = out.georef.crs(columns.projected_to)?;
    let mut warnings = Vec::new();
    for (line, reason) in bad_rows.iter().take(5) {
        eprintln!(
            "warning: {}:{line}: {reason} (row left out)",
            r.file.display()
        );
    }
    if rows_left_out > 5 {
        eprintln!(
            "warning: {}: {} more rows left out",
            r.file.display(),
            rows_left_out - 5
        );
    }
    warnings.extend(processed.warnings.iter().cloned());
    if columns.value_kind == ValueKind::Gradient {
        warnings.push("the value is a gradient: targets are placed on its peaks, but depths and moments come from a total-field dipole model and are indicative only".into());
    }
    if let Some(planned) = r.planned_strips {
        warnings.extend(crate::survey::plan::line_count_warning(
            "lines",
            &line_lengths_m(&processed),
            planned,
        ));
    }
    let (xs, ys) = placed(&processed, placement);
    if let Some(p) = placement {
        // The field's declination was given from the survey's +y; the grid's +y is now north.
        topt.field.declination_deg += p.azimuth_deg;
    }
    let (gx, gy) = placed_xy(&folded.0, &folded.1, placement);
    // Too little ground for a map refused, a small one said (as `map` does), judged on the
    // points the grid is made from.
    warnings.extend(super::map::walk_coverage(r.file, &gx, &gy, cell_m)?);
    let grid = grid_points(
        &gx,
        &gy,
        &folded.2,
        &GridOptions {
            cell_m,
            max_edge_m: out.max_edge,
        },
    )
    .with_context(|| r.file.display().to_string())?;
    let points: Vec<(f64, f64, f64)> = (0..xs.len())
        .map(|i| (xs[i], ys[i], processed.value[i]))
        .collect();
    let mut targets = find_targets(&grid, &points, &topt);
    let outside = keep_within_hull(&mut targets, &Hull::of(&xs, &ys), 0.0);
    if crs.as_ref().is_some_and(|c| wkt(c).is_none()) && out.grid_out.is_some() {
        warnings.push(format!(
            "{}: no definition here to write a .prj from; the grid is in its coordinates",
            crs.as_ref().map(Crs::name).unwrap_or_default()
        ));
    }
    if placement.is_some() && crs.is_none() {
        warnings.push(
            "placed with --origin but no frame named (--epsg or --utm-zone): no .prj, no lat/lon"
                .into(),
        );
    }
    let summary = grid_summary(&grid);
    // The file's points (bounded, `xs` are the sub-cells they were folded into).
    warnings.extend(sparse_grid_warning(&summary, samples));
    let written = write_all(out, &grid, &targets, crs.as_ref(), prj, pgw)?;
    let report = PositionedReport {
        file: r.file.display().to_string(),
        samples,
        rows_left_out,
        points_screened,
        columns,
        lines: processed.lines,
        background: processed.background.clone(),
        stagger_m: processed.stagger_m,
        destaggered: processed.destaggered,
        stagger_asked: r.processing.destagger,
        spikes: processed.spikes,
        diurnal_range_nt: processed.diurnal_range_nt,
        frame: crs.as_ref().map(Crs::name),
        placement,
        warnings,
        grid: summary,
        noise_sigma_nt: targets.noise_sigma_nt,
        threshold_nt: targets.threshold_nt,
        targets_outside_hull: outside,
        targets: rows(&targets.targets, crs.as_ref()),
        written,
    };
    if out.ascii && !out.json {
        say_part!("{}", ascii_map(&grid, &targets.targets, out.ascii_width));
    }
    print(&report, out.json)
}

/// Below this share of its cells filled a grid is mostly empty: said, never silent.
const SPARSE_GRID_PCT: f64 = 5.0;

/// The warning of a grid mostly empty (points far apart, or a few far from the rest).
pub(crate) fn sparse_grid_warning(g: &GridSummary, points: usize) -> Option<String> {
    (g.filled_pct < SPARSE_GRID_PCT).then(|| {
        format!(
            "the grid is {:.1} % filled: its {points} points spread over {:.0} × {:.0} m but leave most of it empty (points far from the rest, or lines further apart than --max-edge bridges)",
            g.filled_pct,
            g.nx as f64 * g.cell_m,
            g.ny as f64 * g.cell_m
        )
    })
}

/// The processed points in the output frame: placed when asked, else as they are.
fn placed(p: &ProcessedTrack, placement: Option<Placement>) -> (Vec<f64>, Vec<f64>) {
    placed_xy(&p.x_m, &p.y_m, placement)
}

/// Points `(xs, ys)` in the output frame: placed when asked, else as they are.
fn placed_xy(xs: &[f64], ys: &[f64], placement: Option<Placement>) -> (Vec<f64>, Vec<f64>) {
    match placement {
        Some(pl) => xs.iter().zip(ys).map(|(&x, &y)| pl.place(x, y)).unzip(),
        None => (xs.to_vec(), ys.to_vec()),
    }
}

/// Refuses an output, or a sidecar (`.prj`, `.pgw`) beside one, that is a directory, before
/// anything is written: found only when writing it, the outputs before it were already written
/// by a run that then failed.
pub(super) fn refuse_directories(outputs: &[Option<&Path>]) -> anyhow::Result<()> {
    for p in outputs.iter().flatten() {
        if p.is_dir() {
            anyhow::bail!(
                "cannot write {}: is a directory, not a file; nothing was written",
                p.display()
            );
        }
    }
    Ok(())
}

/// The bundle and its georeferenced sidecars; what was written.
pub(super) fn write_all(
    out: &OutputArgs,
    grid: &crate::survey::grid::Grid,
    targets: &TargetReport,
    crs: Option<&Crs>,
    prj: Option<PathBuf>,
    pgw: Option<PathBuf>,
) -> anyhow::Result<Vec<String>> {
    let mut files = bundle_files(out);
    // In a known frame the targets carry lat/lon and σ: their CSV is the georeferenced one
    // (the plain one's columns first). Otherwise the plain contract `targets.csv`.
    if crs.is_some() {
        files.retain(|(part, _)| *part != BundlePart::Targets);
    }
    let bundle = MapBundle {
        grid,
        targets: &targets.targets,
        points: &[],
    };
    // The sidecars go in the bundle's all-or-none set: a refused run writes none of them.
    let mut extra: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    if let (Some(p), true) = (&out.targets_out, crs.is_some()) {
        extra.push((
            p.clone(),
            targets_geo_csv(&targets.targets, crs).into_bytes(),
        ));
    }
    if let Some(p) = &out.georef.targets_geojson {
        extra.push((
            p.clone(),
            targets_geojson(&targets.targets, crs).into_bytes(),
        ));
    }
    if let (Some(p), Some(text)) = (prj, crs.and_then(wkt)) {
        extra.push((p, text.into_bytes()));
    }
    if let Some(p) = pgw {
        extra.push((
            p,
            world_file_text(grid, &PngOptions::default()).into_bytes(),
        ));
    }
    let written = write_map_bundle_with(&bundle, &files, extra)?;
    Ok(written.iter().map(|p| p.display().to_string()).collect())
}

pub(super) fn rows(targets: &[Target], crs: Option<&Crs>) -> Vec<TargetRow> {
    let fin = |v: f64| v.is_finite().then_some(v);
    let proj = crs.and_then(Crs::projection);
    targets
        .iter()
        .map(|t| {
            let ll = proj.map(|p| p.inverse(t.x_m, t.y_m));
            TargetRow {
                x: t.x_m,
                y: t.y_m,
                lat: ll.map(|l| l.0),
                lon: ll.map(|l| l.1),
                amplitude_nt: t.amplitude_nt,
                depth_m: if t.depth_unresolved {
                    None
                } else {
                    fin(t.depth_m)
                },
                depth_note: depth_note(t),
                sigma_x_m: fin(t.sigma_x_m),
                sigma_y_m: fin(t.sigma_y_m),
                sigma_depth_m: fin(t.sigma_depth_m),
                moment_am2: fin(t.moment_am2),
                quality: t.quality,
                lobes: t.lobes,
            }
        })
        .collect()
}

/// After a target count: how many targets fitted outside the surveyed area were dropped.
pub(super) fn outside_hull_note(dropped: usize) -> String {
    if dropped > 0 {
        format!(" ({dropped} outside the surveyed area dropped)")
    } else {
        String::new()
    }
}

/// The base station's line of a report, when one was used.
pub(super) fn say_diurnal(range_nt: Option<f64>) {
    if let Some(d) = range_nt {
        say!("base station: diurnal variation of {d:.1} nT removed");
    }
}

fn print(r: &PositionedReport, json: bool) -> anyhow::Result<()> {
    if json {
        say!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    say!("{}: {} points on {} lines", r.file, r.samples, r.lines);
    say!("{}", r.columns.describe());
    say!("background: {}", r.background.how);
    say_diurnal(r.diurnal_range_nt);
    match (r.stagger_m, r.destaggered) {
        (Some(s), true) => say!(
            "stagger: {:+.3} m measured between the two directions, removed",
            Shown(s)
        ),
        (Some(s), false) => say!(
            "stagger: {:+.3} m measured between the two directions, kept",
            Shown(s)
        ),
        (None, _) if r.stagger_asked => {
            say!("stagger: not measurable (no clear anomaly on neighbouring lines)")
        }
        (None, _) => {}
    }
    if let Some(f) = &r.frame {
        say!("frame: {f}");
    }
    for w in &r.warnings {
        say!("warning: {w}");
    }
    say!("{}", r.grid.line(""));
    say!(
        "noise σ {:.2}, threshold {:.1}, {} targets{}",
        r.noise_sigma_nt,
        r.threshold_nt,
        r.targets.len(),
        outside_hull_note(r.targets_outside_hull)
    );
    if !r.targets.is_empty() {
        say!("         x m         y m   ±xy m   amp nT   depth m  ±d m  moment A·m²  quality");
        for t in &r.targets {
            let o = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
            let sxy = match (t.sigma_x_m, t.sigma_y_m) {
                (Some(a), Some(b)) => Some(a.hypot(b)),
                _ => None,
            };
            let depth = if t.depth_note.is_empty() {
                o(t.depth_m, 2)
            } else {
                t.depth_note.clone()
            };
            say!(
                "  {:10.2} {:11.2} {:>7} {:8.1} {:>9} {:>5} {:>12} {:8.3}",
                Shown(t.x),
                Shown(t.y),
                o(sxy, 2),
                t.amplitude_nt,
                depth,
                o(t.sigma_depth_m, 2),
                o(t.moment_am2, 3),
                t.quality
            );
        }
    }
    for w in &r.written {
        say!("wrote {w}");
    }
    Ok(())
}

/// `map FILE` on a positioned file: the map's flags that apply to it.
pub fn run_map(args: super::map::Args) -> anyhow::Result<()> {
    let mut inputs: Vec<&Path> = vec![&args.file];
    inputs.extend(args.calibration.as_deref());
    inputs.extend(args.base.as_deref());
    let correction = args
        .calibration
        .as_deref()
        .map(|p| super::common::read_calibration(p).map(|c| c.correction()))
        .transpose()?;
    let base = args
        .base
        .as_deref()
        .map(super::map_base::read_base_station)
        .transpose()?
        .map(super::map_base::Base::warned);
    let processing = PositionedOptions {
        levelling: if args.no_level {
            LineLevelling::None
        } else {
            args.positioned.level
        },
        despike: (!args.no_despike).then(crate::survey::process::Despike::default),
        destagger: !args.positioned.no_destagger,
        ..PositionedOptions::default()
    };
    run(PositionedRun {
        file: &args.file,
        columns: args.positioned.columns(),
        processing,
        correction,
        base,
        out: &args.out,
        inputs,
        bounded: bounded_choice(args.bounded, args.in_memory),
        planned_strips: args.strips,
    })
}

/// Each line's length, m: the diagonal of its points' extent (the held track's points come in
/// walking order, the bounded one's sub-cells not: the extent serves both).
fn line_lengths_m(t: &ProcessedTrack) -> Vec<f64> {
    let mut boxes = vec![
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY
        ];
        t.lines
    ];
    for ((&x, &y), &l) in t.x_m.iter().zip(&t.y_m).zip(&t.line) {
        if let Some(b) = boxes.get_mut(l as usize)
            && x.is_finite()
            && y.is_finite()
        {
            *b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        }
    }
    boxes
        .iter()
        .map(|b| {
            if b[1] >= b[0] {
                (b[1] - b[0]).hypot(b[3] - b[2])
            } else {
                0.0
            }
        })
        .collect()
}

/// `--bounded` / `--in-memory` as the run's choice (`None`: by the file's size).
pub fn bounded_choice(bounded: bool, in_memory: bool) -> Option<bool> {
    match (bounded, in_memory) {
        (true, _) => Some(true),
        (_, true) => Some(false),
        _ => None,
    }
}

/// `grid FILE` with columns found by name: gridded as given, an absolute field reduced to an
/// anomaly, targets kept within the surveyed hull.
pub fn run_grid(
    file: &Path,
    columns: ColumnArgs,
    out: &OutputArgs,
    bounded: Option<bool>,
) -> anyhow::Result<()> {
    run(PositionedRun {
        file,
        columns,
        processing: PositionedOptions {
            levelling: LineLevelling::Off,
            despike: None,
            destagger: false,
            ..PositionedOptions::default()
        },
        correction: None,
        base: None,
        out,
        inputs: vec![file],
        bounded,
        planned_strips: None,
    })
}
