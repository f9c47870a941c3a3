//! `apply` streams: a large file goes through in steps (memory independent of its length) and
//! writes exactly what the whole-file computation writes; a run refused part-way leaves no
//! output; a FIFO is written as the rows come, and not at all when the run is refused.

use crate::support::site::{Site, apply_expected, make_fifo, stderr};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A 60 s spin at 3 kHz (180,000 rows, ~13 MB: above the size that is streamed).
fn large_spin(site: &Site) -> PathBuf {
    let p = site.large_spin("large.csv", 60, 0);
    assert!(std::fs::metadata(&p).unwrap().len() > 8 << 20);
    p
}

/// `path` with its data row `row` (0-based) replaced by `line`.
fn with_row(path: &Path, row: usize, line: &str, to: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[row + 1] = line;
    std::fs::write(to, lines.join("\n") + "\n").unwrap();
}

#[test]
fn small_and_large_files_write_what_the_whole_file_computation_writes() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let large = large_spin(&site);
    for file in [&spin, &large] {
        for window in [None, Some("0.1")] {
            let out = site.path("out.csv");
            let mut args = site.apply_args(&cal, file, &out);
            args.extend(window.map(|w| ["--window", w]).into_iter().flatten());
            site.ok(&args);
            let want = apply_expected(&cal, file, window.map(|w| w.parse().unwrap()));
            let got = std::fs::read(&out).unwrap();
            assert!(
                got == want,
                "{} with window {window:?}: {} bytes, want {}",
                file.display(),
                got.len(),
                want.len()
            );
        }
    }
}

#[test]
fn a_non_finite_row_deep_in_a_large_file_leaves_no_output() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let large = large_spin(&site);
    let bad = site.path("bad.csv");
    // Row 150,000 of 180,000: many steps written to the temporary before it is met.
    with_row(&large, 150_000, "50.0,1e308,1e308,1e308", &bad);
    let kept = site.path("kept.csv");
    std::fs::write(&kept, "what was here before\n").unwrap();
    let fresh = site.path("fresh.csv");
    for out in [&kept, &fresh] {
        let o = site.run(&site.apply_args(&cal, &bad, out));
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(
            e.contains(&format!("{}:150002", bad.display())) && e.contains("nothing written"),
            "{e}"
        );
    }
    assert_eq!(std::fs::read(&kept).unwrap(), b"what was here before\n");
    assert!(!fresh.exists());
    let left: Vec<_> = std::fs::read_dir(site.path(""))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
}

#[test]
fn a_fifo_output_streams_the_rows_and_a_refused_run_never_opens_it() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let large = large_spin(&site);
    let fifo = site.path("corrected.fifo");
    make_fifo(&fifo);
    let mut child = crate::support::site::fluxmap_command_in(
        &site.path("data"),
        &site.apply_args(&cal, &large, &fifo),
    )
    .spawn()
    .unwrap();
    // The reader takes the rows as they come (a FIFO holds 64 KiB: the whole output could
    // not have been written before it reads).
    let got = std::fs::read(&fifo).unwrap();
    assert!(child.wait().unwrap().success());
    assert!(
        got == apply_expected(&cal, &large, None),
        "{} bytes",
        got.len()
    );
    // Refused: checked before the FIFO is opened, so no reader is waited for.
    let bad = site.path("bad.csv");
    with_row(&large, 150_000, "50.0,1e308,1e308,1e308", &bad);
    let started = Instant::now();
    let o = site.run(&site.apply_args(&cal, &bad, &fifo));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("nothing written"), "{}", stderr(&o));
    assert!(
        !stderr(&o).contains("waiting for a reader"),
        "{}",
        stderr(&o)
    );
    assert!(started.elapsed() < Duration::from_secs(60));
}
