//! Files in and out: the job file, and CSV writers that never leave a half-written file behind.

pub mod csv;
pub mod job;
#[cfg(feature = "npy")]
pub mod npy;
#[cfg(feature = "parquet")]
pub mod parquet;
pub mod points;
pub mod table;

pub use job::Job;

use crate::error::{GnomonError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Temporary files and folders alive now, so that a signal handler can remove them before the
/// process exits (their `Drop` would not run then).
static TEMPORARIES: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Removes every registered temporary (for a signal handler about to exit).
pub fn remove_temporaries() {
    let list = match TEMPORARIES.lock() {
        Ok(l) => l.clone(),
        Err(p) => p.into_inner().clone(),
    };
    for p in list {
        let _ = std::fs::remove_file(&p).or_else(|_| std::fs::remove_dir_all(&p));
    }
}

/// Keeps a temporary's path registered while it lives.
pub(crate) struct Registered(PathBuf);

impl Registered {
    pub(crate) fn new(path: &Path) -> Self {
        if let Ok(mut l) = TEMPORARIES.lock() {
            l.push(path.to_path_buf());
        }
        Registered(path.to_path_buf())
    }
}

impl Drop for Registered {
    fn drop(&mut self) {
        if let Ok(mut l) = TEMPORARIES.lock() {
            if let Some(i) = l.iter().position(|p| *p == self.0) {
                l.swap_remove(i);
            }
        }
    }
}

/// A file that appears at its path only when [`AtomicFile::commit`] succeeds: it is written to a
/// temporary file in the same directory and renamed, so a failure (bad input found late, disk
/// full, Ctrl-C) leaves no output that looks complete.
pub struct AtomicFile {
    path: PathBuf,
    writer: std::io::BufWriter<tempfile::NamedTempFile>,
    _registered: Registered,
}

impl AtomicFile {
    /// A temporary file beside `path`, registered for removal on a signal.
    pub fn create(path: &Path) -> Result<Self> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".gnomon-")
            .suffix(".partial")
            .tempfile_in(dir)
            .map_err(|e| GnomonError::io(path, e))?;
        let registered = Registered::new(tmp.path());
        Ok(AtomicFile {
            path: path.to_path_buf(),
            writer: std::io::BufWriter::with_capacity(1 << 20, tmp),
            _registered: registered,
        })
    }

    #[cfg(feature = "npy")]
    pub(crate) fn seek_inner(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        use std::io::Seek;
        self.writer.seek(pos)
    }

    /// Flushes what is written and syncs it to disk, so that the sync in [`AtomicFile::commit`]
    /// is left only the last of it (a writer that syncs as it goes spreads a large file's
    /// sync over its writing instead of waiting for it at the end).
    pub fn sync_written(&mut self) -> std::io::Result<()> {
        self.writer.flush()?;
        self.writer.get_ref().as_file().sync_data()
    }

    /// Flushes, syncs and renames into place.
    pub fn commit(self) -> Result<()> {
        let AtomicFile {
            path,
            writer,
            _registered,
        } = self;
        let tmp = writer
            .into_inner()
            .map_err(|e| GnomonError::io(&path, e.into_error()))?;
        // Temporary files are private (0600); outputs get the usual 0644.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = tmp
                .as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644));
        }
        tmp.as_file()
            .sync_all()
            .map_err(|e| GnomonError::io(&path, e))?;
        tmp.persist(&path)
            .map_err(|e| GnomonError::io(&path, e.error))?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()
    }
}

/// Maps an I/O error on `path` to the crate's error.
#[cfg(any(feature = "npy", feature = "parquet"))]
pub(crate) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> GnomonError + '_ {
    move |e| GnomonError::io(path, e)
}
