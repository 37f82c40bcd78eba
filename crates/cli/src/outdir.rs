//! The output directory: where it is by default, what is checked before anything is created, and its
//! layout.
//!
//! ```text
//! DIR/
//!   frames/frame_000000.vtu ...   every N steps (the scene's output spec), step number in the name
//!   run.pvd                       ParaView index of the frames, rewritten atomically after each one
//!   final.vtu                     the last state, with a `displacement` point field
//!   summary.json                  what was run and how it went (schema in docs/cli.md)
//! ```
//!
//! The directory is validated before the scene is run and created only once everything else has been
//! validated, so a bad invocation leaves the file system as it was. A directory that already holds a
//! previous run's outputs is reused: drape's own files (`frames/frame_*.vtu`, `run.pvd`, `final.vtu`,
//! `summary.json`) are removed first, so no stale frame of a longer earlier run survives; nothing else in
//! it is touched.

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
        for name in [FRAMES, "run.pvd", "final.vtu", "summary.json"] {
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

    /// Creates the directory (and `frames/` when `with_frames`) and removes drape's files from an earlier
    /// run.
    ///
    /// # Errors
    /// [`CliError::Failed`] naming the path the file system refused.
    pub fn create(&self, with_frames: bool) -> Result<(), CliError> {
        let io = |p: &Path, e: std::io::Error| {
            CliError::Failed(format!("cannot prepare {}: {e}", p.display()))
        };
        fs::create_dir_all(&self.root).map_err(|e| io(&self.root, e))?;
        for name in ["run.pvd", "final.vtu", "summary.json"] {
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
                if name.starts_with(FRAME_PREFIX) && name.ends_with(".vtu") {
                    fs::remove_file(entry.path()).map_err(|e| io(&entry.path(), e))?;
                }
            }
        }
        if with_frames {
            fs::create_dir_all(&frames).map_err(|e| io(&frames, e))?;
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

    /// The frame file of `step`, relative to `DIR` (as the PVD index lists it).
    pub fn frame_file(step: u64) -> String {
        format!("{FRAMES}/{FRAME_PREFIX}{step:06}.vtu")
    }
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
}
