//! The output directory: where it is by default, what is checked before anything is created, and its
//! layout.
//!
//! ```text
//! DIR/
//!   frames/frame_000000.vtu ...   every N steps (the scene's output spec), step number in the name
//!   run.pvd                       ParaView index of the frames, rewritten atomically after each one
//!   final.vtu                     the last state, with a `displacement` point field
//!   summary.json                  what was run and how it went (schema in docs/cli.md)
//!   checkpoint.bin                the state at the last frame, for `drape run --resume` (docs/cli.md)
//!   record.bin                    the frames' energy records, appended one per frame (for the resume)
//! ```
//!
//! The directory is validated before the scene is run and created only once everything else has been
//! validated, so a bad invocation leaves the file system as it was. A directory that already holds
//! another run's outputs is refused ([`OutputDir::refuse_reuse`]) unless `--force` is given: results are
//! never lost to a mistyped `--out`. With `--force`, drape's own files ([`RUN_OUTPUTS`]) are removed
//! first, so no stale frame of a longer earlier run survives; nothing else in the directory is touched,
//! and a directory holding only other files is used as it is.

use std::fs;
use std::path::{Path, PathBuf};

use crate::error::CliError;

/// Where outputs go when `--out` is not given: `drape-out/<scene file stem>` (or `drape-out/default` for
/// the embedded scene), relative to the current directory.
pub fn default_dir(scene: Option<&Path>) -> PathBuf {
    let stem = scene
        .and_then(|s| s.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "default".to_string());
    PathBuf::from("drape-out").join(stem)
}

/// The output directory of a run, validated but not yet created.
#[derive(Clone, Debug)]
pub struct OutputDir {
    root: PathBuf,
}

/// The name of the frames subdirectory, and the prefix of frame files.
pub const FRAMES: &str = "frames";
const FRAME_PREFIX: &str = "frame_";

/// The files `drape run` writes at the top of its directory (besides `frames/frame_*.vtu`): what marks a
/// directory as holding a run, and what `--force` removes.
pub const RUN_OUTPUTS: &[&str] = &[
    "summary.json",
    "run.pvd",
    "final.vtu",
    CHECKPOINT,
    RECORD_LOG,
];

/// The checkpoint's file name.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// The append-only log of the frames' energy records.
pub const RECORD_LOG: &str = "record.bin";

impl OutputDir {
    /// Checks that `root` can be an output directory: it is a directory or does not exist, and its
    /// nearest existing ancestor is a directory. Creates nothing.
    ///
    /// # Errors
    /// [`CliError::Input`] naming the path and the fix.
    pub fn validate(root: PathBuf) -> Result<OutputDir, CliError> {
        if root.as_os_str().is_empty() {
            return Err(CliError::Input(
                "--out is empty: give a directory, for example --out results".into(),
            ));
        }
        match fs::metadata(&root) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(CliError::Input(format!(
                    "output directory {} exists and is not a directory: give another --out",
                    root.display()
                )));
            }
            Err(_) => {
                let mut ancestor = root.parent();
                while let Some(a) = ancestor {
                    let a = if a.as_os_str().is_empty() {
                        Path::new(".")
                    } else {
                        a
                    };
                    match fs::metadata(a) {
                        Ok(m) if m.is_dir() => break,
                        Ok(_) => {
                            return Err(CliError::Input(format!(
                                "cannot create output directory {}: {} is not a directory",
                                root.display(),
                                a.display()
                            )));
                        }
                        Err(_) => ancestor = a.parent(),
                    }
                }
            }
        }
        for name in [
            FRAMES,
            "run.pvd",
            "final.vtu",
            "summary.json",
            CHECKPOINT,
            RECORD_LOG,
        ] {
            let p = root.join(name);
            let is_dir = p.is_dir();
            if (name == FRAMES && p.exists() && !is_dir) || (name != FRAMES && is_dir) {
                return Err(CliError::Input(format!(
                    "{} is in the way of drape's output: remove it or give another --out",
                    p.display()
                )));
            }
        }
        Ok(OutputDir { root })
    }

    /// The outputs of an earlier command already in the directory: those of `names` that exist and, when
    /// `frames`, the `frames/frame_*.vtu` files (reported once, as a pattern). Relative to the directory.
    pub fn previous_outputs(&self, names: &[&str], frames: bool) -> Vec<String> {
        let mut found: Vec<String> = names
            .iter()
            .filter(|n| self.root.join(n).is_file())
            .map(|n| n.to_string())
            .collect();
        if frames && !self.frame_steps().is_empty() {
            found.push(format!("{FRAMES}/{FRAME_PREFIX}*.vtu"));
        }
        found
    }

    /// Refuses a directory that holds the outputs of another command (`names`, and frame files when
    /// `frames`), unless `force`, and one where a folder sits in the place of one of `names` (even with
    /// `force`: drape removes only its own files). Touches nothing either way: with `force`, [`OutputDir::create`] (or the
    /// command's own writes) replaces them.
    ///
    /// # Errors
    /// [`CliError::Input`] naming the directory, what is in it and the two fixes.
    pub fn refuse_reuse(&self, force: bool, names: &[&str], frames: bool) -> Result<(), CliError> {
        if let Some(dir) = names.iter().map(|n| self.root.join(n)).find(|p| p.is_dir()) {
            return Err(CliError::Input(format!(
                "{} is a directory in the way of drape's output: remove it or give another --out",
                dir.display()
            )));
        }
        if force {
            return Ok(());
        }
        let found = self.previous_outputs(names, frames);
        if found.is_empty() {
            return Ok(());
        }
        Err(CliError::Input(format!(
            "output directory {} already holds the outputs of another run ({}): give --force to replace \
             them (only drape's own files are removed), or another --out",
            self.root.display(),
            found.join(", ")
        )))
    }

    /// The steps of the `frames/frame_NNNNNN.vtu` files on disk, ascending (files whose name does not
    /// parse are not drape's and are ignored).
    pub fn frame_steps(&self) -> Vec<u64> {
        let Ok(entries) = fs::read_dir(self.frames_dir()) else {
            return Vec::new();
        };
        let mut steps: Vec<u64> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| Self::frame_step(&e.file_name().to_string_lossy()))
            .collect();
        steps.sort_unstable();
        steps
    }

    /// The step of a frame file name `frame_NNNNNN.vtu`, `None` for any other name.
    fn frame_step(name: &str) -> Option<u64> {
        let digits = name.strip_prefix(FRAME_PREFIX)?.strip_suffix(".vtu")?;
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        digits.parse().ok()
    }

    /// Removes the frame files of steps after `step` (a resume drops what the checkpoint does not cover).
    ///
    /// # Errors
    /// [`CliError::Failed`] naming the file the file system refused.
    pub fn remove_frames_after(&self, step: u64) -> Result<(), CliError> {
        for s in self.frame_steps().into_iter().filter(|&s| s > step) {
            let p = self.root.join(Self::frame_file(s));
            fs::remove_file(&p)
                .map_err(|e| CliError::Failed(format!("cannot remove {}: {e}", p.display())))?;
        }
        Ok(())
    }

    /// Creates the directory (and `frames/` when `with_frames`) and removes drape's files from an earlier
    /// run (allowed by `--force`, see [`OutputDir::refuse_reuse`]).
    ///
    /// # Errors
    /// [`CliError::Failed`] naming the path the file system refused.
    pub fn create(&self, with_frames: bool) -> Result<(), CliError> {
        let io = |p: &Path, e: std::io::Error| {
            CliError::Failed(format!("cannot prepare {}: {e}", p.display()))
        };
        fs::create_dir_all(&self.root).map_err(|e| io(&self.root, e))?;
        for name in RUN_OUTPUTS {
            let p = self.root.join(name);
            if p.is_file() {
                fs::remove_file(&p).map_err(|e| io(&p, e))?;
            }
        }
        let frames = self.frames_dir();
        if frames.is_dir() {
            for entry in fs::read_dir(&frames).map_err(|e| io(&frames, e))? {
                let entry = entry.map_err(|e| io(&frames, e))?;
                let name = entry.file_name();
                let name = name.to_string_lossy();
                if Self::frame_step(&name).is_some() {
                    fs::remove_file(entry.path()).map_err(|e| io(&entry.path(), e))?;
                }
            }
        }
        if with_frames {
            fs::create_dir_all(&frames).map_err(|e| io(&frames, e))?;
        } else if frames.is_dir() {
            // an earlier run's folder, now without its frames: a run that writes none (a static solve)
            // leaves no empty `frames/` behind; one that still holds other files stays (`remove_dir`
            // removes only an empty folder)
            let _ = fs::remove_dir(&frames);
        }
        Ok(())
    }

    /// The directory itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `DIR/frames`.
    pub fn frames_dir(&self) -> PathBuf {
        self.root.join(FRAMES)
    }

    /// `DIR/run.pvd`.
    pub fn pvd(&self) -> PathBuf {
        self.root.join("run.pvd")
    }

    /// `DIR/final.vtu`.
    pub fn final_vtu(&self) -> PathBuf {
        self.root.join("final.vtu")
    }

    /// `DIR/summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.root.join("summary.json")
    }

    /// `DIR/checkpoint.bin`.
    pub fn checkpoint(&self) -> PathBuf {
        self.root.join(CHECKPOINT)
    }

    /// `DIR/record.bin`.
    pub fn record_log(&self) -> PathBuf {
        self.root.join(RECORD_LOG)
    }

    /// The frame file of `step`, relative to `DIR` (as the PVD index lists it).
    pub fn frame_file(step: u64) -> String {
        format!("{FRAMES}/{FRAME_PREFIX}{step:06}.vtu")
    }
}

/// Writes `text` to `path` atomically (a temporary file in the same directory, then a rename), so a
/// reader never sees half of it.
///
/// # Errors
/// [`CliError::Failed`] with the file system's message.
pub fn write_text(path: &Path, text: &str) -> Result<(), CliError> {
    drape_mesh::io::atomic_write(path, |w| w.write_all(text.as_bytes())).map_err(CliError::failed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_dir_is_named_after_the_scene_stem() {
        assert_eq!(
            default_dir(Some(Path::new("docs/scenes/membrane_static.toml"))),
            Path::new("drape-out/membrane_static")
        );
        assert_eq!(default_dir(None), Path::new("drape-out/default"));
    }

    #[test]
    fn a_file_in_place_of_the_directory_is_refused_without_touching_it() {
        let dir = std::env::temp_dir().join(format!("drape-cli-outdir-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let file = dir.join("not-a-dir");
        fs::write(&file, b"x").unwrap();
        assert!(matches!(
            OutputDir::validate(file.clone()),
            Err(CliError::Input(_))
        ));
        assert!(matches!(
            OutputDir::validate(file.join("below")),
            Err(CliError::Input(_))
        ));
        assert_eq!(fs::read(&file).unwrap(), b"x");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn frame_files_sort_by_step() {
        assert_eq!(OutputDir::frame_file(7), "frames/frame_000007.vtu");
        assert!(OutputDir::frame_file(99) < OutputDir::frame_file(100));
    }

    #[test]
    fn frame_file_names_parse_back_to_their_step_and_nothing_else_does() {
        for step in [0, 7, 999_999, 1_234_567] {
            let file = OutputDir::frame_file(step);
            let name = file.strip_prefix("frames/").unwrap();
            assert_eq!(OutputDir::frame_step(name), Some(step));
        }
        for other in [
            "frame_.vtu",
            "frame_12.vtk",
            "frame_1a.vtu",
            "notes.vtu",
            "frame_-1.vtu",
        ] {
            assert_eq!(OutputDir::frame_step(other), None, "{other}");
        }
    }
}
