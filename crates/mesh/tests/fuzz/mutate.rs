//! Structured mutations of valid text inputs, as proptest strategies: what the fuzz tests of the OBJ
//! reader (drape-mesh `tests/fuzz_obj.rs`) and of the scene reader (drape-scene `tests/fuzz_scene.rs`,
//! which includes this file by path) feed to the readers.
//!
//! A [`Mutation`] holds raw random numbers, not positions: it is applied to whatever text it is given,
//! each number taken modulo the number of lines, bytes or tokens there are. That keeps every generated
//! recipe valid for every seed file, and lets proptest shrink a failing recipe (fewer mutations, smaller
//! numbers) without knowing the text.
//!
//! The fuzz configuration ([`config`]) is fixed-seed (ChaCha, [`SEED`]) so CI runs the same cases every
//! time; `PROPTEST_CASES=N` sets the number of cases and `PROPTEST_RNG_SEED=S` another seed, for a long
//! local campaign (docs/robustness.md).

#![allow(dead_code)]

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngAlgorithm, RngSeed};

/// The fixed seed of the CI runs.
pub const SEED: u64 = 0x0d2a_9e5f_1a7e_2026;

/// The proptest configuration of a fuzz target: `cases` unless `PROPTEST_CASES` says otherwise, the
/// fixed seed unless `PROPTEST_RNG_SEED` says otherwise, ChaCha, failures persisted beside the test
/// source (`tests/NAME.proptest-regressions`, replayed first on the next run), and a short shrink budget (a fuzz failure
/// is minimised by hand into a corpus file anyway).
pub fn config(cases: u32) -> Config {
    let env_u64 = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<u64>().ok());
    Config {
        cases: env_u64("PROPTEST_CASES").map_or(cases, |n| n as u32),
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(env_u64("PROPTEST_RNG_SEED").unwrap_or(SEED)),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        max_shrink_iters: 2048,
        ..Config::default()
    }
}

/// Values a number is replaced with: the non-finite, the overflowing, the signed zero, the integer
/// boundaries (u32, i64, u64) and the nonsensical.
pub const NUMBERS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "-0",
    "-0.0",
    "0",
    "0.0",
    "-1",
    "1e308",
    "-1e308",
    "1e400",
    "1e-400",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551616",
    "-9223372036854775808",
    "123456789012345678901234567890",
    "1.",
    ".5",
    "1e",
    "0x10",
    "1_000",
    "2.5",
];

/// Bytes inserted at random: the reader's delimiters, a BOM, invalid UTF-8, NUL, CR, quotes.
pub const INSERTS: &[&[u8]] = &[
    b"\n",
    b"\r\n",
    b"#",
    b"/",
    b"//",
    b" ",
    b"\t",
    b"\x00",
    b"\xff",
    b"\xc3",
    b"\xef\xbb\xbf",
    b"\"",
    b"'",
    b"[",
    b"]",
    b"{",
    b"}",
    b"=",
    b",",
    b"[[",
    b"\\",
    b"\x0b",
    b"\x1b[31m",
];

/// One edit of a text. The numbers are reduced modulo what the text has when applied.
#[derive(Clone, Debug)]
pub enum Mutation {
    /// Keep only the first `at` bytes (cut mid-line, mid-token, mid-table).
    Truncate(usize),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Replace the `k`-th number token with `NUMBERS[v]`.
    ReplaceNumber(usize, usize),
    /// Replace the `k`-th token with a copy of the `j`-th (from the same text).
    ReplaceToken(usize, usize),
    /// Insert `INSERTS[v]` at byte `at`.
    InsertPiece(usize, usize),
    /// Insert arbitrary bytes at byte `at`.
    InsertBytes(usize, Vec<u8>),
    /// Flip one bit of byte `at`.
    FlipBit(usize, u8),
}

/// Any one mutation, weighted towards the structured ones.
pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => any::<usize>().prop_map(Mutation::Truncate),
        2 => any::<usize>().prop_map(Mutation::DeleteLine),
        2 => any::<usize>().prop_map(Mutation::DuplicateLine),
        2 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        5 => (any::<usize>(), any::<usize>()).prop_map(|(k, v)| Mutation::ReplaceNumber(k, v)),
        3 => (any::<usize>(), any::<usize>()).prop_map(|(k, j)| Mutation::ReplaceToken(k, j)),
        2 => (any::<usize>(), any::<usize>()).prop_map(|(a, v)| Mutation::InsertPiece(a, v)),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(a, b)| Mutation::InsertBytes(a, b)),
        1 => (any::<usize>(), 0u8..8).prop_map(|(a, b)| Mutation::FlipBit(a, b)),
    ]
}

/// One to four mutations, in order.
pub fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    proptest::collection::vec(mutation(), 1..=4)
}

/// Byte ranges of the lines of `text` (without their `\n`).
fn lines(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            out.push((start, i));
            start = i + 1;
        }
    }
    if start < text.len() {
        out.push((start, text.len()));
    }
    out
}

fn is_delimiter(b: u8) -> bool {
    b.is_ascii_whitespace() || b"/[]{},=\"'".contains(&b)
}

/// Byte ranges of the tokens of `text`: maximal runs without whitespace or delimiters.
pub fn tokens(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &b) in text.iter().enumerate() {
        match (start, is_delimiter(b)) {
            (None, false) => start = Some(i),
            (Some(s), true) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, text.len()));
    }
    out
}

/// Byte ranges of the number tokens: tokens made of digits, signs, `.`, `e`, `E` with a digit in them.
pub fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    tokens(text)
        .into_iter()
        .filter(|&(a, b)| {
            let t = &text[a..b];
            t.iter().any(u8::is_ascii_digit) && t.iter().all(|c| b"0123456789+-.eE".contains(c))
        })
        .collect()
}

fn splice(text: &mut Vec<u8>, (a, b): (usize, usize), with: &[u8]) {
    text.splice(a..b, with.iter().copied());
}

/// Applies one mutation in place.
pub fn apply(text: &mut Vec<u8>, m: &Mutation) {
    let n = text.len();
    match m {
        Mutation::Truncate(at) => text.truncate(at % (n + 1)),
        Mutation::DeleteLine(i) | Mutation::DuplicateLine(i) => {
            let ls = lines(text);
            if ls.is_empty() {
                return;
            }
            let (a, b) = ls[i % ls.len()];
            let end = (b + 1).min(n); // with its newline, if it has one
            if matches!(m, Mutation::DeleteLine(_)) {
                text.drain(a..end);
            } else {
                let mut copy = text[a..b].to_vec();
                copy.push(b'\n');
                splice(text, (a, a), &copy);
            }
        }
        Mutation::SwapLines(i, j) => {
            let ls = lines(text);
            if ls.len() < 2 {
                return;
            }
            let (mut x, mut y) = (ls[i % ls.len()], ls[j % ls.len()]);
            if x.0 > y.0 {
                std::mem::swap(&mut x, &mut y);
            }
            if x == y {
                return;
            }
            let (lx, ly) = (text[x.0..x.1].to_vec(), text[y.0..y.1].to_vec());
            splice(text, y, &lx); // the later one first, so the earlier range stays valid
            splice(text, x, &ly);
        }
        Mutation::ReplaceNumber(k, v) => {
            let ns = numbers(text);
            if !ns.is_empty() {
                splice(
                    text,
                    ns[k % ns.len()],
                    NUMBERS[v % NUMBERS.len()].as_bytes(),
                );
            }
        }
        Mutation::ReplaceToken(k, j) => {
            let ts = tokens(text);
            if !ts.is_empty() {
                let (a, b) = ts[j % ts.len()];
                let with = text[a..b].to_vec();
                splice(text, ts[k % ts.len()], &with);
            }
        }
        Mutation::InsertPiece(at, v) => {
            let at = at % (n + 1);
            splice(text, (at, at), INSERTS[v % INSERTS.len()]);
        }
        Mutation::InsertBytes(at, bytes) => {
            let at = at % (n + 1);
            splice(text, (at, at), bytes);
        }
        Mutation::FlipBit(at, bit) => {
            if n > 0 {
                text[at % n] ^= 1 << (bit % 8);
            }
        }
    }
}

/// `seed` with every mutation applied in turn.
pub fn mutated(seed: &[u8], ms: &[Mutation]) -> Vec<u8> {
    let mut text = seed.to_vec();
    for m in ms {
        apply(&mut text, m);
    }
    text
}

/// The number of lines a reader can report for `text` (a final line without `\n` counts; an empty text
/// has one, empty, line).
pub fn line_count(text: &[u8]) -> usize {
    text.iter().filter(|&&b| b == b'\n').count() + 1
}
