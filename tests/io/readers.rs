//! The readers on the files a user brings (issue 11, part 5): a logger's preamble before the
//! header, column names in any case, and binary files refused in one sentence without a byte
//! of them echoed.

use crate::support::cmd::{argv, assert_fails_saying, run, stderr, text};
use crate::support::data::ARDUINO_PREAMBLE;
use crate::support::tmp::{p, tmp};
use fluxmap::io::readers::{ReadOptions, Recording, read_recording};
use std::path::Path;

fn columns(names: [&str; 3]) -> ReadOptions {
    ReadOptions {
        columns: Some(names.map(String::from)),
        ..ReadOptions::default()
    }
}

fn read(path: &Path, o: &ReadOptions) -> Result<Recording, String> {
    read_recording(path, o).map_err(|e| e.to_string())
}

#[test]
fn a_preamble_before_the_header_is_skipped_and_counted() {
    let d = tmp();
    let f = p(&d, "log.csv");
    std::fs::write(
        &f,
        format!("{ARDUINO_PREAMBLE}mx,my,mz\n100,200,300\n101,oops,301\n102,202,302\n"),
    )
    .unwrap();
    let r = read(&f, &columns(["mx", "my", "mz"])).unwrap();
    assert_eq!(r.preamble_lines, 2);
    assert_eq!(r.samples.len(), 2);
    assert_eq!(r.samples[1].raw, [102.0, 202.0, 302.0]);
    // Lines are still the file's: the bad row is line 5.
    assert_eq!(r.bad_rows.len(), 1);
    assert_eq!(r.bad_rows[0].line, 5);
    // Without a preamble nothing is counted; a header that never comes is refused at line 1.
    std::fs::write(&f, "mx,my,mz\n1,2,3\n").unwrap();
    assert_eq!(
        read(&f, &columns(["mx", "my", "mz"]))
            .unwrap()
            .preamble_lines,
        0
    );
    std::fs::write(&f, format!("{ARDUINO_PREAMBLE}ax,ay,az\n1,2,3\n")).unwrap();
    let e = read(&f, &columns(["mx", "my", "mz"])).unwrap_err();
    assert!(e.contains("line 1") && e.contains("'mx'"), "{e}");
}

#[test]
fn the_preamble_is_reported_by_the_commands() {
    let d = tmp();
    let f = p(&d, "log.csv");
    let mut rows = format!("{ARDUINO_PREAMBLE}t,x,y,z\n");
    for i in 0..400 {
        let a = i as f64 * 0.05;
        rows.push_str(&format!(
            "{},{},{},{}\n",
            i as f64 / 50.0,
            45_000.0 * a.cos(),
            45_000.0 * a.sin(),
            1.0
        ));
    }
    std::fs::write(&f, &rows).unwrap();
    // Two recordings (one file given twice is refused: its samples would count twice).
    let f2 = p(&d, "log2.csv");
    std::fs::write(&f2, rows).unwrap();
    let o = run(&argv!["evaluate --strategies", f, f2]);
    assert!(
        stderr(&o).contains("skipped 2 preamble lines before the header"),
        "{}",
        text(&o)
    );
}

#[test]
fn column_names_match_in_any_case() {
    let d = tmp();
    let f = p(&d, "a.csv");
    std::fs::write(&f, "Time,MX,My,mZ\n0.5,1,2,3\n").unwrap();
    let r = read(&f, &columns(["mx", "my", "mz"])).unwrap();
    assert!(r.has_time, "'Time' is the time column");
    assert_eq!((r.samples[0].t, r.samples[0].raw), (0.5, [1.0, 2.0, 3.0]));
    std::fs::write(&f, "T,X,Y,Z\n0.5,1,2,3\n").unwrap();
    let r = read(&f, &ReadOptions::default()).unwrap();
    assert!(r.has_time);
    assert_eq!(r.samples[0].raw, [1.0, 2.0, 3.0]);
    let r = read(&f, &columns(["X", "y", "Z"])).unwrap();
    assert_eq!(r.samples[0].raw, [1.0, 2.0, 3.0]);
}

/// Binary files a recording is mistaken for, each with what the refusal must call it.
fn binaries() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let mut mat = b"MATLAB 5.0 MAT-file, Platform: GLNXA64, Created on: Mon Dec 14 2026".to_vec();
    mat.resize(116, b' ');
    mat.extend_from_slice(&[
        0, 0, 0, 0, 0, 0, 0, 0, 0, 1, b'I', b'M', 14, 0, 0, 0, 0x1b, b'[', b'2', b'J',
    ]);
    let mut hdf = b"\x89HDF\r\n\x1a\n\0\0\0\0\0\x08\x08\0".to_vec();
    hdf.extend_from_slice(b"\x1b[31mred");
    let mut nul = b"t,x,y,z\n0,1,2,3\n".to_vec();
    nul.extend_from_slice(&[0, 0, 0x1b, b']', b'0', b';']);
    let control: Vec<u8> = (0..2000u32).map(|i| (i % 7 + 1) as u8).collect();
    vec![
        ("spin.mat", mat, "MATLAB"),
        ("spin.h5", hdf, "HDF5"),
        ("nul.csv", nul, "NUL bytes"),
        ("ctl.csv", control, "control characters"),
    ]
}

#[test]
fn a_binary_file_is_refused_in_one_sentence_without_its_bytes() {
    let d = tmp();
    for (name, bytes, what) in binaries() {
        let f = p(&d, name);
        std::fs::write(&f, &bytes).unwrap();
        let e = read(&f, &ReadOptions::default()).unwrap_err();
        assert!(e.contains(name) && e.contains(what), "{name}: {e}");
        assert!(e.contains("not a text recording"), "{name}: {e}");
        assert!(
            !e.to_lowercase().contains("platform") && !e.contains("red"),
            "{name} echoed: {e}"
        );
        assert!(
            !e.contains('\n') && e.len() < 200,
            "{name}: one sentence: {e}"
        );
        // Through a command: nothing but text reaches the terminal.
        let o = run(&argv![
            "calibrate",
            f,
            "--sensor generic -o",
            p(&d, "cal.toml")
        ]);
        assert_fails_saying(&o, "not a text recording");
        let all = [o.stdout.as_slice(), o.stderr.as_slice()].concat();
        assert!(
            all.iter().all(|&b| b == b'\n' || (b >= 0x20 && b != 0x7f)),
            "{name}: control bytes reached the terminal: {:?}",
            String::from_utf8_lossy(&all)
        );
    }
}

#[test]
fn a_large_binary_file_is_refused_from_its_head() {
    let d = tmp();
    let f = p(&d, "big.mat");
    let mut bytes = b"MATLAB 5.0 MAT-file, Platform: GLNXA64".to_vec();
    bytes.resize(40 << 20, 0);
    std::fs::write(&f, &bytes).unwrap();
    let e = read(&f, &ReadOptions::default()).unwrap_err();
    assert!(e.contains("MATLAB"), "{e}");
}

/// Rows enough for a few read steps: `t,x,y,z`, one a line.
fn stream_rows(n: usize) -> String {
    let mut text = String::from("t,x,y,z\n");
    for i in 0..n {
        text.push_str(&format!(
            "{},{}.25,-2.5,45000.5\n",
            i as f64 * 0.01,
            i % 1000
        ));
    }
    text
}

/// Streams `path` (opened before `meanwhile` runs) and counts its samples.
fn streamed_samples(path: &Path, meanwhile: impl FnOnce()) -> Result<usize, String> {
    use fluxmap::io::readers::{StreamError, open_stream};
    let stream = open_stream(path, &ReadOptions::default(), 1)
        .map_err(|e| e.to_string())?
        .expect("a regular file streams");
    meanwhile();
    let mut n = 0;
    stream
        .for_each_part(|p| -> Result<(), ()> {
            n += p.samples.len();
            Ok(())
        })
        .map_err(|e| match e {
            StreamError::Read(r) => r.to_string(),
            StreamError::Stopped(()) => "stopped".into(),
        })?;
    Ok(n)
}

/// A file cut short while it is streamed (a copy over it, a logger's rotation) was refused as
/// 'line 420178: no line end within 1 MB: not a text recording' (seen on `calibrate` of a
/// 128 MB file truncated to 30 MB a moment after it began): now it says the file shrank.
#[test]
fn a_file_cut_short_while_it_is_streamed_is_refused_saying_so() {
    let d = tmp();
    let f = p(&d, "cut.csv");
    std::fs::write(&f, stream_rows(400_000)).unwrap();
    let e = streamed_samples(&f, || {
        let file = std::fs::OpenOptions::new().write(true).open(&f).unwrap();
        file.set_len(3 << 20).unwrap();
    })
    .unwrap_err();
    assert!(e.contains("cut.csv") && e.contains("shrank"), "{e}");
    assert!(!e.contains("not a text recording"), "{e}");
}

/// A file that grows while it is streamed (a logger still writing) is read to the length it
/// had when it was opened, as a whole read opened then reads it: the rows written after,
/// and a part of a row beyond that length, are not taken in.
#[test]
fn a_file_that_grows_while_it_is_streamed_is_read_to_its_length_when_opened() {
    let d = tmp();
    let f = p(&d, "grows.csv");
    std::fs::write(&f, stream_rows(300_000)).unwrap();
    let n = streamed_samples(&f, || {
        use std::io::Write;
        let mut file = std::fs::OpenOptions::new().append(true).open(&f).unwrap();
        file.write_all(stream_rows(10_000).split_once('\n').unwrap().1.as_bytes())
            .unwrap();
        file.write_all(b"99.5,1").unwrap();
    })
    .unwrap();
    assert_eq!(n, 300_000);
}
