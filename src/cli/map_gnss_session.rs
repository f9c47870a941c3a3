//! `map SESSION_DIR` / `grid SESSION_DIR` on a session recorded headless with a receiver
//! (`record --gnss`): no `[plan]`, no strips, but `positions.csv`. The walk is placed by its
//! fixes and lined by its turns (`survey::gnss_walk`), processed as a positioned survey
//! (`survey::positioned`), gridded in the receiver's UTM frame and written with its `.prj`,
//! world file and georeferenced targets, each target carrying the positions' σ.

use super::gnss_args::FrameReport;
use super::map::{Args, GridSummary, ascii_map, grid_summary};
use super::positioned::TargetRow;
use crate::calib::{Calibration, Correction};
use crate::io::export_geo::{Crs, sidecar};
use crate::io::session::{SAMPLES_FILE, SessionMeta, read_session_samples};
use crate::survey::geo::LocalFrame;
use crate::survey::gnss_map::targets_carry_sigma;
use crate::survey::gnss_track::Fix;
use crate::survey::gnss_walk::{
    Dropout, LeftOut, WalkLine, WalkOptions, line_spacing_m, walk_by_gnss,
};
use crate::survey::grid::{GridOptions, grid_points};
use crate::survey::hull::Hull;
use crate::survey::positioned::{
    Background, LineLevelling, PositionedOptions, ProcessedTrack, process_track,
};
use crate::survey::process::BaseStation;
use crate::survey::targets::{TargetOptions, find_targets, keep_within_hull};
use anyhow::{Context, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};

mod bounded;

/// Fewest samples on lines with a mappable fix worth a map.
const MIN_POSITIONED: usize = 50;

/// True for a session directory without a plan whose walk has positions to map it by (its
/// `positions.csv`, or the `--gnss` file given).
pub fn is_gnss_walk(args: &Args) -> bool {
    let dir = &args.file;
    super::session_input::is_session_dir(dir)
        && SessionMeta::read(dir).is_ok_and(|m| {
            m.plan.is_none() && (m.gnss.is_some() || args.gnss.source(dir).is_some())
        })
}

/// One line of the walk as the report lists it.
#[derive(Debug, Serialize)]
pub struct LineRow {
    /// 1-based, in walking order.
    pub line: usize,
    pub by_gnss: bool,
    /// Share of its samples with a mappable fix.
    pub cover: f64,
    pub sigma_m: Option<f64>,
    pub length_m: f64,
    pub kept: usize,
    /// Its samples without a mappable fix, left out.
    pub left_out: usize,
}

/// The report of a session mapped by its GNSS track.
#[derive(Debug, Serialize)]
pub struct WalkReport {
    pub file: String,
    pub positions: String,
    pub samples: usize,
    /// Where the lines came from: always the track's turns (the session has no plan).
    pub lines_from: &'static str,
    /// Per line in walking order: G by GNSS, g partly (some samples left out), - not at all.
    pub strips: String,
    pub lines: Vec<LineRow>,
    pub mapped: usize,
    pub left_out: LeftOut,
    /// The stretches without a fix (lines 0-based, as `lines` less one).
    pub dropouts: Vec<Dropout>,
    /// The fixes screened out of the positioning (jumps, time going back).
    pub screened_fixes: super::gnss_args::ScreenedFixes,
    pub line_spacing_m: Option<f64>,
    pub frame: FrameReport,
    pub crs: Option<String>,
    /// Median σ of the fixes at the mapped samples, m.
    pub sigma_m: f64,
    pub positions_limit: bool,
    pub background: Background,
    pub spikes: usize,
    pub stagger_m: Option<f64>,
    pub diurnal_range_nt: Option<f64>,
    pub warnings: Vec<String>,
    pub grid: GridSummary,
    pub noise_sigma_nt: f64,
    pub threshold_nt: f64,
    pub targets_outside_hull: usize,
    pub targets: Vec<TargetRow>,
    /// Each target's σ from the positions, m.
    pub target_position_sigma_m: Vec<f64>,
    pub written: Vec<String>,
}

/// The letter of a line in `strips`.
fn strip_letter(kept: usize, by_gnss: bool) -> char {
    match (kept, by_gnss) {
        (_, true) => 'G',
        (0, false) => '-',
        (_, false) => 'g',
    }
}

/// The one-line refusal of a walk too little of which is positioned.
fn too_little(dir: &Path, w: &Walked, max_sigma_m: f64) -> anyhow::Error {
    let l = &w.left_out;
    let mut why = format!(
        "{}: too little of the walk is positioned by GNSS to map: {} of {} samples on \
         {} line(s) found from the track's turns ({} standing, {} turning or off a line, {} \
         without a fix, {} with a fix worse than the limit)",
        dir.display(),
        w.mapped,
        w.samples,
        w.lines.iter().filter(|l| l.kept > 0).count(),
        l.standing,
        l.off_line,
        l.no_fix,
        l.not_mappable
    );
    if l.not_mappable > w.mapped {
        why.push_str(&format!(
            "; the fixes are neither RTK nor within --gnss-max-sigma {max_sigma_m} m: a larger \
             --gnss-max-sigma maps by them, their σ carried"
        ));
    }
    anyhow::anyhow!(why)
}

/// What the map of a walk is made from, once the arguments, the calibration and the fixes are
/// read and checked (before any sample is).
pub(crate) struct Setup {
    pub dir: PathBuf,
    pub positions: PathBuf,
    pub samples_path: PathBuf,
    pub cal: Option<Calibration>,
    pub correction: Correction,
    pub base: Option<BaseStation>,
    pub fixes: Vec<Fix>,
    /// The fixes screened out (jumps, time going back).
    pub screened: super::gnss_args::ScreenedFixes,
    pub frame: LocalFrame,
    pub walk: WalkOptions,
    pub processing: PositionedOptions,
    pub topt: TargetOptions,
    pub prj: Option<PathBuf>,
    pub pgw: Option<PathBuf>,
    pub warnings: Vec<String>,
    /// `--allow-spin`: map a recording that looks like a calibration spin.
    pub allow_spin: bool,
}

/// The walk placed and lined: what the report says of it, whether held or streamed.
pub(crate) struct Walked {
    pub samples: usize,
    pub lines: Vec<WalkLine>,
    pub left_out: LeftOut,
    pub dropouts: Vec<Dropout>,
    /// Samples kept.
    pub mapped: usize,
    /// Median σ of the fixes at the kept samples, m.
    pub median_sigma_m: f64,
    /// The distance between neighbouring lines, m (NaN with fewer than two).
    pub spacing_m: f64,
}

/// The walk processed: its points in the receiver's UTM frame (every kept sample when held,
/// the sub-cells' representatives when bounded) and the σ of the fix at each.
pub(crate) struct Processed {
    pub walked: Walked,
    pub track: ProcessedTrack,
    pub point_sigma_m: Vec<f64>,
    /// What reading the samples found to say (a torn last line, a calibration that does not
    /// fit), after the setup's.
    pub warnings: Vec<String>,
}

/// Maps the session `args.file` by its GNSS track and prints the report: held whole with
/// `--in-memory` or a small `samples.csv`, else in two passes ([`bounded`]).
pub fn run(args: Args) -> anyhow::Result<()> {
    let s = setup(&args)?;
    let p = if bounded::wants_bounded(&args) {
        bounded::walk(&args, &s)?
    } else {
        held(&s)?
    };
    finish(&args, s, p)
}

/// The arguments, the calibration and the fixes read and checked.
fn setup(args: &Args) -> anyhow::Result<Setup> {
    let dir = args.file.clone();
    let meta = SessionMeta::read(&dir)?;
    let out = &args.out;
    if out.georef.origin.is_some() {
        bail!(
            "--origin and --azimuth place a local survey; {} is placed by its GNSS positions",
            dir.display()
        );
    }
    if args.points_out.is_some() {
        bail!(
            "--points-out: not for a session mapped by its GNSS track ({}); the grid and targets carry its positions",
            dir.display()
        );
    }
    let Some((positions, is_nmea)) = args.gnss.source(&dir) else {
        bail!(
            "{}: no positions.csv to map the walk by{} (no plan either, so no pace to fall back to)",
            dir.display(),
            if meta.gnss.is_some() {
                " though session.toml names a receiver ([gnss]): it was removed or never written"
            } else {
                ""
            }
        );
    };
    let calibration = match (&args.calibration, args.uncalibrated) {
        (Some(p), _) => Some(p.clone()),
        (None, true) => None,
        (None, false) => match &meta.calibration {
            Some(p) => Some(p.into()),
            None => bail!(
                "map needs --calibration CAL.toml (made by `fluxmap calibrate`; {} names none), or --uncalibrated to map the raw |B|",
                dir.join(crate::io::session::META_FILE).display()
            ),
        },
    };
    let samples_path = dir.join(SAMPLES_FILE);
    let prj = out.grid_out.as_deref().map(|p| sidecar(p, "prj"));
    let pgw = out.png.as_deref().map(|p| sidecar(p, "pgw"));
    // The session directory itself: every file in it (its log, its plan, its rejects) is an
    // input no output may replace.
    let mut inputs: Vec<&Path> = vec![&dir, &samples_path, &positions];
    inputs.extend(calibration.as_deref());
    inputs.extend(args.base.as_deref());
    let outputs = [
        out.grid_out.as_deref(),
        out.png.as_deref(),
        out.targets_out.as_deref(),
        out.georef.targets_geojson.as_deref(),
        prj.as_deref(),
        pgw.as_deref(),
    ];
    super::common::check_outputs(&outputs, &inputs)?;
    super::positioned::refuse_directories(&outputs)?;
    out.check_cell()?;
    let topt = out.target_options()?;
    let mut warnings = Vec::new();
    let cal = calibration
        .as_deref()
        .map(|p| {
            super::common::read_calibration(p)
                .with_context(|| format!("the calibration of {}", dir.display()))
        })
        .transpose()?;
    if cal.is_none() {
        warnings.push(super::map::UNCALIBRATED_WARNING.into());
    }
    let base = args
        .base
        .as_deref()
        .map(super::map_base::read_base_station)
        .transpose()?
        .map(super::map_base::Base::warned);
    // The fixes, with the receiver's offset, latency and frame the session recorded.
    let in_session = args.gnss.gnss.is_none();
    let session_gnss = meta.gnss.as_ref().filter(|_| in_session);
    let track = args.gnss.track_options(session_gnss)?;
    let read = super::gnss_args::read_fixes(
        &positions,
        is_nmea,
        in_session,
        session_gnss.and_then(|g| g.frame()),
    )?;
    warnings.extend(read.screened.warnings(&positions));
    let good = read
        .fixes
        .iter()
        .filter(|f| f.quality.has_position())
        .count();
    let frame = match read.frame {
        Some(f) if good >= 2 => f,
        _ if is_nmea => return Err(super::gnss_args::no_fix_refusal(&positions, &read)),
        _ => bail!(
            "{}: no GNSS fix to map the walk by ({} row(s), {good} with a fix): {} has no plan either, so its walk cannot be positioned",
            positions.display(),
            read.fixes.len(),
            dir.display()
        ),
    };
    let processing = PositionedOptions {
        levelling: if args.no_level {
            LineLevelling::None
        } else {
            args.positioned.level
        },
        despike: (!args.no_despike).then(crate::survey::process::Despike::default),
        // The fixes place the sensor itself (offset and latency applied): a stagger is
        // measured and removed only when asked.
        destagger: args.destagger,
        ..PositionedOptions::default()
    };
    Ok(Setup {
        allow_spin: args.allow_spin,
        dir,
        positions,
        samples_path,
        correction: cal
            .as_ref()
            .map_or(Correction::IDENTITY, |c| c.correction()),
        cal,
        base,
        screened: read.screened,
        fixes: read.fixes,
        frame,
        walk: WalkOptions {
            track,
            ..WalkOptions::default()
        },
        processing,
        topt,
        prj,
        pgw,
        warnings,
    })
}

/// The walk held whole: every sample read, placed, lined and processed.
fn held(s: &Setup) -> anyhow::Result<Processed> {
    let mut warnings = Vec::new();
    let recorded = read_session_samples(&s.dir)?;
    if recorded.torn_tail {
        warnings.push(torn_warning(&s.samples_path));
    }
    let rec = crate::io::readers::Recording {
        path: s.samples_path.clone(),
        samples: recorded.samples,
        has_time: true,
        ..Default::default()
    };
    if rec.samples.is_empty() {
        bail!("{}: no samples", s.samples_path.display());
    }
    if let Some(c) = &s.cal {
        warnings.extend(super::common::calibration_fits(c, &rec)?);
    }
    super::map_spin::refuse_a_spin(&rec.path, &rec.samples, &s.correction, s.allow_spin)?;
    let times: Vec<f64> = rec.samples.iter().map(|x| x.t).collect();
    let values: Vec<f64> = rec
        .samples
        .iter()
        .map(|x| crate::sample::norm3(s.correction.apply(x.raw)))
        .collect();
    let n_samples = rec.samples.len();
    // Only the times and values go on.
    drop(rec);
    let walk = walk_by_gnss(&times, &values, &s.fixes, &s.walk);
    let walked = Walked {
        samples: n_samples,
        lines: walk.lines.clone(),
        left_out: walk.left_out,
        dropouts: walk.dropouts.clone(),
        mapped: walk.track.x_m.len(),
        median_sigma_m: walk.median_sigma_m,
        spacing_m: line_spacing_m(&walk.track),
    };
    refuse_too_little(s, &walked)?;
    // In the receiver's UTM frame itself, so the grid and its .prj say where it lies.
    let mut lined = walk.track;
    lined.x_m.iter_mut().for_each(|x| *x += s.frame.origin_e_m);
    lined.y_m.iter_mut().for_each(|y| *y += s.frame.origin_n_m);
    let track = process_track(&lined, s.base.as_ref(), &s.processing);
    Ok(Processed {
        walked,
        track,
        point_sigma_m: walk.sigma_m,
        warnings,
    })
}

/// Said when the last line of `samples.csv` was cut short.
pub(crate) fn torn_warning(samples: &Path) -> String {
    format!(
        "{}: its last line was cut short (left out)",
        samples.display()
    )
}

/// Refuses a walk too little of which is positioned (fewer than [`MIN_POSITIONED`] samples
/// kept, or fewer than two lines).
pub(crate) fn refuse_too_little(s: &Setup, w: &Walked) -> anyhow::Result<()> {
    let kept_lines = w.lines.iter().filter(|l| l.kept > 0).count();
    if w.mapped < MIN_POSITIONED || kept_lines < 2 {
        return Err(too_little(&s.dir, w, s.walk.track.max_sigma_m));
    }
    Ok(())
}

/// The grid's cell: `--cell`, else as `map` takes it from a plan, of the measured spacing (to
/// the mm).
pub(crate) fn cell_of(args: &Args, spacing_m: f64) -> f64 {
    args.out.cell.unwrap_or(if spacing_m.is_finite() {
        (crate::survey::plan::cell_for_spacing_m(spacing_m) * 1000.0)
            .round()
            .max(1.0)
            / 1000.0
    } else {
        0.25
    })
}

/// The holes along the walk's lines (the sensor silent while the fixes went on, wider than
/// the lines' spacing, as a planned strip's are judged: `survey::pipeline::finish_map`), each
/// left empty on `grid` (the UTM frame of `frame`) rather than filled in from the lines beside
/// it, and said.
fn holes_emptied(
    walk: &Walked,
    grid: &mut crate::survey::grid::Grid,
    frame: &LocalFrame,
) -> Vec<String> {
    let cell_m = grid.cell_m;
    let spacing_m = walk.spacing_m;
    let widest_gap_m = if spacing_m.is_finite() {
        spacing_m
    } else {
        0.0
    }
    .max(2.0 * cell_m.min(0.1));
    let half_width_m = if spacing_m.is_finite() {
        0.5 * spacing_m
    } else {
        cell_m
    }
    .max(0.5 * cell_m);
    let origin = (frame.origin_e_m, frame.origin_n_m);
    let in_utm = |xy: [f64; 2]| [xy[0] + origin.0, xy[1] + origin.1];
    let mut said = Vec::new();
    for (k, l) in walk.lines.iter().enumerate() {
        for g in l.gaps.iter().filter(|g| g.is_hole(widest_gap_m)) {
            let emptied = grid.blank_along(in_utm(g.from_xy_m), in_utm(g.to_xy_m), half_width_m);
            said.push(crate::survey::map_warnings::walk_hole_warning(
                k + 1,
                g,
                origin,
                emptied,
            ));
        }
    }
    said
}

/// The longest triangle edge gridded when `--max-edge` is not given, m: from the lines'
/// spacing, as a planned survey's (`MapOptions::grid_options`). The grid's own rule (3× the
/// median edge) fails on every sample held: a 10 Hz track's wiggle makes most edges
/// millimetres long, and every triangle across two lines was left out (5 % filled). None (that
/// rule) without a spacing (a single line).
fn max_edge_of(spacing_m: f64, cell_m: f64) -> Option<f64> {
    (spacing_m.is_finite() && spacing_m > 0.0).then(|| (2.5 * spacing_m).max(3.0 * cell_m))
}

/// The processed walk gridded, its targets found and carried their σ, written and reported.
fn finish(args: &Args, s: Setup, p: Processed) -> anyhow::Result<()> {
    let out = &args.out;
    let Processed {
        walked: walk,
        track: processed,
        point_sigma_m,
        warnings: read_warnings,
    } = p;
    let mut warnings = s.warnings;
    warnings.extend(read_warnings);
    warnings.extend(processed.warnings.iter().cloned());
    let spacing = walk.spacing_m;
    let cell_m = cell_of(args, spacing);
    // The strips the command line plans: lines found off that count are said, with the
    // lines to doubt.
    if let Some(planned) = args.strips {
        let lengths: Vec<f64> = walk.lines.iter().map(|l| l.length_m).collect();
        warnings.extend(crate::survey::plan::line_count_warning(
            "lines", &lengths, planned,
        ));
    }
    // Held, every sample is a point, and between two fixes the samples lie on the straight leg
    // joining them: at 1 kHz and 10 Hz fixes, runs of 100 collinear points a line, which cost
    // the Delaunay triangulation 15–20× its time on points in general position (a 20 MB
    // session: 10 s held against 0.5 s in two passes). Folded as the bounded pass folds them.
    let (gx, gy, gv) = crate::survey::positioned::folded_for_grid(
        &processed,
        crate::survey::positioned::grid_sub_cell_m(cell_m),
    );
    // Too little ground refused, a small map said, judged on the points gridded.
    warnings.extend(super::map::walk_coverage(&s.dir, &gx, &gy, cell_m)?);
    let mut grid = grid_points(
        &gx,
        &gy,
        &gv,
        &GridOptions {
            cell_m,
            max_edge_m: out.max_edge.or_else(|| max_edge_of(spacing, cell_m)),
        },
    )
    .with_context(|| s.dir.display().to_string())?;
    warnings.extend(holes_emptied(&walk, &mut grid, &s.frame));
    let points: Vec<(f64, f64, f64)> = (0..processed.x_m.len())
        .map(|i| (processed.x_m[i], processed.y_m[i], processed.value[i]))
        .collect();
    let mut targets = find_targets(&grid, &points, &s.topt);
    let outside = keep_within_hull(&mut targets, &Hull::of(&processed.x_m, &processed.y_m), 0.0);
    let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.0, p.1)).collect();
    let target_sigma = targets_carry_sigma(
        &mut targets.targets,
        &xy,
        &point_sigma_m,
        walk.median_sigma_m,
    );
    let positions_limit = walk.median_sigma_m > 0.5 * cell_m;
    if positions_limit {
        warnings.push(format!(
            "the positions limit this map: GNSS σ {:.2} m against {cell_m:.2} m cells; targets carry that σ",
            walk.median_sigma_m
        ));
    }
    let frame = s.frame;
    let crs = out.georef.crs(Some(frame.zone))?;
    let written = super::positioned::write_all(out, &grid, &targets, crs.as_ref(), s.prj, s.pgw)?;
    let lines: Vec<LineRow> = walk
        .lines
        .iter()
        .map(|l| LineRow {
            line: l.positioning.strip + 1,
            by_gnss: l.positioning.by_gnss,
            cover: l.positioning.cover,
            sigma_m: Some(l.positioning.sigma_m).filter(|s| s.is_finite()),
            length_m: l.length_m,
            kept: l.kept,
            left_out: l.unpositioned,
        })
        .collect();
    let report = WalkReport {
        file: s.dir.display().to_string(),
        positions: s.positions.display().to_string(),
        samples: walk.samples,
        lines_from: "the track's turns",
        strips: lines
            .iter()
            .map(|l| strip_letter(l.kept, l.by_gnss))
            .collect(),
        lines,
        mapped: walk.mapped,
        left_out: walk.left_out,
        dropouts: walk.dropouts,
        screened_fixes: s.screened.clone(),
        line_spacing_m: Some(spacing).filter(|s| s.is_finite()),
        frame: FrameReport {
            zone: frame.zone.label(),
            epsg: frame.zone.epsg(),
            origin_e_m: frame.origin_e_m,
            origin_n_m: frame.origin_n_m,
        },
        crs: crs.as_ref().map(Crs::name),
        sigma_m: walk.median_sigma_m,
        positions_limit,
        background: processed.background.clone(),
        spikes: processed.spikes,
        stagger_m: processed.stagger_m.filter(|_| processed.destaggered),
        diurnal_range_nt: processed.diurnal_range_nt,
        warnings,
        grid: grid_summary(&grid),
        noise_sigma_nt: targets.noise_sigma_nt,
        threshold_nt: targets.threshold_nt,
        targets_outside_hull: outside,
        targets: super::positioned::rows(&targets.targets, crs.as_ref()),
        target_position_sigma_m: target_sigma,
        written,
    };
    if out.ascii && !out.json {
        say_part!("{}", ascii_map(&grid, &targets.targets, out.ascii_width));
    }
    print(&report, out.json)
}

/// Most lines listed one by one for their samples left out.
const LINES_LISTED: usize = 12;

fn print(r: &WalkReport, json: bool) -> anyhow::Result<()> {
    if json {
        say!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    let l = &r.left_out;
    say!(
        "{}: {} samples, no plan: mapped by its GNSS positions ({}), {} lines found from the track's turns",
        r.file,
        r.samples,
        r.positions,
        r.lines.len()
    );
    say!(
        "positioning per line (G: GNSS, g: partly, -: none): {}; GNSS σ {:.3} m",
        r.strips,
        r.sigma_m
    );
    say!(
        "mapped {} samples; left out: {} standing, {} turning or off a line, {} without a fix, {} with a fix worse than the limit",
        r.mapped,
        l.standing,
        l.off_line,
        l.no_fix,
        l.not_mappable
    );
    let short: Vec<&LineRow> = r.lines.iter().filter(|l| l.left_out > 0).collect();
    for x in short.iter().take(LINES_LISTED) {
        say!(
            "  line {}: {} of {} samples without a mappable fix, left out",
            x.line,
            x.left_out,
            x.left_out + x.kept
        );
    }
    if short.len() > LINES_LISTED {
        say!("  … and {} more lines", short.len() - LINES_LISTED);
    }
    for d in r.dropouts.iter().take(LINES_LISTED) {
        // Only the lines beside the stretch: one at the walk's start or end has a line on
        // one side only.
        let beside = match (d.after_line, d.before_line) {
            (Some(a), Some(b)) => format!("after line {}, before line {}", a + 1, b + 1),
            (None, Some(b)) => format!("before line {}", b + 1),
            (Some(a), None) => format!("after line {}", a + 1),
            (None, None) => "no line walked".to_string(),
        };
        say!(
            "  no fix {:.1}–{:.1} s: {} samples left out ({beside})",
            d.from_s,
            d.to_s,
            d.samples,
        );
    }
    if let Some(s) = r.line_spacing_m {
        say!("lines {s:.2} m apart");
    }
    say!(
        "frame: UTM {} (EPSG:{}){}",
        r.frame.zone,
        r.frame.epsg,
        r.crs
            .as_ref()
            .map_or(String::new(), |c| format!("; grid and targets in {c}"))
    );
    say!("background: {}", r.background.how);
    super::positioned::say_diurnal(r.diurnal_range_nt);
    if let Some(s) = r.stagger_m {
        say!("stagger removed: {:+.3} m", super::map::Shown(s));
    }
    for w in &r.warnings {
        say!("warning: {w}");
    }
    say!("{}", r.grid.line(" nT"));
    say!(
        "noise σ {:.2} nT, threshold {:.1} nT, {} targets{}",
        r.noise_sigma_nt,
        r.threshold_nt,
        r.targets.len(),
        super::positioned::outside_hull_note(r.targets_outside_hull)
    );
    for (k, (t, s)) in r.targets.iter().zip(&r.target_position_sigma_m).enumerate() {
        let o = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
        say!(
            "  target {}: E {:.2} N {:.2} ± {s:.2} m from the positions ({}, {}), {:.1} nT, depth {}",
            k + 1,
            super::map::Shown(t.x),
            super::map::Shown(t.y),
            o(t.lat, 7),
            o(t.lon, 7),
            t.amplitude_nt,
            if t.depth_note.is_empty() {
                format!("{} m", o(t.depth_m, 2))
            } else {
                t.depth_note.clone()
            }
        );
    }
    for w in &r.written {
        say!("wrote {w}");
    }
    Ok(())
}
