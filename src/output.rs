//! Atomic output files: every file vkshade writes goes to a temporary name
//! in the destination folder and is renamed into place once complete, so a
//! crash, a kill or a full disk never leaves a truncated file under the
//! final name (docs/cli.md).
//!
//! An output path that already exists and is not a regular file (a
//! character device such as `/dev/null` or `/dev/full`, a FIFO, a
//! terminal) cannot be renamed onto: replacing a device node with a file
//! would be wrong, and as root it would succeed. Such a path is a stream,
//! so it is written directly, and a failed write (`/dev/full`: no space
//! left on device) is an error that names it; no file is left either way.
//!
//! While a temporary file exists it is registered, so that a program
//! that must end at once (a signal handler's last resort, which cannot
//! wait for the work to unwind) can delete it: [`remove_temporaries`].
//! That registry is the one piece of process-wide state here, because
//! such an ending is process-wide: it holds only the temporary files
//! being written at that moment, each removed from it as its write ends.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// A file an atomic write put in place: its path, and which file it was
/// (its device and inode), so that a program that fails after writing it
/// can remove its own output again ([`WrittenFile::remove`]) and never
/// the complete file another process has renamed onto the same path
/// since, nor a device it wrote as a stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WrittenFile {
    path: PathBuf,
    /// `None` for a stream (a device, a FIFO), which is never removed.
    identity: Option<(u64, u64)>,
}

impl WrittenFile {
    /// Where it was written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Removes the file if it is still the one this write put there;
    /// whether it did.
    pub fn remove(&self) -> bool {
        let Some(ours) = self.identity else {
            return false;
        };
        match std::fs::symlink_metadata(&self.path) {
            Ok(m) if m.is_file() && identity(&m) == Some(ours) => {
                std::fs::remove_file(&self.path).is_ok()
            }
            _ => false,
        }
    }
}

/// Which file `meta` describes, where the platform says (Unix: device and
/// inode).
fn identity(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((meta.dev(), meta.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        None
    }
}

/// Writes `path` atomically: `fill` writes the whole content to the writer
/// it is given; only if it and the flush succeed is the file renamed into
/// place. On any failure the temporary file is removed.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<WrittenFile>
where
    F: FnOnce(&mut BufWriter<&mut std::fs::File>) -> Result<()>,
{
    if let Ok(meta) = std::fs::metadata(path) {
        if !meta.is_file() && !meta.is_dir() {
            return write_stream(path, fill);
        }
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut builder = tempfile::Builder::new();
    // A finished file is readable as a new file would be (tempfile makes
    // its files private).
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    let mut tmp = builder
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| {
            // tempfile's message names the random temporary name; the
            // folder is what the user can do something about.
            // (It hides the OS error's own text; asking about the folder
            // gives it back where the folder is the problem.)
            let cause = match std::fs::metadata(dir) {
                Err(m) => m.to_string(),
                Ok(_) => e.kind().to_string(),
            };
            let why = std::io::Error::new(
                e.kind(),
                format!(
                    "cannot create a file in the folder {}: {cause}",
                    dir.display()
                ),
            );
            Error::io(path, why)
        })?;
    let _registered = TempGuard::new(tmp.path());
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    let written = tmp.as_file().metadata().ok().and_then(|m| identity(&m));
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(WrittenFile {
        path: path.to_path_buf(),
        identity: written,
    })
}

/// Temporary files being written, deleted by [`remove_temporaries`].
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Registers a temporary file while the guard lives; dropping it
/// unregisters the path (it does not delete it).
struct TempGuard(PathBuf);

impl TempGuard {
    fn new(path: &Path) -> TempGuard {
        temporaries().push(path.to_path_buf());
        TempGuard(path.to_path_buf())
    }
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        let mut list = temporaries();
        if let Some(i) = list.iter().rposition(|p| *p == self.0) {
            list.swap_remove(i);
        }
    }
}

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|p| p.into_inner())
}

/// Deletes the temporary file of every atomic write in progress in this
/// process (vkshade's EXR and PNG writers, and [`write_atomic`]), so that
/// nothing is left behind: for a program that must end without unwinding,
/// such as a signal handler's watchdog. A write whose temporary file is
/// deleted fails; no file appears under its final name.
pub fn remove_temporaries() {
    for p in temporaries().iter() {
        let _ = std::fs::remove_file(p);
    }
}

/// Writes straight to an existing non-regular file (a device, a FIFO).
fn write_stream<F>(path: &Path, fill: F) -> Result<WrittenFile>
where
    F: FnOnce(&mut BufWriter<&mut std::fs::File>) -> Result<()>,
{
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    let mut w = BufWriter::new(&mut file);
    fill(&mut w)?;
    w.flush().map_err(|e| Error::io(path, e))?;
    Ok(WrittenFile {
        path: path.to_path_buf(),
        identity: None,
    })
}

/// Removes the temporary files a killed [`write_atomic`] of `path` left
/// behind (`.NAME.*.tmp` beside it). Only for a caller that knows no other
/// process is writing `path` now (a resumed batch owns its frames).
pub fn remove_stale_temporaries(path: &Path) -> Result<usize> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Ok(0);
    };
    let prefix = format!(".{name}.");
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(Error::io(dir, e)),
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let file = entry.file_name().to_string_lossy().into_owned();
        if file.starts_with(&prefix) && file.ends_with(".tmp") {
            let p = entry.path();
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            removed += 1;
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_guard_registers_its_file_until_dropped() {
        let p = PathBuf::from("/nonexistent/.x.tmp");
        let g = TempGuard::new(&p);
        assert!(temporaries().contains(&p));
        drop(g);
        assert!(!temporaries().contains(&p));
    }

    #[test]
    fn stale_temporaries_of_one_output_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("f.exr");
        for name in [".f.exr.abc.tmp", ".f.exr.x.tmp", ".g.exr.abc.tmp", "f.exr"] {
            std::fs::write(dir.path().join(name), "x").unwrap();
        }
        assert_eq!(remove_stale_temporaries(&out).unwrap(), 2);
        assert!(out.exists() && dir.path().join(".g.exr.abc.tmp").exists());
        assert!(!dir.path().join(".f.exr.abc.tmp").exists());
    }
}
