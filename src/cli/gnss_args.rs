//! The GNSS flags of `map` and `simulate`, and what they run: the map's GNSS branch
//! (`survey::gnss_map`) fed from a session's `positions.csv`, a `positions.csv` or an NMEA log;
//! and the simulator's receiver written as NMEA.

use crate::io::gnss::positions::{POSITIONS_FILE, read_positions};
use crate::io::gnss::{FixClock, fix_sentences, read_nmea_log};
use crate::sim::gnss::{GnssGrade, GnssSimOptions, simulate_fixes};
use crate::sim::{SimOutput, TruthRow};
use crate::survey::geo::LocalFrame;
use crate::survey::gnss_map::{GnssPositioning, reposition_by_gnss};
use crate::survey::gnss_track::{Fix, TrackOptions};
use crate::survey::pipeline::{MapOptions, SurveyMap};
use anyhow::{Context, bail};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `A,B` → two finite numbers.
fn pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' needs two numbers A,B"))?;
    let p = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("'{x}' in '{s}' is not a number"))
    };
    Ok((p(a)?, p(b)?))
}

#[derive(Debug, Default, Clone, clap::Args)]
pub struct MapGnssArgs {
    /// Position the survey by GNSS: a `positions.csv` (from `record --gnss`) or an NMEA log
    /// (its UTC, seconds of the day, is taken as the recording's clock). A session directory's
    /// own positions.csv is used without this flag.
    #[arg(long, value_name = "POSITIONS.csv|LOG.nmea")]
    pub gnss: Option<PathBuf>,
    /// Sensor ahead of and right of the antenna, m (along the walk, across it).
    #[arg(long, value_name = "ALONG,ACROSS", allow_hyphen_values = true, value_parser = pair)]
    pub antenna_offset: Option<(f64, f64)>,
    /// The receiver's latency: a fix tells where the antenna was this long before it came, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub gnss_latency: f64,
    /// A fix maps the survey when it is RTK, or its σ is at most this, m.
    #[arg(long, value_name = "M", default_value_t = 0.1)]
    pub gnss_max_sigma: f64,
}

impl MapGnssArgs {
    fn track_options(&self) -> anyhow::Result<TrackOptions> {
        if !self.gnss_latency.is_finite() || self.gnss_latency.abs() > 10.0 {
            bail!(
                "--gnss-latency: must be within ±10 s, got {}",
                self.gnss_latency
            );
        }
        if !(self.gnss_max_sigma.is_finite() && self.gnss_max_sigma > 0.0) {
            bail!("--gnss-max-sigma: must be a positive number of metres");
        }
        let (along, across) = self.antenna_offset.unwrap_or((0.0, 0.0));
        Ok(TrackOptions {
            offset_along_m: along,
            offset_across_m: across,
            latency_s: self.gnss_latency,
            max_sigma_m: self.gnss_max_sigma,
            ..TrackOptions::default()
        })
    }

    /// The positions file to use: the flag's, else a session directory's positions.csv.
    fn source(&self, input: &Path) -> Option<(PathBuf, bool)> {
        if let Some(p) = &self.gnss {
            let is_nmea = !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
            return Some((p.clone(), is_nmea));
        }
        let p = input.join(POSITIONS_FILE);
        (input.is_dir() && p.is_file()).then_some((p, false))
    }
}

/// Reads the fixes `args` name for the survey at `input`.
fn read_fixes(path: &Path, is_nmea: bool, in_session: bool) -> anyhow::Result<Vec<Fix>> {
    if is_nmea {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        let (fixes, counts, _, _) = read_nmea_log(&text, None);
        if counts.bad_checksum > 0 {
            eprintln!(
                "fluxmap map: {}: {} sentences with a bad checksum left out",
                path.display(),
                counts.bad_checksum
            );
        }
        return Ok(fixes);
    }
    // A session's positions share its clock (arrival); a loose file is on the receiver's UTC.
    let clock = if in_session {
        FixClock::Arrival
    } else {
        FixClock::Utc
    };
    Ok(read_positions(path, clock, None)?.0)
}

/// The map's GNSS branch, when there are positions: re-positions `map` and returns what it did.
pub fn apply_gnss(
    args: &MapGnssArgs,
    input: &Path,
    map: &mut SurveyMap,
    o: &MapOptions,
) -> anyhow::Result<Option<GnssPositioning>> {
    let Some((path, is_nmea)) = args.source(input) else {
        return Ok(None);
    };
    let track = args.track_options()?;
    let fixes = read_fixes(&path, is_nmea, args.gnss.is_none())?;
    if fixes.len() < 2 {
        bail!("{}: fewer than two fixes with a position", path.display());
    }
    let g = reposition_by_gnss(map, &fixes, &track, o)
        .map_err(|e| anyhow::anyhow!("GNSS positioning: {e}"))?;
    let choice: String = g
        .strips
        .iter()
        .map(|s| if s.by_gnss { 'G' } else { 'P' })
        .collect();
    map.warnings.push(format!(
        "positioning per strip (G: GNSS, P: pace): {choice}; GNSS σ {:.3} m",
        g.sigma_m
    ));
    for (k, (t, s)) in map
        .targets
        .targets
        .iter()
        .zip(&g.target_sigma_m)
        .enumerate()
    {
        map.warnings.push(format!(
            "target {}: at ({:.2}, {:.2}) m ± {s:.2} m from the positions",
            k + 1,
            t.x_m,
            t.y_m
        ));
    }
    Ok(Some(g))
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GradeArg {
    #[default]
    Rtk,
    Autonomous,
}

#[derive(Debug, Default, Clone, clap::Args)]
pub struct SimGnssArgs {
    /// Also write the walk's GNSS receiver as NMEA (GGA, RMC, GST), its UTC the sample time.
    #[arg(long, value_name = "FILE.nmea")]
    pub gnss_out: Option<PathBuf>,
    /// The receiver: rtk (2 cm) or autonomous (1.5 m, wandering); 1 s dropouts in both.
    #[arg(long, value_enum, default_value_t = GradeArg::Rtk)]
    pub gnss_grade: GradeArg,
    /// Fixes per second (1–10).
    #[arg(long, value_name = "HZ", default_value_t = 5.0)]
    pub gnss_rate: f64,
    /// Where the plan's (0, 0) lies: x east, y north of it.
    #[arg(long, value_name = "LAT,LON", allow_hyphen_values = true, value_parser = pair,
          default_value = "59.8586,17.6389")]
    pub origin_latlon: (f64, f64),
}

/// Writes the simulated receiver's NMEA for `out`'s walk, if asked.
pub fn write_sim_gnss(args: &SimGnssArgs, out: &SimOutput, seed: u64) -> anyhow::Result<()> {
    let Some(path) = &args.gnss_out else {
        return Ok(());
    };
    if !(1.0..=10.0).contains(&args.gnss_rate) {
        bail!(
            "--gnss-rate: 1 to 10 fixes per second, got {}",
            args.gnss_rate
        );
    }
    let (lat, lon) = args.origin_latlon;
    let frame = LocalFrame::about(lat, lon).map_err(|e| anyhow::anyhow!("--origin-latlon: {e}"))?;
    if out.truth.is_empty() {
        bail!("--gnss-out needs the walk's truth (a survey)");
    }
    let track: Vec<(f64, f64, f64)> = out
        .truth
        .iter()
        .map(|r: &TruthRow| (r.t, r.x_m, r.y_m))
        .collect();
    let o = GnssSimOptions {
        grade: match args.gnss_grade {
            GradeArg::Rtk => GnssGrade::Rtk,
            GradeArg::Autonomous => GnssGrade::Autonomous,
        },
        rate_hz: args.gnss_rate,
        seed,
        ..GnssSimOptions::default()
    };
    let fixes = simulate_fixes(&track, &frame, &o);
    crate::io::output::write_output(path, |w: &mut dyn Write| {
        for f in &fixes {
            for s in fix_sentences(f, (1, 1, 26)) {
                write!(w, "{s}\r\n")?;
            }
        }
        Ok(())
    })?;
    eprintln!(
        "fluxmap simulate: {} GNSS fixes ({:?}) to {}",
        fixes.len(),
        o.grade,
        path.display()
    );
    Ok(())
}
