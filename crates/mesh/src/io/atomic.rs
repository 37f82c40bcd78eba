//! [`atomic_write`]: a file appears whole under its final name, or not at all.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::WriteError;

/// Distinguishes the temporary files of concurrent writers in one process; the pid separates processes.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes a file atomically: `write` fills a temporary file in the target's directory
/// (`.NAME.tmp-PID-COUNTER`, created exclusively, so concurrent writers never share one), which is then
/// flushed, synced to disk and renamed over `path`. Rename within one directory is atomic on POSIX
/// file systems, so a reader sees either the old file or the complete new one, never a prefix.
///
/// On any error (from `write`, the flush, the sync or the rename) the temporary file is removed and an
/// existing `path` is left untouched. The writer handed to `write` is buffered.
///
/// # Errors
/// [`WriteError::Io`] naming `path`, with the underlying error: the path has no file name, the
/// directory does not exist or is not writable, `write` failed, or the disk is full.
pub fn atomic_write(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    let fail = |source: io::Error| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        fail(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path names no file",
        ))
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(
        ".tmp-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = dir.join(tmp_name);
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(fail)?;
    match fill_and_sync(file, write).and_then(|()| fs::rename(&tmp, path)) {
        Ok(()) => {
            sync_directory(&dir);
            Ok(())
        }
        Err(e) => {
            // Best effort: the error that matters is `e`; a leftover temp file has a hidden name.
            let _ = fs::remove_file(&tmp);
            Err(fail(e))
        }
    }
}

fn fill_and_sync(
    file: File,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let mut w = BufWriter::with_capacity(1 << 16, file);
    write(&mut w)?;
    w.flush()?;
    let file = w.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()
}

/// Makes the rename itself durable (POSIX: the directory entry lives in the directory). Best effort:
/// some file systems refuse to open or sync a directory, and the file's content is already synced.
fn sync_directory(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}
