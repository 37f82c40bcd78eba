//! Fuzzing the OBJ reader with proptest (stable Rust), and the corpus of nasty inputs as regression
//! tests.
//!
//! Property, for every input: [`parse_obj`] returns (never panics); an error's message is non-empty and
//! names the file; an error about one line of the file starts with `FILE:LINE:` for a line that exists;
//! a mesh error that names elements gives their OBJ lines; an accepted mesh has one line per vertex and
//! per triangle, finite coordinates, and in-range triangles.
//!
//! Inputs: (a) arbitrary bytes, (b) OBJ-like token soup, (c) structured mutations of the valid seed files
//! in `tests/corpus/obj/seeds/` and of a file drape itself writes (see `fuzz/mutate.rs`). The case counts
//! below (4000, 4000, 10000) keep each target well under a second in the test profile; `PROPTEST_CASES=100000 cargo test -p
//! drape-mesh --test fuzz_obj` runs a long campaign (docs/robustness.md).

#[path = "fuzz/mutate.rs"]
mod mutate;

use std::path::{Path, PathBuf};

use drape_mesh::io::{ObjError, parse_obj, read_obj, write_obj};
use drape_mesh::{Grid, MeshError};
use mutate::{Mutation, config, line_count, mutated};
use proptest::prelude::*;

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/obj")
}

/// The valid seed files, plus a grid with UV written by drape's own writer.
fn seeds() -> Vec<Vec<u8>> {
    let dir = corpus_dir().join("seeds");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    files.sort();
    let mut out: Vec<Vec<u8>> = files.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let tmp = std::env::temp_dir().join(format!("drape-fuzz-obj-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mesh = Grid::new([3, 2], [1.0, 0.5]).build().unwrap();
    let path = tmp.join("grid.obj");
    write_obj(&path, &mesh, mesh.positions()).unwrap();
    out.push(std::fs::read(&path).unwrap());
    std::fs::remove_dir_all(&tmp).ok();
    out
}

/// The 1-based line an error is about, for the variants that are about one line.
fn error_line(e: &ObjError) -> Option<usize> {
    match e {
        ObjError::Number { line, .. }
        | ObjError::NonFinite { line, .. }
        | ObjError::Arity { line, .. }
        | ObjError::Corner { line, .. }
        | ObjError::ZeroIndex { line, .. }
        | ObjError::IndexOutOfRange { line, .. }
        | ObjError::Unsupported { line, .. }
        | ObjError::PartialFaceUv { line, .. }
        | ObjError::NotText { line, .. } => Some(*line),
        _ => None,
    }
}

/// The property every input must satisfy; returns whether the input was accepted.
fn check(bytes: &[u8]) -> Result<bool, TestCaseError> {
    match parse_obj(bytes, "fuzz.obj") {
        Ok(m) => {
            let (nv, nt) = (m.mesh.num_vertices(), m.mesh.num_triangles());
            prop_assert!(nt > 0 && nv >= 3);
            prop_assert_eq!(m.vertex_lines.len(), nv);
            prop_assert_eq!(m.triangle_lines.len(), nt);
            let lines = line_count(bytes);
            prop_assert!(m.vertex_lines.iter().all(|&l| (1..=lines).contains(&l)));
            prop_assert!(m.triangle_lines.iter().all(|&l| (1..=lines).contains(&l)));
            prop_assert!(m.mesh.positions().iter().flatten().all(|c| c.is_finite()));
            prop_assert!(
                m.mesh
                    .triangles()
                    .iter()
                    .flatten()
                    .all(|&v| (v as usize) < nv)
            );
            Ok(true)
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(
                msg.starts_with("fuzz.obj"),
                "message without the file: {msg}"
            );
            prop_assert!(msg.len() > "fuzz.obj: ".len() + 10, "empty message: {msg}");
            prop_assert!(!msg.contains('\u{fffd}'), "replacement character in: {msg}");
            // Tokens are quoted with anything but printable ASCII escaped, and the file name is ASCII.
            prop_assert!(
                msg.chars().all(|c| c.is_ascii_graphic() || c == ' '),
                "unescaped character in: {msg:?}"
            );
            if let Some(line) = error_line(&e) {
                prop_assert!(
                    (1..=line_count(bytes)).contains(&line),
                    "line {line}: {msg}"
                );
                let prefix = format!("fuzz.obj:{line}:");
                prop_assert!(msg.starts_with(&prefix), "{msg}");
            }
            if let ObjError::Mesh { source, .. } = &e
                && !matches!(
                    source,
                    MeshError::Empty { .. } | MeshError::MaterialCoordinateCount { .. }
                )
            {
                prop_assert!(msg.contains(" on line "), "no OBJ line in: {msg}");
            }
            if let ObjError::Mesh { .. } = &e {
                // Coordinates were finite when read: a NaN or infinity here is an overflow inside
                // validation, reported as something it is not.
                prop_assert!(!msg.contains("NaN") && !msg.contains("inf"), "{msg}");
            }
            Ok(false)
        }
    }
}

/// OBJ-ish tokens for the token soup.
const SOUP: &[&str] = &[
    "v",
    "vt",
    "vn",
    "f",
    "o",
    "g",
    "s",
    "l",
    "#",
    " ",
    " ",
    " ",
    "\n",
    "\n",
    "/",
    "//",
    "0",
    "1",
    "2",
    "3",
    "-1",
    "-2",
    "0.5",
    "1e400",
    "nan",
    "-0",
    "4294967296",
    "\r",
    "\t",
    "1/1",
    "2//1",
    "\u{feff}",
];

proptest! {
    #![proptest_config(config(4000))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        check(&bytes)?;
    }

    #[test]
    fn obj_token_soup_never_panics(parts in proptest::collection::vec(0..SOUP.len(), 0..120)) {
        let text: String = parts.iter().map(|&i| SOUP[i]).collect();
        check(text.as_bytes())?;
    }
}

proptest! {
    #![proptest_config(config(10000))]

    #[test]
    fn mutations_of_valid_files_never_panic(
        which in any::<usize>(),
        ms in mutate::mutations(),
    ) {
        let seeds = seeds_cached();
        let bytes = mutated(&seeds[which % seeds.len()], &ms);
        check(&bytes)?;
    }
}

fn seeds_cached() -> &'static [Vec<u8>] {
    static SEEDS: std::sync::OnceLock<Vec<Vec<u8>>> = std::sync::OnceLock::new();
    SEEDS.get_or_init(seeds)
}

#[test]
fn every_seed_is_valid_and_the_mutations_change_it() {
    let seeds = seeds_cached();
    assert!(seeds.len() >= 4);
    for s in seeds {
        assert!(check(s).unwrap(), "{}", String::from_utf8_lossy(s));
    }
    // Each mutation kind really edits the text (so the fuzz target is not fuzzing the seeds).
    let s = &seeds[0];
    for m in [
        Mutation::Truncate(10),
        Mutation::DeleteLine(3),
        Mutation::DuplicateLine(3),
        Mutation::SwapLines(2, 5),
        Mutation::ReplaceNumber(4, 0),
        Mutation::ReplaceToken(1, 7),
        Mutation::InsertPiece(17, 7),
        Mutation::InsertBytes(5, vec![0xff]),
        Mutation::FlipBit(8, 3),
    ] {
        assert_ne!(&mutated(s, std::slice::from_ref(&m)), s, "{m:?}");
    }
    // A number replaced by NaN in a vertex line is caught on that line.
    let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let bad = mutated(text, &[Mutation::ReplaceNumber(3, 0)]);
    assert_eq!(bad, b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    let e = parse_obj(&bad, "fuzz.obj").unwrap_err();
    assert!(matches!(e, ObjError::NonFinite { line: 2, .. }), "{e}");
}

// ---------------------------------------------------------------------------------------------------
// The corpus: every file in tests/corpus/obj/ (but seeds/) with the error it must give.

/// `expected.tsv`: file, the line the error names (`-` for a whole-mesh error), a substring the message
/// must contain, and where the entry came from.
fn corpus_table() -> Vec<(String, Option<usize>, String)> {
    let table = std::fs::read_to_string(corpus_dir().join("expected.tsv")).unwrap();
    table
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert!(
                f.len() >= 3,
                "expected.tsv line {l:?}: file, line, substring, origin"
            );
            let line = (f[1] != "-").then(|| f[1].parse().expect("a line number or -"));
            (f[0].to_string(), line, f[2].to_string())
        })
        .collect()
}

#[test]
fn every_corpus_file_gives_its_expected_error() {
    let dir = corpus_dir();
    let table = corpus_table();
    // Every file is in the table and every table entry is a file.
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "seeds" && n != "expected.tsv")
        .collect();
    files.sort();
    let mut listed: Vec<String> = table.iter().map(|(f, _, _)| f.clone()).collect();
    listed.sort();
    assert_eq!(files, listed, "tests/corpus/obj and expected.tsv disagree");
    assert!(table.len() >= 20, "{} entries", table.len());

    for (name, line, expected) in &table {
        let path = dir.join(name);
        let e = match read_obj(&path) {
            Ok(_) => panic!("{name}: accepted, expected an error containing {expected:?}"),
            Err(e) => e,
        };
        let msg = e.to_string();
        assert!(msg.contains(expected.as_str()), "{name}: {msg}");
        assert!(
            msg.contains(name.as_str()),
            "{name}: the file is not named: {msg}"
        );
        if let Some(line) = line {
            let prefix = format!("{name}:{line}:");
            assert!(msg.contains(&prefix), "{name}: expected {prefix} in {msg}");
        }
        // And the in-memory reader gives the same error (a folder has no bytes to parse).
        if path.is_file() {
            check(&std::fs::read(&path).unwrap()).unwrap();
        }
    }
}

#[test]
fn a_byte_order_mark_and_non_utf8_names_are_accepted_but_not_non_text_data() {
    let plain = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj").unwrap();
    // A BOM before the first statement is skipped (it used to make `\u{feff}v` an unknown statement).
    let bom = parse_obj(b"\xef\xbb\xbfv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj").unwrap();
    assert_eq!(bom.mesh.positions(), plain.mesh.positions());
    assert_eq!(bom.mesh.triangles(), plain.mesh.triangles());
    // Latin-1 in a comment or in a group name is harmless.
    let named = parse_obj(
        b"# caf\xe9\ng t\xeate\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "t.obj",
    );
    assert_eq!(named.unwrap().mesh.triangles(), plain.mesh.triangles());
    // A BOM anywhere else is not text the reader understands: it is named with its column.
    let e = parse_obj(b"v 0 0 0\n\xef\xbb\xbfv 1 0 0\n", "t.obj").unwrap_err();
    assert!(e.to_string().starts_with("t.obj:2:"), "{e}");
    // Latin-1 in a number is named with its line and column, not shown as a replacement character.
    let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1\xb70\n", "t.obj").unwrap_err();
    match &e {
        ObjError::NotText {
            line, column, what, ..
        } => assert_eq!(
            (*line, *column, what.as_str()),
            (3, 6, "byte 0xb7 (invalid UTF-8)")
        ),
        other => panic!("{other:?}"),
    }
}
