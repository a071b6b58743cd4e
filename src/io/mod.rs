//! Files in and out: the job file, and CSV writers that never leave a half-written file behind.

pub mod csv;
pub mod job;
pub(crate) mod mcap;
#[cfg(feature = "npy")]
pub mod npy;
#[cfg(feature = "parquet")]
pub mod parquet;
pub mod points;
pub mod table;

pub use job::Job;
pub use mcap::StartTime;

use crate::error::{GnomonError, InputError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A writer for `path` (any table: dense samples or summaries), its format chosen by the
/// extension ([`table::Format`]).
pub fn create(path: &Path, schema: &[table::Column]) -> Result<Box<dyn table::TableWriter>> {
    create_stamped(path, schema, StartTime::default())
}

/// [`create`](fn@create), with the instant of t = 0 for a format that stamps its rows with absolute times
/// (MCAP; the others hold t as it is).
pub fn create_stamped(
    path: &Path,
    schema: &[table::Column],
    start: StartTime,
) -> Result<Box<dyn table::TableWriter>> {
    use table::Format;
    Ok(match Format::of(path)? {
        Format::Csv => Box::new(csv::CsvTable::new(path, schema)?),
        #[cfg(feature = "parquet")]
        Format::Parquet => Box::new(parquet::ParquetTable::new(path, schema)?),
        #[cfg(feature = "npy")]
        Format::Npz => Box::new(npy::NpzTable::new(path, schema)?),
        #[cfg(feature = "npy")]
        Format::Npy => Box::new(npy::NpyTable::new(path, schema)?),
        Format::Mcap => Box::new(mcap::McapTable::new(path, schema, start)?),
        #[allow(unreachable_patterns)]
        other => {
            return Err(GnomonError::Input(InputError::Job {
                path: path.to_path_buf(),
                message: format!(
                    "{other:?} output needs gnomon built with its `{}` feature",
                    other.feature()
                ),
            }))
        }
    })
}

/// Files at least this large are read by two threads at once ([`read_file`]).
const READ_IN_HALVES_FROM: u64 = 1 << 20;

/// A file's bytes, as [`std::fs::read`] gives them; a large file is read by two threads at
/// once, each half into its half of the buffer. Reading a file is mostly the page faults of the
/// fresh buffer and the copy out of the page cache, and those go twice as fast on two cores;
/// nothing else can run while a job is read (its first set is not parsed before).
pub fn read_file(path: &Path) -> std::io::Result<Vec<u8>> {
    #[cfg(unix)]
    {
        use std::io::Read;
        let mut file = std::fs::File::open(path)?;
        let len = file.metadata()?.len();
        match usize::try_from(len) {
            Ok(n) if len >= READ_IN_HALVES_FROM => read_in_halves(&mut file, n),
            // As std::fs::read: File's read_to_end reserves the file's size first.
            _ => {
                let mut buf = Vec::new();
                file.read_to_end(&mut buf)?;
                Ok(buf)
            }
        }
    }
    #[cfg(not(unix))]
    std::fs::read(path)
}

/// The `len` bytes of `file`, its halves read at once on two threads, and then whatever the
/// file grew by meanwhile.
#[cfg(unix)]
fn read_in_halves(file: &mut std::fs::File, len: usize) -> std::io::Result<Vec<u8>> {
    use std::io::{Read, Seek};
    use std::os::unix::fs::FileExt;
    // Zeroed by the allocator (fresh pages, faulted in by the reads, in parallel); too large
    // for memory, an error as std::fs::read gives, not an abort.
    let mut buf = bytemuck::allocation::try_zeroed_slice_box::<u8>(len)
        .map_err(|()| std::io::Error::from(std::io::ErrorKind::OutOfMemory))?
        .into_vec();
    let (head, tail) = buf.split_at_mut(len / 2);
    let at = head.len() as u64;
    let shared = &*file;
    let (first, second) = std::thread::scope(|s| {
        let second = s.spawn(move || shared.read_exact_at(tail, at));
        let first = shared.read_exact_at(head, 0);
        let second = second
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("a reading thread failed")));
        (first, second)
    });
    first?;
    second?;
    // A file that grew meanwhile: the rest, as std::fs::read would read it (one that shrank
    // failed above: its reads came to the end early).
    file.seek(std::io::SeekFrom::Start(len as u64))?;
    file.read_to_end(&mut buf)?;
    Ok(buf)
}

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

/// `.gnomon-NAME-`: how the temporaries of an output `.../NAME` begin.
fn temporary_prefix(path: &Path) -> String {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    format!(".gnomon-{name}-")
}

/// Removes the temporaries of `path` that a run killed without a chance to clean up (kill -9)
/// left beside it (`.gnomon-NAME-*.partial`): called once a run that resumed from the killed
/// one's partial file has put `path` in place, when no other run can be writing them.
pub fn remove_stale_temporaries(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let prefix = temporary_prefix(path);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(&prefix) && name.ends_with(".partial") {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

impl AtomicFile {
    /// A temporary file beside `path`, registered for removal on a signal.
    pub fn create(path: &Path) -> Result<Self> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        // Named after the output, so that one a killed run left behind can be found by it
        // (`remove_stale_temporaries`).
        let prefix = temporary_prefix(path);
        let tmp = tempfile::Builder::new()
            .prefix(&prefix)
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

/// (The NPY and MCAP writers seek back to patch their headers and offsets.)
impl std::io::Seek for AtomicFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.writer.seek(pos)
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

/// Refuses two options naming one file (an output over an input, or two outputs), by path
/// as given and, for files that exist, by identity.
pub fn refuse_same_paths(paths: &[(&'static str, Option<&PathBuf>)]) -> Result<()> {
    let given: Vec<(&'static str, &PathBuf)> = paths
        .iter()
        .filter_map(|(n, p)| p.map(|p| (*n, p)))
        .collect();
    let key = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            // Not there yet: its directory's canonical path and its name.
            let dir = p
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            std::fs::canonicalize(dir)
                .unwrap_or_else(|_| dir.to_path_buf())
                .join(p.file_name().unwrap_or_default())
        })
    };
    for (i, (na, pa)) in given.iter().enumerate() {
        for (nb, pb) in &given[i + 1..] {
            if key(pa) == key(pb) {
                // Named by the flag among the two, if one is a flag.
                let flag = [na, nb].into_iter().find(|n| n.starts_with("--"));
                let message = if na == nb {
                    format!("{} is given twice as {na}", pa.display())
                } else {
                    format!(
                        "{} is given as {na} and as {nb}: one file cannot be both",
                        pa.display()
                    )
                };
                return Err(GnomonError::Input(InputError::BadOption {
                    option: flag.map_or(na, |f| f.trim_start_matches('-')),
                    message,
                }));
            }
        }
    }
    Ok(())
}

/// Maps an I/O error on `path` to the crate's error.
#[cfg(any(feature = "npy", feature = "parquet"))]
pub(crate) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> GnomonError + '_ {
    move |e| GnomonError::io(path, e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_reads_as_std_reads_it_below_and_above_the_halves_threshold() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let t = READ_IN_HALVES_FROM as usize;
        for len in [0, 1, 4097, t - 1, t, t + 1, 3 * t + 7] {
            // Bytes that differ from place to place, so that a half read into the wrong place
            // (or twice) shows.
            let bytes: Vec<u8> = (0..len).map(|i| (i * 31 + i / 251) as u8).collect();
            let path = dir.path().join(format!("f{len}"));
            std::fs::write(&path, &bytes).expect("written");
            assert_eq!(read_file(&path).expect("read"), bytes, "{len} bytes");
        }
        let missing = dir.path().join("missing");
        assert_eq!(
            read_file(&missing).map_err(|e| e.kind()),
            Err(std::io::ErrorKind::NotFound)
        );
    }
}
