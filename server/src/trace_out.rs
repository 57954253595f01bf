//! Trace files of `hydrotune simulate --trace` (SPEC §7): CSV with the
//! values as Rust's `Display` prints an `f64` (shortest round-trip digits,
//! no exponent), and JSON exactly as `serde_json` serialises `[Sample]`
//! (its `zmij` shortest digits, `null` for non-finite values). Both are
//! written byte for byte like the earlier `to_string`/`join` and
//! `serde_json::to_writer` code (tests), but without an allocation per
//! value: rows are formatted into one buffer that is handed to the writer
//! in large chunks (issue #14: the CSV cost four times the simulation).

use std::io::{self, Write};

use sim_core::Sample;

/// Chunk size handed to the writer, bytes.
const CHUNK: usize = 1 << 16;

/// Write `trace` as CSV: a header of [`Sample::COLUMNS`], one row per sample.
pub fn write_csv(w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
    let mut out = Vec::with_capacity(CHUNK + 512);
    out.extend_from_slice(Sample::COLUMNS.join(",").as_bytes());
    out.push(b'\n');
    for s in trace {
        for (i, v) in s.values().into_iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            push_display_f64(&mut out, v);
        }
        out.push(b'\n');
        flush_full(w, &mut out)?;
    }
    w.write_all(&out)
}

/// Write `trace` as a JSON array of objects keyed by [`Sample::COLUMNS`].
pub fn write_json(w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
    let keys = json_keys();
    let mut out = Vec::with_capacity(CHUNK + 512);
    out.push(b'[');
    for (row, s) in trace.iter().enumerate() {
        if row > 0 {
            out.push(b',');
        }
        for (key, v) in keys.iter().zip(s.values()) {
            out.extend_from_slice(key.as_bytes());
            push_json_f64(&mut out, v);
        }
        out.push(b'}');
        flush_full(w, &mut out)?;
    }
    out.push(b']');
    w.write_all(&out)
}

fn flush_full(w: &mut impl Write, out: &mut Vec<u8>) -> io::Result<()> {
    if out.len() >= CHUNK {
        w.write_all(out)?;
        out.clear();
    }
    Ok(())
}

/// `{"t_s":`, `,"x_ref_m":`, … (the column names need no JSON escaping).
fn json_keys() -> Vec<String> {
    Sample::COLUMNS
        .iter()
        .enumerate()
        .map(|(i, c)| format!("{}\"{c}\":", if i == 0 { '{' } else { ',' }))
        .collect()
}

/// serde_json's number: shortest round-trip digits, `null` if not finite.
fn push_json_f64(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        out.extend_from_slice(zmij::Buffer::new().format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

/// `format!("{v}")` for an f64, byte for byte. std and zmij (serde_json's
/// formatter) both print the shortest digits that round-trip, closest to
/// the exact value; they differ only when the exact binary value lies
/// exactly halfway between two shortest candidates (std prints
/// 204474516310593.63, zmij …62). Such a tie needs the exact decimal
/// expansion of v to have at most 18 significant digits, so values whose
/// expansion provably has more — every trace value with a full mantissa
/// and a fractional part — take zmij's digits laid out as `Display` does
/// (no exponent); all others go through std.
pub fn push_display_f64(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() && expansion_has_over_18_digits(v) {
        push_zmij_digits_as_display(out, v);
    } else {
        use std::io::Write as _;
        // Writing into a Vec cannot fail.
        let _ = write!(out, "{v}");
    }
}

/// v = m·2^−k with m odd and k > 0 has the exact expansion m·5^k / 10^k,
/// whose significant digits are those of m·5^k; true if that integer is
/// ≥ 2^60.5 > 10^18 (lower bound: ⌊log₂ m⌋ + k·log₂ 5). Integers, zero
/// and huge values (k ≤ 0) answer false.
fn expansion_has_over_18_digits(v: f64) -> bool {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    let fraction = bits & ((1u64 << 52) - 1);
    let (m, e) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    if m == 0 {
        return false;
    }
    let k = -(e + i64::from(m.trailing_zeros()));
    let m = m >> m.trailing_zeros();
    k > 0
        && f64::from(63 - m.leading_zeros()) + k as f64 * std::f64::consts::LOG2_10 * LOG10_5
            >= 60.5
}

/// log₁₀ 5 (so LOG2_10·LOG10_5 = log₂ 5).
const LOG10_5: f64 = 0.698_970_004_336_018_8;

/// zmij's shortest digits of a finite v without an exponent, as `Display`.
fn push_zmij_digits_as_display(out: &mut Vec<u8>, v: f64) {
    let mut buf = zmij::Buffer::new();
    let text = buf.format_finite(v).as_bytes();
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    let (mantissa, exponent) = match text.iter().position(|&c| c == b'e') {
        Some(i) => (&text[..i], parse_exponent(&text[i + 1..])),
        None => (text, 0),
    };
    // The digits without the point; `point` = digits before the point.
    let mut digits = [0u8; 40];
    let mut n = 0;
    let mut point = mantissa.len() as i32;
    for &c in mantissa {
        if c == b'.' {
            point = n as i32;
        } else if n < digits.len() {
            digits[n] = c;
            n += 1;
        }
    }
    point += exponent;
    let mut first = 0;
    while first + 1 < n && digits[first] == b'0' {
        first += 1;
        point -= 1;
    }
    while n > first + 1 && digits[n - 1] == b'0' {
        n -= 1;
    }
    let digits = &digits[first..n];
    if negative {
        out.push(b'-');
    }
    let len = digits.len() as i32;
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', (-point) as usize));
        out.extend_from_slice(digits);
    } else if point >= len {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', (point - len) as usize));
    } else {
        out.extend_from_slice(&digits[..point as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[point as usize..]);
    }
}

fn parse_exponent(s: &[u8]) -> i32 {
    let (sign, digits) = match s.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, s),
    };
    sign * digits
        .iter()
        .fold(0i32, |acc, &c| acc * 10 + i32::from(c - b'0'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn display(v: f64) -> String {
        let mut out = Vec::new();
        push_display_f64(&mut out, v);
        String::from_utf8(out).expect("ascii")
    }

    #[test]
    fn display_matches_std_on_edge_and_tie_prone_values() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            0.1,
            1e-7,
            1.5e-300,
            f64::MIN_POSITIVE,
            5e-324,
            1e21,
            f64::MAX,
            f64::MIN,
            123.456,
            f64::from_bits(0x42e7_3efd_dd21_4834), // 204474516310593.625, a tie
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Few fractional bits and large integers: where ties live.
        for i in 0..2000u32 {
            let base = 2f64.powi(40 + (i % 24) as i32) + f64::from(i) * 7.0;
            for frac in [0.5, 0.25, 0.125, 0.0625, 0.375] {
                values.push(base + frac);
                values.push(-(base + frac));
            }
        }
        for v in values {
            assert_eq!(display(v), v.to_string(), "bits {:#x}", v.to_bits());
        }
    }

    /// Random bit patterns (every exponent) and values in the ranges of a
    /// trace (positions, errors, pressures, small and large magnitudes).
    #[test]
    fn display_matches_std_on_a_million_random_values() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(14);
        for i in 0..1_000_000 {
            let v = if i % 2 == 0 {
                f64::from_bits(rng.random::<u64>())
            } else {
                rng.random_range(-2e7..2e7) * 10f64.powi(rng.random_range(-12..3))
            };
            assert_eq!(display(v), v.to_string(), "bits {:#x}", v.to_bits());
        }
    }
}
