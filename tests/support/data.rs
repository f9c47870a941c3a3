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
