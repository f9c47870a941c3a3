//! The simulator's receiver: `simulate survey --gnss-out`'s flags, and its fixes written as
//! NMEA along the simulated walk.

use super::*;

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
