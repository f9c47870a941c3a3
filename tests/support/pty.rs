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
