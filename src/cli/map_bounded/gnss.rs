//! The bounded map of a planned walk with positions — a session's own `positions.csv` (the
//! TUI's day with a receiver, `record` with a plan and `--gnss`), `map SESSION_DIR --gnss
//! FILE` or `map SURVEY.csv --gnss FILE` — placed by the fixes exactly as the in-memory map
//! places it
//! ([`crate::cli::gnss_args::apply_gnss`]): the map by pace first, then each of its points
//! (an along-track bin: ≈ 10 a metre walked, whatever the sensor's rate) placed by the fixes
//! at its time, strip by strip by GNSS or by pace laid onto the track.
//!
//! What needs all of the walk is exact, from the **bins** pass 2 kept of every strip (no
//! sketch, no third pass over `samples.csv`): each strip's cover and σ, the rigid fit of the
//! pace positions onto the track, the median σ. Only then are the placed points folded into
//! sub-cells ([`crate::survey::thin`], as the bounded map without positions folds its own)
//! for the triangulation, so its points follow the map's area, not the walk's length; each
//! representative's σ is the fix's at its time. The samples themselves are never held, nor
//! placed one by one: the headless walk's machinery ([`crate::survey::gnss_walk::stream`])
//! places samples because its lines come from the track's turns, where a planned walk's come
//! from its segmentation.

use crate::cli::gnss_args::{GnssReport, apply_gnss_thinned};
use crate::cli::map::Args;
use crate::survey::bounded::StripPass;
use crate::survey::pipeline::{MapOptions, SurveyMap};
use crate::survey::segment::Segmentation;
use crate::survey::thin::sub_cell_m;

/// True when the map is placed by positions: `--gnss`, or a session directory's own
/// `positions.csv`.
pub(super) fn placed_by_gnss(args: &Args) -> bool {
    args.gnss.source(&args.file).is_some()
}

/// Pass 2's strips made a map (by pace), then placed by the positions when there are any, as
/// the in-memory map is; what the GNSS branch did, for the report. Without positions the map
/// is the bounded map's (its points folded into sub-cells); a session whose `session.toml`
/// names a receiver but has no `positions.csv` is said to be mapped by pace, as held.
pub(super) fn finish(
    args: &Args,
    pass: StripPass<'_>,
    seg: Segmentation,
    o: &MapOptions,
) -> anyhow::Result<(SurveyMap, Option<GnssReport>)> {
    let named = |e| anyhow::Error::new(e).context(args.file.display().to_string());
    let mut map = pass.finish(seg, Vec::new()).map_err(named)?;
    // Placed by GNSS, the points are folded into sub-cells once placed.
    let sub_m = placed_by_gnss(args).then(|| sub_cell_m(o.cell(), o.bin()));
    let gnss = apply_gnss_thinned(&args.gnss, &args.file, &mut map, o, sub_m)?;
    Ok((map, gnss))
}
