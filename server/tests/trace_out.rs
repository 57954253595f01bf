//! The trace writers write byte for byte what the earlier ones wrote
//! (`to_string` + `join` per CSV row, `serde_json::to_writer` for JSON):
//! on a fixture (a whole TC1 M-STA run plus rows of edge values), on every
//! preset's trace, and on random traces built to hit each path of the
//! writers' branches (repeated values, short decimals, k·h, edge values).

use std::io::Write;

use rand::{Rng, RngExt, SeedableRng};
use server::trace_out::{write_csv, write_json};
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
}

fn assert_both_identical(trace: &[Sample], what: &str) {
    let mut new = Vec::new();
    write_csv(&mut new, trace).expect("write");
    assert!(new == old_csv(trace), "CSV differs: {what}");
    let mut new = Vec::new();
    write_json(&mut new, trace).expect("write");
    assert!(
        new == serde_json::to_vec(trace).expect("serde_json"),
        "JSON differs: {what}"
    );
}

#[test]
fn every_preset_trace_is_byte_identical() {
    for name in presets::names() {
        assert_both_identical(&preset_trace(name), name);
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
        assert_both_identical(&trace, &format!("random trace {round}"));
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
