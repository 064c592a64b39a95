//! One writer per asset path at a time, and the leftovers of killed writers.
//!
//! [`AssetLock`] holds an exclusive advisory lock (`flock`) on `.NAME.relief.lock` beside the
//! asset for as long as a bake that will write it runs. A second process asking for the same
//! path is refused at once with a one-line error, so two bakes to one output end with one
//! complete asset and a clear message from the other. The kernel drops the lock when its
//! holder exits, killed or not. The holder removes the file when it is done; a process that
//! locked a file just removed sees that the path no longer names what it locked and tries
//! again, so two holders never coexist. A killed holder leaves the file, which the next
//! holder takes over. Holding the lock also makes any temporary directory of that asset a
//! leftover of a killed run, which [`AssetLock::sweep`] removes. Where `flock` is not
//! available (not Unix), the lock is a no-op.

use std::fs::{self, File};
use std::path::{Path, PathBuf};

use crate::{AssetError, Result};

/// An exclusive claim on writing one asset path, released when dropped.
#[derive(Debug)]
pub struct AssetLock {
    asset: PathBuf,
    lock_path: PathBuf,
    _file: File,
}

impl Drop for AssetLock {
    fn drop(&mut self) {
        // Removed while still locked: a waiting process then finds the path gone or new.
        let _ = fs::remove_file(&self.lock_path);
    }
}

/// The parent directory and file name of an asset path.
pub(crate) fn parent_and_name(path: &Path) -> Result<(PathBuf, String)> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| {
            AssetError::invalid(
                path,
                "the output path names a directory, not an asset: give NAME.relief (`relief bake --out-dir DIR` puts assets into a directory)",
            )
        })?
        .to_string_lossy()
        .into_owned();
    Ok((parent, name))
}

impl AssetLock {
    /// Claim `asset` (the `NAME.relief` path), or fail at once if another process holds it.
    pub fn acquire(asset: &Path) -> Result<AssetLock> {
        let (parent, name) = parent_and_name(asset)?;
        fs::create_dir_all(&parent).map_err(|e| AssetError::io(&parent, e))?;
        let lock_path = parent.join(format!(".{name}.lock"));
        loop {
            let file = fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&lock_path)
                .map_err(|e| AssetError::io(&lock_path, e))?;
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                use std::os::unix::io::AsRawFd;
                // SAFETY: flock on a file descriptor this function owns.
                if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                    let e = std::io::Error::last_os_error();
                    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                        return Err(AssetError::invalid(
                            asset,
                            "another relief process is writing this asset now; nothing was changed (try again when it has finished)",
                        ));
                    }
                    return Err(AssetError::io(&lock_path, e));
                }
                // The holder before us may have removed the file between our open and lock.
                let held = file.metadata().map_err(|e| AssetError::io(&lock_path, e))?;
                match fs::metadata(&lock_path) {
                    Ok(now) if now.dev() == held.dev() && now.ino() == held.ino() => {}
                    _ => continue,
                }
            }
            return Ok(AssetLock {
                asset: asset.to_path_buf(),
                lock_path,
                _file: file,
            });
        }
    }

    /// The asset path this lock is for.
    pub fn asset(&self) -> &Path {
        &self.asset
    }

    /// Remove the temporary directories that killed writers of this asset left behind
    /// (`.NAME.tmp-*`, including a moved-aside old asset). Only the lock holder may: no one
    /// else can be writing them.
    pub fn sweep(&self) {
        let Ok((parent, name)) = parent_and_name(&self.asset) else { return };
        let prefix = format!(".{name}.tmp-");
        let Ok(entries) = fs::read_dir(&parent) else { return };
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = fs::remove_dir_all(e.path());
            }
        }
    }
}
