//! JSON that reads back as the bits it was written from.
//!
//! A sharded study is merged from its shards' study.json, and the merged errors and orders must equal
//! the unsharded study's bit for bit, so every float must survive `f64 -> text -> f64` exactly.
//! serde_json writes floats with ryu (the shortest text that rounds back to the same `f64`), but its
//! default parser takes a fast path (`mantissa * 10^exponent` in `f64` arithmetic) that is not always
//! correctly rounded: it reads `0.009235540887075873` one ulp low (`0.009235540887075872`). Its
//! `float_roundtrip` feature makes the parser correctly rounded. That feature is set once, on the
//! workspace's `serde_json` dependency, and every crate that reads JSON takes that dependency; this
//! module is the one place drape-study writes and reads JSON, and its tests (and
//! `crates/study/tests/json_roundtrip.rs`) fail if the feature is ever lost.
//!
//! Non-finite floats have no JSON form: serde_json writes NaN and infinities as `null` (a stability
//! cell's energy drift after a blow-up can be infinite). Such fields read back as NaN
//! ([`nan_if_null`]); they are the only values that do not round-trip.

use serde::{Deserialize, Deserializer, Serialize};

/// `value` as pretty-printed JSON.
///
/// # Errors
/// serde_json's (a map with non-string keys; drape's data has none).
pub fn to_string_pretty<T: Serialize + ?Sized>(value: &T) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(value)
}

/// Parses JSON text into `T`, every float correctly rounded.
///
/// # Errors
/// serde_json's, with line and column.
pub fn from_str<T: for<'de> Deserialize<'de>>(text: &str) -> Result<T, serde_json::Error> {
    serde_json::from_str(text)
}

/// Reads a float written by serde_json: a number, or `null` (how it writes NaN and infinities) as NaN.
///
/// # Errors
/// When the value is neither a number nor null.
pub fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    /// The string the merged study misread; the correctly rounded value ends in ...873.
    #[test]
    fn the_merged_studys_value_parses_correctly_rounded() {
        let text = "0.009235540887075873";
        let parsed: f64 = super::from_str(text).unwrap();
        assert_eq!(parsed.to_bits(), text.parse::<f64>().unwrap().to_bits());
        assert_eq!(format!("{parsed:e}"), "9.235540887075873e-3");
    }
}
