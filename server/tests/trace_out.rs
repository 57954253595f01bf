//! The trace writers write byte for byte what the earlier ones wrote
//! (`to_string` + `join` per CSV row, `serde_json::to_writer` for JSON):
//! on a fixture (a whole TC1 M-STA run plus rows of edge values), on every
//! preset's trace, and on random traces built to hit each path of the
//! writers' branches (repeated values, short decimals, k·h, edge values);
//! the same bytes when the trace comes in pieces ([`TraceWriter`], as
//! `simulate --trace` writes it while the run goes on), cut anywhere, and
//! in the file the CLI writes.

use std::io::Write;

use rand::{Rng, RngExt, SeedableRng};
use server::trace_out::{Format, TraceWriter, write_csv, write_json};
use sim_core::{NoCatalog, RunOptions, Sample, Scenario, presets, run};

/// The CSV writer before issue #14.
fn old_csv(trace: &[Sample]) -> Vec<u8> {
    let mut w = Vec::new();
    writeln!(w, "{}", Sample::COLUMNS.join(",")).expect("write");
    for s in trace {
        let row: Vec<String> = s.values().iter().map(|v| v.to_string()).collect();
        writeln!(w, "{}", row.join(",")).expect("write");
    }
    w
}

fn preset_trace(name: &str) -> Vec<Sample> {
    let doc = presets::scenario_document(name).expect("preset");
    let s = Scenario::from_value(doc, &NoCatalog).expect("valid");
    let opts = RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    };
    run(&s, &opts).expect("run").trace
}

fn fixture() -> Vec<Sample> {
    let mut trace = preset_trace("axis2_tc1_msta");
    let edges = [
        0.0,
        -0.0,
        1e-7,
        -2.5e-12,
        1e21,
        f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        12_345_678.0,
    ];
    for (i, v) in edges.iter().enumerate() {
        let mut s = trace[i];
        s.u = *v;
        s.p_a_pa = -*v;
        s.gain_true_m_s = v / 3.0;
        trace.push(s);
    }
    trace
}

#[test]
fn csv_is_byte_identical_to_the_old_writer() {
    let trace = fixture();
    let mut new = Vec::new();
    write_csv(&mut new, &trace).expect("write");
    assert!(new.len() > 1_000_000);
    assert!(new == old_csv(&trace), "CSV differs");
}

#[test]
fn json_is_byte_identical_to_serde_json() {
    let trace = fixture();
    let mut new = Vec::new();
    write_json(&mut new, &trace).expect("write");
    let old = serde_json::to_vec(&trace).expect("serde_json");
    assert!(new == old, "JSON differs");
    let mut empty = Vec::new();
    write_json(&mut empty, &[]).expect("write");
    assert_eq!(empty, b"[]");
    assert_eq!(in_pieces(Format::Json, &[], &[0]).bytes, b"[]");
    let header = format!("{}\n", Sample::COLUMNS.join(","));
    assert_eq!(in_pieces(Format::Csv, &[], &[0]).bytes, header.as_bytes());
}

/// Both writers give the old bytes, whole and in pieces (`cuts`: which of
/// [`assert_pieces_identical`]'s cuts, all if `None`).
fn assert_both_identical(trace: &[Sample], what: &str, cuts: Option<usize>) {
    let mut new = Vec::new();
    write_csv(&mut new, trace).expect("write");
    let old = old_csv(trace);
    assert!(new == old, "CSV differs: {what}");
    assert_pieces_identical(Format::Csv, trace, &old, what, cuts);
    let mut new = Vec::new();
    write_json(&mut new, trace).expect("write");
    let old = serde_json::to_vec(trace).expect("serde_json");
    assert!(new == old, "JSON differs: {what}");
    assert_pieces_identical(Format::Json, trace, &old, what, cuts);
}

/// A writer that records the size of each write.
#[derive(Default)]
struct Recorder {
    bytes: Vec<u8>,
    writes: Vec<usize>,
}

impl Write for Recorder {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.bytes.extend_from_slice(buf);
        self.writes.push(buf.len());
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// `trace` handed to a [`TraceWriter`] in pieces of `sizes` (cycled; 0 =
/// an empty piece), the bytes and the writes it made.
fn in_pieces(format: Format, trace: &[Sample], sizes: &[usize]) -> Recorder {
    let mut w = Recorder::default();
    let mut t = TraceWriter::new(format);
    let mut rest = trace;
    for &n in sizes.iter().cycle() {
        let (piece, more) = rest.split_at(n.min(rest.len()));
        t.rows(&mut w, piece).expect("write");
        rest = more;
        if rest.is_empty() {
            break;
        }
    }
    t.finish(&mut w).expect("write");
    w
}

/// The pieces' bytes are `old` for cuts after every row, every second
/// row, odd and random sizes, empty pieces and the whole trace at once;
/// and the writes are the same as with one piece.
fn assert_pieces_identical(
    format: Format,
    trace: &[Sample],
    old: &[u8],
    what: &str,
    only: Option<usize>,
) {
    let whole = in_pieces(format, trace, &[trace.len()]);
    assert!(
        whole.bytes == old,
        "{format:?} in one piece differs: {what}"
    );
    let mut rng = rand::rngs::StdRng::seed_from_u64(trace.len() as u64);
    let random: Vec<usize> = (0..50).map(|_| rng.random_range(0..3000)).collect();
    let cuts: [&[usize]; 7] = [
        &[1],
        &[2],
        &[3],
        &[1023, 1, 1025],
        &[0, 5, 0, 0, 17],
        &[4096],
        &random,
    ];
    for (i, sizes) in cuts.into_iter().enumerate() {
        if only.is_some_and(|only| only % cuts.len() != i) {
            continue;
        }
        let w = in_pieces(format, trace, sizes);
        let cut = &sizes[..sizes.len().min(5)];
        assert!(
            w.bytes == old,
            "{format:?} in pieces of {cut:?} differs: {what}"
        );
        assert_eq!(w.writes, whole.writes, "{format:?} pieces {cut:?}: {what}");
    }
}

#[test]
fn every_preset_trace_is_byte_identical() {
    for name in presets::names() {
        assert_both_identical(&preset_trace(name), name, None);
    }
}

/// `hydrotune simulate --trace` (the trace written while the run goes on,
/// on a second thread) writes the old writers' bytes for every preset, and
/// replaces a longer file that was there before.
#[test]
fn the_cli_writes_the_old_bytes_for_every_preset() {
    let dir = tempfile::tempdir().expect("temp dir");
    for name in presets::names() {
        let doc = presets::scenario_document(name).expect("preset");
        let scenario = dir.path().join(format!("{name}-scenario.json"));
        std::fs::write(&scenario, doc.to_string()).expect("scenario");
        let trace = preset_trace(name);
        let old: [(&str, Vec<u8>); 2] = [
            ("csv", old_csv(&trace)),
            ("json", serde_json::to_vec(&trace).expect("serde_json")),
        ];
        for (ext, old) in old {
            let path = dir.path().join(format!("{name}.{ext}"));
            std::fs::write(&path, vec![b'x'; old.len() + 100_000]).expect("old file");
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_hydrotune"))
                .arg("simulate")
                .arg(&scenario)
                .arg("--trace")
                .arg(&path)
                .output()
                .expect("run");
            assert!(out.status.success(), "{name}: {out:?}");
            assert!(!out.stdout.is_empty(), "{name}: metrics");
            let new = std::fs::read(&path).expect("trace");
            assert!(
                new == old,
                "{name}.{ext} differs ({} vs {} bytes)",
                new.len(),
                old.len()
            );
        }
    }
}

/// Kinds of value in [`random_value`].
const KINDS: u32 = 12;

/// One value of a random trace column: each branch aims at a path of the
/// writers or at a boundary of one.
fn random_value(rng: &mut impl Rng, kind: u32, k: u64) -> f64 {
    let sign = if rng.random::<bool>() { -1.0 } else { 1.0 };
    match kind {
        // Any bit pattern: every exponent, subnormals, NaN payloads.
        0 => f64::from_bits(rng.random::<u64>()),
        // A decimal n·10^−d of 1..=17 digits, 0..=25 places (text parse:
        // the double nearest to it, as a trace of such values holds).
        1 | 2 => {
            let digits = rng.random_range(1..=17u32);
            let n = rng.random_range(1..10u64.pow(digits));
            let d = rng.random_range(0..=25u32);
            sign * format!("{n}e-{d}").parse::<f64>().expect("decimal")
        }
        // Time-like k·h and multiples of binary and decimal steps.
        3 => k as f64 * [1e-3, 5e-4, 1e-4, 2e-3, 0.01, 0.1, 0.25][rng.random_range(0..7)],
        4 => sign * k as f64 * 1e-3 + rng.random_range(0..3) as f64,
        // Integer-valued floats, near 2^53, 10^15, 10^16 and beyond.
        5 => {
            let e = rng.random_range(0..=70);
            sign * (rng.random::<u64>() >> rng.random_range(0..64)) as f64 * 2f64.powi(e - 10)
        }
        6 => {
            let base: f64 = [1e15, 1e16, 9.007_199_254_740_992e15, 1e-5, 1e-4, 1.0, 1e21]
                [rng.random_range(0..7)];
            let ulps = rng.random_range(-4..=4i64);
            sign * f64::from_bits((base.to_bits() as i64 + ulps) as u64)
        }
        7 => [
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            f64::MIN,
            1.0,
            -1.0,
        ][rng.random_range(0..13)],
        // Subnormals and huge or tiny magnitudes.
        8 => sign * f64::from_bits(rng.random::<u64>() >> 12),
        9 => sign * rng.random::<f64>() * 10f64.powi(rng.random_range(-320..=308)),
        // Trace-like full-precision values.
        _ => sign * rng.random::<f64>() * 10f64.powi(rng.random_range(-9..=8)),
    }
}

/// Random traces: each column repeats its previous value often (runs of
/// equal bits, as a constant supply pressure or a dwell), keeps one kind
/// of value for a while (so a column learns and loses the short form),
/// and switches kind now and then.
#[test]
fn random_traces_are_byte_identical() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(1414);
    for round in 0..20 {
        let rows = rng.random_range(0..6_000usize);
        let mut trace: Vec<Sample> = Vec::with_capacity(rows);
        let mut kinds = [0u32; 12];
        let mut prev = [0.0f64; 12];
        for k in 0..rows as u64 {
            let mut values = [0.0f64; 12];
            for (c, v) in values.iter_mut().enumerate() {
                if rng.random_range(0..50) == 0 {
                    kinds[c] = rng.random_range(0..KINDS);
                }
                *v = if k > 0 && rng.random_range(0..3) == 0 {
                    prev[c]
                } else if rng.random_range(0..4) == 0 {
                    let kind = rng.random_range(0..KINDS);
                    random_value(&mut rng, kind, k)
                } else {
                    random_value(&mut rng, kinds[c], k)
                };
            }
            prev = values;
            trace.push(sample_of(values));
        }
        // One of the cuts per trace, each cut on a few traces.
        assert_both_identical(&trace, &format!("random trace {round}"), Some(round));
    }
}

fn sample_of(v: [f64; 12]) -> Sample {
    Sample {
        t_s: v[0],
        x_ref_m: v[1],
        x_m: v[2],
        e_m: v[3],
        u: v[4],
        x_v: v[5],
        p_a_pa: v[6],
        p_b_pa: v[7],
        p_s_pa: v[8],
        v_m_s: v[9],
        v_ref_m_s: v[10],
        gain_true_m_s: v[11],
    }
}
