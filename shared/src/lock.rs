//! An exclusive lock on a folder (a cell's, an agent's experience), so that two
//! processes (of two cells, or a stray second copy) never share one. Held for the
//! process's life.
use std::fs::{File, TryLockError};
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
    /// Locking failed for another reason (the file system does not lock, say).
    #[error("cannot lock {path}: {cause}")]
    Lock {
        path: PathBuf,
        cause: std::io::Error,
    },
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
        match file.try_lock() {
            Ok(()) => Ok(Self { _file: file }),
            Err(TryLockError::WouldBlock) => Err(LockError::Held { path }),
            Err(TryLockError::Error(cause)) => Err(LockError::Lock { path, cause }),
        }
    }
}
