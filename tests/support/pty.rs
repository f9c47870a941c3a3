//! A serial device emulated by a pseudo-terminal, plugged in and out under a fixed name.

use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::path::Path;

/// A new pty under `link` (a symlink swapped in atomically, as udev does). Its descriptors are
/// made close-on-exec (the pair's are not), so a child process cannot keep the device alive
/// after the test unplugs it by dropping both ends.
pub fn plug_in(link: &Path) -> (TTYPort, TTYPort) {
    let (master, slave) = TTYPort::pair().expect("cannot open a pty pair");
    let master = master
        .try_clone_native()
        .expect("cannot clone the pty master");
    let slave = slave
        .try_clone_native()
        .expect("cannot clone the pty slave");
    let name = slave.name().expect("pty has a name");
    let tmp = link.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(&name, &tmp).unwrap();
    std::fs::rename(&tmp, link).unwrap();
    (master, slave)
}

/// Writes all of `bytes` to the device, waiting out the port's write timeouts.
pub fn write_all(master: &mut TTYPort, bytes: &[u8]) {
    let mut sent = 0;
    while sent < bytes.len() {
        match master.write(&bytes[sent..]) {
            Ok(n) => sent += n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("pty write: {e}"),
        }
    }
}

/// Writes `lines` as a sensor sending `lines_per_s` through a USB link that delivers them in
/// `bursts_per_s` bursts (each burst what is due by then); returns when the last burst went.
pub fn send_paced(
    master: &mut TTYPort,
    lines: &[String],
    lines_per_s: f64,
    bursts_per_s: f64,
) -> std::time::Instant {
    use std::time::{Duration, Instant};
    let start = Instant::now();
    let mut sent = 0;
    let mut k = 0u64;
    while sent < lines.len() {
        let at = k as f64 / bursts_per_s;
        let due = Instant::now().max(start + Duration::from_secs_f64(at));
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let upto = (((at * lines_per_s).floor() as usize) + 1).min(lines.len());
        if upto > sent {
            write_all(master, lines[sent..upto].concat().as_bytes());
            sent = upto;
        }
        k += 1;
    }
    Instant::now()
}

/// Held by a test for as long as it plugs ptys in and out while children run: a pty pair is
/// born without close-on-exec, so a child spawned by another test at that moment would keep
/// the device alive after this one unplugs it (and the source would re-open the dead one).
pub fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    static PTYS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    PTYS.lock().unwrap_or_else(|p| p.into_inner())
}
