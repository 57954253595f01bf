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

/// `format!("{v}")` for an f64, formatted in place (std's own shortest
/// round-trip algorithm: other shortest-digit libraries break exact ties
/// differently, e.g. zmij prints 204474516310593.62 where std prints …63).
pub fn push_display_f64(out: &mut Vec<u8>, v: f64) {
    use std::io::Write as _;
    // Writing into a Vec cannot fail.
    let _ = write!(out, "{v}");
}
