//! # sightline-io: output sets that are written all or nothing
//!
//! A command's outputs (traces, figures, a report, a calibration and its ROS files, a mask and
//! an overlay) form one **set**: after a run either every file of the set has its new content, or
//! every file is exactly as it was before. [`OutputSet`] does this in three steps:
//!
//! 1. **Plan, before the run** ([`OutputSet::plan`]): every output path is checked at once: its
//!    directory exists or is created, the path is not a directory, its name fits the file
//!    system's `NAME_MAX`, no two outputs name the same file, an existing regular file is not
//!    read-only, and a temporary file (`.sightline-<pid>-<n>.tmp`, short whatever the output's
//!    name) is created next to it, which proves the directory writable. Temporaries left by a
//!    killed run (whose process no longer exists) are removed here.
//! 2. **Stage, during or after the run** ([`OutputSet::put`], [`OutputSet::stream`]): the bytes
//!    go to the temporary file, flushed and `fsync`ed. Nothing under a final name changes.
//! 3. **Commit** ([`OutputSet::commit`]): the old content of every existing output is kept as a
//!    hard link (`.sightline-<pid>-<n>.old`), then each temporary is renamed over its final
//!    name; if one rename fails, the ones before it are undone from the kept links, so the old
//!    set is restored; finally the directories are `fsync`ed and the links removed. Dropping a
//!    set without committing removes its temporaries (and the directories it created, if still
//!    empty).
//!
//! **Special paths** are written through, never replaced (as `cp` does): a symlink to a regular
//! file is followed and the file it points to is replaced atomically (the link stays a link);
//! a FIFO, a character or block device (`--mask-out /dev/null`), or a dangling symlink is
//! opened and written at commit time, before any rename, so a write error on it (`/dev/full`:
//! "No space left on device") fails the commit with the old set intact. Bytes for such paths
//! are held in memory until the commit.
//!
//! ```
//! use sightline_io::OutputSet;
//! let dir = std::env::temp_dir().join(format!("sightline-io-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! std::fs::write(dir.join("a.csv"), "old a").unwrap();
//!
//! // Plan both outputs before the work; nothing under a final name changes yet.
//! let mut set = OutputSet::new();
//! let a = set.plan(dir.join("a.csv")).unwrap();
//! let b = set.plan(dir.join("b.json")).unwrap();
//! set.put(a, b"new a").unwrap();
//! set.put(b, b"{}").unwrap();
//! assert_eq!(std::fs::read_to_string(dir.join("a.csv")).unwrap(), "old a");
//! let written = set.commit().unwrap();
//! assert_eq!(written.len(), 2);
//! assert_eq!(std::fs::read_to_string(dir.join("a.csv")).unwrap(), "new a");
//! // Invariant: no temporary or kept file remains after a commit.
//! let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap()
//!     .map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
//! names.sort();
//! assert_eq!(names, ["a.csv", "b.json"]);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod error;

pub use error::{OutputError, Result};

use std::ffi::OsStr;
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Prefix of every temporary and kept file this crate creates (`.sightline-<pid>-<n>.tmp` and
/// `.sightline-<pid>-<n>.old`).
pub const TEMP_PREFIX: &str = ".sightline-";

/// Used when the file system does not report its `NAME_MAX` (POSIX's usual 255 bytes).
const DEFAULT_NAME_MAX: usize = 255;

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn io<'a>(path: &'a Path, op: &'static str) -> impl FnOnce(std::io::Error) -> OutputError + 'a {
    move |error| OutputError::Io {
        path: path.to_path_buf(),
        op,
        error,
    }
}

/// Handle of one planned output (returned by [`OutputSet::plan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputId(usize);

/// How an output reaches its path.
#[derive(Debug)]
enum Route {
    /// Staged in `temp` (same directory as `target`), renamed over `target` at commit.
    Replace { target: PathBuf, temp: PathBuf },
    /// Opened and written at commit (FIFO, device, dangling symlink); bytes held in memory.
    Through { target: PathBuf },
}

#[derive(Debug)]
struct Entry {
    given: PathBuf,
    route: Route,
    /// For `Through`: the bytes to write. For `Replace`: empty (the temp holds them).
    memory: Vec<u8>,
    written: bool,
}

/// A set of output files written all or nothing (see the crate docs).
///
/// Invariant: until [`commit`](Self::commit) returns `Ok`, no file under a final name has
/// changed (except write-through special paths, which are written first at commit); after an
/// `Err` from `commit`, every final name has its old content again.
#[derive(Debug, Default)]
pub struct OutputSet {
    entries: Vec<Entry>,
    /// Directories created by `plan` (outermost first), removed on drop if still empty.
    created_dirs: Vec<PathBuf>,
    /// Directories already scanned for stale temporaries.
    scanned: Vec<PathBuf>,
    committed: bool,
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of planned outputs.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when nothing is planned.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The planned paths (as given), in planning order.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.entries.iter().map(|e| e.given.as_path())
    }

    /// The id of an already planned `path` (as given), if any.
    pub fn find(&self, path: impl AsRef<Path>) -> Option<OutputId> {
        let p = path.as_ref();
        self.entries.iter().position(|e| e.given == p).map(OutputId)
    }

    /// Plans `path` as an output of this set and checks everything that can be checked before
    /// the run (see the crate docs). Creates missing parent directories.
    ///
    /// ```
    /// use sightline_io::{OutputError, OutputSet};
    /// let dir = std::env::temp_dir().join(format!("sightline-io-plan-{}", std::process::id()));
    /// let mut set = OutputSet::new();
    /// set.plan(dir.join("trace.csv")).unwrap();
    /// // The same file twice, a directory, and a name over NAME_MAX are refused up front.
    /// assert!(matches!(set.plan(dir.join("trace.csv")), Err(OutputError::Duplicate { .. })));
    /// assert!(matches!(set.plan(&dir), Err(OutputError::IsDirectory { .. })));
    /// let long = dir.join(format!("trace_{}.csv", "x".repeat(300)));
    /// assert!(matches!(set.plan(long), Err(OutputError::NameTooLong { len: 310, .. })));
    /// drop(set); // removes the temporary and the directory it created
    /// assert!(!dir.exists());
    /// ```
    pub fn plan(&mut self, path: impl AsRef<Path>) -> Result<OutputId> {
        let given = path.as_ref().to_path_buf();
        let Some(name) = given.file_name().filter(|_| !given.as_os_str().is_empty()) else {
            return Err(OutputError::NoFileName { path: given });
        };
        // Before any system call on the path (they fail with ENAMETOOLONG, naming nothing).
        let max = name_max(&dir_of(&given));
        if name.len() > max {
            return Err(OutputError::NameTooLong {
                len: name.len(),
                max,
                path: given,
            });
        }
        let route = match fs::symlink_metadata(&given) {
            Ok(m) if m.file_type().is_symlink() => match fs::metadata(&given) {
                Ok(t) => self.existing_route(&given, &t, || {
                    fs::canonicalize(&given).map_err(io(&given, "resolve the link"))
                })?,
                // A dangling link: written through at commit (creating its target, as `cp`).
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Route::Through {
                    target: given.clone(),
                },
                Err(e) => return Err(io(&given, "follow the link")(e)),
            },
            Ok(m) => self.existing_route(&given, &m, || Ok(given.clone()))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                self.create_parent(&given)?;
                self.replace_route(&given, &given)?
            }
            Err(e) => {
                if let Some(parent) = non_directory_ancestor(&given) {
                    return Err(OutputError::ParentNotDirectory {
                        path: given,
                        parent,
                    });
                }
                return Err(io(&given, "inspect")(e));
            }
        };
        // Two outputs replacing one file would lose one of them; writing twice through a
        // device or FIFO (`--mask-out /dev/null --overlay /dev/null`) is what a shell does.
        let key = identity(&route);
        let replaces = matches!(route, Route::Replace { .. });
        if let Some(first) = self
            .entries
            .iter()
            .find(|e| replaces && identity(&e.route) == key)
        {
            let first = first.given.display().to_string();
            if let Route::Replace { temp, .. } = &route {
                let _ = fs::remove_file(temp);
            }
            return Err(OutputError::Duplicate {
                path: key,
                first,
                second: given.display().to_string(),
            });
        }
        self.entries.push(Entry {
            given,
            route,
            memory: Vec::new(),
            written: false,
        });
        Ok(OutputId(self.entries.len() - 1))
    }

    /// Plans `dir/name` for a plain file `name` (no separators, not `.` or `..`).
    pub fn plan_in(&mut self, dir: impl AsRef<Path>, name: &str) -> Result<OutputId> {
        check_plain_name(name)?;
        self.plan(dir.as_ref().join(name))
    }

    /// Stages the complete content of output `id` (replacing anything staged before).
    pub fn put(&mut self, id: OutputId, bytes: &[u8]) -> Result<()> {
        self.stream(id, |w| w.write_all(bytes))
    }

    /// Plans `path` if it is not planned yet, then stages `bytes` for it.
    pub fn put_path(&mut self, path: impl AsRef<Path>, bytes: &[u8]) -> Result<OutputId> {
        let id = match self.find(&path) {
            Some(id) => id,
            None => self.plan(path)?,
        };
        self.put(id, bytes)?;
        Ok(id)
    }

    /// Stages output `id` by streaming: `fill` writes the content (through a buffer, to the
    /// temporary file, which is then flushed and `fsync`ed), so a large trace never has to be
    /// held in memory. Write-through paths are buffered in memory until the commit.
    pub fn stream(
        &mut self,
        id: OutputId,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<()> {
        let entry = self.entries.get_mut(id.0).ok_or(OutputError::NoFileName {
            path: PathBuf::from(format!("<output #{}>", id.0)),
        })?;
        match &entry.route {
            Route::Replace { temp, .. } => {
                let f = OpenOptions::new()
                    .write(true)
                    .truncate(true)
                    .open(temp)
                    .map_err(io(temp, "open the temporary file"))?;
                let mut w = BufWriter::new(f);
                fill(&mut w).map_err(io(temp, "write"))?;
                let f = w
                    .into_inner()
                    .map_err(|e| io(temp, "write")(e.into_error()))?;
                f.sync_all().map_err(io(temp, "flush to disk"))?;
            }
            Route::Through { target } => {
                let mut buf = Vec::new();
                fill(&mut buf).map_err(io(target, "write"))?;
                entry.memory = buf;
            }
        }
        entry.written = true;
        Ok(())
    }

    /// Commits every staged output (planned outputs never staged are dropped, their
    /// temporaries removed). Returns the paths written, as given, in planning order.
    ///
    /// On `Err`, the old content of every replaced path is restored and every temporary is
    /// removed; the error names the file that failed.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        self.committed = true;
        let result = self.commit_inner();
        self.remove_temporaries();
        if result.is_err() {
            self.remove_created_dirs();
        }
        result
    }

    fn commit_inner(&mut self) -> Result<Vec<PathBuf>> {
        // 1. Write-through paths first: a device or FIFO cannot be rolled back, and a write
        //    error there (`/dev/full`) must leave every replaced file as it was.
        for e in self.entries.iter().filter(|e| e.written) {
            if let Route::Through { target } = &e.route {
                write_through(target, &e.memory)?;
            }
        }
        // 2. Keep the old content of every file about to be replaced.
        let mut kept: Vec<Option<PathBuf>> = Vec::new();
        let replace: Vec<(&PathBuf, &PathBuf)> = self
            .entries
            .iter()
            .filter(|e| e.written)
            .filter_map(|e| match &e.route {
                Route::Replace { target, temp } => Some((target, temp)),
                Route::Through { .. } => None,
            })
            .collect();
        let drop_kept = |kept: &[Option<PathBuf>]| {
            for k in kept.iter().flatten() {
                let _ = fs::remove_file(k);
            }
        };
        for (target, _) in &replace {
            match keep_old(target) {
                Ok(k) => kept.push(k),
                Err(err) => {
                    drop_kept(&kept);
                    return Err(err);
                }
            }
        }
        // 3. Rename each temporary into place; undo on the first failure.
        for (i, (target, temp)) in replace.iter().enumerate() {
            if let Err(e) = fs::rename(temp, target) {
                for ((t, _), k) in replace[..i].iter().zip(&kept) {
                    match k {
                        Some(k) => {
                            let _ = fs::rename(k, t);
                        }
                        None => {
                            let _ = fs::remove_file(t);
                        }
                    }
                }
                drop_kept(&kept);
                return Err(io(target, "rename into place")(e));
            }
        }
        // 4. Make the renames durable, then drop the kept copies.
        let mut dirs: Vec<PathBuf> = replace.iter().map(|(t, _)| dir_of(t)).collect();
        dirs.dedup();
        for d in dirs {
            if let Ok(f) = File::open(&d) {
                let _ = f.sync_all();
            }
        }
        drop_kept(&kept);
        Ok(self
            .entries
            .iter()
            .filter(|e| e.written)
            .map(|e| e.given.clone())
            .collect())
    }

    /// The route of `given`, which exists with metadata `m` (of a link's target when it is a
    /// link): a directory or a read-only regular file is refused; a regular file is replaced at
    /// `real()` (the file itself, or where the link points); anything else (a device, a FIFO)
    /// is written through once it is known to be writable.
    fn existing_route(
        &mut self,
        given: &Path,
        m: &fs::Metadata,
        real: impl FnOnce() -> Result<PathBuf>,
    ) -> Result<Route> {
        if m.is_dir() {
            return Err(OutputError::IsDirectory {
                path: given.to_path_buf(),
            });
        }
        if m.is_file() {
            if m.permissions().readonly() {
                return Err(OutputError::ReadOnly {
                    path: given.to_path_buf(),
                });
            }
            return self.replace_route(given, &real()?);
        }
        special_kind(given, m)?;
        check_writable(given)?;
        Ok(Route::Through {
            target: given.to_path_buf(),
        })
    }

    fn replace_route(&mut self, given: &Path, real: &Path) -> Result<Route> {
        let dir = dir_of(real);
        let name = real.file_name().unwrap_or(OsStr::new(""));
        let max = name_max(&dir);
        if name.len() > max {
            return Err(OutputError::NameTooLong {
                path: given.to_path_buf(),
                len: name.len(),
                max,
            });
        }
        self.clean_stale(&dir);
        let temp = new_temp_name(&dir, "tmp");
        OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| OutputError::Io {
                path: dir.clone(),
                op: "create a temporary file in the directory",
                error: e,
            })?;
        let canon_dir = fs::canonicalize(&dir).unwrap_or(dir);
        Ok(Route::Replace {
            target: canon_dir.join(name),
            temp,
        })
    }

    fn create_parent(&mut self, path: &Path) -> Result<()> {
        let dir = dir_of(path);
        if dir.is_dir() {
            return Ok(());
        }
        if let Some(parent) = non_directory_ancestor(path) {
            return Err(OutputError::ParentNotDirectory {
                path: path.to_path_buf(),
                parent,
            });
        }
        // Record which directories are new, outermost first, to remove them on failure.
        let mut missing: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        missing.reverse();
        fs::create_dir_all(&dir).map_err(io(&dir, "create the directory"))?;
        self.created_dirs.extend(missing);
        Ok(())
    }

    /// Removes `.sightline-<pid>-*.tmp|.old` files in `dir` whose process no longer exists.
    fn clean_stale(&mut self, dir: &Path) {
        if self.scanned.iter().any(|d| d == dir) {
            return;
        }
        self.scanned.push(dir.to_path_buf());
        let Ok(rd) = fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let name = e.file_name();
            let Some(name) = name.to_str() else { continue };
            let Some(pid) = stale_pid(name) else { continue };
            if pid != std::process::id() && !process_alive(pid) {
                let p = e.path();
                if fs::symlink_metadata(&p).is_ok_and(|m| m.is_file()) {
                    let _ = fs::remove_file(p);
                }
            }
        }
    }

    fn remove_temporaries(&mut self) {
        for e in &self.entries {
            if let Route::Replace { temp, .. } = &e.route {
                let _ = fs::remove_file(temp);
            }
        }
    }

    fn remove_created_dirs(&mut self) {
        for d in self.created_dirs.iter().rev() {
            let _ = fs::remove_dir(d); // only succeeds when empty
        }
        self.created_dirs.clear();
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            self.remove_temporaries();
            self.remove_created_dirs();
        }
    }
}

/// Writes `bytes` to `path` as a one-file [`OutputSet`]: atomically for regular files, written
/// through for devices, FIFOs and symlinks (see the crate docs).
///
/// ```
/// let dir = std::env::temp_dir().join(format!("sightline-io-one-{}", std::process::id()));
/// let p = dir.join("hello.txt");
/// sightline_io::write_atomic(&p, b"hi").unwrap();
/// assert_eq!(std::fs::read(&p).unwrap(), b"hi");
/// assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1); // no temporary left
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let mut set = OutputSet::new();
    let id = set.plan(path)?;
    set.put(id, bytes)?;
    set.commit().map(|_| ())
}

/// Checks that `name` is a plain file name (no separators, not empty, not `.`/`..`).
pub fn check_plain_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains('/')
        && !name.contains('\\')
        && !name.contains('\0');
    if ok {
        Ok(())
    } else {
        Err(OutputError::BadFileName {
            name: name.to_string(),
        })
    }
}

/// `message` with its control characters escaped as Rust's `char::escape_default` writes them
/// (`\n`, `\u{1}`), every other character kept: a message that quotes untrusted input (a parser
/// quoting the offending character as it is) stays one line. Used for the messages of the XML
/// readers (OpenCV FileStorage in `sightline-camera`, URDF in `sightline-kinematics`).
///
/// ```
/// assert_eq!(sightline_io::escape_controls("bad char '\n' at 2:1\u{1}"), "bad char '\\n' at 2:1\\u{1}");
/// assert_eq!(sightline_io::escape_controls("tab\there, é"), "tab\\there, é");
/// ```
pub fn escape_controls(message: &str) -> String {
    message
        .chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

fn identity(route: &Route) -> PathBuf {
    match route {
        Route::Replace { target, .. } => target.clone(),
        Route::Through { target } => fs::canonicalize(target).unwrap_or_else(|_| target.clone()),
    }
}

fn dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn new_temp_name(dir: &Path, ext: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!("{TEMP_PREFIX}{}-{n}.{ext}", std::process::id()))
}

/// The pid in `.sightline-<pid>-<n>.tmp` or `.old`, if `name` is one of ours.
fn stale_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix(TEMP_PREFIX)?;
    let rest = rest
        .strip_suffix(".tmp")
        .or_else(|| rest.strip_suffix(".old"))?;
    let (pid, n) = rest.split_once('-')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill with signal 0 sends nothing; it only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

#[cfg(not(unix))]
fn process_alive(_pid: u32) -> bool {
    true // no cheap check: never remove another process's files
}

#[cfg(unix)]
fn name_max(dir: &Path) -> usize {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return DEFAULT_NAME_MAX;
    };
    // SAFETY: `c` is a valid NUL-terminated string for the duration of the call.
    let r = unsafe { libc::pathconf(c.as_ptr(), libc::_PC_NAME_MAX) };
    usize::try_from(r)
        .ok()
        .filter(|&n| n > 0)
        .unwrap_or(DEFAULT_NAME_MAX)
}

#[cfg(not(unix))]
fn name_max(_dir: &Path) -> usize {
    DEFAULT_NAME_MAX
}

/// The first ancestor of `path` that exists and is not a directory.
fn non_directory_ancestor(path: &Path) -> Option<PathBuf> {
    path.ancestors()
        .skip(1)
        .filter(|a| !a.as_os_str().is_empty())
        .find(|a| fs::metadata(a).is_ok_and(|m| !m.is_dir()))
        .map(Path::to_path_buf)
}

/// Refuses special files that cannot take output; FIFOs and devices pass.
fn special_kind(path: &Path, m: &fs::Metadata) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if m.file_type().is_socket() {
            return Err(OutputError::Unsupported {
                path: path.to_path_buf(),
                kind: "socket",
            });
        }
    }
    let _ = (path, m);
    Ok(())
}

#[cfg(unix)]
fn check_writable(path: &Path) -> Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(path.as_os_str().as_bytes()) else {
        return Ok(());
    };
    // SAFETY: `c` is a valid NUL-terminated string for the duration of the call.
    if unsafe { libc::access(c.as_ptr(), libc::W_OK) } != 0 {
        return Err(io(path, "open for writing")(std::io::Error::last_os_error()));
    }
    Ok(())
}

#[cfg(not(unix))]
fn check_writable(_path: &Path) -> Result<()> {
    Ok(())
}

fn write_through(target: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(target)
        .map_err(io(target, "open for writing"))?;
    f.write_all(bytes).map_err(io(target, "write"))?;
    f.flush().map_err(io(target, "write"))?;
    if f.metadata().is_ok_and(|m| m.is_file()) {
        f.sync_all().map_err(io(target, "flush to disk"))?;
    }
    Ok(())
}

/// Keeps the current content of `target` (if it exists) as a hard link next to it; falls back
/// to a copy on file systems without hard links.
fn keep_old(target: &Path) -> Result<Option<PathBuf>> {
    match fs::symlink_metadata(target) {
        Ok(m) if m.is_file() => {
            let kept = new_temp_name(&dir_of(target), "old");
            if fs::hard_link(target, &kept).is_err() {
                fs::copy(target, &kept).map_err(io(target, "keep a copy of the old file"))?;
            }
            Ok(Some(kept))
        }
        Ok(m) if m.is_dir() => Err(OutputError::IsDirectory {
            path: target.to_path_buf(),
        }),
        _ => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Expected: the temporary-name grammar this crate writes (`.sightline-<pid>-<n>.tmp|.old`).
    #[test]
    fn stale_names_are_recognised() {
        assert_eq!(stale_pid(".sightline-123-4.tmp"), Some(123));
        assert_eq!(stale_pid(".sightline-123-4.old"), Some(123));
        assert_eq!(stale_pid(".sightline-123.tmp"), None);
        assert_eq!(stale_pid(".sightline-x-4.tmp"), None);
        assert_eq!(stale_pid("trace.csv"), None);
    }

    // Expected: POSIX plain-name rule (no separator, not `.`/`..`, not empty).
    #[test]
    fn plain_names() {
        for bad in ["", ".", "..", "a/b", "a\\b"] {
            assert!(check_plain_name(bad).is_err(), "{bad:?}");
        }
        assert!(check_plain_name("trace_dismc.csv").is_ok());
    }
}
