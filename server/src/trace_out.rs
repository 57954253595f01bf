//! Trace files of `hydrotune simulate --trace` (SPEC §7): CSV with the
//! values as Rust's `Display` prints an `f64` (shortest round-trip digits,
//! no exponent), and JSON exactly as `serde_json` serialises `[Sample]`
//! (its `zmij` shortest digits, `null` for non-finite values). Both are
//! written byte for byte like the earlier `to_string`/`join` and
//! `serde_json::to_writer` code (tests), but without an allocation per
//! value: rows are formatted into one buffer that is handed to the writer
//! in large chunks (issue #14: the CSV cost four times the simulation).
//! `simulate --trace` writes them while the run goes on, on a second
//! thread ([`run_writing`]).

use std::io::{self, Write};
use std::ops::ControlFlow;
use std::sync::mpsc;

use sim_core::{RunOptions, RunResult, Sample, Scenario, SimError};

/// Chunk size handed to the writer, bytes.
const CHUNK: usize = 1 << 16;
/// Room after a full chunk: the longest row (12 values of at most 350
/// bytes each in `Display` form, e.g. 5e−324, plus keys) fits.
const SLACK: usize = 8192;

/// The output buffer: a zeroed block written by index, so that the many
/// short copies (keys, digits) are a few fixed-size moves instead of a
/// `memmove` call each — those calls were 40 % of the JSON writer.
struct Out {
    buf: Vec<u8>,
    pos: usize,
}

impl Out {
    fn new() -> Self {
        Self::with_len(CHUNK + SLACK)
    }

    fn with_len(len: usize) -> Self {
        Self {
            buf: vec![0; len],
            pos: 0,
        }
    }

    #[inline]
    fn byte(&mut self, b: u8) {
        self.buf[self.pos] = b;
        self.pos += 1;
    }

    /// Append `s` (≤ 64 bytes on the hot paths; longer ones are copied whole).
    #[inline]
    fn put(&mut self, s: &[u8]) {
        let (p, n) = (self.pos, s.len());
        let d = &mut self.buf[p..p + n.max(16)];
        // Two overlapping fixed-size copies cover any length in [k, 2k].
        match n {
            0 => {}
            1..4 => {
                d[0] = s[0];
                d[n / 2] = s[n / 2];
                d[n - 1] = s[n - 1];
            }
            4..8 => {
                d[..4].copy_from_slice(&s[..4]);
                d[n - 4..n].copy_from_slice(&s[n - 4..]);
            }
            8..16 => {
                d[..8].copy_from_slice(&s[..8]);
                d[n - 8..n].copy_from_slice(&s[n - 8..]);
            }
            16..=32 => {
                d[..16].copy_from_slice(&s[..16]);
                d[n - 16..n].copy_from_slice(&s[n - 16..]);
            }
            _ => d[..n].copy_from_slice(s),
        }
        self.pos = p + n;
    }

    /// Hand a full chunk to the writer.
    #[inline]
    fn flush_full(&mut self, w: &mut impl Write) -> io::Result<()> {
        if self.pos >= CHUNK {
            self.flush(w)?;
        }
        Ok(())
    }

    fn flush(&mut self, w: &mut impl Write) -> io::Result<()> {
        w.write_all(&self.buf[..self.pos])?;
        self.pos = 0;
        Ok(())
    }
}

/// The two trace file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Csv,
    Json,
}

/// A trace written piece by piece as the samples come (issue #14:
/// `simulate --trace` writes while the run goes on): [`TraceWriter::new`],
/// [`TraceWriter::rows`] per piece, [`TraceWriter::finish`]. The bytes do
/// not depend on where the pieces are cut: they are those of
/// [`write_csv`]/[`write_json`] of all the rows at once (those are this
/// writer with one piece), handed to `w` in the same 64 KiB chunks.
pub struct TraceWriter {
    format: Format,
    out: Out,
    /// JSON: `{"t_s":`, `,"x_ref_m":`, …
    keys: Vec<String>,
    /// JSON: a row was written (the next one starts with `,`).
    any_row: bool,
}

impl TraceWriter {
    /// The CSV header or the JSON array's `[`, buffered.
    pub fn new(format: Format) -> Self {
        let mut out = Out::new();
        let keys = match format {
            Format::Csv => {
                out.put(Sample::COLUMNS.join(",").as_bytes());
                out.byte(b'\n');
                Vec::new()
            }
            Format::Json => {
                out.byte(b'[');
                json_keys()
            }
        };
        Self {
            format,
            out,
            keys,
            any_row: false,
        }
    }

    /// The next rows.
    pub fn rows(&mut self, w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
        match self.format {
            Format::Csv => self.csv_rows(w, trace),
            Format::Json => self.json_rows(w, trace),
        }
    }

    /// The JSON array's `]`, and whatever is still buffered.
    pub fn finish(mut self, w: &mut impl Write) -> io::Result<()> {
        if self.format == Format::Json {
            self.out.byte(b']');
        }
        self.out.flush(w)
    }

    fn csv_rows(&mut self, w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
        let out = &mut self.out;
        for s in trace {
            for (i, v) in s.values().into_iter().enumerate() {
                if i > 0 {
                    out.byte(b',');
                }
                put_display_f64(out, v);
            }
            out.byte(b'\n');
            out.flush_full(w)?;
        }
        Ok(())
    }

    fn json_rows(&mut self, w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
        let out = &mut self.out;
        for s in trace {
            if self.any_row {
                out.byte(b',');
            }
            self.any_row = true;
            for (key, v) in self.keys.iter().zip(s.values()) {
                out.put(key.as_bytes());
                if v.is_finite() {
                    out.put(zmij::Buffer::new().format_finite(v).as_bytes());
                } else {
                    out.put(b"null");
                }
            }
            out.byte(b'}');
            out.flush_full(w)?;
        }
        Ok(())
    }
}

/// Write `trace` as CSV: a header of [`Sample::COLUMNS`], one row per sample.
pub fn write_csv(w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
    write(w, Format::Csv, trace)
}

/// Write `trace` as a JSON array of objects keyed by [`Sample::COLUMNS`].
pub fn write_json(w: &mut impl Write, trace: &[Sample]) -> io::Result<()> {
    write(w, Format::Json, trace)
}

/// Write the whole `trace` in `format`.
pub fn write(w: &mut impl Write, format: Format, trace: &[Sample]) -> io::Result<()> {
    let mut t = TraceWriter::new(format);
    t.rows(w, trace)?;
    t.finish(w)
}

/// Samples per piece handed to the writer thread of [`run_writing`]:
/// ~100 KiB, about 2.5 write chunks of TC1's JSON rows.
const PIECE: usize = 1024;
/// Pieces on their way to the writer at most: bounds a long run's memory
/// (the run waits for a slower disk) instead of keeping the whole trace.
const PIECES_IN_FLIGHT: usize = 4;

/// How [`run_writing`] failed.
#[derive(Debug)]
pub enum RunWriteError {
    /// The run failed (the trace up to its failure was written).
    Run(SimError),
    /// Writing the trace failed; the run stopped.
    Write(io::Error),
}

/// Run `scenario` with its whole trace written to `w` in `format` while
/// the run goes on (issue #14: `simulate --trace`): the simulation hands
/// pieces of samples over a bounded channel to a second thread that calls
/// `start(&mut w)` (e.g. emptying the file), then formats and writes them,
/// so formatting and the kernel's writes overlap the simulation instead of
/// following it. Same bytes as [`write`] of the run's trace. A write error
/// ends the writer thread, which drops its end of the channel: the run's
/// next hand-over fails and the run stops (no deadlock). A run that fails
/// leaves the rows up to its failure written, the format closed.
pub fn run_writing<W: Write + Send>(
    scenario: &Scenario,
    format: Format,
    mut w: W,
    start: impl FnOnce(&mut W) -> io::Result<()> + Send,
) -> Result<(RunResult, W), RunWriteError> {
    let options = RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    };
    let (to_writer, pieces) = mpsc::sync_channel::<Vec<Sample>>(PIECES_IN_FLIGHT);
    // Written pieces come back empty, so the run reuses a few buffers.
    let (spent, reuse) = mpsc::channel::<Vec<Sample>>();
    std::thread::scope(|scope| {
        let writer = std::thread::Builder::new()
            .name("trace writer".into())
            .spawn_scoped(scope, move || {
                start(&mut w)?;
                let mut t = TraceWriter::new(format);
                for mut piece in pieces {
                    t.rows(&mut w, &piece)?;
                    piece.clear();
                    // The run may have finished and stopped taking buffers back.
                    let _ = spent.send(piece);
                }
                t.finish(&mut w)?;
                w.flush()?;
                Ok(w)
            })
            .map_err(RunWriteError::Write)?;
        let mut piece = Vec::with_capacity(PIECE);
        let run = sim_core::sim::run_with_sink(scenario, &options, &mut |s| {
            piece.push(*s);
            if piece.len() < PIECE {
                return ControlFlow::Continue(());
            }
            let next = reuse
                .try_recv()
                .unwrap_or_else(|_| Vec::with_capacity(PIECE));
            match to_writer.send(std::mem::replace(&mut piece, next)) {
                Ok(()) => ControlFlow::Continue(()),
                Err(_) => ControlFlow::Break(()),
            }
        });
        if !piece.is_empty() {
            // A writer that already failed reports its error below.
            let _ = to_writer.send(piece);
        }
        drop(to_writer);
        let written = writer
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the trace writer stopped")));
        match (run, written) {
            // The run stopped because the writer had: report why it had.
            (Ok(_) | Err(SimError::Cancelled { .. }), Err(e)) => Err(RunWriteError::Write(e)),
            (Err(e), _) => Err(RunWriteError::Run(e)),
            (Ok(r), Ok(w)) => Ok((r, w)),
        }
    })
}

/// `{"t_s":`, `,"x_ref_m":`, … (the column names need no JSON escaping).
fn json_keys() -> Vec<String> {
    Sample::COLUMNS
        .iter()
        .enumerate()
        .map(|(i, c)| format!("{}\"{c}\":", if i == 0 { '{' } else { ',' }))
        .collect()
}

/// `format!("{v}")` for an f64, byte for byte. std and zmij (serde_json's
/// formatter) both print the shortest digits that round-trip, closest to
/// the exact value; they differ only when the exact binary value lies
/// exactly halfway between two shortest candidates (std prints
/// 204474516310593.63, zmij …62). Such a tie needs the exact decimal
/// expansion of v to have at most 18 significant digits, so values whose
/// expansion provably has more — every trace value with a full mantissa
/// and a fractional part — take zmij's digits laid out as `Display` does
/// (no exponent); integers below 2^53 are printed directly; all others go
/// through std.
pub fn push_display_f64(out: &mut Vec<u8>, v: f64) {
    let mut o = Out::with_len(1024);
    put_display_f64(&mut o, v);
    out.extend_from_slice(&o.buf[..o.pos]);
}

#[inline]
fn put_display_f64(out: &mut Out, v: f64) {
    if v.is_finite() && expansion_has_over_18_digits(v) {
        put_zmij_digits_as_display(out, v);
    } else if v.trunc() == v && v.abs() < 9.007_199_254_740_992e15 {
        // An integer-valued f64 below 2^53: `Display` prints its digits
        // (and "-0" for −0.0).
        put_integer(out, v);
    } else {
        use std::io::Write as _;
        let mut tmp = Vec::new();
        // Writing into a Vec cannot fail.
        let _ = write!(tmp, "{v}");
        out.put(&tmp);
    }
}

/// The decimal digits of an integer-valued |v| < 2^53, signed as `Display`.
fn put_integer(out: &mut Out, v: f64) {
    if v.is_sign_negative() {
        out.byte(b'-');
    }
    let mut n = v.abs() as u64;
    let mut digits = [0u8; 20];
    let mut i = digits.len();
    loop {
        i -= 1;
        digits[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.put(&digits[i..]);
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
fn put_zmij_digits_as_display(out: &mut Out, v: f64) {
    let mut buf = zmij::Buffer::new();
    let text = buf.format_finite(v).as_bytes();
    // No exponent: zmij's form is `Display`'s except that an integral
    // value ends in ".0" (zmij) where `Display` stops.
    // The exponent ("e-324" at most) sits in the last five bytes; a short
    // scan, not `contains` (a memchr call per value, 15 % of the CSV).
    if !text.iter().rev().take(5).any(|&c| c == b'e') {
        out.put(text.strip_suffix(b".0").unwrap_or(text));
        return;
    }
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
        out.byte(b'-');
    }
    let len = digits.len() as i32;
    if point <= 0 {
        out.put(b"0.");
        for _ in 0..-point {
            out.byte(b'0');
        }
        out.put(digits);
    } else if point >= len {
        out.put(digits);
        for _ in 0..point - len {
            out.byte(b'0');
        }
    } else {
        out.put(&digits[..point as usize]);
        out.byte(b'.');
        out.put(&digits[point as usize..]);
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
