//! A surveyor's site for the file-promise tests: a temporary directory with its own data
//! directory, the fluxmap binary run in it, and the inputs a day makes (a simulated spin, its
//! calibration, a walked survey).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The sensor and plan of [`Site::survey`]'s walk, as `map` needs them too.
const SURVEY_PLAN: [&str; 8] = [
    "--sensor",
    "mag649",
    "--strips",
    "4",
    "--spacing",
    "1",
    "--speed",
    "1",
];

pub fn fluxmap_in(data: &Path, args: &[&str]) -> Output {
    fluxmap_command_in(data, args)
        .output()
        .expect("the fluxmap binary runs")
}

/// The fluxmap command with `args`, its data directory `data`, not yet run (to spawn).
pub fn fluxmap_command_in(data: &Path, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_fluxmap"));
    cmd.args(args).env("FLUXMAP_DATA", data);
    cmd
}

pub fn s(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A process that ended by itself, not by a signal (an abort is SIGABRT, a panic exit 101).
pub fn assert_no_crash(o: &Output, what: &str) {
    use std::os::unix::process::ExitStatusExt;
    assert!(
        o.status.signal().is_none(),
        "{what}: killed by a signal: {}",
        stderr(o)
    );
    assert_ne!(
        o.status.code(),
        Some(101),
        "{what}: panicked: {}",
        stderr(o)
    );
    assert!(!stderr(o).contains("panicked"), "{what}: {}", stderr(o));
}

pub struct Site {
    pub dir: tempfile::TempDir,
}

impl Default for Site {
    fn default() -> Self {
        Site::new()
    }
}

impl Site {
    pub fn new() -> Self {
        Site {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    pub fn run(&self, args: &[&str]) -> Output {
        fluxmap_in(&self.path("data"), args)
    }

    pub fn ok(&self, args: &[&str]) -> Output {
        let o = self.run(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        o
    }

    /// A 60 s simulated Mag-649 spin at 100 Hz.
    pub fn spin(&self, name: &str) -> PathBuf {
        self.spin_of_seed(name, 3)
    }

    /// [`Site::spin`] of the simulator's `seed` (another spin of the same sensor).
    pub fn spin_of_seed(&self, name: &str, seed: u32) -> PathBuf {
        let seed = seed.to_string();
        let p = self.path(name);
        self.ok(&[
            "simulate",
            "spin",
            "--sensor",
            "mag649",
            "--duration",
            "60",
            "--rate",
            "100",
            "--seed",
            &seed,
            "-o",
            s(&p),
        ]);
        p
    }

    /// A simulated Mag-649 spin of `seconds` at 3 kHz with `bad` of its data rows (from row
    /// 1000 on, every 997th) not numbers: at 30 s ~6.5 MB, above the size the commands stream.
    pub fn large_spin(&self, name: &str, seconds: u32, bad: usize) -> PathBuf {
        let p = self.path(name);
        let duration = seconds.to_string();
        self.ok(&[
            "simulate",
            "spin",
            "--sensor",
            "mag649",
            "--duration",
            &duration,
            "--rate",
            "3000",
            "--seed",
            "5",
            "-o",
            s(&p),
        ]);
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        for k in 0..bad {
            let row = 1 + 1000 + k * 997;
            lines[row] = format!("{},oops,1,2", k);
        }
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 4 << 20);
        p
    }

    /// A copy of `from` as `name` with the reading of file line `line` (1-based, the header is
    /// line 1) replaced by `fields` (`x,y,z`), its time kept: one bad reading in a good file.
    pub fn with_reading_at(&self, from: &Path, name: &str, line: usize, fields: &str) -> PathBuf {
        let text = std::fs::read_to_string(from).unwrap();
        let row = text.lines().nth(line - 1).unwrap();
        let t = row.split(',').next().unwrap();
        self.with_line_at(from, name, line, &format!("{t},{fields}"))
    }

    /// A copy of `from` as `name` with file line `line` (1-based) replaced by `row` whole.
    pub fn with_line_at(&self, from: &Path, name: &str, line: usize, row: &str) -> PathBuf {
        let text = std::fs::read_to_string(from).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        lines[line - 1] = row.to_string();
        let p = self.path(name);
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        p
    }

    /// The first `rows` data rows of `from` (with its header), as `name`.
    pub fn head_of(&self, from: &Path, name: &str, rows: usize) -> PathBuf {
        let text = std::fs::read_to_string(from).unwrap();
        let head: Vec<&str> = text.lines().take(rows + 1).collect();
        let p = self.path(name);
        std::fs::write(&p, head.join("\n") + "\n").unwrap();
        p
    }

    pub fn calibration(&self, spin: &Path) -> PathBuf {
        let p = self.path("cal.toml");
        self.ok(&["calibrate", s(spin), "--sensor", "mag649", "-o", s(&p)]);
        p
    }

    /// `map SURVEY --calibration CAL` with the plan of [`Site::survey`], then `more`.
    pub fn map_args<'a>(&self, survey: &'a Path, cal: &'a Path, more: &[&'a str]) -> Vec<&'a str> {
        let mut args = vec!["map", s(survey), "--calibration", s(cal)];
        args.extend_from_slice(&SURVEY_PLAN);
        args.extend_from_slice(more);
        args
    }

    /// `map SURVEY --uncalibrated` with the plan of [`Site::survey`], then `more`.
    pub fn map_raw_args<'a>(&self, survey: &'a Path, more: &[&'a str]) -> Vec<&'a str> {
        let mut args = vec!["map", s(survey), "--uncalibrated"];
        args.extend_from_slice(&SURVEY_PLAN);
        args.extend_from_slice(more);
        args
    }

    /// `apply --calibration CAL FILE --sensor mag649 -o OUT`.
    pub fn apply_args<'a>(&self, cal: &'a Path, file: &'a Path, out: &'a Path) -> Vec<&'a str> {
        vec![
            "apply",
            "--calibration",
            s(cal),
            s(file),
            "--sensor",
            "mag649",
            "-o",
            s(out),
        ]
    }

    /// A spin (`spin.csv`) and its calibration (`cal.toml`).
    pub fn spin_and_calibration(&self) -> (PathBuf, PathBuf) {
        let spin = self.spin("spin.csv");
        let cal = self.calibration(&spin);
        (spin, cal)
    }

    /// A 4-strip simulated survey at 100 Hz with one target.
    pub fn survey(&self, name: &str) -> PathBuf {
        self.survey_of_length(name, "10")
    }

    /// [`Site::survey`] with strips `length_m` long (its plan otherwise the same).
    pub fn survey_of_length(&self, name: &str, length_m: &str) -> PathBuf {
        let p = self.path(name);
        let mut args = vec!["simulate", "survey"];
        args.extend_from_slice(&SURVEY_PLAN);
        args.extend_from_slice(&[
            "--length",
            length_m,
            "--rate",
            "100",
            "--seed",
            "1",
            "--target",
            "2,5,0.6,1.5",
            "-o",
            s(&p),
        ]);
        self.ok(&args);
        p
    }
}

/// What `apply` writes for `file` with `cal` (and `--window`), computed the plain way: the
/// whole recording read, each sample corrected, every number in `f64`'s `Display`, the average
/// over the whole series. The streamed command must write exactly this.
pub fn apply_expected(cal: &Path, file: &Path, window_s: Option<f64>) -> Vec<u8> {
    use fluxmap::calib::quality::{moving_average_centred, window_len};
    use std::fmt::Write as _;
    let text = std::fs::read_to_string(cal).unwrap();
    let cal = fluxmap::calib::profile_check::check_profile(&text, "")
        .unwrap()
        .calibration;
    let rec = fluxmap::io::readers::read_recording(file, &Default::default()).unwrap();
    let corrected: Vec<[f64; 3]> = rec.samples.iter().map(|s| cal.apply(s.raw)).collect();
    let total: Vec<f64> = corrected
        .iter()
        .map(|c| fluxmap::sample::norm3(*c))
        .collect();
    let times: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
    let avg = window_s.map(|w| moving_average_centred(&total, window_len(&times, w)));
    let mut out = String::from(match avg {
        Some(_) => "t,x,y,z,total,total_avg\n",
        None => "t,x,y,z,total\n",
    });
    for (i, c) in corrected.iter().enumerate() {
        let _ = write!(out, "{},{},{},{},{}", times[i], c[0], c[1], c[2], total[i]);
        if let Some(a) = &avg {
            let _ = write!(out, ",{}", a[i]);
        }
        out.push('\n');
    }
    out.into_bytes()
}

/// A FIFO made at `path` (by `mkfifo`).
pub fn make_fifo(path: &Path) {
    let made = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .unwrap();
    assert!(made.success(), "mkfifo {}", path.display());
}

/// Writes `bytes` into the FIFO `fifo` in one go and closes it, as a quick writer does (a
/// `cat` of a small file, a logger's last burst): opened without blocking, tried until a
/// reader holds the FIFO, so the write starts the moment the reader has opened it. A reader
/// that opens the FIFO, closes it and opens it again loses what was written meanwhile (or
/// makes this write fail, or waits for a writer that has gone). Returns the write's result.
pub fn write_fifo_at_once(fifo: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let start = std::time::Instant::now();
    let mut w = loop {
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(fifo)
        {
            Ok(w) => break w,
            // ENXIO: no reader yet.
            Err(e) if e.raw_os_error() == Some(libc::ENXIO) => {
                if start.elapsed() > std::time::Duration::from_secs(30) {
                    return Err(e);
                }
                std::thread::yield_now();
            }
            Err(e) => return Err(e),
        }
    };
    // Blocking again for a write larger than the pipe's buffer.
    set_blocking(&w)?;
    w.write_all(bytes)
}

/// Clears O_NONBLOCK on `f` (the FIFO was opened without blocking only to find a reader).
fn set_blocking(f: &std::fs::File) -> std::io::Result<()> {
    use rustix::fs::{OFlags, fcntl_getfl, fcntl_setfl};
    let flags = fcntl_getfl(f)?;
    fcntl_setfl(f, flags - OFlags::NONBLOCK)?;
    Ok(())
}

/// The profile's lines without its creation time (which differs run to run).
pub fn profile_body(p: &std::path::Path) -> String {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("created_utc"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The user id the tests run a command as to try another user's view (`nobody`).
pub const NOBODY_UID: u32 = 65534;

/// Runs fluxmap with `args` as user `nobody` (through `setpriv`), its data directory `data`.
/// None where this process cannot change user (not root, or no `setpriv`).
pub fn fluxmap_as_nobody(data: &Path, args: &[&str]) -> Option<Output> {
    let uid = format!("--reuid={NOBODY_UID}");
    let gid = format!("--regid={NOBODY_UID}");
    let o = Command::new("setpriv")
        .args([uid.as_str(), gid.as_str(), "--clear-groups"])
        .arg(env!("CARGO_BIN_EXE_fluxmap"))
        .args(args)
        .env("FLUXMAP_DATA", data)
        .output()
        .ok()?;
    // setpriv's own failure (no permission to change user) is not fluxmap's answer.
    let refused = String::from_utf8_lossy(&o.stderr).starts_with("setpriv:");
    (!refused).then_some(o)
}
