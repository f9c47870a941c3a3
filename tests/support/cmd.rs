//! The fluxmap binary as a command (like bottom's `btm_command`), and what it said.

use std::ffi::OsStr;
use std::process::{Command, Output, Stdio};

/// The binary cargo built for these tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_fluxmap");

/// A command that runs fluxmap with `args`; add more, pipes or environment before running it.
pub fn fluxmap<I, S>(args: I) -> Command
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let mut c = Command::new(BIN);
    c.args(args);
    c
}

/// The words of a command line written as one string (`"calibrate --sensor mag649"`): for
/// arguments that hold no spaces, so a case of a table reads as the surveyor would type it.
pub fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// Runs fluxmap with a command line written as one string (see [`words`]: no argument holds a
/// space, as temporary paths do not), to its end.
pub fn run_line(line: &str) -> Output {
    run(&words(line))
}

/// Runs fluxmap with `args` to its end.
pub fn run<S: AsRef<OsStr>>(args: &[S]) -> Output {
    fluxmap(args).output().expect("run fluxmap")
}

/// Runs fluxmap with `args` to its end, asked for no colour (`NO_COLOR=1`).
pub fn run_no_color<S: AsRef<OsStr>>(args: &[S]) -> Output {
    fluxmap(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run fluxmap")
}

/// Starts fluxmap with `args`, stdout and stderr piped.
pub fn spawn_piped<S: AsRef<OsStr>>(args: &[S]) -> std::process::Child {
    fluxmap(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start fluxmap")
}

/// Runs fluxmap with `args` to its end, its stdout a pipe this test made whose reader takes the
/// first `bytes` and then closes it (as `| head -c BYTES` does): what a command says when the
/// reader of its output goes away early.
pub fn run_reader_closing_after<S: AsRef<OsStr>>(args: &[S], bytes: usize) -> Output {
    use std::io::Read;
    let mut child = spawn_piped(args);
    let mut out = child.stdout.take().expect("the child's stdout");
    let mut head = vec![0u8; bytes];
    let _ = out.read_exact(&mut head);
    drop(out);
    child.wait_with_output().expect("fluxmap's output")
}

/// Runs fluxmap with `args` (NO_COLOR) for at most `limit`; None when it was still running then
/// (it is killed): for runs that must not block, as on a FIFO nobody writes to.
pub fn run_within<S: AsRef<OsStr>>(args: &[S], limit: std::time::Duration) -> Option<Output> {
    let mut child = fluxmap(args)
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start fluxmap");
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait for fluxmap").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    Some(child.wait_with_output().expect("fluxmap's output"))
}

/// Everything the command said: stdout, then stderr.
pub fn text(o: &Output) -> String {
    format!("{}{}", stdout(o), stderr(o))
}

/// What the command wrote to stdout.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// What the command wrote to stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Its stdout read as a JSON report.
pub fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).expect("a JSON report on stdout")
}

/// The targets' (x, y) of a JSON map report, m.
pub fn targets_xy(r: &serde_json::Value) -> Vec<(f64, f64)> {
    r["targets"]
        .as_array()
        .expect("targets")
        .iter()
        .map(|t| (t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap()))
        .collect()
}

/// Sends signal `sig` (`"-INT"`, `"-KILL"`, …) to process `pid`; true when `kill` succeeded.
pub fn signal(sig: &str, pid: u32) -> bool {
    Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .expect("run kill")
        .success()
}

/// A command line as a list of arguments: each string literal is split on whitespace (so flags
/// and their values read as typed), every other expression (a path, a `String`) is one argument
/// whatever it holds. `argv!["calibrate", spin, "--sensor mag649 -o", cal]`.
macro_rules! argv {
    (@push $v:ident;) => {};
    (@push $v:ident; $l:literal $(, $($rest:tt)*)?) => {
        $v.extend($l.split_whitespace().map(std::ffi::OsString::from));
        $crate::support::cmd::argv!(@push $v; $($($rest)*)?);
    };
    (@push $v:ident; $e:expr $(, $($rest:tt)*)?) => {
        $v.push(std::ffi::OsString::from(&$e));
        $crate::support::cmd::argv!(@push $v; $($($rest)*)?);
    };
    ($($part:tt)*) => {{
        #[allow(unused_mut)] // an empty command line pushes nothing
        let mut v: Vec<std::ffi::OsString> = Vec::new();
        $crate::support::cmd::argv!(@push v; $($part)*);
        v
    }};
}
pub(crate) use argv;

/// `fluxmap record` from `source` (`file:…`, `serial:…`, `sim`, `-`) of a `sensor` into the
/// session directory `session_dir`, its store in `data_dir`; add more flags or pipes to it.
pub fn record(
    source: impl AsRef<OsStr>,
    sensor: &str,
    session_dir: &std::path::Path,
    data_dir: &std::path::Path,
) -> Command {
    let mut c = fluxmap(["record", "--source"]);
    c.arg(source)
        .args(["--sensor", sensor, "--session-dir"])
        .arg(session_dir)
        .arg("--data-dir")
        .arg(data_dir);
    c
}

/// `fluxmap record --quiet` of `text` written to `tmp/NAME` and replayed as a `file:` source
/// into the session `tmp/s` (data dir `tmp/data`), `args` added: the run and the session's
/// folder.
pub fn record_text(
    tmp: &std::path::Path,
    name: &str,
    text: &str,
    sensor: &str,
    args: &[&str],
) -> (Output, std::path::PathBuf) {
    let input = tmp.join(name);
    std::fs::write(&input, text).expect("write the replayed lines");
    let dir = tmp.join("s");
    let o = record(
        format!("file:{}", input.display()),
        sensor,
        &dir,
        &tmp.join("data"),
    )
    .arg("--quiet")
    .args(args)
    .output()
    .expect("run fluxmap record");
    (o, dir)
}

/// Asserts that the command failed and said `why` (on stdout or stderr).
pub fn assert_fails_saying(o: &Output, why: &str) {
    assert!(!o.status.success(), "should have failed: {}", text(o));
    assert!(text(o).contains(why), "expected '{why}' in: {}", text(o));
}

/// What a command's standard input is fed from.
pub enum Fed<'a> {
    /// A pipe the test writes these bytes into, then closes.
    Pipe(&'a [u8]),
    /// A regular file, as the shell's `< FILE` gives it.
    File(&'a std::path::Path),
}

/// Runs `cmd` to its end with its standard input fed as `fed` (stdout and stderr kept).
pub fn output_fed(mut cmd: Command, fed: Fed) -> Output {
    use std::io::Write;
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    match fed {
        Fed::File(path) => {
            let file = std::fs::File::open(path).expect("open the file fed to stdin");
            cmd.stdin(Stdio::from(file)).output().expect("run fluxmap")
        }
        Fed::Pipe(bytes) => {
            let mut child = cmd.stdin(Stdio::piped()).spawn().expect("run fluxmap");
            let mut pipe = child.stdin.take().expect("the child's stdin");
            let bytes = bytes.to_vec();
            // Written from a thread: a command that refuses without reading must not leave the
            // test blocked on a full pipe (its write then fails, which is fine).
            let writer = std::thread::spawn(move || {
                let _ = pipe.write_all(&bytes);
            });
            let out = child.wait_with_output().expect("fluxmap's output");
            let _ = writer.join();
            out
        }
    }
}
