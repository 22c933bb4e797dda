//! The command line end to end: one integration-test binary, one module per command family
//! (`cargo test --test cli`, one family: `cargo test --test cli track::`).
//!
//! ## Adding a command's tests
//! 1. Create `tests/cli/<command>.rs`; start it with a `//!` comment saying what it covers and
//!    where its expected values come from (peer tool and version, paper equation, closed form).
//! 2. Register it below with `mod <command>;` (alphabetical).
//! 3. Use the helpers of this file instead of writing your own: [`run`] / [`run_text`] (the
//!    real binary, `CARGO_BIN_EXE_sightline`), [`stdout`] / [`stderr`], [`TempDir`] (a fresh
//!    folder removed on drop) or [`scratch_dir`] (a fresh folder kept for inspection).
//!    A module may wrap them (e.g. to prepend its subcommand), not copy them.
//! 4. Tests bind 127.0.0.1 (or a pty) only, and their loops are bounded in count and time.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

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
