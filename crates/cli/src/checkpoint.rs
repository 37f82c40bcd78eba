//! `checkpoint.bin`: the exact state of a dynamic run at its last frame, so that `drape run --resume DIR`
//! continues it bit for bit (docs/cli.md, "Resuming a run").
//!
//! A checkpoint is written atomically after every frame, once the frame and the PVD index are on disk,
//! so the checkpoint on disk is always the state of a complete, listed frame. It holds what a step
//! reads and nothing derived: the positions and velocities (f64 bits), the time, and the integrator's
//! history ([`drape_integrate::Integrator::history`]: BDF2's previous step), plus the run's totals so
//! far (Newton statistics, timing) for the summary of the whole run. The frames' energy records go to an
//! append-only log, `record.bin` ([`RecordLog`]), one fixed-size record per frame, so that a checkpoint
//! costs the same at the 10 000th frame as at the first; the checkpoint says how many records it covers
//! and their running hash, and a resume truncates whatever a crash appended after. What the model derives from
//! the run's first state (the pins' anchors, the explicit energy monitor) is rebuilt on resume by
//! re-taking the first step from the scene's initial state (see [`crate::resume`]).
//!
//! # Layout (little-endian)
//!
//! ```text
//! 8 bytes   magic "DRAPECKP"
//! u32       format version (FORMAT_VERSION)
//! u64       H, the header's length in bytes
//! H bytes   header: UTF-8 JSON (Header), every float as a string of Rust's shortest round-trip form
//! u64       P, the number of f64 that follow
//! P x f64   x (3n), v (3n), integrator history (Header::history_len), state-dependent terms' persistent
//!           state (Header::terms_len: `Potential::persistent_state`, the barrier's balanced stiffness)
//! u64       FNV-1a 64 of every byte before it (a truncated or damaged file is refused)
//! ```
//!
//! Floats in the header are strings because JSON parsers, serde_json's default one included, may
//! round the last bit of a decimal; `f64::from_str` does not.
//!
//! `record.bin` is a sequence of records, one per frame, little-endian, no header:
//! `u64 step, f64 time, f64 kinetic, f64 total, T x f64 potential` with the `T` term names (in this order)
//! in the checkpoint's `record.terms`, followed, in a run with contact (`record.contact`), by the
//! [`ContactTally::WORDS`] words of the frame's contact tally ([`ContactTally::to_words`]): the run's
//! contact figures up to the checkpoint are the fold of its records' tallies, so the checkpoint does not
//! repeat them.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::contact::ContactTally;
use crate::error::CliError;
use crate::summary::{EnergyRecord, FrameRecord, NewtonStats, Timing};

/// The version of the layout above; a reader refuses any other.
pub const FORMAT_VERSION: u32 = 1;

const MAGIC: &[u8; 8] = b"DRAPECKP";

/// An f64 that survives JSON exactly: written as Rust's shortest round-trip decimal string.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exact(pub f64);

impl Serialize for Exact {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{:?}", self.0))
    }
}

impl<'de> Deserialize<'de> for Exact {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Exact, D::Error> {
        let s = String::deserialize(d)?;
        s.parse::<f64>()
            .map(Exact)
            .map_err(|_| serde::de::Error::custom(format!("{s:?} is not a number")))
    }
}

/// What the checkpoint says about the run (the JSON header).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Header {
    pub format_version: u32,
    /// The drape that wrote it; a resume needs the same (the physics may differ between versions).
    pub drape_version: String,
    /// `"energy"` or `"baseline"`.
    pub pipeline: String,
    /// The integrator's name.
    pub integrator: String,
    /// Steps taken at the checkpoint.
    pub step: u64,
    /// The time of the state (s).
    pub time: Exact,
    /// The time step (s).
    pub dt: Exact,
    /// Steps the run was planned to take.
    pub steps_planned: u64,
    /// Vertex count of the mesh.
    pub vertices: usize,
    pub scene: SceneId,
    /// Number of f64 of integrator history after `x` and `v`.
    pub history_len: usize,
    /// Number of f64 of the state-dependent terms' persistent state after the history
    /// ([`drape_forces::Potential::persistent_state`]); 0 in a checkpoint written before terms kept any.
    #[serde(default)]
    pub terms_len: usize,
    /// The run so far, for the summary of the whole run.
    pub record: Record,
    /// What `solver = "auto"` picked (`"cholesky"` or `"pcg"`), once it has: a resume keeps it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub auto_picked: Option<String>,
}

/// Which scene the run is of.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SceneId {
    /// The scene file as given on the command line (`null` for the embedded default).
    pub file: Option<String>,
    /// The same file, absolute, as it is read back on resume.
    pub path: Option<String>,
    /// FNV-1a 64 of the scene text, hex.
    pub text_hash: String,
    /// FNV-1a 64 of the mesh's rest positions (f64 bits) and triangles, hex.
    pub mesh_hash: String,
}

/// The run's totals up to the checkpoint, and which records of `record.bin` it covers.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Record {
    /// Frames (and records of `record.bin`) up to and including the checkpoint's.
    pub frames: u64,
    /// The potential terms of every record, in record order.
    pub terms: Vec<String>,
    /// FNV-1a 64 of the first `frames` records, hex.
    pub log_hash: String,
    pub newton: RecordNewton,
    /// Wall-clock seconds so far (not exact: timings are not part of the result).
    pub timing: Timing,
    /// Whether every record ends with a contact tally (a run with obstacles).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub contact: bool,
}

impl Record {
    /// The bytes of one record of `record.bin`.
    fn size(&self) -> usize {
        record_size(self.terms.len(), self.contact)
    }
}

/// The bytes of a record with `terms` potential terms, and a contact tally if `contact`.
fn record_size(terms: usize, contact: bool) -> usize {
    8 * (4 + terms + if contact { ContactTally::WORDS } else { 0 })
}

/// [`NewtonStats`] without the mean (recomputed over the whole run).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RecordNewton {
    pub iterations_total: u64,
    pub iterations_max: u64,
    pub line_search_backtracks: u64,
    pub unconverged_steps: u64,
    pub residual_max: Exact,
    #[serde(default)]
    pub factorizations: u64,
    #[serde(default)]
    pub cg_iterations: u64,
}

impl Default for Exact {
    fn default() -> Exact {
        Exact(0.0)
    }
}

impl RecordNewton {
    pub fn new(n: &NewtonStats) -> RecordNewton {
        RecordNewton {
            iterations_total: n.iterations_total,
            iterations_max: n.iterations_max,
            line_search_backtracks: n.line_search_backtracks,
            unconverged_steps: n.unconverged_steps,
            residual_max: Exact(n.residual_max),
            factorizations: n.factorizations,
            cg_iterations: n.cg_iterations,
        }
    }

    /// Back to [`NewtonStats`] (the mean is left at 0 until the run is finished).
    pub fn unpack(&self) -> NewtonStats {
        NewtonStats {
            iterations_total: self.iterations_total,
            iterations_max: self.iterations_max,
            iterations_mean: 0.0,
            line_search_backtracks: self.line_search_backtracks,
            unconverged_steps: self.unconverged_steps,
            residual_max: self.residual_max.0,
            factorizations: self.factorizations,
            cg_iterations: self.cg_iterations,
        }
    }
}

/// `record.bin`, the append-only log of the frames' energy records (layout in the module documentation).
pub struct RecordLog {
    path: PathBuf,
    file: File,
    /// Records written, their running FNV-1a 64 and their term names (set by the first record).
    count: u64,
    hash: u64,
    terms: Option<Vec<String>>,
    /// Whether the records carry contact tallies.
    contact: bool,
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

impl RecordLog {
    /// A new, empty log at `path` (an existing file is truncated), its records with a contact tally
    /// each if `contact`.
    pub fn fresh(path: PathBuf, contact: bool) -> Result<RecordLog, String> {
        let file =
            File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        Ok(RecordLog {
            path,
            file,
            count: 0,
            hash: FNV_OFFSET,
            terms: None,
            contact,
        })
    }

    /// Appends the record of a frame and syncs it to disk.
    pub fn append(&mut self, e: &EnergyRecord) -> Result<(), String> {
        let names: Vec<String> = e.potential.keys().cloned().collect();
        match &self.terms {
            None => self.terms = Some(names),
            Some(t) if *t == names => {}
            Some(t) => {
                return Err(format!(
                    "the energy terms changed during the run ({t:?}, then {names:?})"
                ));
            }
        }
        let mut bytes = Vec::with_capacity(record_size(e.potential.len(), self.contact));
        bytes.extend_from_slice(&e.step.to_le_bytes());
        for v in [e.time, e.kinetic, e.total]
            .into_iter()
            .chain(e.potential.values().copied())
        {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        if self.contact {
            for w in e.contact.unwrap_or_default().to_words() {
                bytes.extend_from_slice(&w);
            }
        }
        let io = |err: std::io::Error| format!("{}: {err}", self.path.display());
        self.file.write_all(&bytes).map_err(io)?;
        self.file.sync_data().map_err(io)?;
        self.hash = fnv1a64_from(self.hash, &bytes);
        self.count += 1;
        Ok(())
    }

    /// The checkpoint's view of the log: how many records, their terms and hash, with `newton` and
    /// `timing`.
    pub fn record(&self, newton: &NewtonStats, timing: &Timing) -> Record {
        Record {
            frames: self.count,
            terms: self.terms.clone().unwrap_or_default(),
            log_hash: format!("fnv1a64:{:016x}", self.hash),
            newton: RecordNewton::new(newton),
            timing: timing.clone(),
            contact: self.contact,
        }
    }

    /// Reads the first `record.frames` records of the log at `path` and checks their hash; the frames
    /// and energies they describe. Touches nothing.
    ///
    /// # Errors
    /// A message saying what does not match (the caller names the directory and the fix).
    pub fn read(
        path: &Path,
        record: &Record,
    ) -> Result<(Vec<FrameRecord>, Vec<EnergyRecord>), String> {
        let bytes =
            std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let size = record.size();
        let n = record.frames as usize;
        let Some(covered) = n.checked_mul(size).filter(|&c| c <= bytes.len()) else {
            return Err(format!(
                "{} holds {} bytes, fewer than the {n} records its checkpoint lists",
                path.display(),
                bytes.len()
            ));
        };
        let hash = format!("fnv1a64:{:016x}", fnv1a64(&bytes[..covered]));
        if hash != record.log_hash {
            return Err(format!(
                "{} does not match its checkpoint (hash)",
                path.display()
            ));
        }
        let mut frames = Vec::with_capacity(n);
        let mut energies = Vec::with_capacity(n);
        for r in bytes[..covered].chunks_exact(size) {
            let word = |k: usize| -> [u8; 8] { r[8 * k..8 * k + 8].try_into().expect("8 bytes") };
            let f = |k: usize| f64::from_le_bytes(word(k));
            let step = u64::from_le_bytes(word(0));
            let (time, kinetic, total) = (f(1), f(2), f(3));
            let terms = record.terms.len();
            let potential = record
                .terms
                .iter()
                .enumerate()
                .map(|(k, name)| (name.clone(), f(4 + k)))
                .collect();
            let contact = record.contact.then(|| {
                let words: [[u8; 8]; ContactTally::WORDS] =
                    std::array::from_fn(|k| word(4 + terms + k));
                ContactTally::from_words(&words)
            });
            frames.push(FrameRecord {
                step,
                time,
                file: crate::outdir::OutputDir::frame_file(step),
            });
            energies.push(EnergyRecord {
                step,
                time,
                kinetic,
                potential,
                total,
                contact,
            });
        }
        Ok((frames, energies))
    }

    /// Reopens the log at `path` for appending after the records `record` covers, dropping any record
    /// written after them (a crash between a record and its checkpoint). Call after [`RecordLog::read`].
    pub fn reopen(path: PathBuf, record: &Record) -> Result<RecordLog, String> {
        let io = |e: std::io::Error| format!("{}: {e}", path.display());
        let size = record.size() as u64;
        let file = OpenOptions::new().write(true).open(&path).map_err(io)?;
        file.set_len(record.frames * size).map_err(io)?;
        let mut file = OpenOptions::new().append(true).open(&path).map_err(io)?;
        file.flush().map_err(io)?;
        let hash = u64::from_str_radix(record.log_hash.trim_start_matches("fnv1a64:"), 16)
            .map_err(|_| format!("{}: bad hash in its checkpoint", path.display()))?;
        Ok(RecordLog {
            path,
            file,
            count: record.frames,
            hash,
            terms: (record.frames > 0).then(|| record.terms.clone()),
            contact: record.contact,
        })
    }
}

/// A checkpoint: the header and the state it describes.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub header: Header,
    pub x: Vec<Vector3<f64>>,
    pub v: Vec<Vector3<f64>>,
    pub history: Vec<f64>,
    /// The state-dependent terms' persistent state ([`drape_forces::Potential::persistent_state`]).
    pub terms: Vec<f64>,
}

impl Checkpoint {
    /// Encodes the checkpoint in the layout of the module documentation.
    pub fn encode(&self) -> Result<Vec<u8>, String> {
        let header = serde_json::to_vec(&self.header).map_err(|e| e.to_string())?;
        let count = 3 * self.x.len() + 3 * self.v.len() + self.history.len() + self.terms.len();
        let mut bytes = Vec::with_capacity(36 + header.len() + 8 * count);
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&(header.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&header);
        bytes.extend_from_slice(&(count as u64).to_le_bytes());
        for p in self.x.iter().chain(&self.v) {
            for c in p.iter() {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        for h in self.history.iter().chain(&self.terms) {
            bytes.extend_from_slice(&h.to_le_bytes());
        }
        let sum = fnv1a64(&bytes);
        bytes.extend_from_slice(&sum.to_le_bytes());
        Ok(bytes)
    }

    /// Writes the checkpoint to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let bytes = self.encode()?;
        drape_mesh::io::atomic_write(path, |w: &mut dyn Write| w.write_all(&bytes))
            .map_err(|e| e.to_string())
    }

    /// Decodes a checkpoint, checking its magic, version, checksum and sizes.
    ///
    /// # Errors
    /// A message saying what is wrong with the file (the caller names it).
    pub fn decode(bytes: &[u8]) -> Result<Checkpoint, String> {
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err("not a drape checkpoint (wrong magic bytes)".into());
        }
        let damaged = || "truncated or damaged (its checksum does not match)".to_string();
        if bytes.len() < 8 + 4 + 8 + 8 + 8 {
            return Err(damaged());
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if fnv1a64(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
            return Err(damaged());
        }
        let version = u32::from_le_bytes(body[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(format!(
                "checkpoint format version {version}, and this drape reads version {FORMAT_VERSION}"
            ));
        }
        let mut at = 12;
        let u64_at = |at: &mut usize| -> Result<u64, String> {
            let b = body.get(*at..*at + 8).ok_or_else(damaged)?;
            *at += 8;
            Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
        };
        let h = u64_at(&mut at)? as usize;
        let header_bytes = body
            .get(at..at.checked_add(h).ok_or_else(damaged)?)
            .ok_or_else(damaged)?;
        at += h;
        let header: Header = serde_json::from_slice(header_bytes)
            .map_err(|e| format!("its header cannot be read: {e}"))?;
        let count = u64_at(&mut at)? as usize;
        let n = header.vertices;
        let expected = n
            .checked_mul(6)
            .and_then(|k| k.checked_add(header.history_len))
            .and_then(|k| k.checked_add(header.terms_len));
        if expected != Some(count) || body.len() - at != count.saturating_mul(8) {
            return Err(format!(
                "its state has {count} numbers, and {n} vertices with {} history and {} term numbers need {}",
                header.history_len,
                header.terms_len,
                expected.map_or("more".to_string(), |e| e.to_string())
            ));
        }
        let values: Vec<f64> = body[at..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        let vectors = |k: usize| -> Vec<Vector3<f64>> {
            values[3 * n * k..3 * n * (k + 1)]
                .chunks_exact(3)
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect()
        };
        Ok(Checkpoint {
            x: vectors(0),
            v: vectors(1),
            history: values[6 * n..6 * n + header.history_len].to_vec(),
            terms: values[6 * n + header.history_len..].to_vec(),
            header,
        })
    }

    /// Reads and decodes the checkpoint at `path`.
    ///
    /// # Errors
    /// [`CliError::Input`] naming the file, what is wrong and the fix.
    pub fn read(path: &Path) -> Result<Checkpoint, CliError> {
        let bytes = std::fs::read(path).map_err(|e| {
            CliError::Input(format!(
                "cannot read the checkpoint {}: {e}",
                path.display()
            ))
        })?;
        Checkpoint::decode(&bytes).map_err(|m| {
            CliError::Input(format!(
                "{}: {m}; the run cannot be resumed from it: start it again with drape run SCENE --out DIR \
                 --force",
                path.display()
            ))
        })
    }
}

/// FNV-1a, 64 bits: a small, dependency-free hash to recognise a file or a mesh again (not a
/// cryptographic one: it detects edits and damage, not tampering).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv1a64_from(FNV_OFFSET, bytes)
}

/// FNV-1a 64 continued from the state `h` (the hash of the bytes before `bytes`).
fn fnv1a64_from(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The hash of a scene text, as the checkpoint records it.
pub fn text_hash(text: &str) -> String {
    format!("fnv1a64:{:016x}", fnv1a64(text.as_bytes()))
}

/// The hash of a mesh's rest positions (f64 bits) and triangles, as the checkpoint records it.
pub fn mesh_hash(mesh: &drape_mesh::TriMesh) -> String {
    let mut bytes = Vec::with_capacity(24 * mesh.num_vertices() + 12 * mesh.triangles().len());
    for p in mesh.positions() {
        for c in p.iter() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in mesh.triangles() {
        for v in t {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    format!("fnv1a64:{:016x}", fnv1a64(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let x = vec![
            Vector3::new(0.1, -2.5e-300, 1.0 / 3.0),
            Vector3::new(7.0, 8.0, 9.0),
        ];
        let v = vec![
            Vector3::new(f64::MIN_POSITIVE, -0.0, 1e300),
            Vector3::zeros(),
        ];
        let mut newton = NewtonStats::default();
        newton.add(3, 1, 1.0 / 3.0 * 1e-9, true);
        Checkpoint {
            header: Header {
                format_version: FORMAT_VERSION,
                drape_version: "0.1.0".into(),
                pipeline: "energy".into(),
                integrator: "bdf2".into(),
                step: 4,
                time: Exact(0.1 + 0.2),
                dt: Exact(1.0 / 30.0),
                steps_planned: 10,
                vertices: 2,
                scene: SceneId {
                    file: None,
                    path: None,
                    text_hash: text_hash("a"),
                    mesh_hash: "m".into(),
                },
                history_len: 3,
                terms_len: 4,
                record: Record {
                    frames: 2,
                    terms: vec!["stvk".into()],
                    log_hash: "fnv1a64:0123456789abcdef".into(),
                    newton: RecordNewton::new(&newton),
                    timing: Timing::default(),
                    contact: false,
                },
                auto_picked: Some("pcg".into()),
            },
            x,
            v,
            history: vec![std::f64::consts::PI, -1e-17, 2.0],
            terms: vec![1.0, 1.5e7, f64::INFINITY, 1.0 / 3.0],
        }
    }

    fn bits(v: &[Vector3<f64>]) -> Vec<u64> {
        v.iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect()
    }

    #[test]
    fn a_checkpoint_round_trips_bit_for_bit() {
        let c = sample();
        let d = Checkpoint::decode(&c.encode().unwrap()).unwrap();
        assert_eq!(bits(&d.x), bits(&c.x));
        assert_eq!(bits(&d.v), bits(&c.v));
        assert_eq!(
            d.history.iter().map(|h| h.to_bits()).collect::<Vec<_>>(),
            c.history.iter().map(|h| h.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(
            d.terms.iter().map(|h| h.to_bits()).collect::<Vec<_>>(),
            c.terms.iter().map(|h| h.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(d.header.time.0.to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(d.header.dt.0.to_bits(), (1.0f64 / 30.0).to_bits());
        let n = d.header.record.newton.unpack();
        assert_eq!(n.residual_max.to_bits(), (1.0f64 / 3.0 * 1e-9).to_bits());
        assert_eq!(d.header.record.log_hash, "fnv1a64:0123456789abcdef");
    }

    fn temp(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("drape-cli-ckpt-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("record.bin")
    }

    fn energy(step: u64, kinetic: f64) -> EnergyRecord {
        EnergyRecord::new(
            step,
            step as f64 * 0.1,
            kinetic,
            &[("stvk".into(), 1.0 / 3.0), ("gravity".into(), -0.7)],
        )
    }

    #[test]
    fn the_record_log_reads_back_exactly_what_its_checkpoint_covers() {
        let path = temp("log");
        let mut log = RecordLog::fresh(path.clone(), false).unwrap();
        log.append(&energy(0, 0.0)).unwrap();
        log.append(&energy(4, 1.0 / 7.0)).unwrap();
        let covered = log.record(&NewtonStats::default(), &Timing::default());
        // a record appended after the checkpoint (a crash before the next one) is not read ...
        log.append(&energy(8, 2.0)).unwrap();
        let (frames, energies) = RecordLog::read(&path, &covered).unwrap();
        assert_eq!(frames.iter().map(|f| f.step).collect::<Vec<_>>(), [0, 4]);
        assert_eq!(frames[1].file, "frames/frame_000004.vtu");
        assert_eq!(energies[1].kinetic.to_bits(), (1.0f64 / 7.0).to_bits());
        assert_eq!(
            energies[1].potential["stvk"].to_bits(),
            (1.0f64 / 3.0).to_bits()
        );
        assert_eq!(
            energies[1].total.to_bits(),
            energy(4, 1.0 / 7.0).total.to_bits()
        );
        // ... and reopening drops it, then appends after the covered records with a continued hash.
        let mut again = RecordLog::reopen(path.clone(), &covered).unwrap();
        again.append(&energy(8, 3.0)).unwrap();
        let now = again.record(&NewtonStats::default(), &Timing::default());
        let (_, e) = RecordLog::read(&path, &now).unwrap();
        assert_eq!(
            e.iter().map(|r| r.kinetic).collect::<Vec<_>>(),
            [0.0, 1.0 / 7.0, 3.0]
        );
        assert_eq!(std::fs::metadata(&path).unwrap().len(), 3 * 8 * 6);
        // An altered record is caught by the hash.
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[60] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        assert!(RecordLog::read(&path, &now).is_err());
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn contact_tallies_ride_in_the_record_log_and_read_back_exactly() {
        use crate::contact::StepContact;
        let path = temp("contact");
        let mut log = RecordLog::fresh(path.clone(), true).unwrap();
        // the initial frame has no steps to tally
        log.append(&energy(0, 0.0)).unwrap();
        let mut tally = ContactTally::default();
        tally.add(&StepContact {
            bounded_steps: 2,
            smallest_bound: Some(1.0 / 3.0),
            active_set: Some(drape_forces::ActiveSetStats {
                active: 5,
                max_active: 7,
                min_distance: 1e-7 / 3.0,
                stiffness: 1.0 / 7.0,
                stiffness_updates: 1,
            }),
        });
        let mut second = energy(4, 1.0 / 7.0);
        second.contact = Some(tally);
        log.append(&second).unwrap();
        let covered = log.record(&NewtonStats::default(), &Timing::default());
        assert!(covered.contact);
        assert_eq!(
            std::fs::metadata(&path).unwrap().len(),
            2 * 8 * (4 + 2 + ContactTally::WORDS) as u64
        );
        let (_, e) = RecordLog::read(&path, &covered).unwrap();
        assert_eq!(e[0].contact.unwrap().steps, 0);
        assert_eq!(e[1].contact.unwrap().to_words(), tally.to_words());
        assert_eq!(e[1].contact.unwrap().smallest_bound, Some(1.0 / 3.0));
        // reopened after the covered records, it goes on with tallies
        let mut again = RecordLog::reopen(path.clone(), &covered).unwrap();
        again.append(&second).unwrap();
        let now = again.record(&NewtonStats::default(), &Timing::default());
        let (_, e) = RecordLog::read(&path, &now).unwrap();
        assert_eq!(e.len(), 3);
        assert_eq!(e[2].contact.unwrap().active_max, 7);
        // the flag survives the header's JSON; a run without contact writes no such key
        let back: Record = serde_json::from_str(&serde_json::to_string(&now).unwrap()).unwrap();
        assert!(back.contact);
        assert!(
            !serde_json::to_string(&Record::default())
                .unwrap()
                .contains("contact")
        );
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn a_truncated_or_altered_checkpoint_is_refused() {
        let bytes = sample().encode().unwrap();
        for cut in [0, 7, 20, bytes.len() / 2, bytes.len() - 1] {
            assert!(Checkpoint::decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let mut flipped = bytes.clone();
        let k = flipped.len() - 20;
        flipped[k] ^= 1;
        assert!(
            Checkpoint::decode(&flipped)
                .unwrap_err()
                .contains("damaged")
        );
        let mut other = bytes;
        other[8] = 9; // another format version (and so another checksum)
        assert!(Checkpoint::decode(&other).is_err());
    }

    #[test]
    fn the_text_hash_tells_one_character_apart() {
        assert_ne!(text_hash("dt = 0.01"), text_hash("dt = 0.02"));
        assert_eq!(text_hash("dt = 0.01"), text_hash("dt = 0.01"));
        // The FNV-1a 64 test vector of "a".
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
