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

/// A program run under a pseudo-terminal of its own, as in a terminal window: its stdin, stdout
/// and stderr are the pty's slave; everything it draws is drained by a reader thread (so it never
/// blocks on a full pty) and kept; keys are typed into the master.
pub struct PtyChild {
    pub child: std::process::Child,
    master: TTYPort,
    screen: std::sync::Arc<std::sync::Mutex<Vec<u8>>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

/// Starts `cmd` under a new pty of `cols`×`rows` (set with `stty` on the slave before the start).
pub fn spawn_in_pty(mut cmd: std::process::Command, cols: u16, rows: u16) -> PtyChild {
    use std::process::Stdio;
    // Clones are close-on-exec (the pair's descriptors are not): the child holds the slave
    // only as its stdio, so its end (even by SIGKILL) ends the reader.
    // Another test's children must not inherit this pair before its clones are made, nor this
    // child another test's pair: the pair is born and the child spawned under the one lock.
    let _ptys = exclusive();
    let (master, slave) = {
        let (m, s) = TTYPort::pair().expect("cannot open a pty pair");
        (
            m.try_clone_native().expect("cannot clone the pty master"),
            s.try_clone_native().expect("cannot clone the pty slave"),
        )
    };
    let name = slave.name().expect("pty has a name");
    let size = std::process::Command::new("stty")
        .args([
            "-F",
            &name,
            "rows",
            &rows.to_string(),
            "cols",
            &cols.to_string(),
        ])
        .stdin(Stdio::null())
        .status()
        .expect("run stty");
    assert!(size.success(), "stty could not size {name}");
    let slave = {
        use std::os::fd::{FromRawFd, IntoRawFd};
        // SAFETY: the descriptor was just taken out of the TTYPort, which no longer owns it.
        unsafe { std::fs::File::from_raw_fd(slave.into_raw_fd()) }
    };
    let stdio = || Stdio::from(slave.try_clone().expect("cannot clone the pty slave"));
    let child = cmd
        .stdin(stdio())
        .stdout(stdio())
        .stderr(stdio())
        .spawn()
        .expect("cannot start the program under the pty");
    drop(slave);
    let screen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut out = master
        .try_clone_native()
        .expect("cannot clone the pty master");
    out.set_timeout(std::time::Duration::from_millis(100))
        .expect("a read timeout on the pty master");
    let kept = screen.clone();
    let reader = std::thread::spawn(move || {
        use std::io::Read;
        let mut buf = [0u8; 64 * 1024];
        loop {
            match out.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => kept.lock().unwrap().extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => break, // EIO: the slave's last holder is gone
            }
        }
    });
    PtyChild {
        child,
        master,
        screen,
        reader: Some(reader),
    }
}

impl PtyChild {
    /// Types `keys` as a person would.
    pub fn keys(&mut self, keys: &str) {
        write_all(&mut self.master, keys.as_bytes());
    }

    /// Everything drawn so far with the escape sequences taken out (text runs, not a screen).
    pub fn text(&self) -> String {
        strip_escapes(&String::from_utf8_lossy(&self.screen.lock().unwrap()))
    }

    /// Waits up to `timeout` for the program's end.
    pub fn wait_exit(&mut self, timeout: std::time::Duration) -> Option<std::process::ExitStatus> {
        let start = std::time::Instant::now();
        while start.elapsed() < timeout {
            if let Some(s) = self.child.try_wait().expect("wait for the child") {
                return Some(s);
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        None
    }
}

impl Drop for PtyChild {
    /// A test that fails midway leaves no program running.
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
    }
}

/// `text` without CSI (`ESC [ … final`) and two-byte escape sequences.
pub fn strip_escapes(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '\u{1b}' {
            out.push(c);
            continue;
        }
        if chars.peek() == Some(&'[') {
            chars.next();
            for c in chars.by_ref() {
                if ('@'..='~').contains(&c) {
                    break;
                }
            }
        } else {
            chars.next();
        }
    }
    out
}
