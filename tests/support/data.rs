//! The real recordings in the project's shared data (`shared/data/real/`).

use std::path::PathBuf;

/// `shared/data/real/<name>`: beside the checkout (`<repo>/../shared`, the main checkout's
/// layout) or one level further up (`<repo>/../../shared`, a worktree under `wt/`), whichever
/// holds it; the first when neither does, so that a test names the path it looked for.
pub fn real(name: &str) -> PathBuf {
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let beside = manifest.join("../shared/data/real").join(name);
    let above = manifest.join("../../shared/data/real").join(name);
    if beside.exists() || !above.exists() {
        beside
    } else {
        above
    }
}

/// The MEMS spin logged by a CK explorer: `mx,my,mz` in gauss, no time column.
pub fn real_spin() -> PathBuf {
    real("ck-explorer-acc_mag_log.csv")
}

/// The real spin as a logger stamping whole seconds writes it: `t,x,y,z` (gauss), its times
/// the row's at `rows_per_s` rounded down to the second (`rows_per_s` rows share each stamp).
pub fn write_real_spin_stamped_1hz(path: &std::path::Path, rows_per_s: usize) {
    let text = std::fs::read_to_string(real_spin()).expect("the real spin");
    let mut out = String::from("t,x,y,z\n");
    for (i, line) in text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .enumerate()
    {
        let c: Vec<&str> = line.split(',').collect();
        out.push_str(&format!("{},{},{},{}\n", i / rows_per_s, c[3], c[4], c[5]));
    }
    std::fs::write(path, out).expect("write the 1 Hz-stamped spin");
}

/// `fluxmap calibrate` of the real spin in gauss into `cal`, as the report's JSON (the run
/// must succeed).
pub fn calibrate_real_spin_in_gauss(cal: &std::path::Path) -> serde_json::Value {
    let o = crate::support::cmd::run(&crate::support::cmd::argv![
        "calibrate",
        real_spin(),
        "--sensor generic --columns mx,my,mz --units G --json -o",
        cal
    ]);
    assert!(o.status.success(), "{}", crate::support::cmd::text(&o));
    crate::support::cmd::json(&o)
}

/// nT per count of the QMC5883L-like sensor [`write_counts_log`] imitates (its ±8 G range:
/// 3,000 counts per gauss), so a 45,000 nT field reads ~1,350 counts.
pub const QMC_NT_PER_COUNT: f64 = 100_000.0 / 3_000.0;

/// The preamble a popular Arduino logger writes before its header.
pub const ARDUINO_PREAMBLE: &str = "Fs,50.00\nInitialization time,60\n";

/// A 90 s hand spin of a QMC5883L-like MEMS sensor from the simulator (50 Hz, 20 nT noise, its
/// offsets and scale errors drawn from the profile), written as an Arduino logger does: the
/// preamble, a `mx,my,mz` header, then integer counts (one count = [`QMC_NT_PER_COUNT`] nT) and
/// no time column. Returns the typical |raw| in counts.
pub fn write_counts_log(path: &std::path::Path, seed: u64) -> f64 {
    use fluxmap::sim::run::{MotionPlan, Scenario, simulate};
    use fluxmap::sim::sensor::SensorModel;
    let profile = fluxmap::SensorProfile::from_toml_str(
        "name = \"qmc\"\nmodel = \"QMC5883L-like\"\ndefault_rate_hz = 50.0\nnoise_white_nt = 20.0\noffset_error_nt = 2000.0\nscale_error = 0.02\northogonality_deg = 1.0\n",
        "qmc",
    )
    .expect("the QMC-like profile");
    let motion = MotionPlan::Spin {
        duration_s: 90.0,
        spin_rate_deg_s: 36.0,
    };
    let sc = Scenario::new(SensorModel::from_profile(&profile, seed), motion, seed);
    let out = simulate(&sc).expect("the QMC-like spin simulates");
    let mut text = format!("{ARDUINO_PREAMBLE}mx,my,mz\n");
    let mut magnitudes = Vec::new();
    for s in &out.samples {
        let c = s.raw.map(|v| (v / QMC_NT_PER_COUNT).round());
        magnitudes.push((c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt());
        text.push_str(&format!("{},{},{}\n", c[0], c[1], c[2]));
    }
    std::fs::write(path, text).expect("write the counts log");
    fluxmap::numeric::robust::median(&magnitudes)
}
