//! The walk's map placed on the ground by the session's positions, for the map screen: the
//! strips kept, as the live survey positioned them by pace in the plan's frame, handed to the
//! same GNSS branch `fluxmap map SESSION` runs (`cli::gnss_args::apply_gnss`: the session's
//! `positions.csv` read and screened, laid on its frame, each strip by GNSS where the fixes
//! allow and by pace laid onto the track elsewhere, re-gridded and its targets picked again).
//! So the map screen and the offline map of one session are in one frame (the receiver's UTM,
//! less the frame's whole-metre origin) with one set of targets; the walk screen keeps the
//! plan's frame (the operator steers by it). Run off the loop, with the map's last build.

use crate::survey::grid::Grid;
use crate::survey::pipeline::SurveyMap;
use crate::survey::targets::TargetReport;
use crate::tui::ports::{GnssJob, GnssMap, GnssPlaced};

impl GnssJob {
    /// Places the points by the session's positions (pure but for reading them).
    pub fn run(self) -> GnssPlaced {
        GnssPlaced {
            counts: self.counts,
            placed: self.place(),
        }
    }

    fn place(self) -> Result<Option<GnssMap>, String> {
        if self.points.is_empty() {
            return Ok(None);
        }
        // The map as `map SESSION` has it before its GNSS branch: the strips' reports and
        // points; the grid and targets are made again from the points as placed.
        let mut map = SurveyMap {
            segmentation: Default::default(),
            strips: self.strips,
            points: self.points,
            grid: Grid::blank(0.0, 0.0, 0.0, 0.0, self.options.cell()),
            targets: TargetReport::default(),
            stagger_m: None,
            warnings: Default::default(),
        };
        // A session's own positions, with its receiver's offset, latency and frame: what
        // `map SESSION` without `--gnss` takes.
        let args = crate::cli::gnss_args::MapGnssArgs::default();
        // Refused as `map` refuses, its files named as in the session (the screen is narrow).
        let in_session = format!("{}/", self.session.display());
        let report =
            crate::cli::gnss_args::apply_gnss(&args, &self.session, &mut map, &self.options)
                .map_err(|e| format!("{e:#}").replace(&in_session, ""))?;
        let Some(r) = report else {
            return Ok(None);
        };
        let by_pace = r.strips.len() - r.strips_by_gnss;
        let frame_note = format!(
            "Map by GNSS as `fluxmap map` places it: UTM {} (EPSG:{}), x = E − {:.0} m, y = N − {:.0} m; {} of {} strips by GNSS{}",
            r.frame.zone,
            r.frame.epsg,
            r.frame.origin_e_m,
            r.frame.origin_n_m,
            r.strips_by_gnss,
            r.strips.len(),
            if by_pace > 0 {
                format!(", {by_pace} by pace laid onto the track")
            } else {
                String::new()
            }
        );
        Ok(Some(GnssMap {
            grid: map.grid,
            outside_hull: map.targets.outside_hull,
            targets: map.targets.targets,
            frame_note,
        }))
    }
}
