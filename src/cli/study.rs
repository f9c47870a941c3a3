//! `fluxmap study`: the hardware study. Simulates a 60 s spin for each hardware configuration
//! (bandwidth, converter averaging, sampling rate, spin rate, spin duration), calibrates it with
//! the real engine, and prints the spread of |B| before and after, like the study's Table 13.

use crate::io::profiles::shipped;
use crate::sim::study::{StudyRow, run_study, study_cases};

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// Print the rows as JSON (one array of objects) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Only the sweeps that show the study's trends, at a lower analog rate (a few seconds).
    #[arg(long)]
    pub quick: bool,
    /// Seed of the sensor's errors, the spin and the noise (the same in every row).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cases = study_cases(args.quick);
    let rows = run_study(&cases, shipped, args.seed, args.quick)?;
    if args.json {
        say!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        say_part!("{}", render_table(&rows));
    }
    Ok(())
}

/// A number, or a dash where a fit was refused.
fn num(v: f64) -> String {
    if !v.is_finite() {
        "—".to_string()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// The study's Table 13 first (bandwidth × averaging, raw and calibrated p-p), then every
/// row of every sweep.
pub fn render_table(rows: &[StudyRow]) -> String {
    let mut s = String::new();
    s.push_str("Table 13 (as in the study's Appendix 2): 60 s spin, 250 Hz sampling,\n");
    s.push_str("calibrated with the plain algebraic ellipsoid fit (the study's method).\n\n");
    s.push_str(&format!(
        "{:>14} | {:>10} {:>10} | {:>10} {:>10}\n",
        "bandwidth", "raw p-p", "", "cal. p-p", ""
    ));
    s.push_str(&format!(
        "{:>14} | {:>10} {:>10} | {:>10} {:>10}\n",
        "(−3 dB)", "avg 5", "no avg", "avg 5", "no avg"
    ));
    s.push_str(&format!("{}\n", "-".repeat(62)));
    let table: Vec<&StudyRow> = rows.iter().filter(|r| r.group == "bandwidth").collect();
    let mut bandwidths: Vec<f64> = table.iter().filter_map(|r| r.bandwidth_hz).collect();
    bandwidths.dedup();
    for bw in bandwidths {
        let find = |avg: u32| {
            table
                .iter()
                .find(|r| r.bandwidth_hz == Some(bw) && (r.internal_avg > 1) == (avg > 1))
        };
        let (a, n) = (find(5), find(1));
        let get = |r: Option<&&StudyRow>, f: fn(&StudyRow) -> f64| r.map_or(f64::NAN, |r| f(r));
        s.push_str(&format!(
            "{:>11} Hz | {:>10} {:>10} | {:>10} {:>10}\n",
            num(bw),
            num(get(a, |r| r.raw_ptp_nt)),
            num(get(n, |r| r.raw_ptp_nt)),
            num(get(a, |r| r.calibrated_ptp_nt)),
            num(get(n, |r| r.calibrated_ptp_nt)),
        ));
    }
    s.push_str(
        "\nThe study's own simulation (its spin was faster) gave: raw 2949/2570, 1319/1230,\n\
         1215/1187 nT; calibrated 2134/1556, 170/48, 54/7 nT for 5/30/250 Hz (avg 5 / no avg).\n",
    );
    s.push_str("\nAll sweeps (p-p in nT, variance in nT²; 'full' is fluxmap's refined fit with dynamics):\n\n");
    s.push_str(&format!(
        "{:<10} {:<7} {:>7} {:>4} {:>6} {:>6} {:>6} | {:>8} {:>9} | {:>8} {:>9} | {:>8} {:>9}\n",
        "sweep",
        "sensor",
        "bw Hz",
        "avg",
        "fs Hz",
        "°/s",
        "dur s",
        "raw p-p",
        "raw var",
        "cal p-p",
        "cal var",
        "full p-p",
        "full var"
    ));
    s.push_str(&format!("{}\n", "-".repeat(122)));
    for r in rows {
        s.push_str(&format!(
            "{:<10} {:<7} {:>7} {:>4} {:>6} {:>6} {:>6} | {:>8} {:>9} | {:>8} {:>9} | {:>8} {:>9}{}\n",
            r.group,
            r.sensor,
            r.bandwidth_hz.map_or("wide".to_string(), num),
            r.internal_avg,
            num(r.rate_hz),
            num(r.spin_rate_deg_s),
            num(r.duration_s),
            num(r.raw_ptp_nt),
            num(r.raw_var_nt2),
            num(r.calibrated_ptp_nt),
            num(r.calibrated_var_nt2),
            num(r.full_ptp_nt),
            num(r.full_var_nt2),
            r.error
                .as_ref()
                .map(|e| format!("  ({e})"))
                .unwrap_or_default(),
        ));
    }
    s
}
