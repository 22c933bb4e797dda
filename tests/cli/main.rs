//! The command line end to end: one integration-test binary, one module per command family
//! (`cargo test --test cli`, one family: `cargo test --test cli track::`).
//!
//! ## Adding a command's tests
//! 1. Create `tests/cli/<command>.rs`; start it with a `//!` comment saying what it covers and
//!    where its expected values come from (peer tool and version, paper equation, closed form).
//! 2. Register it below with `mod <command>;` (alphabetical).
//! 3. Use the helpers of this file instead of writing your own: [`run`] / [`run_text`] (the
//!    real binary, `CARGO_BIN_EXE_sightline`), [`stdout`] / [`stderr`], [`TempDir`] (a fresh
//!    folder removed on drop) or [`scratch_dir`] (a fresh folder kept for inspection); for a
//!    binary that keeps running (a console), [`Running`] and [`http`].
//!    A module may wrap them (e.g. to prepend its subcommand), not copy them.
//! 4. Tests bind 127.0.0.1 (or a pty) only, and their loops are bounded in count and time.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

mod calibrate;
mod console;
mod console_scene;
mod control;
mod kinematics;
mod live;
mod locate;
mod ptu;
mod robust;
mod track;
mod twin;
mod vision;

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_sightline");

/// A command for the binary under test.
pub fn sightline() -> Command {
    Command::new(BIN)
}

/// Runs the binary with `args` and waits for it.
pub fn run(args: &[&str]) -> Output {
    sightline().args(args).output().expect("run sightline")
}

/// Runs the binary: exit code (−1 if killed by a signal), stdout, stderr.
pub fn run_text(args: &[&str]) -> (i32, String, String) {
    let o = run(args);
    (o.status.code().unwrap_or(-1), stdout(&o), stderr(&o))
}

/// The process's stdout (lossy UTF-8).
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The process's stderr (lossy UTF-8).
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh, empty temporary directory, unique per process and call; removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// `$TMP/sightline-cli-<tag>-<pid>-<n>`.
    pub fn new(tag: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        TempDir(scratch_dir(&format!("{tag}-{n}")))
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fresh, empty directory `$TMP/sightline-cli-<name>-<pid>`, kept after the test.
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create a temporary directory");
    d
}

/// A running binary with piped stdout and stderr, killed on drop if still running. Its stdout
/// stays open while it runs (a closed pipe would fail the binary's later prints).
pub struct Running {
    /// The process.
    pub child: Child,
    stdout: BufReader<ChildStdout>,
}

impl Running {
    /// Spawns `cmd` with stdout and stderr piped.
    pub fn spawn(cmd: &mut Command) -> Self {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn sightline");
        let stdout = BufReader::new(child.stdout.take().expect("stdout piped"));
        Running { child, stdout }
    }

    /// The `HOST:PORT` of the console from the next stdout line, `console: http://HOST:PORT/`
    /// (what `--serve` prints first); panics naming the line if it is not that.
    pub fn console_host(&mut self) -> String {
        let mut line = String::new();
        self.stdout.read_line(&mut line).unwrap();
        let url = line
            .trim()
            .strip_prefix("console: ")
            .unwrap_or_else(|| panic!("no `console:` line first on stdout: {line:?}"));
        url.trim_start_matches("http://")
            .trim_end_matches('/')
            .to_owned()
    }

    /// Waits (polling, at most `limit`) for the process to end by itself: its status and all
    /// of its stderr.
    pub fn finish(&mut self, limit: Duration) -> (ExitStatus, String) {
        let end = Instant::now() + limit;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < end, "the run did not end within {limit:?}");
            std::thread::sleep(Duration::from_millis(50));
        };
        let mut err = String::new();
        self.child
            .stderr
            .take()
            .expect("stderr piped")
            .read_to_string(&mut err)
            .unwrap();
        (status, err)
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `METHOD path` over HTTP/1.0 to `host` (`127.0.0.1:PORT`) with an empty body: (status code,
/// body); status 0 if the answer has no status line. Reads are bounded by a 10 s timeout.
pub fn http(host: &str, method: &str, path: &str) -> (u16, String) {
    let mut c = TcpStream::connect(host).expect("connect to the console");
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let head = format!("{method} {path} HTTP/1.0\r\nHost: {host}\r\nContent-Length: 0\r\n\r\n");
    c.write_all(head.as_bytes()).unwrap();
    let mut answer = String::new();
    c.read_to_string(&mut answer).unwrap();
    let status = answer
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let body = answer.split_once("\r\n\r\n").map(|(_, b)| b.to_owned());
    (status, body.unwrap_or_default())
}

/// `GET /api/state` of the console at `host` (docs/console.md), which must answer 200.
pub fn api_state(host: &str) -> serde_json::Value {
    let (status, body) = http(host, "GET", "/api/state");
    assert_eq!(status, 200, "{body}");
    serde_json::from_str(&body).unwrap()
}
