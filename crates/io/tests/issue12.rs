//! Issue 12, items 1 and 2: output sets are all or nothing; special paths are written through.
//!
//! Expected values come from the issue's rules ("a failed run leaves the old set exactly as it
//! was", "write through a symlink, FIFO or device as `cp` does", "a write error is an error")
//! and from POSIX (`rename` onto a non-empty directory fails, `/dev/full` answers ENOSPC).

use std::fs;
use std::path::{Path, PathBuf};

use sightline_io::{OutputError, OutputSet, TEMP_PREFIX};

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-io-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

fn read(p: impl AsRef<Path>) -> String {
    fs::read_to_string(p).unwrap()
}

// A rename that fails part-way through the commit (the third file's path became a non-empty
// directory after planning, as when another process races us) must restore the two files
// already renamed: the old set survives exactly, and no temporary or kept file remains.
#[test]
fn issue12_item1_a_failed_commit_restores_the_old_set() {
    let d = tmpdir("restore");
    for n in ["a.csv", "b.svg", "c.html"] {
        fs::write(d.join(n), format!("old {n}")).unwrap();
    }
    let mut set = OutputSet::new();
    let ids: Vec<_> = ["a.csv", "b.svg", "c.html"]
        .iter()
        .map(|n| set.plan(d.join(n)).unwrap())
        .collect();
    for (id, n) in ids.iter().zip(["a.csv", "b.svg", "c.html"]) {
        set.put(*id, format!("new {n}").as_bytes()).unwrap();
    }
    fs::remove_file(d.join("c.html")).unwrap();
    fs::create_dir(d.join("c.html")).unwrap();
    fs::write(d.join("c.html").join("keep"), "k").unwrap();
    let err = set.commit().unwrap_err();
    assert!(err.to_string().contains("c.html"), "{err}");
    assert_eq!(read(d.join("a.csv")), "old a.csv");
    assert_eq!(read(d.join("b.svg")), "old b.svg");
    assert_eq!(read(d.join("c.html").join("keep")), "k");
    assert_eq!(names(&d), ["a.csv", "b.svg", "c.html"]);
    fs::remove_dir_all(&d).unwrap();
}

// A new file that did not exist before is removed again when a later rename fails.
#[test]
fn issue12_item1_a_failed_commit_removes_files_that_were_new() {
    let d = tmpdir("new");
    let mut set = OutputSet::new();
    let a = set.plan(d.join("a.csv")).unwrap();
    let b = set.plan(d.join("b.csv")).unwrap();
    set.put(a, b"1").unwrap();
    set.put(b, b"2").unwrap();
    fs::create_dir(d.join("b.csv")).unwrap();
    fs::write(d.join("b.csv").join("x"), "x").unwrap();
    assert!(set.commit().is_err());
    assert_eq!(names(&d), ["b.csv"]);
    fs::remove_dir_all(&d).unwrap();
}

// Everything that can be checked is checked when planning, before any work: a directory in the
// way, a file where a directory should be, a name over NAME_MAX (255 bytes on Linux file
// systems), the same file twice (two controllers with one label), a read-only file.
#[test]
fn issue12_item1_blocked_paths_are_refused_before_the_run() {
    let d = tmpdir("blocked");
    fs::create_dir(d.join("trace_dismc.csv")).unwrap();
    fs::write(d.join("file"), "f").unwrap();
    let mut set = OutputSet::new();
    let e = set.plan(d.join("trace_dismc.csv")).unwrap_err();
    assert!(matches!(e, OutputError::IsDirectory { .. }), "{e}");
    assert!(e.to_string().contains("trace_dismc.csv"), "{e}");
    let e = set.plan(d.join("file").join("x.csv")).unwrap_err();
    assert!(matches!(e, OutputError::ParentNotDirectory { .. }), "{e}");
    assert!(
        e.to_string().contains("file exists and is not a directory"),
        "{e}"
    );
    let long = format!("trace_{}.csv", "a".repeat(260));
    let e = set.plan(d.join(&long)).unwrap_err();
    assert!(
        matches!(
            e,
            OutputError::NameTooLong {
                len: 270,
                max: 255,
                ..
            }
        ),
        "{e}"
    );
    set.plan(d.join("trace_pid.csv")).unwrap();
    let e = set.plan(d.join(".").join("trace_pid.csv")).unwrap_err();
    assert!(matches!(e, OutputError::Duplicate { .. }), "{e}");
    fs::write(d.join("ro.csv"), "keep").unwrap();
    let mut perm = fs::metadata(d.join("ro.csv")).unwrap().permissions();
    perm.set_readonly(true);
    fs::set_permissions(d.join("ro.csv"), perm).unwrap();
    let e = set.plan(d.join("ro.csv")).unwrap_err();
    assert!(matches!(e, OutputError::ReadOnly { .. }), "{e}");
    drop(set);
    // The planned temporary of trace_pid.csv is gone with the set.
    assert_eq!(names(&d), ["file", "ro.csv", "trace_dismc.csv"]);
    assert_eq!(read(d.join("ro.csv")), "keep");
    fs::remove_dir_all(&d).unwrap();
}

// A set dropped without commit (an error in the run) leaves nothing: no temporary, and the
// output directory it created is removed again.
#[test]
fn issue12_item1_an_abandoned_set_leaves_nothing() {
    let d = tmpdir("abandon");
    let out = d.join("out").join("run1");
    let mut set = OutputSet::new();
    let a = set.plan(out.join("a.csv")).unwrap();
    set.put(a, b"partial").unwrap();
    assert_eq!(names(&out).len(), 1); // the temporary
    drop(set);
    assert!(names(&d).is_empty(), "{:?}", names(&d));
    fs::remove_dir_all(&d).unwrap();
}

// Temporaries of a killed run (a process that no longer exists) are removed by the next run
// in the same directory; a live process's temporaries are left alone.
#[test]
fn issue12_item1_temporaries_of_a_killed_run_are_cleaned() {
    let d = tmpdir("stale");
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let stale_tmp = format!("{TEMP_PREFIX}{dead}-7.tmp");
    let stale_old = format!("{TEMP_PREFIX}{dead}-8.old");
    // pid 1 (init) always exists.
    let live = format!("{TEMP_PREFIX}1-3.tmp");
    for n in [&stale_tmp, &stale_old, &live] {
        fs::write(d.join(n), "x").unwrap();
    }
    fs::write(d.join("user.txt"), "mine").unwrap();
    sightline_io::write_atomic(d.join("a.csv"), b"a").unwrap();
    assert_eq!(names(&d), [live.as_str(), "a.csv", "user.txt"]);
    fs::remove_dir_all(&d).unwrap();
}

// `--mask-out /dev/null` is written through and /dev/null stays a character device (before,
// it was replaced by a regular file when run as root, or failed to rename otherwise).
#[cfg(unix)]
#[test]
fn issue12_item2_a_device_is_written_through() {
    use std::os::unix::fs::FileTypeExt;
    let d = tmpdir("devnull");
    let mut set = OutputSet::new();
    let n = set.plan("/dev/null").unwrap();
    let a = set.plan(d.join("a.png")).unwrap();
    set.put(n, b"mask").unwrap();
    set.put(a, b"png").unwrap();
    let written = set.commit().unwrap();
    assert_eq!(written, [PathBuf::from("/dev/null"), d.join("a.png")]);
    assert!(
        fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    assert_eq!(read(d.join("a.png")), "png");
    fs::remove_dir_all(&d).unwrap();
}

// A write error on a device (`/dev/full` answers ENOSPC to every write) is an error naming it,
// and the other files of the set keep their old content.
#[cfg(target_os = "linux")]
#[test]
fn issue12_item2_dev_full_is_an_error_and_the_set_is_kept() {
    let d = tmpdir("devfull");
    fs::write(d.join("a.png"), "old").unwrap();
    let mut set = OutputSet::new();
    let a = set.plan(d.join("a.png")).unwrap();
    let f = set.plan("/dev/full").unwrap();
    set.put(a, b"new").unwrap();
    set.put(f, b"overlay").unwrap();
    let e = set.commit().unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("/dev/full: cannot write"), "{msg}");
    assert!(msg.contains("No space left on device"), "{msg}");
    assert_eq!(read(d.join("a.png")), "old");
    assert_eq!(names(&d), ["a.png"]);
    fs::remove_dir_all(&d).unwrap();
}

// A symlink to a regular file stays a symlink; the file it points to gets the new content.
// A dangling symlink is written through (its target is created), as `cp` does.
#[cfg(unix)]
#[test]
fn issue12_item2_a_symlink_is_followed_not_replaced() {
    let d = tmpdir("symlink");
    fs::create_dir(d.join("real")).unwrap();
    fs::write(d.join("real").join("mask.png"), "old").unwrap();
    std::os::unix::fs::symlink(d.join("real").join("mask.png"), d.join("link.png")).unwrap();
    std::os::unix::fs::symlink(d.join("real").join("new.png"), d.join("dangling.png")).unwrap();
    sightline_io::write_atomic(d.join("link.png"), b"new").unwrap();
    sightline_io::write_atomic(d.join("dangling.png"), b"created").unwrap();
    assert!(
        fs::symlink_metadata(d.join("link.png"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(read(d.join("real").join("mask.png")), "new");
    assert!(
        fs::symlink_metadata(d.join("dangling.png"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(read(d.join("real").join("new.png")), "created");
    assert_eq!(names(&d.join("real")), ["mask.png", "new.png"]);
    // Through the link and directly: one file, named twice in one set.
    let mut set = OutputSet::new();
    set.plan(d.join("link.png")).unwrap();
    let e = set.plan(d.join("real").join("mask.png")).unwrap_err();
    assert!(matches!(e, OutputError::Duplicate { .. }), "{e}");
    drop(set);
    fs::remove_dir_all(&d).unwrap();
}

// A FIFO is written through (a reader gets the bytes) and stays a FIFO.
#[cfg(unix)]
#[test]
fn issue12_item2_a_fifo_is_written_through() {
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::FileTypeExt;
    let d = tmpdir("fifo");
    let fifo = d.join("pipe");
    let c = std::ffi::CString::new(fifo.as_os_str().as_bytes()).unwrap();
    // SAFETY: `c` is a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read(fifo).unwrap())
    };
    sightline_io::write_atomic(&fifo, b"through the pipe").unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    fs::remove_dir_all(&d).unwrap();
}

// Streaming a large output goes to the temporary file, not memory, and commits like `put`.
#[test]
fn issue12_item1_streamed_outputs_commit_like_put() {
    let d = tmpdir("stream");
    let mut set = OutputSet::new();
    let t = set.plan(d.join("trace.csv")).unwrap();
    set.stream(t, |w| {
        for k in 0..1000 {
            writeln!(w, "{k},{}", k * 2)?;
        }
        Ok(())
    })
    .unwrap();
    set.commit().unwrap();
    let text = read(d.join("trace.csv"));
    assert_eq!(text.lines().count(), 1000);
    assert_eq!(text.lines().nth(999), Some("999,1998"));
    fs::remove_dir_all(&d).unwrap();
}
