//! Outputs that must never look complete when they are not: every file is written under a
//! temporary name beside its target and renamed into place only when complete.
//! Also the per-frame CSV of DESIGN.md §6 and the JSON summary.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name used for `target` while it is being written: hidden, beside it, with the
/// same extension (OpenCV picks the container from it), unique to this process.
pub fn partial_path(target: &Path) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = target.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    let tmp = format!(".{name}.partial-{}{ext}", std::process::id());
    target.with_file_name(tmp)
}

/// Bytes free to an unprivileged writer on the file system holding `path` (a folder or a file);
/// `None` when it cannot be told.
pub fn free_bytes(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `st` a writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return None;
    }
    Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

/// [`partial_path`] for a new write of `target`, after removing the temporary files that runs
/// no longer alive left for the same target (a `kill -9`, a power cut): they are ours, by name,
/// and can never be completed.
pub fn claim_partial(target: &Path) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = target.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    remove_stale_partials(dir, &name, &ext);
    partial_path(target)
}

/// Removes `dir`'s temporary files (`.NAME….partial-PID.EXT`, as [`partial_path`] names them)
/// whose NAME starts with `name_prefix` and whose writing process is no longer alive.
pub fn remove_stale_partials(dir: &Path, name_prefix: &str, ext: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = file.strip_prefix('.').filter(|r| r.starts_with(name_prefix)) else { continue };
        let Some((_, tail)) = rest.rsplit_once(".partial-") else { continue };
        let Some(Ok(pid)) = tail.strip_suffix(ext).map(str::parse::<u32>) else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// A file written to a temporary name and renamed onto its target by [`AtomicFile::commit`].
/// Dropped without a commit (an error, a panic, an interrupt), the temporary file is removed
/// and the target is left untouched. Targets that are not regular files — `-` (standard
/// output), a character device such as `/dev/null`, a FIFO — are written directly: a rename
/// would replace the device with a regular file.
pub struct AtomicFile {
    target: PathBuf,
    /// The temporary file, for a regular target.
    tmp: Option<PathBuf>,
    out: Option<Out>,
}

enum Out {
    File(BufWriter<File>),
    Stdout(BufWriter<io::Stdout>),
}

/// True for a target written in place: `-`, anything under `/dev` or `/proc` (`/dev/stdout` may
/// lead to a regular file, but its link must stay), or an existing file that is not a regular
/// file.
pub(crate) fn written_directly(target: &Path) -> bool {
    target.as_os_str() == "-"
        || target.starts_with("/dev")
        || target.starts_with("/proc")
        || std::fs::metadata(target).map(|m| !m.is_file() && !m.is_dir()).unwrap_or(false)
}

impl AtomicFile {
    pub fn create(target: &Path) -> io::Result<AtomicFile> {
        let cannot = |e: io::Error| io::Error::new(e.kind(), format!("cannot create the file: {e}"));
        let (tmp, out) = if target.as_os_str() == "-" {
            (None, Out::Stdout(BufWriter::new(io::stdout())))
        } else if written_directly(target) {
            let f = std::fs::OpenOptions::new().write(true).open(target).map_err(cannot)?;
            (None, Out::File(BufWriter::new(f)))
        } else {
            let tmp = claim_partial(target);
            let f = File::create(&tmp).map_err(cannot)?;
            (Some(tmp), Out::File(BufWriter::new(f)))
        };
        Ok(AtomicFile { target: target.to_path_buf(), tmp, out: Some(out) })
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs and renames onto the target (only flushes a target written directly).
    pub fn commit(mut self) -> io::Result<()> {
        match self.out.take().expect("not yet committed") {
            Out::Stdout(mut w) => w.flush(),
            Out::File(w) => {
                let tmp = self.tmp.take();
                let done = (|| {
                    let f = w.into_inner().map_err(|e| e.into_error())?;
                    let Some(tmp) = &tmp else { return Ok(()) };
                    f.sync_all()?;
                    drop(f);
                    std::fs::rename(tmp, &self.target)
                        .map_err(|e| io::Error::new(e.kind(), format!("cannot move the output into place: {e}")))
                })();
                // A failed last flush (a full disk) must not leave the temporary file behind.
                if let (Err(_), Some(tmp)) = (&done, &tmp) {
                    let _ = std::fs::remove_file(tmp);
                }
                done
            }
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self.out.as_mut().expect("not yet committed") {
            Out::File(w) => w.write(buf),
            Out::Stdout(w) => w.write(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match self.out.as_mut().expect("not yet committed") {
            Out::File(w) => w.flush(),
            Out::Stdout(w) => w.flush(),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            if let Some(tmp) = &self.tmp {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

/// Writes `value` as pretty JSON to `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    serde_json::to_writer_pretty(&mut f, value)?;
    writeln!(f)?;
    f.commit()
}

/// Writes bytes to `path`, atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// Writes text to `path`, atomically.
pub fn write_text(path: &Path, text: &str) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(text.as_bytes())?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_file_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        {
            let mut f = AtomicFile::create(&target).unwrap();
            writeln!(f, "half a file").unwrap();
            // dropped without commit
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let mut f = AtomicFile::create(&target).unwrap();
        writeln!(f, "whole").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "whole\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn stale_partials_of_dead_runs_are_removed_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("est.csv");
        // pid 4194304 is above Linux's pid_max: never alive
        let dead = dir.path().join(".est.csv.partial-4194304.csv");
        let live = dir.path().join(format!(".est.csv.partial-{}.csv", 1)); // init is alive
        let other = dir.path().join(".other.csv.partial-4194304.csv");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        let tmp = claim_partial(&target);
        assert!(!dead.exists() && live.exists() && other.exists());
        assert_eq!(tmp, partial_path(&target));
    }

    #[test]
    fn partial_name_keeps_the_extension() {
        let p = partial_path(Path::new("/x/y/out.mp4"));
        assert!(p.to_string_lossy().ends_with(".mp4"));
        assert!(p.file_name().unwrap().to_string_lossy().starts_with(".out.mp4.partial-"));
    }
}
