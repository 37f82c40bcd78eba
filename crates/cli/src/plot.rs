//! What the study plots share: log axes labelled at every decade the data reach (as `10⁻³`, never two
//! labels that print alike), light minor ticks at 2..9 times each decade, and ranges padded so that no
//! marker sits on a frame. plotters picks its own key points on a log axis, and at `{:.1e}` several of
//! them printed as the same label while whole decades of data went unlabelled: here the key points
//! are chosen, not found.

use std::ops::Range;

/// `n` in Unicode superscript digits (`-3` as `⁻³`).
fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// The decade exponent and mantissa of a tick value: `(k, m)` with `v = m 10^k`, `m` an integer 1..9
/// when `v` is one (to a relative 1e-9), else `None`.
fn decompose(v: f64) -> Option<(i32, u32)> {
    if !(v.is_finite() && v > 0.0) {
        return None;
    }
    let k = v.log10().floor() as i32;
    for k in [k - 1, k, k + 1] {
        let m = if k >= 0 {
            v / 10f64.powi(k)
        } else {
            v * 10f64.powi(-k)
        };
        let r = m.round();
        if (1.0..=9.0).contains(&r) && (m - r).abs() <= 1e-9 * r {
            return Some((k, r as u32));
        }
    }
    None
}

/// A tick label on a log axis: `10⁻³` for a decade, `2×10⁻³` for another multiple, `{:.2e}` otherwise.
pub fn log_label(v: f64) -> String {
    match decompose(v) {
        Some((k, 1)) => format!("10{}", superscript(k)),
        Some((k, m)) => format!("{m}×10{}", superscript(k)),
        None => format!("{v:.2e}"),
    }
}

/// `m 10^k`, correctly rounded: `10^|k|` is exact in f64 for `|k| <= 22` (a product of exact powers), and
/// one multiplication or division by it rounds once, so `3 x 10^-1` is the double nearest 0.3 (as the
/// literal `0.3` is). `10f64.powi(k)` is not: LLVM may evaluate `powi` as repeated multiplication or as
/// `1 / 10^|k|`, differently by build, and `3.0 * 0.1` is `0.30000000000000004`.
fn times_decade(m: u32, k: i32) -> f64 {
    let p = 10f64.powi(k.abs());
    if k >= 0 {
        f64::from(m) * p
    } else {
        f64::from(m) / p
    }
}

/// The values `m 10^k` in `range` (inclusive, to a relative 1e-9) for the given mantissas, ascending.
fn multiples(range: &Range<f64>, mantissas: &[u32]) -> Vec<f64> {
    let (lo, hi) = (range.start, range.end);
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in (lo.log10().floor() as i32 - 1)..=(hi.log10().ceil() as i32 + 1) {
        for &m in mantissas {
            let v = times_decade(m, k);
            if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                out.push(v);
            }
        }
    }
    out
}

/// A log axis: its range, the labelled ticks and the light (unlabelled) ones.
#[derive(Clone, Debug, PartialEq)]
pub struct LogAxis {
    pub range: Range<f64>,
    pub major: Vec<f64>,
    pub minor: Vec<f64>,
}

impl LogAxis {
    /// An axis over the positive finite `values`, padded by `pad` (a factor, > 1) each way (without
    /// data: 1e-3 to 1), widened to the neighbouring multiples of a decade when it is narrower than two. Every decade inside is labelled; when fewer than three are, 2 and 5 times each
    /// decade are labelled too, and when that still gives fewer than three labels, every multiple 1..9:
    /// a reader always has labelled ticks to read values and slopes against.
    pub fn covering(values: impl IntoIterator<Item = f64>, pad: f64) -> LogAxis {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite() && *v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (1e-3, 1.0);
        }
        let axis = LogAxis::over((lo / pad)..(hi * pad));
        if axis.major.len() >= 2 {
            return axis;
        }
        // Narrower than two neighbouring multiples: out to the multiples around it.
        let (lo, hi) = (axis.range.start, axis.range.end);
        let (a, b) = (
            10f64.powf(lo.log10().floor()),
            10f64.powf(hi.log10().floor()),
        );
        let (lo, hi) = ((lo / a).floor() * a, (hi / b).floor() * b + b);
        LogAxis::over(lo..hi)
    }

    /// An axis over exactly `range` (positive, increasing), labelled as [`LogAxis::covering`] says;
    /// the other multiples 2..9 of each decade are light ticks.
    pub fn over(range: Range<f64>) -> LogAxis {
        const ALL: [u32; 9] = [1, 2, 3, 4, 5, 6, 7, 8, 9];
        let mut labelled: &[u32] = &[1];
        if multiples(&range, labelled).len() < 3 {
            labelled = &[1, 2, 5];
            if multiples(&range, labelled).len() < 3 {
                labelled = &ALL;
            }
        }
        let light: Vec<u32> = ALL.into_iter().filter(|m| !labelled.contains(m)).collect();
        LogAxis {
            major: multiples(&range, labelled),
            minor: multiples(&range, &light),
            range,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_decades_in_superscript_and_never_repeat() {
        assert_eq!(log_label(1e-3), "10⁻³");
        assert_eq!(log_label(1.0), "10⁰");
        assert_eq!(log_label(100.0), "10²");
        assert_eq!(log_label(2e-5), "2×10⁻⁵");
        let axis = LogAxis::covering([9.2e-3, 4.1e-4, 2.3e-6], 1.5);
        let labels: Vec<String> = axis.major.iter().map(|v| log_label(*v)).collect();
        // every decade the data reach, once each
        assert_eq!(labels, ["10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²"]);
        assert!(axis.range.start < 2.3e-6 && axis.range.end > 9.2e-3);
    }

    #[test]
    fn a_range_within_one_decade_labels_two_and_five_times_the_decade() {
        let axis = LogAxis::covering([0.0625, 0.25], 1.6);
        let labels: Vec<String> = axis.major.iter().map(|v| log_label(*v)).collect();
        assert_eq!(labels, ["5×10⁻²", "10⁻¹", "2×10⁻¹"]);
        // light ticks between them, none on a labelled value
        assert!(axis.minor.iter().all(|v| !axis.major.contains(v)));
        assert!(axis.minor.contains(&0.3) && axis.minor.contains(&0.07));
        // a range holding a single multiple (0.0295..0.0378 after padding holds only 0.03) is widened to
        // the multiples around it, 0.02 and 0.04, and labelled at every multiple; the tick values are
        // the doubles nearest them (`times_decade` rounds once)
        let narrow = LogAxis::covering([0.031, 0.036], 1.05);
        assert_eq!(narrow.major, [0.02, 0.03, 0.04], "{narrow:?}");
        assert!(narrow.range.start <= 0.031 / 1.05 && narrow.range.end >= 0.036 * 1.05);
    }

    #[test]
    fn no_data_gives_a_default_axis() {
        let axis = LogAxis::covering([f64::NAN, -1.0, 0.0], 2.0);
        assert_eq!(axis.major, [1e-3, 1e-2, 1e-1, 1.0]);
    }
}
