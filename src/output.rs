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
//! While a temporary file exists it is registered with `cancel.rs`, so
//! that a SIGINT or SIGTERM that has to end the process deletes it too;
//! a stop asked for before the rename fails the write instead.
//!
//! Each file renamed into place is remembered by its inode, so that a
//! command that fails later removes its own output ([`remove_if_ours`])
//! and never the complete file another process has since renamed onto the
//! same path.

use std::io::{BufWriter, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// Writes `path` atomically: `fill` writes the whole content to the writer
/// it is given; only if it and the flush succeed is the file renamed into
/// place. On any failure the temporary file is removed.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<()>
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
    let mut tmp = tempfile::Builder::new()
        .permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644))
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
    let _registered = crate::cancel::TempGuard::new(tmp.path());
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    crate::cancel::check()?;
    let identity = tmp.as_file().metadata().ok().map(|m| (m.dev(), m.ino()));
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    if let Some(identity) = identity {
        remember(path, identity);
    }
    Ok(())
}

/// The files this process renamed into place, by path: (device, inode).
static WRITTEN: Mutex<Vec<(PathBuf, (u64, u64))>> = Mutex::new(Vec::new());

fn remember(path: &Path, identity: (u64, u64)) {
    let mut list = WRITTEN.lock().unwrap_or_else(|p| p.into_inner());
    list.retain(|(p, _)| p != path);
    list.push((path.to_path_buf(), identity));
}

fn forget(path: &Path) -> Option<(u64, u64)> {
    let mut list = WRITTEN.lock().unwrap_or_else(|p| p.into_inner());
    let i = list.iter().position(|(p, _)| p == path)?;
    Some(list.swap_remove(i).1)
}

/// Removes `path` if it is still the regular file this process wrote there
/// with [`write_atomic`]: not a device written as a stream, not a file
/// another process has renamed onto the path since.
pub fn remove_if_ours(path: &Path) {
    let Some(ours) = forget(path) else {
        return;
    };
    if let Ok(m) = std::fs::symlink_metadata(path) {
        if m.is_file() && (m.dev(), m.ino()) == ours {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Writes straight to an existing non-regular file (a device, a FIFO).
fn write_stream<F>(path: &Path, fill: F) -> Result<()>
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
    Ok(())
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
