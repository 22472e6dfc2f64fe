//! An exclusive lock on a folder (a cell's, an agent's experience), so that two
//! processes (of two cells, or a stray second copy) never share one. Held for the
//! process's life.
use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};

/// Why the folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// The lock file could not be created.
    #[error("cannot create lock file {path}: {cause}")]
    Create {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// Another process holds it.
    #[error("{path} is locked by another process: is another copy of this agent (or another cell with the same state folder) running?")]
    Held { path: PathBuf },
}

/// A held lock; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
}

impl FolderLock {
    pub fn acquire(dir: &Path) -> Result<Self, LockError> {
        let path = dir.join("lock");
        crate::paths::create_private_dir(dir).map_err(|cause| LockError::Create {
            path: path.clone(),
            cause,
        })?;
        let file = File::create(&path).map_err(|cause| LockError::Create {
            path: path.clone(),
            cause,
        })?;
        // SAFETY: flock on a file descriptor we own; no memory is touched.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            return Err(LockError::Held { path });
        }
        Ok(Self { _file: file })
    }
}
