//! Files in and out: the job file, and CSV writers that never leave a half-written file behind.

pub mod csv;
pub mod job;
pub mod table;

pub use job::Job;

use crate::error::{GnomonError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file that appears at its path only when [`AtomicFile::commit`] succeeds: it is written to a
/// temporary file in the same directory and renamed, so a failure (bad input found late, disk
/// full, Ctrl-C) leaves no output that looks complete.
pub struct AtomicFile {
    path: PathBuf,
    writer: std::io::BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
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
        Ok(AtomicFile {
            path: path.to_path_buf(),
            writer: std::io::BufWriter::with_capacity(1 << 20, tmp),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub(crate) fn seek_inner(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        use std::io::Seek;
        self.writer.seek(pos)
    }

    /// Flushes, syncs and renames into place.
    pub fn commit(self) -> Result<()> {
        let path = self.path;
        let tmp = self
            .writer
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
