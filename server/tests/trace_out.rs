//! The trace writers write byte for byte what the earlier ones wrote
//! (`to_string` + `join` per CSV row, `serde_json::to_writer` for JSON)
//! on a fixture: a whole TC1 run plus rows of edge values.

use std::io::Write;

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

fn fixture() -> Vec<Sample> {
    let doc = presets::scenario_document("axis2_tc1_msta").expect("preset");
    let s = Scenario::from_value(doc, &NoCatalog).expect("valid");
    let opts = RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    };
    let mut trace = run(&s, &opts).expect("run").trace;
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
