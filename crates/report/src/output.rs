//! Writing output files atomically, through `sightline-io`.
//!
//! Every file is staged in a temporary sibling (`.sightline-<pid>-<n>.tmp`) and renamed over the
//! final name only once complete. A [`Staged`] set goes further: all files are rendered in
//! memory first and committed as one [`sightline_io::OutputSet`], so a failing run writes
//! nothing and a failing commit restores the old set.

use std::path::{Path, PathBuf};

use sightline_io::OutputSet;

use crate::error::{ReportError, Result};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |error| ReportError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// Writes `bytes` to `path` atomically: temp file in the same directory, flush, rename (a
/// device, FIFO or symlink is written through, never replaced; see `sightline-io`).
///
/// On any error the temporary file is removed and `path` is untouched (its previous content, if
/// any, survives).
///
/// ```
/// let dir = std::env::temp_dir().join(format!("sightline-report-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let p = dir.join("hello.txt");
/// sightline_report::write_atomic(&p, b"hi").unwrap();
/// assert_eq!(std::fs::read(&p).unwrap(), b"hi");
/// // No temporary file is left behind.
/// assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(sightline_io::write_atomic(path, bytes)?)
}

/// An output directory: created on demand, files written into it atomically.
#[derive(Debug, Clone)]
pub struct OutputDir {
    root: PathBuf,
}

impl OutputDir {
    /// Creates the directory (and its parents) if missing.
    pub fn create(root: impl AsRef<Path>) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        std::fs::create_dir_all(&root).map_err(io_err(&root))?;
        Ok(Self { root })
    }

    /// The directory's path.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Path of a file inside the directory (validated as a plain file name).
    pub fn file(&self, name: &str) -> Result<PathBuf> {
        check_name(name)?;
        Ok(self.root.join(name))
    }

    /// Writes `bytes` to `<dir>/<name>` atomically (see [`write_atomic`]).
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        let p = self.file(name)?;
        write_atomic(&p, bytes)?;
        Ok(p)
    }
}

fn check_name(name: &str) -> Result<()> {
    sightline_io::check_plain_name(name).map_err(|_| ReportError::BadFileName {
        name: name.to_string(),
    })
}

/// A set of output files held in memory until [`Staged::commit`].
///
/// Build every output first (figures, CSV, JSON, HTML); if anything fails nothing has been
/// written. `commit` then writes the files as one [`OutputSet`]: all of them, or (on an error)
/// none, the old files kept exactly as they were.
///
/// ```
/// use sightline_report::Staged;
/// let dir = std::env::temp_dir().join(format!("sightline-staged-doc-{}", std::process::id()));
/// let mut s = Staged::new();
/// s.add("a.txt", b"1".to_vec()).unwrap();
/// s.add("b.txt", b"2".to_vec()).unwrap();
/// assert!(!dir.exists()); // nothing written yet
/// let written = s.commit(&dir).unwrap();
/// assert_eq!(written.len(), 2);
/// assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"2");
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
#[derive(Debug, Default, Clone)]
pub struct Staged {
    files: Vec<(String, Vec<u8>)>,
}

impl Staged {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) a file. The name must be a plain file name.
    pub fn add(&mut self, name: &str, bytes: Vec<u8>) -> Result<()> {
        check_name(name)?;
        if let Some(slot) = self.files.iter_mut().find(|(n, _)| n == name) {
            slot.1 = bytes;
        } else {
            self.files.push((name.to_string(), bytes));
        }
        Ok(())
    }

    /// Names of the staged files, in insertion order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(|(n, _)| n.as_str())
    }

    /// Content of a staged file.
    pub fn get(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
    }

    /// Number of staged files.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// True when nothing is staged.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Creates `dir` if missing and writes every file, all or nothing. Returns the written paths.
    ///
    /// On an error no file under a final name has changed (see [`OutputSet::commit`]); the
    /// error names the file that failed.
    pub fn commit(&self, dir: impl AsRef<Path>) -> Result<Vec<PathBuf>> {
        let mut set = OutputSet::new();
        self.stage_into(&mut set, dir.as_ref())?;
        Ok(set.commit()?)
    }

    /// Stages every file as `dir/<name>` in `set` (planning the ones not planned yet, e.g. by a
    /// check before the run), so that other outputs can join the same commit.
    pub fn stage_into(&self, set: &mut OutputSet, dir: &Path) -> Result<()> {
        for (name, bytes) in &self.files {
            set.put_path(dir.join(name), bytes)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "sightline-report-test-{tag}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    // Expected: a plain rename-based write replaces the old content and leaves no temp file.
    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let d = tmpdir("replace");
        let out = OutputDir::create(&d).unwrap();
        out.write("x.csv", b"old").unwrap();
        out.write("x.csv", b"new").unwrap();
        assert_eq!(std::fs::read(d.join("x.csv")).unwrap(), b"new");
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, vec!["x.csv".to_string()]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    // Expected: a failing write (target is an existing directory) keeps the directory intact
    // and leaves no temporary file (refused when planned, before anything is written).
    #[test]
    fn failed_rename_cleans_up() {
        let d = tmpdir("fail");
        let out = OutputDir::create(&d).unwrap();
        std::fs::create_dir(d.join("busy")).unwrap();
        std::fs::write(d.join("busy").join("keep"), b"k").unwrap();
        let err = out.write("busy", b"data").unwrap_err();
        assert!(
            matches!(
                err,
                ReportError::Output(sightline_io::OutputError::IsDirectory { .. })
            ),
            "{err}"
        );
        assert!(err.to_string().contains("busy"), "{err}");
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, vec!["busy".to_string()]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    // Expected: names with separators or dot-dirs are rejected before touching the disk.
    #[test]
    fn bad_names_rejected() {
        let mut s = Staged::new();
        for bad in ["", ".", "..", "a/b", "a\\b"] {
            assert!(matches!(
                s.add(bad, vec![]),
                Err(ReportError::BadFileName { .. })
            ));
        }
        s.add("ok.txt", vec![1]).unwrap();
        s.add("ok.txt", vec![2]).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(s.get("ok.txt"), Some(&[2u8][..]));
    }
}
