//! 50 kHz (3 channels) into `fluxmap record` for 60 s: drops and CPU time of the recording
//! process (the whole pipeline: socket, line parser, channel, session writer with fsync).
//!
//! `cargo bench --bench io_throughput` (FLUXMAP_BENCH_SECONDS=10 for a short run). Prints its own
//! figures: samples sent, recorded, dropped, and CPU seconds (utime + stime of the child, from
//! /proc/self/stat's cutime + cstime) as a share of one core.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const RATE_HZ: u64 = 50_000;

fn clock_ticks_per_s() -> f64 {
    Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(100.0)
}

/// CPU seconds of this process's waited-for children (cutime + cstime).
fn children_cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // rest starts at field 3 (state); cutime is field 16, cstime field 17.
    let get = |n: usize| {
        fields
            .get(n - 3)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (get(16) + get(17)) / clock_ticks_per_s()
}

/// Lines as a 24-bit logger prints them, pre-formatted so the server costs little.
fn lines() -> Vec<Vec<u8>> {
    (0..1000)
        .map(|i| {
            let x = 48_123.456_789 + i as f64 * 0.001;
            format!("{x:.6},-20000.125000,{:.6}\n", 12_345.678_901 - i as f64).into_bytes()
        })
        .collect()
}

struct Outcome {
    sent: u64,
    recorded: u64,
    dropped: u64,
    cpu_s: f64,
    wall_s: f64,
}

fn summary_number(summary: &str, before: &str) -> u64 {
    summary
        .split(before)
        .next()
        .and_then(|s| s.split_whitespace().last())
        .and_then(|n| n.trim_end_matches(',').parse().ok())
        .unwrap_or(0)
}

/// The `dropped N` count of `record`'s summary line (whatever follows it, such as the count
/// of lines kept in rejects.csv); u64::MAX when the line has none.
fn dropped(summary: &str) -> u64 {
    summary
        .rsplit("dropped ")
        .next()
        .and_then(|n| {
            let digits: String = n.chars().take_while(char::is_ascii_digit).collect();
            digits.parse().ok()
        })
        .unwrap_or(u64::MAX)
}

fn tcp_run(seconds: f64) -> Outcome {
    let dir = tempfile::tempdir().unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let cpu_before = children_cpu_s();
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_fluxmap"))
        .args(["record", "--sensor", "mag649", "--rate", "50000", "--quiet"])
        .arg("--source")
        .arg(format!("tcp:{addr}"))
        .arg("--duration")
        .arg(format!("{seconds}"))
        .arg("--session-dir")
        .arg(dir.path().join("s"))
        .arg("--data-dir")
        .arg(dir.path().join("data"))
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let (mut conn, _) = listener.accept().unwrap();
    let lines = lines();
    let start = Instant::now();
    let mut sent = 0u64;
    let mut buf = Vec::with_capacity(64 * 1024);
    loop {
        let due = (start.elapsed().as_secs_f64() * RATE_HZ as f64) as u64;
        buf.clear();
        while sent < due {
            buf.extend_from_slice(&lines[(sent % 1000) as usize]);
            sent += 1;
        }
        if conn.write_all(&buf).is_err() {
            break;
        }
        if start.elapsed().as_secs_f64() > seconds + 5.0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let out = BufReader::new(child.stdout.take().unwrap());
    let summary = out
        .lines()
        .map_while(Result::ok)
        .find(|l| l.starts_with("done"))
        .unwrap_or_default();
    child.wait().unwrap();
    let wall_s = started.elapsed().as_secs_f64();
    let recorded = std::fs::read(dir.path().join("s/samples.csv"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count() as u64 - 1)
        .unwrap_or(0);
    println!("  summary: {summary}");
    Outcome {
        sent,
        recorded,
        dropped: dropped(&summary),
        cpu_s: children_cpu_s() - cpu_before,
        wall_s,
    }
}

fn file_run(n: u64) -> (Outcome, u64) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("big.csv");
    let lines = lines();
    let mut f = std::io::BufWriter::new(std::fs::File::create(&input).unwrap());
    for i in 0..n {
        f.write_all(&lines[(i % 1000) as usize]).unwrap();
    }
    drop(f);
    let cpu_before = children_cpu_s();
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_fluxmap"))
        .args(["record", "--sensor", "mag649", "--rate", "50000", "--quiet"])
        .arg("--source")
        .arg(format!("file:{}", input.display()))
        .arg("--session-dir")
        .arg(dir.path().join("s"))
        .arg("--data-dir")
        .arg(dir.path().join("data"))
        .output()
        .unwrap();
    let wall_s = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary = stdout.lines().find(|l| l.starts_with("done")).unwrap_or("");
    println!("  summary: {summary}");
    let recorded = summary_number(summary, " samples in");
    (
        Outcome {
            sent: n,
            recorded,
            dropped: dropped(summary),
            cpu_s: children_cpu_s() - cpu_before,
            wall_s,
        },
        n,
    )
}

/// The line decoder alone, in process: ns per line.
fn decoder_ns_per_line(n: usize) -> f64 {
    let lines = lines();
    let mut bytes = Vec::with_capacity(n * 40);
    for i in 0..n {
        bytes.extend_from_slice(&lines[i % 1000]);
    }
    let mut decoder = fluxmap::io::source::LineDecoder::new(1.0, Some(1e5), Some(50_000.0), 0.0);
    let mut out = Vec::with_capacity(n);
    let start = Instant::now();
    for chunk in bytes.chunks(64 * 1024) {
        decoder.push(chunk, 0.0, &mut out);
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / n as f64;
    assert_eq!(out.len(), n);
    ns
}

fn main() {
    // `cargo test --benches` runs benches with --bench absent; keep that quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    let seconds: f64 = std::env::var("FLUXMAP_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(if quick { 2.0 } else { 60.0 });

    let n = if quick { 100_000 } else { 2_000_000 };
    println!(
        "io_throughput: line decoder (parse, units, range, stamp) {:.0} ns/line over {n} lines",
        decoder_ns_per_line(n)
    );

    println!(
        "io_throughput: tcp source at {RATE_HZ} Hz x 3 channels for {seconds} s into `fluxmap record`"
    );
    let o = tcp_run(seconds);
    println!(
        "  sent {} samples, recorded {}, dropped {}; record used {:.2} s CPU over {:.1} s = {:.1} % of one core ({:.2} us/sample)",
        o.sent,
        o.recorded,
        o.dropped,
        o.cpu_s,
        o.wall_s,
        100.0 * o.cpu_s / o.wall_s,
        1e6 * o.cpu_s / o.recorded.max(1) as f64
    );

    let n = if quick { 200_000 } else { 3_000_000 };
    println!("io_throughput: file source, {n} lines replayed as fast as possible");
    let (o, n) = file_run(n);
    println!(
        "  recorded {} of {n}, dropped {}; {:.2} s wall, {:.2} s CPU: {:.0} samples/s ({:.2} us/sample)",
        o.recorded,
        o.dropped,
        o.wall_s,
        o.cpu_s,
        o.recorded as f64 / o.wall_s,
        1e6 * o.cpu_s / o.recorded.max(1) as f64
    );
}
