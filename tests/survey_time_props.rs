//! Issue 10, case 9 as a property: `map --destagger`'s path (the reader with its time check,
//! then the survey pipeline) on a walked survey whose times are made wild at random — huge,
//! negative, NaN, infinite, repeated, a step the rows after it keep — never panics, never asks
//! for more memory than the grid's cell limit allows, and finishes in a few seconds.

#[path = "support/mod.rs"]
mod support;

use fluxmap::cli::common::read_survey;
use fluxmap::io::readers::ReadOptions;
use fluxmap::survey::grid::MAX_CELLS;
use fluxmap::survey::pipeline::{MapOptions, map_survey};
use proptest::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{LazyLock, Mutex};
use std::time::{Duration, Instant};
use support::survey::{Walk, WalkOut};

/// The system allocator, noting the largest single request: a grid or a resampling sized by a
/// wild time is one huge request (the abort this replaces asked for 4e17 bytes).
struct Largest;

static LARGEST_BYTES: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST_BYTES.fetch_max(layout.size(), Ordering::Relaxed);
        // SAFETY: the caller's contract is passed on to the system allocator unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST_BYTES.fetch_max(new_size, Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Largest = Largest;

/// The most one request may take: a grid at the cell limit (f64 cells).
const BUDGET_BYTES: usize = MAX_CELLS * std::mem::size_of::<f64>();

/// A small zig-zag walk (4 strips of 6 m at 50 Hz), made once.
fn walk() -> &'static (Walk, WalkOut) {
    static WALK: LazyLock<(Walk, WalkOut)> = LazyLock::new(|| {
        let w = Walk {
            strips: 4,
            spacing_m: 1.0,
            length_m: 6.0,
            rate_hz: 50.0,
            ..Walk::default()
        };
        let out = w.run();
        (w, out)
    });
    &WALK
}

/// Cells of the walk's grid with its times as they were made.
fn clean_cells() -> usize {
    static CELLS: LazyLock<usize> = LazyLock::new(|| {
        let (w, out) = walk();
        let options = MapOptions {
            plan: w.plan(),
            destagger: true,
            ..MapOptions::default()
        };
        let m = map_survey(&out.samples, &[], &out.correction, None, &options).unwrap();
        m.grid.nx * m.grid.ny
    });
    *CELLS
}

/// What one row's time becomes.
#[derive(Clone, Debug)]
enum Wild {
    Value(f64),
    /// The previous row's time.
    Repeat,
    /// This and every later row shifted by this much (a pause or a clock reset).
    Step(f64),
}

fn wild() -> impl Strategy<Value = Wild> {
    prop_oneof![
        2 => (-1e15f64..1e15).prop_map(Wild::Value),
        1 => prop_oneof![Just(1e4), Just(1e6), Just(1e15), Just(1e300), Just(-1e15), Just(-1.0)]
            .prop_map(Wild::Value),
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
            .prop_map(Wild::Value),
        2 => Just(Wild::Repeat),
        1 => prop_oneof![Just(1e6), Just(-30.0), Just(1e15), Just(-1e15)].prop_map(Wild::Step),
    ]
}

/// The walk as the CSV `map` reads, with the rows `changes` name made wild.
fn csv_with(out: &WalkOut, changes: &[(usize, Wild)]) -> String {
    let mut times: Vec<f64> = out.samples.iter().map(|s| s.t).collect();
    for (at, w) in changes {
        let i = at % times.len();
        match w {
            Wild::Value(v) => times[i] = *v,
            Wild::Repeat => times[i] = times[i.saturating_sub(1)],
            Wild::Step(d) => times[i..].iter_mut().for_each(|t| *t += d),
        }
    }
    let mut text = String::from("t,x,y,z\n");
    for (t, s) in times.iter().zip(&out.samples) {
        text.push_str(&format!("{t},{},{},{}\n", s.raw[0], s.raw[1], s.raw[2]));
    }
    text
}

/// 48 cases (CI stays fast); `PROPTEST_CASES` asks for more.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(48)
}

/// One run at a time: the largest request is measured per run.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn wild_times_never_abort_nor_overallocate_a_destaggered_map(
        changes in proptest::collection::vec((0usize..100_000, wild()), 1..12)
    ) {
        let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let (w, out) = walk();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("survey.csv");
        std::fs::write(&path, csv_with(out, &changes)).unwrap();
        let options = MapOptions {
            plan: w.plan(),
            destagger: true,
            ..MapOptions::default()
        };
        LARGEST_BYTES.store(0, Ordering::Relaxed);
        let started = Instant::now();
        // A refusal (no rows left, a grid too large) is fine; a panic or an abort is not.
        let mut cells = None;
        if let Ok((rec, _breaks)) = read_survey(&path, &ReadOptions::default(), fluxmap::io::time_rows::Breaks::Close) {
            let map = map_survey(&rec.samples, &rec.markers, &out.correction, None, &options);
            cells = map.ok().map(|m| m.grid.nx * m.grid.ny);
        }
        let took = started.elapsed();
        let largest = LARGEST_BYTES.load(Ordering::Relaxed);
        prop_assert!(largest <= BUDGET_BYTES, "one request of {largest} bytes");
        prop_assert!(took < Duration::from_secs(5), "took {took:?}");
        // Wild rows are left out and kept steps closed: the grid is the walk's own.
        if let Some(cells) = cells {
            prop_assert!(cells <= 2 * clean_cells(), "a grid stretched to {cells} cells");
        }
    }
}
