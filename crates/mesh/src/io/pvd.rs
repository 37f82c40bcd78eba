//! ParaView data collections (`.pvd`): the time index of a series of VTU frames.

use std::io::Write;
use std::path::{Component, Path, PathBuf};

use super::vtu::VtuFrame;
use super::{WriteError, atomic_write};

/// One entry of a PVD index: a time and the frame file, relative to the index's directory.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdFrame {
    /// Simulation time, seconds.
    pub time: f64,
    /// Path of the `.vtu` file relative to the directory holding the `.pvd`, `/`-separated.
    pub file: String,
}

/// A `.pvd` collection index that grows by one frame at a time and is rewritten atomically after each,
/// so that a run stopped at any point leaves an index listing exactly the frames that were finished.
///
/// ```text
/// <?xml version="1.0"?>
/// <VTKFile type="Collection" version="0.1" byte_order="LittleEndian">
///   <Collection>
///     <DataSet timestep="1e-2" group="" part="0" file="frames/frame_000001.vtu"/>
///   </Collection>
/// </VTKFile>
/// ```
///
/// Times are written with `{:e}` (exact) and must be finite and strictly increasing. Frame paths are
/// relative (a series can be moved as a whole) and the file must exist when it is listed.
#[derive(Clone, Debug)]
pub struct PvdIndex {
    path: PathBuf,
    frames: Vec<PvdFrame>,
}

impl PvdIndex {
    /// An empty index to be written at `path` (nothing touches the disk until the first frame or
    /// [`PvdIndex::write`]).
    pub fn new(path: impl Into<PathBuf>) -> PvdIndex {
        PvdIndex {
            path: path.into(),
            frames: Vec::new(),
        }
    }

    /// Where the index is written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The frames listed so far, in time order.
    pub fn frames(&self) -> &[PvdFrame] {
        &self.frames
    }

    /// The directory frame paths are relative to.
    pub fn directory(&self) -> PathBuf {
        match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }

    /// Writes `frame` to `file` (relative to the index's directory; missing directories are created),
    /// then appends it to the index and rewrites the index. Both writes are atomic.
    ///
    /// # Errors
    /// Those of [`PvdIndex::push`] (checked before the frame is written) and of [`VtuFrame::write`].
    pub fn write_frame(
        &mut self,
        time: f64,
        file: &str,
        frame: &VtuFrame<'_>,
    ) -> Result<(), WriteError> {
        self.check(time, file)?;
        let target = self.directory().join(file);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|source| WriteError::Io {
                path: parent.to_path_buf(),
                source,
            })?;
        }
        frame.write(&target)?;
        self.push(time, file)
    }

    /// Appends an already written frame file and rewrites the index atomically. On error the index is
    /// unchanged, in memory and on disk.
    ///
    /// # Errors
    /// [`WriteError::PvdTime`] for a non-finite time or one not after the last frame's;
    /// [`WriteError::PvdFile`] for an empty or absolute path, one with characters that would break the
    /// XML (`<>&"'`, control characters, backslash), or a file that does not exist; [`WriteError::Io`].
    pub fn push(&mut self, time: f64, file: &str) -> Result<(), WriteError> {
        self.check(time, file)?;
        if !self.directory().join(file).is_file() {
            return Err(self.file_error(file, "does not exist (write the frame before listing it)"));
        }
        self.frames.push(PvdFrame {
            time,
            file: file.to_string(),
        });
        if let Err(e) = self.write() {
            self.frames.pop();
            return Err(e);
        }
        Ok(())
    }

    /// Writes the index as it is now, atomically.
    ///
    /// # Errors
    /// [`WriteError::Io`].
    pub fn write(&self) -> Result<(), WriteError> {
        atomic_write(&self.path, |w: &mut dyn Write| {
            writeln!(w, r#"<?xml version="1.0"?>"#)?;
            writeln!(
                w,
                r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#
            )?;
            writeln!(w, "  <Collection>")?;
            for f in &self.frames {
                writeln!(
                    w,
                    r#"    <DataSet timestep="{:e}" group="" part="0" file="{}"/>"#,
                    f.time, f.file
                )?;
            }
            writeln!(w, "  </Collection>")?;
            writeln!(w, "</VTKFile>")
        })
    }

    fn file_error(&self, file: &str, reason: &'static str) -> WriteError {
        WriteError::PvdFile {
            index: self.path.clone(),
            file: file.to_string(),
            reason,
        }
    }

    fn check(&self, time: f64, file: &str) -> Result<(), WriteError> {
        let previous = self.frames.last().map(|f| f.time);
        let time_error = |reason| WriteError::PvdTime {
            index: self.path.clone(),
            time,
            previous,
            reason,
        };
        if !time.is_finite() {
            return Err(time_error("is not finite"));
        }
        if previous.is_some_and(|p| time <= p) {
            return Err(time_error("is not after the previous frame's"));
        }
        if file.is_empty() {
            return Err(self.file_error(file, "is empty"));
        }
        if file
            .chars()
            .any(|c| c.is_control() || "<>&\"'\\".contains(c))
        {
            return Err(
                self.file_error(file, "contains one of < > & \" ' \\ or a control character")
            );
        }
        let p = Path::new(file);
        if p.is_absolute() || p.components().any(|c| matches!(c, Component::Prefix(_))) {
            return Err(self.file_error(
                file,
                "is absolute: give it relative to the index's directory, so the series can be moved",
            ));
        }
        Ok(())
    }
}
