//! Every float drape writes to JSON (summary.json, study.json, checkpoint headers) must read back as the
//! same bits: a sharded study is merged from its shards' study.json, and a merged study must be bit for
//! bit the unsharded one. serde_json's default float parser takes a fast path that is not always
//! correctly rounded; the workspace enables its `float_roundtrip` feature. These values are ones that
//! fast path gets wrong (the first is the one a merged convergence study printed one ulp off).

use serde_json::Value;

/// Strings whose correctly rounded value serde_json's fast path misses (each checked to fail without
/// `float_roundtrip`).
const HARD: [&str; 3] = [
    "0.009235540887075873",
    "2.2250738585072011e-308",
    "9007199254740993.0",
];

#[test]
fn json_floats_parse_correctly_rounded() {
    for s in HARD {
        let expected: f64 = s.parse().unwrap();
        let parsed: f64 = serde_json::from_str(s).unwrap();
        assert_eq!(parsed.to_bits(), expected.to_bits(), "{s}");
    }
}

#[test]
fn json_floats_written_by_drape_read_back_bit_for_bit() {
    // A deterministic sweep over magnitudes and mantissas (SplitMix64 bits, finite values only).
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut values = Vec::new();
    while values.len() < 20_000 {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        let v = f64::from_bits(z ^ (z >> 31));
        if v.is_finite() {
            values.push(v);
        }
    }
    values.extend(HARD.iter().map(|s| s.parse::<f64>().unwrap()));
    let text = serde_json::to_string(&values).unwrap();
    let back: Vec<f64> = serde_json::from_str(&text).unwrap();
    let wrong = values
        .iter()
        .zip(&back)
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .count();
    assert_eq!(
        wrong,
        0,
        "{wrong} of {} values changed in a JSON round trip",
        values.len()
    );
    // Through `Value` too (how the resume and merge code read files).
    let v: Value = serde_json::from_str(&text).unwrap();
    let via_value: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        values
            .iter()
            .zip(&via_value)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}
