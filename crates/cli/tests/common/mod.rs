//! What every CLI test needs: run the real `drape` binary, make a fresh temporary directory, read the
//! outputs back (VTU points and fields, the PVD index, summary.json) with small independent parsers.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU64, Ordering};

/// The binary under test.
pub fn drape() -> Command {
    Command::new(env!("CARGO_BIN_EXE_drape"))
}

/// The workspace root (for docs/scenes).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scene shipped in docs/scenes.
pub fn scene(name: &str) -> PathBuf {
    workspace().join("docs/scenes").join(name)
}

/// A new empty directory under the system temp dir, unique to this process and call.
pub fn temp_dir(tag: &str) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = std::env::temp_dir().join(format!(
        "drape-cli-test-{tag}-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `cmd`, returning its output; the message on failure shows stdout and stderr.
pub fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the drape binary runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Panics with both streams unless the exit code is `code`.
pub fn assert_exit(o: &Output, code: i32) {
    assert_eq!(
        o.status.code(),
        Some(code),
        "exit status {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status,
        stdout(o),
        stderr(o)
    );
}

/// A VTU file read back: points and each point field, by an independent parser of the XML drape writes,
/// with ASCII arrays or arrays appended raw (`UInt64` headers, optionally zlib blocks).
pub struct Vtu {
    pub points: Vec<[f64; 3]>,
    pub cells: usize,
    pub fields: Vec<(String, Vec<f64>)>,
    /// The `format` of the arrays: `ascii`, or `appended` for both binary formats.
    pub array_format: String,
    /// The `compressor` attribute of `<VTKFile>`, if any.
    pub compressor: Option<String>,
}

impl Vtu {
    pub fn read(path: &Path) -> Vtu {
        let bytes =
            std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        // The XML, and the bytes after the `_` of <AppendedData> up to its last newline.
        let open = b"<AppendedData encoding=\"raw\">";
        let (text, appended) = match bytes.windows(open.len()).position(|w| w == open) {
            None => (String::from_utf8(bytes).unwrap(), Vec::new()),
            Some(at) => {
                let start = at + bytes[at..].iter().position(|&b| b == b'_').unwrap() + 1;
                let close = b"\n  </AppendedData>\n</VTKFile>\n";
                assert!(bytes.ends_with(close), "{} is incomplete", path.display());
                let mut text = String::from_utf8(bytes[..at].to_vec()).unwrap();
                text.push_str("</VTKFile>");
                (text, bytes[start..bytes.len() - close.len()].to_vec())
            }
        };
        assert!(
            text.trim_end().ends_with("</VTKFile>"),
            "{} is incomplete",
            path.display()
        );
        let attr = |tag: &str, name: &str| -> Option<String> {
            let key = format!("{name}=\"");
            let start = tag.find(&key)? + key.len();
            let end = tag[start..].find('"')? + start;
            Some(tag[start..end].to_string())
        };
        let file_tag = &text[text.find("<VTKFile").unwrap()..];
        let compressor = attr(&file_tag[..file_tag.find('>').unwrap()], "compressor");
        let u64_at =
            |at: usize| u64::from_le_bytes(appended[at..at + 8].try_into().unwrap()) as usize;
        let appended_f64 = |offset: usize| -> Vec<f64> {
            let data = match compressor.as_deref() {
                None => appended[offset + 8..offset + 8 + u64_at(offset)].to_vec(),
                Some("vtkZLibDataCompressor") => {
                    let blocks = u64_at(offset);
                    let mut at = offset + 8 * (3 + blocks);
                    let mut out = Vec::new();
                    for k in 0..blocks {
                        let size = u64_at(offset + 8 * (3 + k));
                        std::io::Read::read_to_end(
                            &mut flate2::read::ZlibDecoder::new(&appended[at..at + size]),
                            &mut out,
                        )
                        .unwrap();
                        at += size;
                    }
                    out
                }
                Some(other) => panic!("unexpected compressor {other}"),
            };
            data.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let piece = &text[text.find("<Piece").unwrap()..];
        let piece_tag = &piece[..piece.find('>').unwrap()];
        let n: usize = attr(piece_tag, "NumberOfPoints").unwrap().parse().unwrap();
        let cells: usize = attr(piece_tag, "NumberOfCells").unwrap().parse().unwrap();
        let mut formats = Vec::new();
        let mut arrays_in = |section: &str| -> Vec<(String, Vec<f64>)> {
            let (Some(a), Some(b)) = (
                text.find(&format!("<{section}>")),
                text.find(&format!("</{section}>")),
            ) else {
                return Vec::new();
            };
            let mut out = Vec::new();
            let mut s = &text[a..b];
            while let Some(i) = s.find("<DataArray") {
                s = &s[i..];
                let tag_end = s.find('>').unwrap();
                let tag = &s[..tag_end];
                let format = attr(tag, "format").unwrap();
                let values = if format == "appended" {
                    let offset = attr(tag, "offset").unwrap().parse().unwrap();
                    s = &s[tag_end..];
                    appended_f64(offset)
                } else {
                    let body_end = s.find("</DataArray>").unwrap();
                    let values = s[tag_end + 1..body_end]
                        .split_whitespace()
                        .map(|t| t.parse::<f64>().unwrap())
                        .collect();
                    s = &s[body_end..];
                    values
                };
                out.push((attr(tag, "Name").unwrap(), values));
                formats.push(format);
            }
            out
        };
        let (_, coords) = arrays_in("Points").pop().expect("a Points array");
        assert_eq!(coords.len(), 3 * n, "Points array length");
        let points = coords.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let fields = arrays_in("PointData");
        formats.dedup();
        assert_eq!(formats.len(), 1, "every array in one format: {formats:?}");
        Vtu {
            points,
            cells,
            fields,
            array_format: formats.pop().unwrap(),
            compressor,
        }
    }

    /// A point field as 3-vectors.
    pub fn vectors(&self, name: &str) -> Vec<[f64; 3]> {
        let (_, v) = self
            .fields
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no point field {name}"));
        assert_eq!(v.len(), 3 * self.points.len(), "field {name} length");
        v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
    }
}

/// The frame files listed by a PVD index, with their times.
pub fn pvd_frames(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    assert!(text.trim_end().ends_with("</VTKFile>"));
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let get = |k: &str| {
                let key = format!("{k}=\"");
                let s = l.find(&key).unwrap() + key.len();
                let e = l[s..].find('"').unwrap() + s;
                l[s..e].to_string()
            };
            (get("timestep").parse().unwrap(), get("file"))
        })
        .collect()
}

/// summary.json parsed.
pub fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Writes a scene file `name` with `text` into `dir`.
pub fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Waits until `child`'s run lists at least `frames` frames in `pvd` (two minutes at most), so it can
/// be stopped part way. Panics if the run ends first.
pub fn wait_for_frames(child: &mut std::process::Child, pvd: &Path, frames: usize) {
    let start = std::time::Instant::now();
    while !(pvd.is_file() && pvd_frames(pvd).len() >= frames) {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("drape ended before it was stopped: {status:?}");
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(120),
            "fewer than {frames} frames after two minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// Sends SIGINT to `child` (as Ctrl-C does) and waits for its output.
pub fn interrupt(child: std::process::Child) -> Output {
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    child.wait_with_output().unwrap()
}
